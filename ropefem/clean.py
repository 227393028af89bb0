"""Removing what ropefem wrote, and nothing else: output folders by their markers (a batch
folder by its layout, its cases by theirs), caches by their layout (``ropefem clean``)."""

from __future__ import annotations

import shutil
from pathlib import Path

from .cache import CACHE_LAYOUT, CACHE_MARKER, foreign_entries
from .folders import BATCH_LOCK, LOCK_TAG, MARKER, BusyError, discard, folder_lock, read_marker, recover_leftovers

__all__ = ["remove_owned", "remove_cache"]


def remove_owned(root: Path) -> list[str]:
    """Remove what ropefem wrote below ``root``: every output folder by its marker (a batch
    folder by its layout, its cases by theirs); returns the paths left (not ropefem's)."""
    left: list[str] = []
    if not root.is_dir() or root.is_symlink():
        return [str(root)] if root.exists() else []
    marker = read_marker(root)
    if marker is not None and marker.get("command") == "batch":
        kept = set(marker.get("kept") or [])  # the user's files the batch was written beside
        for name in (BATCH_LOCK, "manifest.jsonl", "batch.json", "summary.csv"):
            if name not in kept:
                (root / name).unlink(missing_ok=True)
        for sub, pattern in (("plots", "*.png"), (".accounting", "*.json")):
            for f in (root / sub).glob(pattern) if (root / sub).is_dir() else []:
                if f.relative_to(root).as_posix() not in kept:
                    f.unlink()
            _rmdir(root / sub)
        left += sorted(str(root / k) for k in kept if (root / k).exists())
        recover_leftovers(root / "cases")
        for case in sorted((root / "cases").glob("*")) if (root / "cases").is_dir() else []:
            left += remove_owned(case)
        _rmdir(root / "cases")
        (root / MARKER).unlink(missing_ok=True)
    elif marker is not None:
        try:
            with folder_lock(root):
                left += [str(root / f) for f in discard(root, root / ".ropefem-nothing")]
                (root / MARKER).unlink(missing_ok=True)
        except BusyError:  # being written now: leave it whole
            return [str(root)]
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
    keep = set(foreign_entries(folder))
    for name in sorted(CACHE_LAYOUT - {CACHE_MARKER}):
        sub = folder / name
        if sub in keep or not sub.is_dir():
            continue
        for entry in sorted(sub.iterdir()):
            if entry in keep:
                continue
            if entry.is_dir():
                shutil.rmtree(entry)
            else:
                entry.unlink()
        _rmdir(sub)
    (folder / CACHE_MARKER).unlink()
    left = sorted(str(p) for p in keep)
    _rmdir(folder)
    return left
