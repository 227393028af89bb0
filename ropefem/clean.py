"""Removing what ropefem wrote, and nothing else: output folders by their markers (a batch
folder by its layout, its cases by theirs), caches by their layout (``ropefem clean``)."""

from __future__ import annotations

import shutil
from pathlib import Path

from .cache import CACHE_LAYOUT, CACHE_MARKER
from .folders import BATCH_LOCK, LOCK_TAG, MARKER, discard, read_marker, recover_leftovers

__all__ = ["remove_owned", "remove_cache"]


def remove_owned(root: Path) -> list[str]:
    """Remove what ropefem wrote below ``root``: every output folder by its marker (a batch
    folder by its layout, its cases by theirs); returns the paths left (not ropefem's)."""
    left: list[str] = []
    if not root.is_dir() or root.is_symlink():
        return [str(root)] if root.exists() else []
    marker = read_marker(root)
    if marker is not None and marker.get("command") == "batch":
        for name in (BATCH_LOCK, "manifest.jsonl", "batch.json", "summary.csv"):
            (root / name).unlink(missing_ok=True)
        for sub, pattern in (("plots", "*.png"), (".accounting", "*.json")):
            for f in (root / sub).glob(pattern):
                f.unlink()
            _rmdir(root / sub)
        recover_leftovers(root / "cases")
        for case in sorted((root / "cases").glob("*")) if (root / "cases").is_dir() else []:
            left += remove_owned(case)
        _rmdir(root / "cases")
        (root / MARKER).unlink(missing_ok=True)
    elif marker is not None:
        left += [str(root / f) for f in discard(root, root / ".ropefem-nothing")]
        (root / MARKER).unlink(missing_ok=True)
    else:
        recover_leftovers(root)
        for child in sorted(root.iterdir()):
            if child.is_dir() and not child.is_symlink() and (read_marker(child) or child.name.endswith(LOCK_TAG)):
                left += remove_owned(child)
            elif not child.name.endswith(LOCK_TAG):
                left.append(str(child))
    _rmdir(root)
    return left


def _rmdir(path: Path) -> None:
    try:
        path.rmdir()
    except OSError:
        pass


def remove_cache(folder: Path) -> list[str]:
    """Remove a ropefem cache folder's own contents (its layout folders and marker); returns what
    is left (files that are not the cache's)."""
    if not (folder / CACHE_MARKER).is_file():
        return [str(folder)] if folder.exists() else []
    for name in sorted(CACHE_LAYOUT - {CACHE_MARKER}):
        if (folder / name).is_dir() and not (folder / name).is_symlink():
            shutil.rmtree(folder / name)
    (folder / CACHE_MARKER).unlink()
    left = sorted(str(p) for p in folder.iterdir())
    if not left:
        folder.rmdir()
    return left
