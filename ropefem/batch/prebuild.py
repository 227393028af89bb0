"""Load histories and meshes built in fresh subprocesses while the cluster starts."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..pipeline import _cached_history, _cached_mesh, has_duty_cycle, load_source, mesh_key
from ..progress import status as say
from .spec import Batch


def _prebuild(batch: Batch, todo: Sequence[int], cache: Path, lanes: int, env: dict[str, str], progress: bool) -> None:
    """Build the load history and every mesh the cases ``todo`` need into the cache, ``lanes``
    at a time, each in a fresh subprocess (while the local cluster starts).

    A subprocess, not this process: a mesh built here while the cluster started in a background
    thread came out different (52,414-52,554 instead of 52,419 tetrahedra for the 80 mm 1x6
    strand; measured), and the batch must give the serial run's results.  A failure is left to
    the case itself, which meshes again on its worker and reports the error with its retries.
    """

    firsts: dict[str, int] = {}
    for i in todo:
        firsts.setdefault(mesh_key(batch.cases[i]), i)
    jobs = list(firsts.values())
    code = (
        "import sys, pickle; from ropefem.batch.prebuild import _prebuild_one; "
        "_prebuild_one(*pickle.load(sys.stdin.buffer))"
    )
    running: list[subprocess.Popen] = []
    failed = 0
    try:
        for n, i in enumerate(jobs):
            while len(running) >= max(1, lanes):
                time.sleep(0.05)
                failed += sum(1 for p in running if p.poll() not in (None, 0))
                running = [p for p in running if p.poll() is None]
            p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, env=env)
            running.append(p)
            show = progress and len(jobs) == 1  # one bar; several would interleave
            assert p.stdin is not None
            p.stdin.write(pickle.dumps((batch.cases[i], batch.stages, str(cache), show)))
            p.stdin.close()
        for p in running:
            failed += p.wait() != 0
        running = []
    finally:
        for p in running:  # interrupted: do not leave meshers behind
            p.kill()
            p.wait()
    if failed:
        say(f"batch: pre-building {failed} mesh(es) failed; their cases will retry and report it")


def _prebuild_one(case: dict[str, Any], stages: str, cache: str, progress: bool) -> None:
    """Subprocess body of :func:`_prebuild`: one case's load history and mesh, into the cache."""

    if not progress:
        os.environ["ROPEFEM_QUIET"] = "1"
    if stages == "full" and has_duty_cycle(case):
        _cached_history(load_source(case), Path(cache), progress)
    _cached_mesh(case, Path(cache), progress)
