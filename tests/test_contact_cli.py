"""``ropefem solve``: validation before output, files written, results.json byte-identical run to run,
invalid friction inputs refused, and a conservation check on the output."""

import json
import os
import subprocess
import sys

import pytest

from ropefem.case import load_case
from ropefem.schema import CaseError
from ropefem.verification.cases import TINY_1X6_TOML

CASE = TINY_1X6_TOML


def _run(args, cwd, env):
    return subprocess.run(
        [sys.executable, "-m", "ropefem", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600
    )


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    e = dict(os.environ, ROPEFEM_CACHE=str(tmp_path_factory.mktemp("cache")), ROPEFEM_QUIET="1", OMP_NUM_THREADS="1")
    return e


def test_solve_cli_outputs_and_determinism(tmp_path, env):
    case = tmp_path / "tiny.toml"
    case.write_text(CASE)
    r1 = _run(["solve", str(case), "--out", str(tmp_path / "a")], tmp_path, env)
    assert r1.returncode == 0, r1.stderr
    r2 = _run(["solve", str(case), "--out", str(tmp_path / "b"), "--no-vtu"], tmp_path, env)
    assert r2.returncode == 0, r2.stderr
    for name in ("solution.vtu", "contact.vtu", "results.json", "timings.json"):
        assert (tmp_path / "a" / name).is_file()
    a = (tmp_path / "a" / "results.json").read_bytes()
    assert a == (tmp_path / "b" / "results.json").read_bytes()
    res = json.loads(a)
    for key in (
        "dofs",
        "newton_iterations",
        "converged",
        "applied_axial_force_N",
        "reaction_force_N",
        "axial_strain",
        "end_torque_Nm",
        "wires",
        "contact_pairs",
        "flags",
    ):
        assert key in res
    assert res["converged"]
    # the plate reaction equals the applied force (force control), the wire section forces add up to it (1 %)
    assert res["reaction_force_N"] == pytest.approx(20000.0, rel=1e-9)
    assert sum(w["axial_force_N"] for w in res["wires"]) == pytest.approx(20000.0, rel=0.01)
    assert {"id", "name", "layer", "axial_force_N", "max_von_mises_Pa", "max_principal_Pa", "location_m"} <= set(
        res["wires"][0]
    )
    assert {"pair", "line_load_N_per_m", "peak_pressure_Pa", "hertz_peak_pressure_Pa"} <= set(res["contact_pairs"][0])


def test_invalid_contact_inputs_refused_before_output(tmp_path, env):
    bad = tmp_path / "bad.toml"
    bad.write_text(CASE + "[contact]\nfriction = true\nmu_wire_wire = 1.5\n")
    with pytest.raises(CaseError, match="contact.mu_wire_wire"):
        load_case(bad)
    r = _run(["solve", str(bad), "--out", str(tmp_path / "o")], tmp_path, env)
    assert r.returncode == 2 and "contact.mu_wire_wire" in r.stderr
    assert not (tmp_path / "o").exists()
    both = tmp_path / "both.toml"
    both.write_text(CASE.replace("axial_force_N = 20000.0", "axial_force_N = 1.0\naxial_displacement_m = 1e-4"))
    with pytest.raises(CaseError, match="load.axial_displacement_m"):
        load_case(both)
