"""`ropefem run`: output layout, caching, determinism, missing stages, quiet mode.

Most tests run the pipeline machinery with the stand-in stages of ``pipeline_fakes`` (cheap,
and independent of the other stages' progress); ``test_real_stages_deterministic`` runs the
real geometry + FE stages on a tiny P1 strand.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ropefem.cli import main

DATA = Path(__file__).parent / "data" / "pipeline"


def _solves(fake_dir: Path) -> int:
    log = fake_dir / "solves.log"
    return len(log.read_text().splitlines()) if log.exists() else 0


def test_run_full_pipeline_layout(fakes, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(DATA / "tiny-duty.toml"), "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    for name in (
        "results.json",
        "timings.json",
        "report.md",
        "report.html",
        "dynamics/loads.csv",
        "dynamics/loads.png",
        "mesh/mesh.json",
        "fatigue/fatigue.json",
        "figures/von_mises.png",
        "figures/section.png",
        "figures/layers.png",
    ):
        assert (out / name).is_file(), name
    res = json.loads((out / "results.json").read_text())
    # the fake load_levels asks for 3 levels: 0.25, 0.5 and 1.0 x 1 % of the peak drag tension (9e5 N)
    assert [lv["axial_force_N"] for lv in res["levels"]] == pytest.approx([2250.0, 4500.0, 9000.0])
    for lv in res["levels"]:
        assert (out / lv["dir"] / "solution.vtu").is_file()
    assert res["fatigue"]["summary"]["min_safety_factor"] == 1.5
    assert "time_s" not in json.dumps(res)  # timings live in timings.json only
    assert str(tmp_path) not in json.dumps(res)  # no machine-specific paths
    report = (out / "report.md").read_text()
    assert "![" in report and "figures/von_mises.png" in report and "| layer |" in report
    assert "max von Mises at top level (MPa)" in printed  # summary table on the terminal
    assert not list(tmp_path.glob(".out.ropefem-*"))  # staging folder published, not left behind


def test_rerun_reuses_cache_and_is_byte_identical(fakes, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", str(DATA / "tiny-duty.toml"), "--out", str(a), "--quiet", "--no-render"]) == 0
    n_first = _solves(fakes)
    assert n_first == 3
    assert main(["run", str(DATA / "tiny-duty.toml"), "--out", str(b), "--quiet", "--no-render"]) == 0
    assert _solves(fakes) == n_first  # every level's solution came from the cache
    assert (a / "results.json").read_bytes() == (b / "results.json").read_bytes()
    timings = json.loads((b / "timings.json").read_text())
    assert len(timings["cache_hits"]) == 3
    # re-running into an existing folder replaces it whole
    assert main(["run", str(DATA / "tiny-duty.toml"), "--out", str(a), "--quiet", "--no-render"]) == 0
    assert (a / "results.json").read_bytes() == (b / "results.json").read_bytes()


def test_solution_cache_keys(monkeypatch):
    from ropefem.case import load_case
    from ropefem.pipeline import mesh_key, solution_key

    case = load_case(DATA / "tiny.toml")
    other_load = json.loads(json.dumps(case))
    other_load["load"]["axial_force_N"] = 2000.0
    other_geom = json.loads(json.dumps(case))
    other_geom["strand"]["layers"][0]["lay_length_m"] = 0.07
    assert mesh_key(case) == mesh_key(other_load) != mesh_key(other_geom)
    # a new version of the meshing code gives new mesh and solution keys (no stale cached solutions)
    import ropefem.pipeline.keys

    before = (mesh_key(case), solution_key(case, 1000.0))
    monkeypatch.setattr(ropefem.pipeline.keys, "GEOMETRY_VERSION", "test-next")
    assert mesh_key(case) != before[0] and solution_key(case, 1000.0) != before[1]
    assert solution_key(case, None) != solution_key(other_load, None)
    assert solution_key(case, 2000.0) == solution_key(other_load, None)


def test_missing_stage_is_a_clear_message(fakes, tmp_path, monkeypatch, capsys):
    import ropefem.pipeline as pl

    monkeypatch.setenv("ROPEFEM_STAGES", "")
    monkeypatch.setitem(pl.STAGES, "build_problem", "ropefem.fem.not_written_yet:build_problem")
    out = tmp_path / "out"
    rc = main(["run", str(DATA / "tiny.toml"), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 3
    assert err.startswith("ropefem run: the FE stage is not available") and "\n" not in err
    assert not out.exists()


def test_quiet_mode_prints_no_progress(fakes, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ROPEFEM_QUIET", "0")
    assert main(["run", str(DATA / "tiny.toml"), "--out", str(tmp_path / "loud"), "--no-render"]) == 0
    assert "[2/5] mesh" in capsys.readouterr().err
    assert main(["run", str(DATA / "tiny.toml"), "--out", str(tmp_path / "q"), "--no-render", "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_real_stages_deterministic(tmp_path, monkeypatch):
    """Real geometry + FE on the tiny P1 strand, twice with separate caches: identical bytes."""
    from ropefem.case import load_case
    from ropefem.pipeline import check_stages

    case = load_case(DATA / "tiny.toml")
    check_stages(case, "solve")  # every stage is built: a missing one is a failure, not a skip
    outs = []
    for run in ("a", "b"):
        monkeypatch.setenv("ROPEFEM_CACHE", str(tmp_path / f"cache-{run}"))
        out = tmp_path / run
        assert main(["run", str(DATA / "tiny.toml"), "--out", str(out), "--quiet", "--no-render"]) == 0
        outs.append((out / "results.json").read_bytes())
        lv = json.loads(outs[-1])["levels"][0]
        # equilibrium: the end reaction balances the applied 1000 N (1 %)
        assert abs(abs(lv["reaction_force_N"]) - 1000.0) <= 10.0
        # axial stiffness of a simple strand with fixed ends, thin-rod estimate
        # F / eps = E (A_core + sum A_i cos^3 alpha_i) (Hruska 1951; Costello 1997, Theory of Wire
        # Rope, ch. 3, small-lay-angle limit); 15 % covers the coarse P1 mesh of this test case
        strand = case["strand"]
        layer = strand["layers"][0]
        r_helix = (strand["core_diameter_m"] + layer["wire_diameter_m"]) / 2 + layer["radial_gap_m"]
        cos_a = math.cos(math.atan(2 * math.pi * r_helix / layer["lay_length_m"]))
        area = (
            math.pi / 4 * (strand["core_diameter_m"] ** 2 + layer["n_wires"] * layer["wire_diameter_m"] ** 2 * cos_a**3)
        )
        eps_ref = 1000.0 / (case["material"]["youngs_modulus_Pa"] * area)
        assert lv["axial_strain"] == pytest.approx(eps_ref, rel=0.15)
    assert outs[0] == outs[1]


def test_set_overrides_are_validated(fakes, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(DATA / "tiny.toml"), "--out", str(out), "--quiet", "--set", "bogus.key=1"]) == 2
    assert capsys.readouterr().err.startswith("error: --set bogus.key: unknown case key")
    assert main(["run", str(DATA / "tiny.toml"), "--out", str(out), "--quiet", "--set", "load.axial_force_N=-5"]) == 2
    assert capsys.readouterr().err.startswith("error: load.axial_force_N: out of range")
    assert not out.exists()
    assert (
        main(
            [
                "run",
                str(DATA / "tiny.toml"),
                "--out",
                str(out),
                "--quiet",
                "--no-render",
                "--set",
                "load.axial_force_N=2500.0",
            ]
        )
        == 0
    )
    res = json.loads((out / "results.json").read_text())
    assert res["levels"][0]["axial_force_N"] == 2500.0


def test_failing_stage_is_one_line_and_leaves_nothing(fakes, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["run", str(DATA / "tiny.toml"), "--out", str(out), "--quiet", "--set", "load.axial_force_N=777.0"])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "\n" not in err
    assert err.startswith("ropefem run: FE solve at 1 load level(s) failed: RuntimeError: fake solver diverged")
    assert not out.exists() and not list(tmp_path.glob(".out.ropefem-*"))


def test_real_full_pipeline_with_load_history(tmp_path, monkeypatch):
    """Real geometry + FE + fatigue from a loads.csv: every stage's outputs, renders, report;
    run twice with separate caches -> byte-identical results.json."""
    from ropefem.case import load_case
    from ropefem.pipeline import check_stages

    case = load_case(DATA / "tiny-csv.toml")
    check_stages(case, "full")  # every stage is built: a missing one is a failure, not a skip
    blobs = []
    for run in ("a", "b"):
        monkeypatch.setenv("ROPEFEM_CACHE", str(tmp_path / f"cache-{run}"))
        out = tmp_path / run
        args = ["run", str(DATA / "tiny-csv.toml"), "--out", str(out), "--quiet"] + (
            ["--no-render"] if run == "b" else []
        )
        assert main(args) == 0
        blobs.append((out / "results.json").read_bytes())
    a = tmp_path / "a"
    res = json.loads(blobs[0])
    assert len(res["levels"]) == 2 and all(lv["converged"] for lv in res["levels"])
    for name in (
        "fatigue/fatigue.json",
        "dynamics/loads.csv",
        "mesh/mesh.vtu",
        "figures/von_mises.png",
        "figures/section.png",
        "figures/layers.png",
        "report.html",
    ):
        assert (a / name).is_file(), name
    import csv

    with open(DATA / "loads-small.csv") as fh:
        peak = max(float(r["drag_tension_N"]) for r in csv.DictReader(fh))
    assert res["fatigue"]["summary"]["peak_rope_tension_N"] == pytest.approx(peak, rel=1e-9)
    assert res["loads"]["peak_tension_N"] == pytest.approx(peak, rel=1e-12)
    # results.json does not list the figures of a --no-render run: compare without them
    ra, rb = json.loads(blobs[0]), json.loads(blobs[1])
    ra.pop("figures"), rb.pop("figures")
    assert ra == rb
