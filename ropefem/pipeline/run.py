"""``run_case``: one case through the stages into an output folder ropefem owns, with the
summary ``results.json``, ``timings.json`` and the report."""

from __future__ import annotations

import copy
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import __version__
from ..cache import link_tree
from ..folders import OutputClaim, check_apart, claim_output, output_folder
from ..io import write_json
from ..progress import status
from .artifacts import _cached_mesh, _cached_solution
from .keys import case_key, strip_timings
from .prepare import Prepared, _cache, prepare
from .stages import _step, get_stage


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
    check_apart(out_dir, cache)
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
        with _step(f"FE solve at {len(prep.levels_N)} load level(s)", 3, n_steps) as t:
            levels, solutions = _solve_levels(case, mesh, prep.levels_N, cache, tmp, timings, progress)
        timings["solve_s"] = t.seconds
        results["levels"] = levels
        top = max(range(len(levels)), key=lambda j: levels[j]["axial_force_N"] or 0.0)
        top_res = json.loads((tmp / levels[top]["dir"] / "results.json").read_text())
        results["layers"] = _layer_table(top_res)
        results["contact_pairs"] = strip_timings(top_res.get("contact_pairs", []))
        flags = _level_flags(levels, case["material"]["yield_strength_Pa"])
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
        with _step("renders and report", 5, n_steps) as t:
            figures = _figures(case, prep, mesh, levels[top], tmp, render)
            results["figures"] = figures
            write_json(tmp / "results.json", results)
            timings["total_s"] = time.perf_counter() - t_start
            if report:
                from ..report import write_report

                write_report(tmp, results, timings, yield_Pa=case["material"]["yield_strength_Pa"])
        timings["renders_s"] = t.seconds
        write_json(tmp / "timings.json", timings)
    return RunResult(out_dir=out_dir, results=results, timings=timings, figures=figures)


def _solve_levels(
    case: dict[str, Any],
    mesh: Any,
    levels_N: list[float | None],
    cache: Path,
    tmp: Path,
    timings: dict[str, Any],
    progress: bool,
) -> tuple[list[dict[str, Any]], dict[float, dict[str, Any]]]:
    """Each load level's solution (cached), linked into ``tmp/solve/level_NN``; (level summaries
    in ascending order, results by force).  Per-level times and cache hits go to ``timings``."""
    # the active set and the (load-scaled) field are carried from level to level, from the
    # highest load down: a warm start from a higher load needs fewer Newton steps than one from a
    # lower load (contact zones shrink rather than grow; on the 81 k-DOF 1x36, 50 -> 33 kN took
    # 6 steps, 50 -> 75 kN 10, cold 11)
    warm: dict[str, Any] = {}
    by_index: dict[int, dict[str, Any]] = {}
    solutions: dict[float, dict[str, Any]] = {}
    solve_t: dict[str, float] = {}
    for i in sorted(range(len(levels_N)), key=lambda j: -(levels_N[j] or 0.0)):
        force = levels_N[i]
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
            f"max von Mises {(level['max_von_mises_Pa'] or float('nan')) / 1e6:.1f} MPa" + (" (cached)" if hit else "")
        )
    timings["solve_levels_s"] = solve_t
    return [by_index[i] for i in sorted(by_index)], solutions


def _level_flags(levels: list[dict[str, Any]], yield_Pa: float) -> list[dict[str, Any]]:
    """The FE flags of every level (with its index), and one for levels whose peak von Mises is
    above yield (linear elasticity is not valid there: said next to the numbers)."""
    flags = [
        dict(f, level=i) if isinstance(f, dict) else {"level": i, "reason": str(f)}
        for i, lv in enumerate(levels)
        for f in (lv["flags"] or [])
    ]
    above = [i for i, lv in enumerate(levels) if (lv["max_von_mises_Pa"] or 0.0) > yield_Pa]
    if above:
        flags.append(
            {
                "where": "strand",
                "quantity": "max_von_mises_Pa",
                "levels": above,
                "yield_strength_Pa": yield_Pa,
                "reason": "von Mises above the yield strength: linear elasticity not valid there",
            }
        )
    return flags


def _figures(
    case: dict[str, Any], prep: Prepared, mesh: Any, top: dict[str, Any], tmp: Path, render: bool
) -> list[str]:
    """The PNGs (relative to ``tmp``): the load history, the renders of the top level, the fatigue plots."""
    figures: list[str] = []
    if prep.with_fatigue:
        from ..report import plot_history

        loads_png = plot_history(prep.history, case["duty_cycle"]["rope"], tmp / "dynamics" / "loads.png")
        figures.append(loads_png.relative_to(tmp).as_posix())
    if render:
        from ..render import render_solution

        vtu = tmp / top["dir"] / "solution.vtu"
        if vtu.is_file():
            hs = top["hot_spot"] or {}
            pngs = render_solution(
                vtu,
                tmp / "figures",
                info=_mesh_info(mesh),
                hot_spot_m=hs.get("location_m"),
                hot_value_Pa=top["max_von_mises_Pa"],
            )
            figures += [p.relative_to(tmp).as_posix() for p in pngs]
    if prep.with_fatigue:
        figures += sorted(p.relative_to(tmp).as_posix() for p in (tmp / "fatigue").glob("*.png"))
    return figures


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
    from ..case import load_case

    return run_case(load_case(case_path), out_dir, **kw)
