"""Robustness corpus: every malformed case gives one line naming the key, exit 2, no output.

Each file in ``tests/data/bad_cases/`` states on its first line ``# expect: KEY`` — the key
path the error must start with (``FILE`` = the error names the file itself: empty, binary,
non-UTF-8 or invalid TOML).  ``batch_*.toml`` go through ``ropefem batch``, the rest through
``ropefem run``.  The CLI runs in-process for speed; two files also go through a real
subprocess (console entry point semantics: exit status, nothing on stdout).
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ropefem.cli import main

CORPUS = Path(__file__).parent / "data" / "bad_cases"
FILES = sorted(CORPUS.glob("*.toml"))


def _expected(path: Path) -> str:
    try:
        first = path.read_text(encoding="utf-8").splitlines()[0]
    except (UnicodeDecodeError, IndexError):
        return "FILE"
    return first.removeprefix("# expect:").strip() if first.startswith("# expect:") else "FILE"


def _argv(path: Path, out: Path) -> list[str]:
    cmd = "batch" if path.name.startswith("batch_") else "run"
    return [cmd, str(path), "--out", str(out), "--quiet"]


def test_corpus_is_large_enough():
    assert len(FILES) >= 40


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ROPEFEM_CACHE", str(tmp_path / "cache"))


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_bad_case(path: Path, tmp_path: Path, capsys):
    out = tmp_path / "out"
    rc = main(_argv(path, out))
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert rc == 2, f"{path.name}: exit {rc}, stderr: {err!r}"
    assert "\n" not in err, f"{path.name}: more than one line: {err!r}"
    assert "Traceback" not in err
    assert err.startswith("error: ")
    msg = err.removeprefix("error: ")
    key = _expected(path)
    if key == "FILE":
        assert path.name in msg.split(":")[0], msg
    else:
        assert msg.startswith(key), f"{path.name}: expected the key {key!r} first, got {msg!r}"
    assert "allowed:" in msg
    assert not out.exists(), f"{path.name}: left an output folder"


@pytest.mark.parametrize("name", ["nan_force.toml", "batch_missing_case.toml"])
def test_bad_case_subprocess(name: str, tmp_path: Path):
    path = CORPUS / name
    out = tmp_path / "out"
    env = dict(os.environ, ROPEFEM_CACHE=str(tmp_path / "cache"))
    proc = subprocess.run([sys.executable, "-m", "ropefem", *_argv(path, out)], capture_output=True,
                          text=True, timeout=120, env=env)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: " + _expected(path)), proc.stderr
    assert proc.stdout == ""
    assert not out.exists()
