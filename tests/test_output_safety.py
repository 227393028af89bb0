"""Output folders ropefem owns: a user's files are never deleted, names and paths from case files
cannot reach outside, publishing survives SIGKILL, modes follow the umask, damaged cache entries
are rebuilt, a full disk leaves no half-written files.

The pipeline runs with the cheap stand-in stages of ``pipeline_fakes``; the kill tests run the
CLI in a subprocess with ``$ROPEFEM_FAULT`` fault points (:func:`ropefem.folders.fault_point`).
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ropefem.cli import main
from ropefem.folders import MARKER

TESTS = Path(__file__).parent
TINY = TESTS / "data" / "pipeline" / "tiny.toml"
TINY_DUTY = TESTS / "data" / "pipeline" / "tiny-duty.toml"


def snapshot(root: Path) -> dict[str, tuple]:
    """Every entry below ``root``: kind, mode, size, mtime and content hash (links: target)."""
    out: dict[str, tuple] = {}
    for top, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(top) / name
            st = p.lstat()
            rel = p.relative_to(root).as_posix()
            if stat.S_ISLNK(st.st_mode):
                out[rel] = ("link", os.readlink(p))
            elif stat.S_ISDIR(st.st_mode):
                out[rel] = ("dir", stat.S_IMODE(st.st_mode))
            elif not stat.S_ISREG(st.st_mode):  # a pipe or socket: never read it
                out[rel] = ("special", stat.S_IFMT(st.st_mode), stat.S_IMODE(st.st_mode), st.st_mtime_ns)
            else:
                out[rel] = (
                    "file",
                    stat.S_IMODE(st.st_mode),
                    st.st_size,
                    st.st_mtime_ns,
                    hashlib.sha256(p.read_bytes()).hexdigest(),
                )
    return out


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert err.startswith("error: "), err
    return err.removeprefix("error: ")


def _run(argv: list[str]) -> int:
    return main([*argv, "--quiet"])


# ----------------------------------------------------------------------------- the four findings


def test_out_folder_with_user_files_is_refused_and_kept_with_overwrite(fakes, tmp_path, capsys):
    proj = tmp_path / "proj"
    (proj / "notes").mkdir(parents=True)
    (proj / "notes.txt").write_text("my notes\n")
    (proj / "notes" / "data.csv").write_text("1,2\n")
    (proj / "empty").mkdir()
    (proj / "link").symlink_to("/etc/hostname")
    before = snapshot(proj)
    assert _run(["run", str(TINY), "--out", str(proj), "--stages", "solve"]) == 2
    msg = _one_line_error(capsys)
    assert (
        msg.startswith("--out: holds 3 file(s) ropefem did not write (link, notes.txt, notes/data.csv)")
        and "--overwrite" in msg
    ), msg
    assert snapshot(proj) == before
    # with --overwrite: written beside them; the user's files are the same files (inode, content, mtime)
    assert _run(["run", str(TINY), "--out", str(proj), "--stages", "solve", "--overwrite"]) == 0
    after = snapshot(proj)
    for rel, entry in before.items():
        if entry[0] != "dir":
            assert after[rel] == entry, rel
    assert (proj / "empty").is_dir() and os.readlink(proj / "link") == "/etc/hostname"
    assert (proj / "results.json").is_file() and (proj / MARKER).is_file()
    marker = json.loads((proj / MARKER).read_text())
    assert marker["command"] == "run" and "notes.txt" in marker["kept"] and "results.json" in marker["files"]
    # a re-run replaces ropefem's files only; files kept once need no --overwrite again
    assert _run(["run", str(TINY), "--out", str(proj), "--stages", "solve", "--set", "load.axial_force_N=2000"]) == 0
    again = snapshot(proj)
    assert all(again[rel] == e for rel, e in before.items() if e[0] != "dir")
    assert json.loads((proj / "results.json").read_text())["levels"][0]["axial_force_N"] == 2000.0
    # a file added since is refused again, and a user file where ropefem writes is refused even with --overwrite
    (proj / "later.txt").write_text("x")
    assert _run(["run", str(TINY), "--out", str(proj), "--stages", "solve"]) == 2
    assert "later.txt" in _one_line_error(capsys)
    (proj / "report.md").write_text("mine")  # a ropefem name, but this content is the user's
    assert _run(["run", str(TINY), "--out", str(proj), "--stages", "solve", "--overwrite"]) == 2
    assert "report.md" in _one_line_error(capsys)
    assert (proj / "report.md").read_text() == "mine"


def test_case_name_cannot_reach_outside_results(fakes, tmp_path, monkeypatch, capsys):
    proj = tmp_path / "a" / "b" / "proj"
    proj.mkdir(parents=True)
    case = proj / "case.toml"
    case.write_text(TINY.read_text().replace('name = "tiny"', 'name = "../../proj"'))
    (proj / "keep.txt").write_text("k")
    monkeypatch.chdir(proj)
    before = snapshot(tmp_path / "a")
    assert _run(["run", "case.toml", "--stages", "solve"]) == 2
    msg = _one_line_error(capsys)
    assert msg.startswith("name: not a safe name '../../proj'; allowed: 1-64 letters"), msg
    assert snapshot(tmp_path / "a") == before


@pytest.mark.parametrize("where", [".", "..", "home", "/", "cwd-abs"])
def test_refused_output_places(fakes, tmp_path, monkeypatch, capsys, where):
    work = tmp_path / "home" / "work"
    work.mkdir(parents=True)
    (work / "mine.txt").write_text("m")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.chdir(work)
    out = {"home": str(tmp_path / "home"), "cwd-abs": str(work)}.get(where, where)
    before = snapshot(tmp_path / "home")
    assert _run(["run", str(TINY), "--out", out, "--stages", "solve"]) == 2
    msg = _one_line_error(capsys)
    assert msg.startswith("--out: refused as an output folder ("), msg
    assert snapshot(tmp_path / "home") == before


@pytest.mark.parametrize("mask, fmode, dmode", [(0o022, 0o644, 0o755), (0o077, 0o600, 0o700)])
def test_published_modes_follow_the_umask(fakes, tmp_path, mask, fmode, dmode):
    out = tmp_path / "out"
    old = os.umask(mask)
    try:
        assert _run(["run", str(TINY_DUTY), "--out", str(out)]) == 0
        assert _run(["mesh", str(TINY), "--out", str(tmp_path / "mesh")]) == 0
    finally:
        os.umask(old)
    for root in (out, tmp_path / "mesh", tmp_path / "cache"):
        modes = {rel: e[1] for rel, e in snapshot(root).items() if e[0] != "link"}
        for rel, e in snapshot(root).items():
            want = dmode if e[0] == "dir" else fmode
            assert modes[rel] == want, f"{root.name}/{rel}: {oct(modes[rel])} != {oct(want)}"
    assert stat.S_IMODE(out.stat().st_mode) == dmode


# ----------------------------------------------------------------------------- other refusals


def test_out_symlink_and_file_are_refused(fakes, tmp_path, capsys):
    target = tmp_path / "elsewhere"
    target.mkdir()
    (tmp_path / "ln").symlink_to(target)
    assert _run(["run", str(TINY), "--out", str(tmp_path / "ln"), "--stages", "solve"]) == 2
    assert _one_line_error(capsys).startswith("--out: is a symbolic link")
    assert not any(target.iterdir())
    (tmp_path / "f").write_text("x")
    assert _run(["run", str(TINY), "--out", str(tmp_path / "f"), "--stages", "solve"]) == 2
    assert _one_line_error(capsys).startswith("--out: exists and is not a folder")


def test_cache_folder_with_other_files_is_refused(fakes, tmp_path, capsys):
    cache = tmp_path / "notacache"
    cache.mkdir()
    (cache / "thesis.tex").write_text("x")
    before = snapshot(cache)
    assert _run(["run", str(TINY), "--out", str(tmp_path / "o"), "--stages", "solve", "--cache", str(cache)]) == 2
    assert _one_line_error(capsys).startswith("--cache: holds files that are not a ropefem cache (thesis.tex)")
    assert snapshot(cache) == before and not (tmp_path / "o").exists()


def test_other_commands_own_their_folders(fakes, tmp_path, capsys):
    out = tmp_path / "m"
    out.mkdir()
    (out / "x.txt").write_text("x")
    assert _run(["mesh", str(TINY), "--out", str(out)]) == 2
    assert _one_line_error(capsys).startswith("--out: holds 1 file(s) ropefem did not write (x.txt)")
    assert _run(["mesh", str(TINY), "--out", str(out), "--overwrite"]) == 0
    assert (out / "x.txt").read_text() == "x" and (out / "mesh.json").is_file()
    assert json.loads((out / MARKER).read_text())["command"] == "mesh"


def test_batch_folder_rules(fakes, tmp_path, capsys):
    batch = tmp_path / "b.toml"
    batch.write_text(
        f'name = "b"\nbase_case = "{TINY}"\nstages = "solve"\n[sweep]\n"load.axial_force_N" = [1.0, 2.0]\n'
    )
    out = tmp_path / "bo"
    out.mkdir()
    (out / "x.txt").write_text("x")
    assert _run(["batch", str(batch), "--out", str(out), "--workers", "0"]) == 2
    assert _one_line_error(capsys).startswith("--out: holds 1 file(s) ropefem did not write (x.txt)")
    assert _run(["batch", str(batch), "--out", str(out), "--workers", "0", "--overwrite"]) == 0
    assert (out / "x.txt").read_text() == "x"
    assert _run(["batch", str(batch), "--out", str(out), "--workers", "0"]) == 0  # resumes its own folder
    # a run folder is not a batch folder
    assert _run(["run", str(TINY), "--out", str(tmp_path / "r"), "--stages", "solve"]) == 0
    assert _run(["batch", str(batch), "--out", str(tmp_path / "r"), "--workers", "0"]) == 2
    assert "holds the output of 'ropefem run'" in _one_line_error(capsys)


def test_batch_sweep_above_the_cap_is_refused_before_work(fakes, tmp_path, capsys):
    batch = tmp_path / "big.toml"
    values = ", ".join(str(float(i + 1)) for i in range(101))
    batch.write_text(
        f'name = "big"\nbase_case = "{TINY}"\nstages = "solve"\n[sweep]\n'
        f'"load.axial_force_N" = [{values}]\n"strand.layers[0].lay_length_m" = [{values}]\n'
    )
    assert _run(["batch", str(batch), "--out", str(tmp_path / "o")]) == 2
    assert _one_line_error(capsys).startswith("sweep: sweep too large: '10201 cases'; allowed: at most 10000")
    assert not (tmp_path / "o").exists() and not (tmp_path / "cache").exists()


def test_input_paths_are_resolved_checked_and_reported(fakes, tmp_path, capsys):
    work = tmp_path / "w"
    (work / "machines").mkdir(parents=True)
    (work / "machines" / "m.toml").write_text('name = "m"\n')
    text = TINY_DUTY.read_text()
    import re

    case = work / "case.toml"
    case.write_text(re.sub(r'machine_case = "[^"]*"', 'machine_case = "machines/../machines/m.toml"', text))
    assert _run(["run", str(case), "--out", str(tmp_path / "o"), "--no-render"]) == 0
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    want = hashlib.sha256((work / "machines" / "m.toml").read_bytes()).hexdigest()
    assert res["inputs"] == {"machine_case": {"path": "machines/m.toml", "sha256": want}}
    os.mkfifo(work / "fifo")
    for target, problem in (
        ("machines", "is a folder"),
        ("/dev/null", "not a regular file"),
        ("fifo", "not a regular file"),
    ):
        case.write_text(re.sub(r'machine_case = "[^"]*"', f'machine_case = "{target}"', text))
        assert _run(["run", str(case), "--out", str(tmp_path / "o2")]) == 2
        assert _one_line_error(capsys).startswith(f"duty_cycle.machine_case: {problem}")
    assert not (tmp_path / "o2").exists()


# ----------------------------------------------------------------------------- concurrency, kills


def _cli(args: list[str], env: dict[str, str], **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "ropefem", *args, "--quiet"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


def _env(tmp_path: Path, fakes: Path, **extra: str) -> dict[str, str]:
    return dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
        ROPEFEM_STAGES="pipeline_fakes",
        ROPEFEM_FAKE_DIR=str(fakes),
        ROPEFEM_CACHE=str(tmp_path / "cache"),
        **extra,
    )


def test_two_runs_on_one_folder_one_refuses(fakes, tmp_path):
    out = tmp_path / "out"
    slow = _cli(
        ["run", str(TINY), "--out", str(out), "--stages", "solve"], _env(tmp_path, fakes, ROPEFEM_FAKE_SLEEP="4")
    )
    lock = tmp_path / ".out.ropefem-lock"
    t0 = time.monotonic()
    while not lock.exists() and time.monotonic() - t0 < 60:
        time.sleep(0.05)
    assert lock.exists()
    second = _cli(
        ["run", str(TINY), "--out", str(out), "--stages", "solve", "--set", "load.axial_force_N=5.0"],
        _env(tmp_path, fakes),
    )
    _, err = second.communicate(timeout=120)
    assert second.returncode == 2 and "another ropefem process is writing this folder" in err, err
    assert slow.wait(timeout=120) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["levels"][0]["axial_force_N"] == 1000.0
    assert not lock.exists() and not list(tmp_path.glob(".out.ropefem-*"))


def _complete(folder: Path) -> bool:
    """Every file the marker lists is there with its size and mtime: a whole folder, no mix."""
    marker = json.loads((folder / MARKER).read_text())
    files = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file() or p.is_symlink()}
    listed = set(marker["files"]) | set(marker["kept"]) | {MARKER}
    if files != listed:
        return False
    return all(
        [(folder / f).lstat().st_size, (folder / f).lstat().st_mtime_ns] == st[:2] for f, st in marker["files"].items()
    )


@pytest.mark.parametrize(
    "point, exchange",
    [
        ("publish:before-exchange", "1"),
        ("publish:after-exchange", "1"),
        ("publish:removing-old", "1"),
        ("publish:between-renames", "0"),
        ("publish:after-exchange", "0"),
    ],
)
def test_sigkill_while_publishing_leaves_old_or_new(fakes, tmp_path, point, exchange):
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("user")
    base = ["run", str(TINY), "--out", str(out), "--stages", "solve", "--no-render", "--overwrite"]
    first = _cli(base, _env(tmp_path, fakes))
    assert first.wait(timeout=120) == 0, first.stderr.read() if first.stderr else ""
    killed = _cli(
        [*base, "--set", "load.axial_force_N=2000"],
        _env(tmp_path, fakes, ROPEFEM_FAULT=point, ROPEFEM_RENAME_EXCHANGE=exchange),
    )
    assert killed.wait(timeout=120) == -9
    if point == "publish:between-renames":  # the fallback's one gap: the next command restores it
        assert not out.exists()
        from ropefem.folders import recover

        recover(out)
    force = json.loads((out / "results.json").read_text())["levels"][0]["axial_force_N"]
    assert force == (1000.0 if point in ("publish:before-exchange", "publish:between-renames") else 2000.0)
    assert _complete(out) and (out / "mine.txt").read_text() == "user"
    # the next run cleans up what the killed one left and publishes normally
    again = _cli([*base, "--set", "load.axial_force_N=3000"], _env(tmp_path, fakes))
    assert again.wait(timeout=120) == 0
    assert _complete(out) and (out / "mine.txt").read_text() == "user"
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".out")) == []


# ----------------------------------------------------------------------------- cache, disk


def test_damaged_cache_entry_is_rebuilt(fakes, tmp_path):
    out = tmp_path / "o"
    assert _run(["run", str(TINY), "--out", str(out), "--stages", "solve", "--no-render"]) == 0
    first = (out / "results.json").read_bytes()
    solves = lambda: len((fakes / "solves.log").read_text().splitlines())  # noqa: E731 - a counter
    assert solves() == 1
    entry = next((tmp_path / "cache" / "solutions").iterdir())
    assert _run(["run", str(TINY), "--out", str(out), "--stages", "solve", "--no-render"]) == 0
    assert solves() == 1  # intact: reused
    vtu = entry / "solution.vtu"
    os.unlink(vtu)  # the output folder holds a link of it
    vtu.write_bytes(b"truncated")
    assert _run(["run", str(TINY), "--out", str(out), "--stages", "solve", "--no-render"]) == 0
    assert solves() == 2  # altered: rebuilt, not used
    (entry / "results.json").write_text((entry / "results.json").read_text().replace("1000", "1001"))
    assert _run(["run", str(TINY), "--out", str(out), "--stages", "solve", "--no-render"]) == 0
    assert solves() == 3
    assert (out / "results.json").read_bytes() == first


def test_full_disk_injected_leaves_no_half_written_files(fakes, tmp_path, monkeypatch, capsys):
    import errno

    import ropefem.io as rio

    real, calls = rio.write_text, []

    def failing(target, text):
        calls.append(target)
        if len(calls) == 3:
            raise OSError(errno.ENOSPC, "No space left on device", str(target))
        return real(target, text)

    monkeypatch.setattr(rio, "write_text", failing)
    out = tmp_path / "out"
    before = snapshot(tmp_path)
    rc = _run(["run", str(TINY), "--out", str(out), "--stages", "solve", "--no-render"])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "\n" not in err and "No space left on device" in err and "Traceback" not in err, err
    assert not out.exists()
    leftovers = [
        rel
        for rel in snapshot(tmp_path)
        if rel not in before
        and "/." in "/" + rel
        and not rel.endswith((".ropefem-cache.json",))
        and "/locks/" not in "/" + rel + "/"
    ]
    assert leftovers == [], leftovers


@pytest.fixture
def small_disk(tmp_path):
    """A 200 KiB tmpfs (root only; skipped elsewhere)."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here (needs root)")
    yield mnt
    subprocess.run(["umount", str(mnt)], check=False)


def _run_on(mnt: Path, tmp_path: Path, fakes: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "ropefem",
            "run",
            str(TINY_DUTY),
            "--out",
            str(mnt / "out"),
            "--cache",
            str(mnt / "cache"),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        env=_env(tmp_path, fakes, **env),
        timeout=300,
        cwd=tmp_path,
    )


def test_small_disk_is_refused_before_work(fakes, tmp_path, small_disk):
    proc = _run_on(small_disk, tmp_path, fakes)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: --out: only 0.") and "MiB free on its device" in lines[0], lines
    assert list(small_disk.iterdir()) == []


def test_disk_full_while_writing_leaves_no_partial_file(fakes, tmp_path, small_disk):
    """The disk fills during the run: one line, exit 1, no output folder, no half-written file."""
    proc = _run_on(small_disk, tmp_path, fakes, ROPEFEM_MIN_FREE_BYTES="0")
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1 and "No space left on device" in lines[0], proc.stderr
    assert not (small_disk / "out").exists()
    partial = [
        p
        for p in small_disk.rglob("*")
        if p.is_file() and p.name.startswith(".") and p.name not in (".ropefem-cache.json", ".ropefem-entry.json")
    ]
    staging = [p for p in small_disk.rglob("*") if ".ropefem-tmp-" in p.name or "-lock" in p.name]
    assert partial == [] and staging == [], (partial, staging)


def test_clean_removes_only_what_ropefem_wrote(fakes, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    results = tmp_path / "results"
    (results / "a").mkdir(parents=True)
    (results / "notes.txt").write_text("mine")
    (results / "a" / "mine.csv").write_text("1")
    assert _run(["run", str(TINY_DUTY), "--out", "results/a", "--overwrite"]) == 0
    assert _run(["run", str(TINY), "--out", "results/b", "--stages", "solve"]) == 0
    batch = tmp_path / "bt.toml"
    batch.write_text(f'name = "bt"\nbase_case = "{TINY}"\nstages = "solve"\n[sweep]\n"load.axial_force_N" = [1.0]\n')
    assert _run(["batch", str(batch), "--out", "results/batch", "--workers", "0"]) == 0
    (tmp_path / "cache" / "mine.txt").write_text("x")
    assert main(["clean", "results", str(tmp_path / "cache")]) == 0
    left = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file())
    assert left == [
        "bt.toml",
        "cache/mine.txt",
        "fake/meshes.log",
        "fake/solves.log",
        "results/a/mine.csv",
        "results/notes.txt",
    ], left


def test_a_killed_writers_lock_file_is_dropped_but_a_held_one_is_not(tmp_path):
    import fcntl

    from ropefem.folders import LOCK_TAG, recover_leftovers

    stale, held = tmp_path / f".a{LOCK_TAG}", tmp_path / f".b{LOCK_TAG}"
    stale.write_text("")
    held.write_text("")
    with open(held) as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        recover_leftovers(tmp_path)
        assert not stale.exists() and held.exists()


# ----------------------------------------------------------------------------- review findings


def test_a_users_file_in_place_of_a_cache_linked_output_is_kept(fakes, tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(["run", str(TINY), "--out", str(out), "--stages", "solve", "--no-render"]) == 0
    mine = out / "solve" / "level_00" / "results.json"
    mine.unlink()
    mine.write_text('{"my": 1}\n')  # a new file (new inode) at a place the cache linked
    assert _run(["run", str(TINY), "--out", str(out), "--stages", "solve", "--no-render", "--overwrite"]) == 2
    assert "solve/level_00/results.json" in _one_line_error(capsys)
    assert mine.read_text() == '{"my": 1}\n'
    assert main(["clean", str(out)]) == 0
    assert mine.read_text() == '{"my": 1}\n'


def test_a_folder_with_cache_like_names_is_not_adopted_as_cache(fakes, tmp_path, capsys):
    data = tmp_path / "data"
    (data / "meshes").mkdir(parents=True)
    (data / "loads").mkdir()
    (data / "meshes" / "bridge.msh").write_text("m")
    (data / "loads" / "site.csv").write_text("t,F")
    before = snapshot(data)
    assert _run(["run", str(TINY), "--out", str(tmp_path / "o"), "--stages", "solve", "--cache", str(data)]) == 2
    assert _one_line_error(capsys).startswith("--cache: holds files that are not a ropefem cache (loads/site.csv")
    assert main(["clean", str(data)]) == 0
    assert snapshot(data) == before


def test_batch_overwrite_never_replaces_a_users_file_at_a_batch_place(fakes, tmp_path, capsys):
    batch = tmp_path / "b.toml"
    batch.write_text(f'name = "b"\nbase_case = "{TINY}"\nstages = "solve"\n[sweep]\n"load.axial_force_N" = [1.0]\n')
    out = tmp_path / "bo"
    (out / "plots").mkdir(parents=True)
    (out / "summary.csv").write_text("mine")
    (out / "plots" / "my_figure.png").write_text("png")
    before = snapshot(out)
    assert _run(["batch", str(batch), "--out", str(out), "--workers", "0", "--overwrite"]) == 2
    assert "in a batch's places (plots/my_figure.png, summary.csv)" in _one_line_error(capsys)
    assert snapshot(out) == before


def test_recovery_touches_only_its_own_folder_names(fakes, tmp_path):
    other = tmp_path / ".ox.ropefem-tmp-abcd"  # another folder's live staging
    other.mkdir()
    (other / ".ropefem-staging").touch()
    assert _run(["run", str(TINY), "--out", str(tmp_path / "o[x]"), "--stages", "solve", "--no-render"]) == 0
    assert other.is_dir()


def test_an_existing_folder_keeps_its_mode(fakes, tmp_path):
    out = tmp_path / "out"
    out.mkdir(mode=0o700)
    os.chmod(out, 0o700)
    (out / "mine.txt").write_text("x")
    assert _run(["run", str(TINY), "--out", str(out), "--stages", "solve", "--no-render", "--overwrite"]) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o700


def test_clean_leaves_a_folder_being_written(fakes, tmp_path):
    from ropefem.clean import remove_owned
    from ropefem.folders import folder_lock

    out = tmp_path / "out"
    assert _run(["run", str(TINY), "--out", str(out), "--stages", "solve", "--no-render"]) == 0
    before = snapshot(out)
    code = f"from ropefem.clean import remove_owned; print(remove_owned(__import__('pathlib').Path({str(out)!r})))"
    with folder_lock(out):  # held by this process; clean runs in another
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and str(out) in proc.stdout, proc.stderr
    assert snapshot(out) == before
    assert remove_owned(out) == [] and not out.exists()


def test_mount_point_and_cache_inside_output_refused_before_work(fakes, tmp_path, small_disk, capsys):
    assert _run(["run", str(TINY), "--out", str(small_disk), "--stages", "solve", "--no-render"]) == 2
    assert _one_line_error(capsys).startswith("--out: is a mount point")
    assert _run(["mesh", str(TINY), "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "o" / "cache")]) == 2
    assert "overlaps the output folder" in _one_line_error(capsys)
    assert not (tmp_path / "o").exists()
