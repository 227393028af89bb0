"""`ropefem batch`: expansion, validation, dask vs serial, crash retries, kill-and-resume.

The batch machinery runs with the stand-in stages of ``pipeline_fakes`` (each solve and each
mesh build logs a line, so the tests can count work); the real stages are exercised by
``tests/test_pipeline_run.py::test_real_stages_deterministic``.
"""

from __future__ import annotations

import collections
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ropefem.batch import _order, _prebuild, load_batch, read_manifest, set_key, worker_environ
from ropefem.cli import main
from ropefem.schema import CaseError

TESTS = Path(__file__).parent
TINY = TESTS / "data" / "pipeline" / "tiny.toml"


def _batch_file(tmp_path: Path, forces, extra: str = "", name: str = "b") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(
        f'name = "{name}"\nbase_case = "{TINY}"\nstages = "solve"\nretries = 1\n{extra}\n'
        f'[sweep]\n"load.axial_force_N" = {list(map(float, forces))}\n'
    )
    return path


@pytest.fixture
def fakes(tmp_path, monkeypatch):
    fake_dir = tmp_path / "fake"
    fake_dir.mkdir()
    env = {
        "ROPEFEM_STAGES": "pipeline_fakes",
        "ROPEFEM_FAKE_DIR": str(fake_dir),
        "ROPEFEM_CACHE": str(tmp_path / "cache"),
        "ROPEFEM_QUIET": "1",
        "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
    }
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    return fake_dir


def _solve_log(fake_dir: Path) -> list[float]:
    log = fake_dir / "solves.log"
    return [json.loads(line)["force"] for line in log.read_text().splitlines()] if log.exists() else []


def _starts(out: Path) -> collections.Counter:
    return collections.Counter(r["id"] for r in read_manifest(out) if r["event"] == "start")


def test_expansion_is_a_cartesian_product(tmp_path):
    path = tmp_path / "x.toml"
    path.write_text(
        f'name = "x"\nbase_case = "{TINY}"\n[sweep]\n"load.axial_force_N" = [1.0, 2.0, 3.0]\n'
        '"strand.layers[0].lay_length_m" = [0.06, 0.07]\n'
    )
    batch = load_batch(path)
    assert len(batch.cases) == 6 and len(set(batch.ids)) == 6
    assert batch.params[1] == {"load.axial_force_N": 1.0, "strand.layers[0].lay_length_m": 0.07}
    assert batch.cases[5]["load"]["axial_force_N"] == 3.0
    assert batch.cases[5]["strand"]["layers"][0]["lay_length_m"] == 0.07
    # the base case itself is untouched by set_key
    raw = {"a": {"b": 1}, "l": [{"k": 1}]}
    assert set_key(raw, "l[0].k", 5) == {"a": {"b": 1}, "l": [{"k": 5}]} and raw["l"][0]["k"] == 1


def test_case_id_ignores_name_and_path(tmp_path):
    a = load_batch(_batch_file(tmp_path, [1000.0], name="a"))
    b = load_batch(_batch_file(tmp_path, [1000.0, 2000.0], name="b"))
    assert a.ids[0] == b.ids[0] != b.ids[1]


def test_invalid_expanded_case_names_key(tmp_path):
    with pytest.raises(CaseError) as err:
        load_batch(_batch_file(tmp_path, [1000.0, -1.0]))
    assert str(err.value).startswith("load.axial_force_N (sweep case 1")


def test_dask_equals_serial_and_crashes_are_retried_then_reported(fakes, tmp_path, capsys):
    """13131 N kills its worker once (retried -> done); 666 N kills it every time (-> failed)."""
    batch = _batch_file(tmp_path, [1000.0, 2000.0, 13131.0, 666.0])
    out = tmp_path / "dask"
    rc = main(["batch", str(batch), "--out", str(out), "--workers", "2", "--quiet"])
    printed = capsys.readouterr().out
    assert rc == 1  # a case failed: reported, not hidden
    assert "3 done" in printed and "1 failed" in printed
    b = load_batch(batch)
    failed = [r for r in read_manifest(out) if r["event"] == "failed"]
    assert [r["id"] for r in failed] == [b.ids[3]] and "died" in failed[0]["error"]
    starts = _starts(out)
    assert starts[b.ids[2]] == 2 and starts[b.ids[0]] == 1 and starts[b.ids[1]] == 1
    # the four cases differ only in the load: one mesh, built once although two workers ran
    # them; it is pre-built while the cluster starts, so no worker built (or waited for) it
    assert len((fakes / "meshes.log").read_text().splitlines()) == 1
    built = [json.loads((out / "cases" / cid / "timings.json").read_text())["mesh_built"] for cid in b.ids[:3]]
    assert sum(built) == 0
    # every finished case reports its CPU accounting to the manifest
    done = [r for r in read_manifest(out) if r["event"] == "done"]
    assert len(done) == 3 and all(r["usage"]["cpu_s"] >= 0 and r["pid"] != os.getpid() for r in done)
    rows = (out / "summary.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[4].split(",")[1] == "failed"
    assert (out / "plots" / "von_mises_vs_load_axial_force_N.png").is_file()
    # the same sweep without the crashing case, serially in-process: the same results
    serial = tmp_path / "serial"
    batch2 = _batch_file(tmp_path, [1000.0, 2000.0, 13131.0], name="b2")
    assert main(["batch", str(batch2), "--out", str(serial), "--workers", "0", "--quiet"]) == 0
    for cid in b.ids[:3]:
        assert (serial / "cases" / cid / "results.json").read_bytes() == (
            out / "cases" / cid / "results.json"
        ).read_bytes()
    # a re-run retries only the failed case (and it fails again, still reported)
    before = _starts(out)
    assert main(["batch", str(batch), "--out", str(out), "--workers", "1", "--quiet"]) == 1
    after = _starts(out)
    assert after[b.ids[3]] > before[b.ids[3]]
    assert all(after[cid] == before[cid] for cid in b.ids[:3])


def test_kill_and_resume(fakes, tmp_path):
    """SIGKILL the batch after its first finished case; the re-run ends with the same results
    and computes no finished case twice."""
    forces = [1000.0, 2000.0, 3000.0, 4000.0]
    batch = _batch_file(tmp_path, forces)
    out = tmp_path / "out"
    env = dict(os.environ, ROPEFEM_FAKE_SLEEP="0.7")
    cmd = [sys.executable, "-m", "ropefem", "batch", str(batch), "--out", str(out), "--workers", "2", "--quiet"]
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            if any(r["event"] == "done" for r in read_manifest(out)):
                break
            if proc.poll() is not None:
                pytest.fail("the batch ended before it could be killed")
            time.sleep(0.05)
        else:
            pytest.fail("no case finished within 120 s")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the client, its local cluster and workers
        proc.wait(timeout=30)
    b = load_batch(batch)
    finished = [cid for cid in b.ids if (out / "cases" / cid / "results.json").is_file()]
    assert 1 <= len(finished) < len(forces), (read_manifest(out), list((out / "cases").iterdir()))
    first = {cid: (out / "cases" / cid / "results.json").read_bytes() for cid in finished}
    rerun = subprocess.run(cmd, env=dict(os.environ), capture_output=True, text=True, timeout=180)
    assert rerun.returncode == 0, rerun.stderr
    starts = _starts(out)
    for cid in finished:
        assert starts[cid] == 1, f"finished case {cid} was computed again"
        assert (out / "cases" / cid / "results.json").read_bytes() == first[cid]
    assert all((out / "cases" / cid / "results.json").is_file() for cid in b.ids)
    assert sorted(set(_solve_log(fakes))) == forces
    assert not [p for p in (out / "cases").iterdir() if p.name.startswith(".")]  # no half-built folders
    # an independent serial run of the same sweep gives byte-identical results
    ref = tmp_path / "ref"
    assert main(["batch", str(batch), "--out", str(ref), "--workers", "0", "--quiet"]) == 0
    for cid in b.ids:
        assert (ref / "cases" / cid / "results.json").read_bytes() == (
            out / "cases" / cid / "results.json"
        ).read_bytes()


@pytest.mark.parametrize("name", ["batch-dd.toml", "batch-loads.toml"])
def test_shipped_batch_files_validate(name):
    batch = load_batch(TESTS.parent / "cases" / name)
    assert len(batch.cases) == 8 and len(set(batch.ids)) == 8


def test_order_round_robin_over_meshes(tmp_path):
    """Cases are handed out one mesh at a time, so the first cases build different meshes in
    parallel; within a mesh the expansion order is kept."""
    path = tmp_path / "o.toml"
    path.write_text(
        f'name = "o"\nbase_case = "{TINY}"\n[sweep]\n"strand.layers[0].lay_length_m" = [0.06, 0.07]\n'
        '"load.axial_force_N" = [1.0, 2.0, 3.0]\n'
    )
    batch = load_batch(path)  # expansion: (L0, F1) (L0, F2) (L0, F3) (L1, F1) ...
    assert _order(batch, range(6)) == [0, 3, 1, 4, 2, 5]
    assert _order(batch, [1, 2, 5]) == [1, 5, 2]


def test_worker_environ_keeps_user_tunables():
    env = worker_environ({"GLIBC_TUNABLES": "glibc.malloc.tcache_count=0", "OMP_NUM_THREADS": "8"})
    assert env["GLIBC_TUNABLES"] == "glibc.malloc.tcache_count=0:glibc.malloc.hugetlb=1"
    assert env["OMP_NUM_THREADS"] == env["ROPEFEM_THREADS"] == env["OPENBLAS_NUM_THREADS"] == "1"
    assert worker_environ({"GLIBC_TUNABLES": "glibc.malloc.hugetlb=0"})["GLIBC_TUNABLES"] == "glibc.malloc.hugetlb=0"


def test_prebuild_builds_each_mesh_once_in_subprocesses(fakes, tmp_path):
    """Two meshes (two lay lengths) x two loads: two builds, in two processes other than this one."""
    path = tmp_path / "m.toml"
    path.write_text(
        f'name = "m"\nbase_case = "{TINY}"\nstages = "solve"\n[sweep]\n'
        '"strand.layers[0].lay_length_m" = [0.06, 0.07]\n"load.axial_force_N" = [1.0, 2.0]\n'
    )
    batch = load_batch(path)
    cache = tmp_path / "cache"
    _prebuild(batch, _order(batch, range(4)), cache, 2, dict(os.environ), False)
    pids = (fakes / "meshes.log").read_text().split()
    assert len(pids) == 2 and str(os.getpid()) not in pids
    assert len([p for p in (cache / "meshes").iterdir() if not p.name.startswith(".")]) == 2
    _prebuild(batch, range(4), cache, 2, dict(os.environ), False)  # all cached: nothing built
    assert len((fakes / "meshes.log").read_text().split()) == 2


def test_kill_between_publishing_a_case_and_its_accounting(fakes, tmp_path):
    """A worker killed right after it published a case (before .accounting/<id>.json): the task's
    re-run reports that run (its pid, recovered = true), and does not compute the case again."""
    from ropefem.batch import execute_case

    b = load_batch(_batch_file(tmp_path, [1000.0]))
    out = tmp_path / "out"
    task = {
        "id": b.ids[0],
        "case": b.cases[0],
        "out_root": str(out),
        "cache_dir": str(tmp_path / "cache"),
        "stages": "solve",
        "render": False,
    }
    from ropefem.folders import claim_batch_folder

    claim_batch_folder(out, "b")
    code = "import sys, json; from ropefem.batch import execute_case; execute_case(json.loads(sys.stdin.read()))"
    proc = subprocess.run(
        [sys.executable, "-c", code],
        input=json.dumps(task),
        text=True,
        capture_output=True,
        env=dict(os.environ, ROPEFEM_FAULT="batch:after-publish"),
        timeout=120,
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert (out / "cases" / b.ids[0] / "results.json").is_file()
    assert not (out / ".accounting" / f"{b.ids[0]}.json").exists()
    killed_pid = [r["pid"] for r in read_manifest(out) if r["event"] == "start"]
    rec = execute_case(task)
    assert rec["recovered"] is True and rec["skipped"] is False and rec["pid"] == killed_pid[0]
    assert execute_case(task) == rec  # stored: a later re-run reports the same
    assert _solve_log(fakes) == [1000.0] and _starts(out)[b.ids[0]] == 1
