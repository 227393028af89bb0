"""The whole pipeline for one strand case: dynamics -> mesh -> FE at the load levels -> fatigue.

Every artifact is cached by a content hash of exactly the inputs it depends on
(:func:`ropefem.cache.content_hash`), so a re-run — or another case of a batch that differs only
in the load — reuses the load history, the mesh and each level's solution:

=============  ==============================================================  ===================
artifact       key payload                                                     cache folder
=============  ==============================================================  ===================
load history   the validated machine case (without its file path), or the     ``loads/<key>/``
               bytes of ``duty_cycle.loads_csv``
mesh           ``[strand]``, ``[placement]``, ``[mesh]``                       ``mesh/`` (stage 2)
solution       mesh key + ``[material]``, ``[load]`` (force = level),          ``solutions/<key>/``
               ``[contact]``, ``[solver]``
=============  ==============================================================  ===================

Cached folders are sealed (size and SHA-256 of each file, :func:`ropefem.cache.seal`),
published atomically and built under an exclusive file lock per key, so concurrent batch
workers never build the same artifact twice nor read a half-written one, and a damaged entry
is rebuilt instead of used.  The output folder is one ropefem owns (:mod:`ropefem.folders`):
checked before any work, assembled under a temporary name beside ``out_dir`` and swapped into
place at the end, so a failed run leaves the old folder as it was, and invalid input (a
:class:`~ropefem.schema.CaseError`, raised before any stage writes) leaves nothing at all.

Stages are looked up in :data:`STAGES` (name -> ``"module:attribute"``) when used, so a build
without one of them stops with :class:`StageUnavailable` naming it instead of a traceback.
``$ROPEFEM_STAGES`` may name a module whose own ``STAGES`` dict overrides entries (used by the
tests to run the batch machinery with cheap stand-in stages).
"""

from __future__ import annotations

import copy
import hashlib
import importlib
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from geometry.spec import GEOMETRY_VERSION
from ropefem.fem.spec import require_load

from . import __version__
from .cache import check_entry, checked_cache, content_hash, default_cache_dir, link_tree, seal, staged
from .case import check_input_file
from .folders import OutputClaim, claim_output, output_folder
from .fsops import file_lock
from .io import write_json
from .progress import stage as stage_timer
from .progress import status
from .schema import CaseError

__all__ = [
    "STAGES",
    "StageUnavailable",
    "StageFailed",
    "get_stage",
    "required_stages",
    "check_stages",
    "Prepared",
    "RunResult",
    "prepare",
    "run_case",
    "run",
    "mesh_key",
    "solution_key",
    "loads_key",
    "case_key",
    "strip_timings",
    "input_files",
    "RUN_WRITES",
]

#: stage function -> "module:attribute" (see docs/architecture.md)
STAGES: dict[str, str] = {
    "load_machine_case": "ropefem.case:load_machine_case",
    "simulate": "dynamics:simulate",
    "build_mesh": "geometry:build_mesh",
    "solve_case": "ropefem.fem:solve_case",
    "load_levels": "ropefem.fatigue:load_levels",
    "assess": "ropefem.fatigue:assess",
}

#: which stage (for messages) each function belongs to
_STAGE_OF = {
    "load_machine_case": "dynamics",
    "simulate": "dynamics",
    "build_mesh": "geometry",
    "solve_case": "FE",
    "load_levels": "fatigue",
    "assess": "fatigue",
}

#: keys that carry wall-clock time; kept out of deterministic result files
_TIMING_KEYS = {"time_s", "timings", "wall_s", "elapsed_s"}


class StageFailed(RuntimeError):
    """A stage raised while running (solver divergence, gmsh failure, ...): names the stage."""


@contextmanager
def _step(name: str, index: int, total: int) -> Iterator[Any]:
    """Timed pipeline step; an unexpected exception becomes :class:`StageFailed` naming it."""
    try:
        with stage_timer(name, index, total) as t:
            yield t
    except (CaseError, StageUnavailable, StageFailed, KeyboardInterrupt):
        raise
    except Exception as exc:  # noqa: BLE001 - re-raised with the stage named, cause chained
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise StageFailed(f"{name} failed: {type(exc).__name__}: {first}") from exc


class StageUnavailable(RuntimeError):
    """A stage this case needs is not part of this build (not written yet, or failed to import)."""

    def __init__(self, name: str, ref: str, reason: str):
        self.name, self.ref, self.reason = name, ref, reason
        super().__init__(f"the {_STAGE_OF.get(name, name)} stage is not available in this build ({ref}: {reason})")


def _overrides() -> dict[str, Any]:
    mod = os.environ.get("ROPEFEM_STAGES", "")
    if not mod:
        return {}
    return dict(getattr(importlib.import_module(mod), "STAGES", {}))


def get_stage(name: str) -> Callable[..., Any]:
    """The callable for stage function ``name`` (a key of :data:`STAGES`)."""
    over = _overrides()
    if name in over and callable(over[name]):
        return over[name]
    ref = over.get(name, STAGES[name])
    module, _, attr = ref.partition(":")
    try:
        fn = getattr(importlib.import_module(module), attr)
    except ModuleNotFoundError as exc:
        raise StageUnavailable(name, ref, f"module {exc.name} not found") from None
    except AttributeError:
        raise StageUnavailable(name, ref, f"{module} has no {attr!r} yet") from None
    except ImportError as exc:  # a stage that exists but cannot load (missing system library, ...)
        raise StageUnavailable(name, ref, str(exc).splitlines()[0]) from None
    return fn


def has_duty_cycle(case: dict[str, Any]) -> bool:
    dc = case["duty_cycle"]
    return bool(dc["machine_case"] or dc.get("loads_csv"))


def required_stages(case: dict[str, Any], stages: str = "full") -> list[str]:
    """Stage functions ``case`` needs: mesh + solve always; dynamics + fatigue with a duty cycle.

    ``stages="solve"`` runs only mesh + one solve at ``load.axial_force_N`` (batch load sweeps).
    """
    names = ["build_mesh", "solve_case"]
    if stages == "full" and has_duty_cycle(case):
        dyn = [] if case["duty_cycle"].get("loads_csv") else ["load_machine_case", "simulate"]
        names = [*dyn, *names, "load_levels", "assess"]
    return names


def check_stages(case: dict[str, Any], stages: str = "full") -> None:
    """Raise :class:`StageUnavailable` for the first stage the case needs that is missing."""
    for name in required_stages(case, stages):
        get_stage(name)


# ----------------------------------------------------------------------------- hashing


def _public(d: Any) -> Any:
    """``d`` without private keys (``_path`` ...) at any depth: hashes must not see file paths."""
    if isinstance(d, dict):
        return {k: _public(v) for k, v in d.items() if not k.startswith("_")}
    if isinstance(d, list):
        return [_public(v) for v in d]
    return d


def loads_key(source: dict[str, Any]) -> str:
    """Key of a load history from its source (see :func:`load_source`)."""
    return content_hash("loads", _public(source))


def mesh_key(case: dict[str, Any]) -> str:
    """Key of the case's mesh: its geometry tables and the geometry stage's version (a change of
    the meshing code must not reuse solutions on the old meshes)."""
    payload = {k: case[k] for k in ("strand", "placement", "mesh")}
    return content_hash("mesh", {**payload, "geometry_version": GEOMETRY_VERSION})


def solution_key(case: dict[str, Any], axial_force_N: float | None) -> str:
    load = dict(case["load"])
    if axial_force_N is not None:
        load["axial_force_N"], load["axial_displacement_m"] = float(axial_force_N), None
    payload = {"mesh": mesh_key(case), "load": load, **{k: case[k] for k in ("material", "contact", "solver")}}
    return content_hash("solution", payload)


def case_key(case: dict[str, Any], source: dict[str, Any] | None = None, stages: str = "full") -> str:
    """Content id of a whole case: its physics tables, its load source (machine case content
    or load-history file content, not their paths), the stages run."""
    body = {k: v for k, v in _public(case).items() if k not in ("name", "description")}
    if stages == "full" and has_duty_cycle(case):
        body["duty_cycle"] = dict(
            body["duty_cycle"], machine_case=None, loads_csv=None, source=_public(source) if source else None
        )
    else:
        body.pop("duty_cycle", None)
    return content_hash("case", {"case": body, "stages": stages})


# ----------------------------------------------------------------------------- timings


def _is_timing(key: str) -> bool:
    return key in _TIMING_KEYS or key.startswith(("time_", "timing", "wall_")) or key.endswith(("_time_s", "_wall_s"))


def strip_timings(obj: Any) -> Any:
    """``obj`` without wall-clock keys (``time_s``, ``time_phases_s``, ``timings``, ``wall_s``...),
    for deterministic files."""
    if isinstance(obj, dict):
        return {k: strip_timings(v) for k, v in obj.items() if not _is_timing(k)}
    if isinstance(obj, (list, tuple)):
        return [strip_timings(v) for v in obj]
    return obj


# ----------------------------------------------------------------------------- cached stages


def _usable(folder: Path, required: tuple[str, ...], progress: bool) -> bool:
    """Whether the cache entry ``folder`` is complete and intact; a damaged one is said and removed
    (it is rebuilt by the caller)."""
    problem = check_entry(folder, required)
    if problem is None:
        return True
    if problem != "missing":
        if progress:
            status(f"cache: entry {folder.name} not used ({problem}); rebuilding it")
        shutil.rmtree(folder, ignore_errors=True)  # a cache entry: ropefem's alone
    return False


def _cached_history(source: dict[str, Any], cache: Path, progress: bool, publish: bool = True) -> tuple[Any, str, bool]:
    """The load history of ``source`` from the cache, simulating (or reading) it first if needed.

    ``publish=False``: a history not cached yet is not stored (the caller validates it first and
    then calls :func:`_publish_history`), so invalid input leaves the cache untouched.
    """
    key = loads_key(source)
    folder = cache / "loads" / key
    if _usable(folder, ("loads.csv",), progress):
        return _read_history(folder), key, True
    if not publish:
        with tempfile.TemporaryDirectory(prefix="ropefem-loads-") as tmp:
            return _read_history(_write_history(_compute_history(source, progress), Path(tmp))), key, False
    with file_lock(cache / "locks" / f"loads-{key}.lock"):
        if not _usable(folder, ("loads.csv",), progress):
            _publish_history(_compute_history(source, progress), key, cache)
    return _read_history(folder), key, False


def _compute_history(source: dict[str, Any], progress: bool) -> Any:
    if source["kind"] == "csv":
        return _read_loads_csv(Path(source["_path"]))
    return get_stage("simulate")(source["machine"], progress=progress)


def _write_history(hist: Any, folder: Path) -> Path:
    hist.write_csv(folder / "loads.csv")
    write_json(folder / "meta.json", hist.meta)
    return folder


def _read_history(folder: Path) -> Any:
    """Read back from the CSV even on a miss, so a cached and a fresh run use identical numbers."""
    from dynamics.history import LoadHistory

    meta = json.loads((folder / "meta.json").read_text()) if (folder / "meta.json").is_file() else {}
    return LoadHistory.read_csv(folder / "loads.csv", meta=meta)


def _publish_history(hist: Any, key: str, cache: Path) -> None:
    """Store the load history ``hist`` (keyed ``key``) in the cache, sealed."""
    folder = checked_cache(cache) / "loads" / key
    with file_lock(cache / "locks" / f"loads-{key}.lock"):
        if check_entry(folder, ("loads.csv",)) is not None:
            with staged(folder) as tmp:
                seal(_write_history(hist, tmp))


def _cached_mesh(case: dict[str, Any], cache: Path, progress: bool) -> tuple[Any, str, bool]:
    """(mesh, key, built): ``built`` is False when the mesh came from the cache."""
    key = mesh_key(case)
    # stage 2 caches under <cache>/meshes/ by its own geometry hash; the lock keeps concurrent
    # workers from meshing the same geometry twice (the second waits, then finds it cached)
    meshes = cache / "meshes"
    with file_lock(cache / "locks" / f"mesh-{key}.lock"):
        before = set(os.listdir(meshes)) if meshes.is_dir() else set()
        mesh = get_stage("build_mesh")(case, cache_dir=cache, progress=progress)
        after = set(os.listdir(meshes)) if meshes.is_dir() else set()
    return mesh, key, bool({n for n in after - before if not n.startswith(".")})


def _cached_solution(
    case: dict[str, Any],
    mesh: Any,
    force_N: float | None,
    cache: Path,
    progress: bool,
    warm: dict[str, Any] | None = None,
) -> tuple[Path, str, bool]:
    """Folder holding ``solution.vtu``, ``results.json``, ``timings.json`` of one solve."""
    key = solution_key(case, force_N)
    folder = cache / "solutions" / key
    hit = _usable(folder, ("results.json",), progress)
    if not hit:
        with file_lock(cache / "locks" / f"solution-{key}.lock"):
            if not _usable(folder, ("results.json",), progress):
                kw = {"warm": warm} if warm is not None else {}
                sol = get_stage("solve_case")(case, mesh, axial_force_N=force_N, progress=progress, **kw)
                with staged(folder) as tmp:
                    sol.write(tmp)
                    if not (tmp / "timings.json").is_file():
                        write_json(tmp / "timings.json", getattr(sol, "timings", {}))
                    seal(tmp)
            else:
                hit = True
    return folder, key, hit


# ----------------------------------------------------------------------------- the pipeline


@dataclass
class Prepared:
    """A validated case with everything that must succeed before any output is written."""

    case: dict[str, Any]
    stages: str = "full"
    source: dict[str, Any] | None = None  # load source, see load_source()
    history: Any = None  # dynamics.history.LoadHistory
    loads_key: str | None = None
    loads_cached: bool = False
    levels_N: list[float | None] = field(default_factory=lambda: [None])
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def with_fatigue(self) -> bool:
        return self.source is not None


def _read_loads_csv(path: Path) -> Any:
    from dynamics.history import LoadHistory

    try:
        return LoadHistory.read_csv(path)
    except (ValueError, IndexError, OSError) as exc:
        raise CaseError(
            "duty_cycle.loads_csv",
            str(path),
            "a loads.csv written by ropefem dynamics",
            f"unreadable load history ({str(exc).splitlines()[0]})",
        ) from None


def _input_path(case: dict[str, Any], key: str) -> Path:
    """The file ``duty_cycle.<key>`` names, resolved from the case file's folder and checked to be
    a readable regular file."""
    value = case["duty_cycle"][key]
    rel = Path(value)
    path = (rel if rel.is_absolute() else Path(case["_path"]).parent / rel).resolve()
    check_input_file(path, f"duty_cycle.{key}", value)
    return path


def load_source(case: dict[str, Any]) -> dict[str, Any] | None:
    """Where the case's load history comes from, validated; ``None`` without a duty cycle.

    ``{"kind": "machine", "machine": <validated machine case>, "_path", "_sha256"}`` or
    ``{"kind": "csv", "sha256": <content hash>, "_path": <file>}`` (private keys are not hashed).
    """
    if not has_duty_cycle(case):
        return None
    dc = case["duty_cycle"]
    if dc.get("loads_csv"):
        path = _input_path(case, "loads_csv")
        _read_loads_csv(path)  # unreadable -> CaseError now, before any output
        return {"kind": "csv", "sha256": hashlib.sha256(path.read_bytes()).hexdigest(), "_path": str(path)}
    path = _input_path(case, "machine_case")
    return {
        "kind": "machine",
        "machine": load_machine(case),
        "_path": str(path),
        "_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
    }


def load_machine(case: dict[str, Any]) -> dict[str, Any]:
    """The machine case named by ``duty_cycle.machine_case``, validated (CaseError if bad)."""
    path = _input_path(case, "machine_case")
    try:
        return get_stage("load_machine_case")(path)
    except CaseError as exc:  # name the file: its keys are not the strand case's
        raise CaseError(
            f"{case['duty_cycle']['machine_case']}:{exc.path}", exc.value, exc.allowed, exc.problem
        ) from None


def prepare(
    case: dict[str, Any], stages: str = "full", cache_dir: Path | None = None, progress: bool = True
) -> Prepared:
    """Everything that can reject the case, before any output: stage availability, the
    machine case, the load history (cached) and the fatigue stage's load levels (which
    check the load similitude, e.g. a model load above the strand's breaking force)."""
    prep = Prepared(case=case, stages=stages)
    full = stages == "full" and has_duty_cycle(case)
    if full:  # invalid input is reported before a missing stage
        prep.source = load_source(case)
    if full:
        cache = _cache(cache_dir, create=False)
        with _step("dynamics (load history)", 1, 5) as t:
            prep.history, prep.loads_key, prep.loads_cached = _cached_history(
                prep.source, cache, progress, publish=False
            )
        prep.timings["dynamics_s"] = t.seconds
        levels = get_stage("load_levels")(case, prep.history)
        if not levels:
            raise CaseError(
                "duty_cycle",
                case["duty_cycle"]["machine_case"] or case["duty_cycle"]["loads_csv"],
                "a load history that loads the rope",
                "no load levels",
            )
        prep.levels_N = sorted(float(x) for x in levels)
        if not prep.loads_cached:  # valid: keep it for the next run
            _publish_history(prep.history, prep.loads_key, cache)
    else:
        require_load(case["load"])
    check_stages(case, stages)  # after the input checks: bad input is reported as such first
    return prep


@dataclass
class RunResult:
    out_dir: Path
    results: dict[str, Any]  # results.json (deterministic)
    timings: dict[str, Any]  # timings.json
    figures: list[str]  # PNGs relative to out_dir


def _wires(res: dict[str, Any]) -> list[dict[str, Any]]:
    """The wires of a solve's results (the FE stage lists the sheave too, with layer < 0)."""
    return [w for w in res.get("wires", []) if int(w.get("layer", 0)) >= 0 and w.get("name") != "sheave"]


def _level_summary(res: dict[str, Any], force_N: float | None, key: str, rel: str) -> dict[str, Any]:
    wires = _wires(res)
    hot = max(
        (w for w in wires if w.get("max_von_mises_Pa") is not None), key=lambda w: w["max_von_mises_Pa"], default=None
    )
    return {
        "axial_force_N": force_N if force_N is not None else res.get("applied_axial_force_N"),
        "solution_key": key,
        "dir": rel,
        "converged": res.get("converged"),
        "newton_iterations": res.get("newton_iterations"),
        "dofs": res.get("dofs"),
        "reaction_force_N": res.get("reaction_force_N"),
        "axial_strain": res.get("axial_strain"),
        "end_torque_Nm": res.get("end_torque_Nm"),
        "max_von_mises_Pa": hot.get("max_von_mises_Pa") if hot else None,
        "max_principal_Pa": max(
            (w["max_principal_Pa"] for w in wires if w.get("max_principal_Pa") is not None), default=None
        ),
        "hot_spot": (
            {"wire": hot.get("name", hot.get("id")), "layer": hot.get("layer"), "location_m": hot.get("location_m")}
            if hot
            else None
        ),
        "flags": res.get("flags", []),
    }


def _layer_table(res: dict[str, Any]) -> list[dict[str, Any]]:
    """Per layer: wire count, mean wire axial force (N), max von Mises and principal (Pa)."""
    layers: dict[int, list[dict[str, Any]]] = {}
    for w in _wires(res):
        layers.setdefault(int(w.get("layer", 0)), []).append(w)
    rows = []
    for layer in sorted(layers):
        ws = layers[layer]
        forces = [w["axial_force_N"] for w in ws if w.get("axial_force_N") is not None]
        rows.append(
            {
                "layer": layer,
                "n_wires": len(ws),
                "mean_axial_force_N": sum(forces) / len(forces) if forces else None,
                "max_von_mises_Pa": max(
                    (w["max_von_mises_Pa"] for w in ws if w.get("max_von_mises_Pa") is not None), default=None
                ),
                "max_principal_Pa": max(
                    (w["max_principal_Pa"] for w in ws if w.get("max_principal_Pa") is not None), default=None
                ),
            }
        )
    return rows


def _history_summary(hist: Any, rope: str, key: str) -> dict[str, Any]:
    tension = hist.tension(rope)
    return {
        "key": key,
        "rope": rope,
        "n_samples": int(len(hist.t_s)),
        "duration_s": hist.duration_s,
        "peak_tension_N": float(tension.max()),
        "min_tension_N": float(tension.min()),
    }


#: top-level names ``ropefem run`` writes in its output folder
RUN_WRITES = (
    "dynamics",
    "mesh",
    "solve",
    "fatigue",
    "figures",
    "results.json",
    "timings.json",
    "report.md",
    "report.html",
)


def _cache(cache_dir: str | Path | None, create: bool = True) -> Path:
    """The checked cache folder (``create=False``: not created yet if new)."""
    return checked_cache(cache_dir if cache_dir is not None else default_cache_dir(), create=create)


def input_files(case: dict[str, Any], source: dict[str, Any] | None) -> dict[str, Any]:
    """The files a case read besides itself: path relative to the case file's folder (resolved)
    and SHA-256 of the content."""
    if source is None or "_path" not in source:
        return {}
    key = "loads_csv" if source["kind"] == "csv" else "machine_case"
    rel = os.path.relpath(source["_path"], Path(case["_path"]).parent)
    return {key: {"path": Path(rel).as_posix(), "sha256": source.get("sha256") or source.get("_sha256")}}


def run_case(
    case: dict[str, Any],
    out_dir: str | Path | OutputClaim,
    *,
    stages: str = "full",
    cache_dir: str | Path | None = None,
    render: bool = True,
    report: bool = True,
    progress: bool = True,
    prepared: Prepared | None = None,
    overwrite: bool = False,
) -> RunResult:
    """Run the pipeline for a validated case; publish everything in the folder ``out_dir``.

    ``out_dir`` is a path or a :class:`~ropefem.folders.OutputClaim` checked earlier; ropefem
    writes only a new, empty or ropefem-written folder (``overwrite``: also beside other files,
    which are kept; see :mod:`ropefem.folders`).

    Layout: ``dynamics/loads.csv`` + ``loads.png``, ``mesh/`` (stage 2 ``write``),
    ``solve/level_NN/`` (stage 3 ``write``, one per load level), ``fatigue/`` (stage 4
    ``write``), ``figures/*.png``, ``results.json`` (deterministic summary), ``timings.json``,
    ``report.md`` and ``report.html``.
    """
    t_start = time.perf_counter()
    claim = (
        out_dir
        if isinstance(out_dir, OutputClaim)
        else claim_output(out_dir, "run", overwrite=overwrite, writes=RUN_WRITES)
    )
    out_dir = claim.path
    cache = _cache(cache_dir)
    prep = prepared or prepare(case, stages, cache, progress)
    timings: dict[str, Any] = dict(prep.timings)
    n_steps = 5
    cid = case_key(case, prep.source, stages)
    results: dict[str, Any] = {
        "ropefem_version": __version__,
        "case": {"name": case["name"], "id": cid},
        "stages": stages,
        "inputs": input_files(case, prep.source),
    }
    with output_folder(claim, case=case["name"], case_id=cid) as tmp:
        # 1. load history (already computed in prepare)
        if prep.with_fatigue:
            rope = case["duty_cycle"]["rope"]
            (tmp / "dynamics").mkdir()
            prep.history.write_csv(tmp / "dynamics" / "loads.csv")
            write_json(tmp / "dynamics" / "meta.json", prep.history.meta)
            results["loads"] = _history_summary(prep.history, rope, prep.loads_key)
        else:
            results["loads"] = None
        # 2. mesh
        with _step("mesh", 2, n_steps) as t:
            mesh, mkey, built = _cached_mesh(case, cache, progress)
            mesh.write(tmp / "mesh")
        timings["mesh_s"], timings["mesh_built"] = t.seconds, built
        # the cached mesh may have been built for another case (same geometry): drop its name
        results["mesh"] = {
            "key": mkey,
            **{k: v for k, v in strip_timings(_mesh_info(mesh)).items() if k not in ("case", "name")},
        }
        # 3. solves
        levels = []
        solutions: dict[float, dict[str, Any]] = {}
        solve_t: dict[str, float] = {}
        with _step(f"FE solve at {len(prep.levels_N)} load level(s)", 3, n_steps) as t:
            # the active set and the (load-scaled) field are carried from level to level, from
            # the highest load down: a warm start from a higher load needs fewer Newton steps
            # than one from a lower load (contact zones shrink rather than grow; on the 81 k-DOF
            # 1x36, 50 -> 33 kN took 6 steps, 50 -> 75 kN 10, cold 11)
            warm: dict[str, Any] = {}
            by_index: dict[int, dict[str, Any]] = {}
            for i in sorted(range(len(prep.levels_N)), key=lambda j: -(prep.levels_N[j] or 0.0)):
                force = prep.levels_N[i]
                t0 = time.perf_counter()
                folder, skey, hit = _cached_solution(case, mesh, force, cache, progress, warm)
                rel = f"solve/level_{i:02d}"
                link_tree(folder, tmp / rel)
                res = json.loads((folder / "results.json").read_text())
                level = _level_summary(res, force, skey, rel)
                by_index[i] = level
                solutions[float(level["axial_force_N"] or 0.0)] = res
                solve_t[rel] = round(time.perf_counter() - t0, 3)
                if hit:
                    timings.setdefault("cache_hits", []).append(rel)
                status(
                    f"    level {i}: F = {level['axial_force_N']:.6g} N, "
                    f"max von Mises {(level['max_von_mises_Pa'] or float('nan')) / 1e6:.1f} MPa"
                    + (" (cached)" if hit else "")
                )
            levels = [by_index[i] for i in sorted(by_index)]
        timings["solve_s"], timings["solve_levels_s"] = t.seconds, solve_t
        results["levels"] = levels
        top = max(range(len(levels)), key=lambda j: levels[j]["axial_force_N"] or 0.0)
        top_res = json.loads((tmp / levels[top]["dir"] / "results.json").read_text())
        results["layers"] = _layer_table(top_res)
        results["contact_pairs"] = strip_timings(top_res.get("contact_pairs", []))
        flags = [
            dict(f, level=i) if isinstance(f, dict) else {"level": i, "reason": str(f)}
            for i, lv in enumerate(levels)
            for f in (lv["flags"] or [])
        ]
        yield_Pa = case["material"]["yield_strength_Pa"]
        above = [i for i, lv in enumerate(levels) if (lv["max_von_mises_Pa"] or 0.0) > yield_Pa]
        if above:  # linear elasticity is not valid there: say so next to the numbers
            flags.append(
                {
                    "where": "strand",
                    "quantity": "max_von_mises_Pa",
                    "levels": above,
                    "yield_strength_Pa": yield_Pa,
                    "reason": "von Mises above the yield strength: linear elasticity not valid there",
                }
            )
        # 4. fatigue
        if prep.with_fatigue:
            with _step("fatigue", 4, n_steps) as t:
                rep = get_stage("assess")(case, prep.history, solutions, progress=progress)
                rep.write(tmp / "fatigue")
            timings["fatigue_s"] = t.seconds
            results["fatigue"] = strip_timings(rep.data)
            flags += [
                dict(f, stage="fatigue") if isinstance(f, dict) else {"stage": "fatigue", "reason": str(f)}
                for f in rep.data.get("flags", []) or []
            ]
        else:
            results["fatigue"] = None
        results["flags"] = _unique_flags(flags)
        # 5. figures and report
        figures: list[str] = []
        with _step("renders and report", 5, n_steps) as t:
            if prep.with_fatigue:
                from .report import plot_history

                figures.append(
                    plot_history(prep.history, case["duty_cycle"]["rope"], tmp / "dynamics" / "loads.png")
                    .relative_to(tmp)
                    .as_posix()
                )
            if render:
                from .render import render_solution

                vtu = tmp / levels[top]["dir"] / "solution.vtu"
                if vtu.is_file():
                    hs = levels[top]["hot_spot"] or {}
                    figures += [
                        p.relative_to(tmp).as_posix()
                        for p in render_solution(
                            vtu,
                            tmp / "figures",
                            info=_mesh_info(mesh),
                            hot_spot_m=hs.get("location_m"),
                            hot_value_Pa=levels[top]["max_von_mises_Pa"],
                        )
                    ]
            if prep.with_fatigue:
                figures += sorted(p.relative_to(tmp).as_posix() for p in (tmp / "fatigue").glob("*.png"))
            results["figures"] = figures
            write_json(tmp / "results.json", results)
            timings["total_s"] = time.perf_counter() - t_start
            if report:
                from .report import write_report

                write_report(tmp, results, timings, yield_Pa=case["material"]["yield_strength_Pa"])
        timings["renders_s"] = t.seconds
        write_json(tmp / "timings.json", timings)
    return RunResult(out_dir=out_dir, results=results, timings=timings, figures=figures)


def _unique_flags(flags: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Flags without duplicates, in a deterministic order."""
    seen: dict[str, dict[str, Any]] = {}
    for f in flags:
        seen.setdefault(json.dumps(f, sort_keys=True, default=str), f)
    return [seen[k] for k in sorted(seen)]


def _mesh_info(mesh: Any) -> dict[str, Any]:
    return copy.deepcopy(getattr(mesh, "info", {}) or {})


def run(case_path: str | Path, out_dir: str | Path, **kw: Any) -> RunResult:
    """Load, validate and run the case file ``case_path`` (convenience for Python users)."""
    from .case import load_case

    return run_case(load_case(case_path), out_dir, **kw)
