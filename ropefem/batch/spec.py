"""Batch files: the spec, sweep keys and their expansion into validated cases."""

from __future__ import annotations

import copy
import itertools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..case import check_input_file, load_case, read_toml, strand_case_spec, tomllib, validate_case
from ..pipeline import case_key, has_duty_cycle, load_source
from ..schema import Bool, CaseError, Int, Name, Section, Str, Table, validate

BATCH_SPEC = Section(
    {
        "name": Name(doc="batch name, used for the default output folder results/batch-<name>"),
        "description": Str(default="", doc="free text"),
        "base_case": Str(doc="strand case file the sweeps modify, relative to the batch file"),
        "stages": Str(
            default="full", choices=("full", "solve"), doc="full pipeline, or mesh + one solve at load.axial_force_N"
        ),
        "render": Bool(default=False, doc="write the PNG renders of every case"),
        "retries": Int(default=2, ge=0, le=10, doc="extra attempts for a case that raises or crashes its worker"),
        "sweep": Section({}, doc="dotted case key -> list of values (cartesian product)"),
    },
    doc="batch file",
)


#: the largest sweep accepted (cases after expansion); a larger one is refused before any work
MAX_CASES = 10_000


_KEY_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


@dataclass
class Batch:
    name: str
    path: Path
    base_case: Path
    stages: str
    render: bool
    retries: int
    sweep: dict[str, list[Any]]
    cases: list[dict[str, Any]] = field(default_factory=list)  # validated case dicts
    params: list[dict[str, Any]] = field(default_factory=list)  # the swept values of each
    ids: list[str] = field(default_factory=list)


def _parse_key(key: str, where: str = "sweep.") -> list[tuple[str, int | None]]:
    parts = []
    for token in key.split("."):
        m = _KEY_RE.match(token)
        if not m:
            raise CaseError(
                f"{where}{key}",
                key,
                "a dotted case key such as 'load.axial_force_N' or 'strand.layers[0].lay_length_m'",
                "malformed key",
            )
        parts.append((m.group(1), int(m.group(2)) if m.group(2) is not None else None))
    return parts


def _check_key(key: str, where: str = "sweep.") -> list[tuple[str, int | None]]:
    """Resolve ``key`` against the strand case spec (unknown keys are errors)."""
    parts = _parse_key(key, where)
    spec: Any = strand_case_spec()
    for i, (name, index) in enumerate(parts):
        fields = spec.fields if isinstance(spec, Section) else {}
        if name not in fields:
            raise CaseError(f"{where}{key}", name, "keys " + ", ".join(fields), "unknown case key")
        spec = fields[name]
        if isinstance(spec, Table):
            if index is None:
                raise CaseError(f"{where}{key}", name, f"{name}[index]", "array of tables needs an index")
            spec = spec.item
        elif index is not None:
            raise CaseError(f"{where}{key}", f"{name}[{index}]", name, "not an array of tables")
    if isinstance(spec, (Section, Table)):
        raise CaseError(f"{where}{key}", key, "a key holding a value, not a table", "not a value")
    return parts


def set_key(data: dict[str, Any], key: str, value: Any, where: str = "sweep.") -> dict[str, Any]:
    """A deep copy of the raw case ``data`` with dotted ``key`` set to ``value``."""
    out = copy.deepcopy(data)
    node: Any = out
    parts = _parse_key(key, where)
    for depth, (name, index) in enumerate(parts):
        last = depth == len(parts) - 1
        if index is not None:
            seq = node.get(name)
            if not isinstance(seq, list) or index >= len(seq):
                have = len(seq) if isinstance(seq, list) else 0
                raise CaseError(f"{where}{key}", index, f"an index below {have}", "no such entry in the base case")
            node = seq[index]
            if last:
                raise CaseError(f"{where}{key}", key, "a key holding a value", "not a value")
            continue
        if last:
            node[name] = value
        else:
            node = node.setdefault(name, {})
            if not isinstance(node, dict):
                raise CaseError(f"{where}{key}", node, "a table", "not a table in the base case")
    return out


def _check_values(key: str, values: Any) -> list[Any]:
    if not isinstance(values, list) or not values:
        raise CaseError(f"sweep.{key}", values, "a non-empty list of values", "expected a list")
    for v in values:
        if isinstance(v, (dict, list)):
            raise CaseError(f"sweep.{key}", v, "numbers, strings or booleans", "not a scalar")
    return values


def load_batch(path: str | Path) -> Batch:
    """Read a batch file, expand and validate every case (nothing is written)."""

    path = Path(path)
    raw = read_toml(path)
    sweep_raw = raw.get("sweep", {})
    if not isinstance(sweep_raw, dict):
        raise CaseError("sweep", sweep_raw, "a table of key = [values]", "expected a table")
    head = validate(BATCH_SPEC, {k: v for k, v in raw.items() if k != "sweep"} | {"sweep": {}})
    base = Path(head["base_case"])
    base = (base if base.is_absolute() else path.resolve().parent / base).resolve()
    check_input_file(base, "base_case", head["base_case"])
    base_raw = read_toml(base)
    sweep: dict[str, list[Any]] = {}
    for key, values in sweep_raw.items():
        _check_key(key)
        sweep[key] = _check_values(key, values)
    n = math.prod(len(v) for v in sweep.values()) if sweep else 1
    if n > MAX_CASES:
        raise CaseError(
            "sweep", f"{n} cases", f"at most {MAX_CASES} cases per batch (split the sweep)", "sweep too large:"
        )
    batch = Batch(
        name=head["name"],
        path=path.resolve(),
        base_case=base.resolve(),
        stages=head["stages"],
        render=head["render"],
        retries=head["retries"],
        sweep=sweep,
    )
    keys = list(sweep)
    sources: dict[tuple, dict[str, Any] | None] = {}
    for i, combo in enumerate(itertools.product(*(sweep[k] for k in keys))):
        data = base_raw
        params = dict(zip(keys, combo))
        for k, v in params.items():
            data = set_key(data, k, v)
        try:
            case = validate_case(data, batch.base_case)
            source = None
            if batch.stages == "full" and has_duty_cycle(case):
                dc = case["duty_cycle"]
                ref = (dc["machine_case"], dc.get("loads_csv"))
                if ref not in sources:
                    sources[ref] = load_source(case)
                source = sources[ref]
        except CaseError as exc:
            where = f"sweep case {i}" if params else "base case"
            raise CaseError(
                f"{exc.path} ({where}: {_params_text(params)})" if params else exc.path,
                exc.value,
                exc.allowed,
                exc.problem,
            ) from None
        batch.cases.append(case)
        batch.params.append(params)
        batch.ids.append(case_key(case, source, batch.stages))
    return batch


def parse_value(text: str) -> Any:
    """A TOML value (``2.0e4``, ``true``, ``"S"``); anything else is taken as a string."""

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def load_case_with(path: str | Path, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """:func:`ropefem.case.load_case` with ``KEY=VALUE`` overrides (``ropefem run --set``)."""

    if not overrides:
        return load_case(path)
    data = read_toml(path)
    for item in overrides:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise CaseError("--set", item, "KEY=VALUE, e.g. fatigue.n_load_levels=3", "malformed override")
        _check_key(key, where="--set ")
        data = set_key(data, key, parse_value(text.strip()), where="--set ")
    return validate_case(data, path)


def _params_text(params: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in params.items())
