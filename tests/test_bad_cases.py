"""Robustness corpus: every hostile or malformed input gives one line naming the key, exit 2, and
changes nothing on disk.

Each file in ``tests/data/bad_cases/`` starts with comment lines that say how to run it:

* ``# expect: KEY`` - the key path the error must start with (``FILE`` = the error names the file
  itself: empty, binary, non-UTF-8 or invalid TOML);
* ``# value: TOML`` (optional) - the offending value the message must show;
* ``# command: NAME`` (optional) - the sub-command (default ``batch`` for ``batch_*.toml``, else
  ``run``);
* ``# out: PATH`` (optional) - ``--out`` (``none`` = no ``--out``; ``{home}``, ``{cwd}`` are
  replaced); default a new folder in the sandbox;
* ``# args: ...`` (optional) - more arguments (``{home}``, ``{cwd}`` replaced);
* ``# setup: WHAT`` (optional) - ``user-files`` / ``user-files-clash`` (the output folder exists
  and holds the user's files), ``out-file``, ``out-symlink``, ``fifo`` (a named pipe ``fifo``
  beside the case), ``cache-at-out`` (the output folder is a ropefem cache);
* ``# env: KEY=VALUE`` (optional) - an environment variable for the run.

Every file runs in a sandbox: ``tests/data`` is copied to ``sandbox/home/data`` (the corpus
folder is the working directory; ``$HOME`` is ``sandbox/home``), the cache is ``sandbox/cache``, and the whole sandbox
is compared entry by entry (kind, mode, size, mtime, content) before and after the run.  The CLI
runs in-process for speed; two files also go through a real subprocess.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from test_output_safety import snapshot

from ropefem.case import tomllib
from ropefem.cli import main

CORPUS = Path(__file__).parent / "data" / "bad_cases"
FILES = sorted(CORPUS.glob("*.toml"))


def _headers(path: Path) -> dict[str, str]:
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        return {"expect": "FILE"}
    out: dict[str, str] = {}
    for line in lines:
        m = re.match(r"^# (expect|value|command|out|args|setup|env): ?(.*)$", line)
        if not m:
            break
        out[m.group(1)] = m.group(2).strip()
    out.setdefault("expect", "FILE")
    return out


def test_corpus_is_large_enough():
    assert len(FILES) >= 100


def _prepare(path: Path, tmp_path: Path, monkeypatch) -> tuple[Path, list[str], dict[str, str]]:
    """The sandbox and the argv of one corpus file."""
    h = _headers(path)
    home = tmp_path / "sandbox" / "home"
    shutil.copytree(CORPUS.parent, home / "data", symlinks=True)  # the corpus refers to ../pipeline
    proj = home / "data" / CORPUS.name
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("ROPEFEM_CACHE", str(tmp_path / "sandbox" / "cache"))
    monkeypatch.chdir(proj)
    fill = {"home": str(home), "cwd": str(proj)}
    out = proj / "out"
    setup = h.get("setup", "")
    if setup.startswith("user-files"):
        (out / "notes").mkdir(parents=True)
        (out / "notes.txt").write_text("the user's notes\n")
        (out / "notes" / "data.csv").write_text("1,2\n")
        if setup == "user-files-clash":
            (out / "report.md").write_text("the user's own report\n")
    elif setup == "out-file":
        out.write_text("a file of the user's\n")
    elif setup == "out-symlink":
        (proj / "elsewhere").mkdir()
        out.symlink_to(proj / "elsewhere")
    elif setup == "fifo":
        os.mkfifo(proj / "fifo")
    elif setup == "cache-at-out":
        out.mkdir()
        (out / ".ropefem-cache.json").write_text('{"tool": "ropefem", "kind": "cache"}\n')
    cmd = h.get("command", "batch" if path.name.startswith("batch_") else "run")
    argv = [cmd, path.name, "--quiet"]
    where = h.get("out", str(out)).format(**fill)
    if where != "none":
        argv += ["--out", where]
    argv += h.get("args", "").format(**fill).split()
    if "env" in h:
        key, _, value = h["env"].partition("=")
        monkeypatch.setenv(key, value)
    return tmp_path / "sandbox", argv, h


def _check_message(path: Path, msg: str, h: dict[str, str]) -> None:
    key = h["expect"]
    if key == "FILE":
        assert path.name in msg.split(":")[0], msg
    else:
        assert re.match(rf"{re.escape(key)}(: | \()", msg), f"{path.name}: expected the key {key!r} first, got {msg!r}"
    assert re.search(r"; allowed: \S", msg), f"{path.name}: no rule in {msg!r}"
    if "value" in h:
        value = tomllib.loads(f"v = {h['value']}")["v"]
        assert repr(value)[:50] in msg, f"{path.name}: value {value!r} not in {msg!r}"


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_bad_case(path: Path, tmp_path: Path, monkeypatch, capsys):
    sandbox, argv, h = _prepare(path, tmp_path, monkeypatch)
    before = snapshot(sandbox)
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2, f"{path.name}: exit {rc}, stderr: {err!r}"
    assert "\n" not in err, f"{path.name}: more than one line: {err!r}"
    assert "Traceback" not in err
    assert err.startswith("error: ")
    _check_message(path, err.removeprefix("error: "), h)
    after = snapshot(sandbox)
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    assert changed == [], f"{path.name}: changed on disk: {changed[:5]}"


@pytest.mark.parametrize("name", ["nan_force.toml", "batch_missing_case.toml", "name_parent_path.toml"])
def test_bad_case_subprocess(name: str, tmp_path: Path, monkeypatch):
    path = CORPUS / name
    sandbox, argv, h = _prepare(path, tmp_path, monkeypatch)
    before = snapshot(sandbox)
    proc = subprocess.run(
        [sys.executable, "-m", "ropefem", *argv], capture_output=True, text=True, timeout=120, env=dict(os.environ)
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: " + h["expect"]), proc.stderr
    assert proc.stdout == ""
    assert snapshot(sandbox) == before
