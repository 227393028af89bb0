"""Atomic file output: a reader never sees a half-written file.

Everything the tool writes goes through these helpers: the data lands in a temporary file
in the destination folder and is then renamed over the target (``os.replace`` is atomic on
POSIX within one filesystem).  Published files get the mode the user's umask gives.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = [
    "atomic_path",
    "write_text",
    "write_json",
    "canonical_json",
    "round_significant",
    "file_mode",
    "dir_mode",
]


def _umask() -> int:
    """The process umask, read without changing it (``/proc``); falls back to set-and-restore."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def file_mode() -> int:
    """Mode of a new regular file under the current umask (``0o666 & ~umask``)."""
    return 0o666 & ~_umask()


def dir_mode() -> int:
    """Mode of a new folder under the current umask (``0o777 & ~umask``)."""
    return 0o777 & ~_umask()


@contextmanager
def atomic_path(target: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; rename it onto ``target`` on success.

    ``suffix`` defaults to the target's own suffix, so writers that pick a format from
    the extension (meshio, gmsh, pyvista, matplotlib) keep working.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=suffix if suffix is not None else target.suffix, dir=target.parent
    )
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, file_mode())  # mkstemp makes it 0600; published files follow the umask
        os.replace(tmp_path, target)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_text(target: str | os.PathLike, text: str) -> Path:
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(target)


def round_significant(x: Any, digits: int = 7) -> Any:
    """``x`` with every float rounded to ``digits`` significant digits and non-finite floats as
    None (nested dicts, lists, tuples; numpy scalars become Python numbers): results files then
    hold the same bytes run to run although the last bits of a solve vary with summation order."""
    if isinstance(x, dict):
        return {k: round_significant(v, digits) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [round_significant(v, digits) for v in x]
    if isinstance(x, bool) or not isinstance(x, numbers.Real):  # numpy scalars register as numbers
        return x
    if isinstance(x, numbers.Integral):
        return int(x)
    v = float(x)
    return float(f"{v:.{digits}g}") if math.isfinite(v) else None


def canonical_json(obj: Any) -> str:
    """Deterministic JSON: sorted keys, fixed float formatting, trailing newline."""
    return json.dumps(obj, sort_keys=True, indent=2, allow_nan=False, default=_default) + "\n"


def _default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return obj.as_posix()
    raise TypeError(f"cannot serialise {type(obj).__name__} to JSON")


def write_json(target: str | os.PathLike, obj: Any) -> Path:
    return write_text(target, canonical_json(obj))
