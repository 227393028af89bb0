"""Declarative validation of case files (TOML) at the boundary.

Each stage declares the sections it reads as a :class:`Section` of fields; a case is
validated against them before any work or output starts.  Every failure is a
:class:`CaseError` whose message is one line naming the key path, the value and the
allowed range, so the CLI can print it and exit with code 2.

The same specs generate the case-file reference in the README (``ropefem spec``), so the
documentation cannot drift from what the loader accepts.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "CaseError",
    "Refused",
    "REQUIRED",
    "Num",
    "Int",
    "Str",
    "Name",
    "Bool",
    "Section",
    "Table",
    "NumList",
    "validate",
    "reference_rows",
]


class CaseError(ValueError):
    """An invalid input, described in one line: key path, offending value, allowed range."""

    def __init__(self, path: str, value: Any, allowed: str, problem: str = "invalid value"):
        self.path, self.value, self.allowed, self.problem = path, value, allowed, problem
        shown = _short(value)
        super().__init__(f"{path or '<case>'}: {problem} {shown}; allowed: {allowed}")


class Refused(RuntimeError):
    """The command cannot go ahead now although its input is valid - a folder another ropefem
    process is writing, a scheduler that does not answer: one line naming the option, its value,
    what would be needed and why (CLI exit 2, nothing written)."""

    def __init__(self, path: str, value: Any, allowed: str, problem: str):
        self.path, self.value, self.allowed, self.problem = path, value, allowed, problem
        super().__init__(f"{path}: {problem} {_short(value)}; needs: {allowed}")


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class _Required:
    def __repr__(self) -> str:  # shown in the reference table
        return "required"


REQUIRED: Any = _Required()


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


@dataclass(frozen=True)
class Num:
    """A real number in SI units; ``gt``/``ge``/``lt``/``le`` bound it."""

    unit: str
    default: Any = REQUIRED
    doc: str = ""
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None

    def allowed(self) -> str:
        lo = f"> {self.gt:g}" if self.gt is not None else (f">= {self.ge:g}" if self.ge is not None else "")
        hi = f"< {self.lt:g}" if self.lt is not None else (f"<= {self.le:g}" if self.le is not None else "")
        rng = " and ".join(p for p in (lo, hi) if p) or "any finite number"
        return f"{rng} ({self.unit})" if self.unit else rng

    def check(self, value: Any, path: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CaseError(path, value, self.allowed(), f"expected a number, got {type(value).__name__}")
        value = float(value)
        if not math.isfinite(value):
            raise CaseError(path, value, self.allowed(), "non-finite number")
        bad = (
            (self.gt is not None and not value > self.gt)
            or (self.ge is not None and not value >= self.ge)
            or (self.lt is not None and not value < self.lt)
            or (self.le is not None and not value <= self.le)
        )
        if bad:
            raise CaseError(path, value, self.allowed(), "out of range")
        return value


@dataclass(frozen=True)
class Int(Num):
    """An integer count."""

    unit: str = ""

    def check(self, value: Any, path: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise CaseError(path, value, self.allowed(), f"expected an integer, got {type(value).__name__}")
        super().check(value, path)
        return int(value)


@dataclass(frozen=True)
class Str:
    default: Any = REQUIRED
    doc: str = ""
    choices: Sequence[str] | None = None
    unit: str = ""

    def allowed(self) -> str:
        return "one of " + ", ".join(map(repr, self.choices)) if self.choices else "a string"

    def check(self, value: Any, path: str) -> str:
        if not isinstance(value, str):
            raise CaseError(path, value, self.allowed(), f"expected a string, got {type(value).__name__}")
        if self.choices is not None and value not in self.choices:
            raise CaseError(path, value, self.allowed(), "unknown choice")
        return value


@dataclass(frozen=True)
class Name(Str):
    """A name that becomes part of a file path: letters, digits, ``-``, ``_``, ``.``; 1-64
    characters; not ``.`` or ``..`` (so it can never reach outside the folder it is put in)."""

    def allowed(self) -> str:
        return "1-64 letters, digits, '-', '_' or '.', not '.' or '..'"

    def check(self, value: Any, path: str) -> str:
        value = super().check(value, path)
        if not _NAME_RE.fullmatch(value) or value in (".", ".."):
            raise CaseError(path, value, self.allowed(), "not a safe name")
        return value


_NAME_RE = re.compile(r"[A-Za-z0-9_.-]{1,64}")


@dataclass(frozen=True)
class Bool:
    default: Any = REQUIRED
    doc: str = ""
    unit: str = ""

    def allowed(self) -> str:
        return "true or false"

    def check(self, value: Any, path: str) -> bool:
        if not isinstance(value, bool):
            raise CaseError(path, value, self.allowed(), f"expected a boolean, got {type(value).__name__}")
        return value


@dataclass(frozen=True)
class NumList:
    """A list of numbers, each checked by ``item``."""

    item: Num
    default: Any = REQUIRED
    doc: str = ""
    min_len: int = 1
    max_len: int = 10_000
    increasing: bool = False
    unit: str = ""

    def allowed(self) -> str:
        order = ", strictly increasing" if self.increasing else ""
        return f"a list of {self.min_len}..{self.max_len} numbers {self.item.allowed()}{order}"

    def check(self, value: Any, path: str) -> list[float]:
        if not isinstance(value, list):
            raise CaseError(path, value, self.allowed(), f"expected a list, got {type(value).__name__}")
        if not self.min_len <= len(value) <= self.max_len:
            raise CaseError(path, value, self.allowed(), f"wrong length {len(value)}")
        out = [self.item.check(v, _join(path, i)) for i, v in enumerate(value)]
        if self.increasing and any(b <= a for a, b in zip(out, out[1:])):
            raise CaseError(path, value, self.allowed(), "not increasing")
        return out


@dataclass(frozen=True)
class Section:
    """A TOML table with a fixed set of keys; unknown keys are errors."""

    fields: Mapping[str, Any]
    doc: str = ""
    default: Any = REQUIRED  # a whole section may be optional: default={} fills its defaults
    unit: str = ""

    def allowed(self) -> str:
        return "a table with keys " + ", ".join(self.fields)

    def check(self, value: Any, path: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise CaseError(path, value, self.allowed(), f"expected a table, got {type(value).__name__}")
        for key in value:
            if key not in self.fields:
                raise CaseError(_join(path, key), value[key], "keys " + ", ".join(self.fields), "unknown key")
        out: dict[str, Any] = {}
        for key, spec in self.fields.items():
            sub = _join(path, key)
            if key in value:
                out[key] = spec.check(value[key], sub)
            elif spec.default is REQUIRED:
                raise CaseError(sub, None, spec.allowed(), "missing key")
            elif isinstance(spec, (Section, Table)) and spec.default is not None:
                out[key] = spec.check(spec.default, sub)
            else:
                out[key] = spec.default
        return out


@dataclass(frozen=True)
class Table:
    """An array of tables (``[[layers]]``), each a :class:`Section`."""

    item: Section
    default: Any = REQUIRED
    doc: str = ""
    min_len: int = 1
    max_len: int = 1000
    unit: str = ""

    def allowed(self) -> str:
        return f"{self.min_len}..{self.max_len} tables"

    def check(self, value: Any, path: str) -> list[dict[str, Any]]:
        if not isinstance(value, list):
            raise CaseError(path, value, self.allowed(), f"expected an array of tables, got {type(value).__name__}")
        if not self.min_len <= len(value) <= self.max_len:
            raise CaseError(path, f"{len(value)} entries", self.allowed(), "wrong count")
        return [self.item.check(v, _join(path, i)) for i, v in enumerate(value)]


def validate(spec: Section, data: Any, path: str = "") -> dict[str, Any]:
    """Check ``data`` against ``spec``; return a new dict with defaults filled in."""
    return spec.check(data, path)


def reference_rows(spec: Section, path: str = "") -> list[tuple[str, str, str, str]]:
    """(key path, unit / allowed, default, description) rows for the docs."""
    rows: list[tuple[str, str, str, str]] = []
    for key, sub in spec.fields.items():
        p = _join(path, key)
        if isinstance(sub, Section):
            rows.append((f"[{p}]", "table", "optional" if sub.default is not REQUIRED else "required", sub.doc))
            rows += reference_rows(sub, p)
        elif isinstance(sub, Table):
            rows.append((f"[[{p}]]", sub.allowed(), "required" if sub.default is REQUIRED else "optional", sub.doc))
            rows += reference_rows(sub.item, p + "[]")
        else:
            default = sub.default
            shown = "required" if default is REQUIRED else ("—" if default is None else repr(default))
            rows.append((p, sub.allowed(), shown, sub.doc))
    return rows
