"""The marker of a folder ropefem publishes, and which of the folder's files are ropefem's.

:data:`MARKER` (``.ropefem.json``) names the command, the case and every file ropefem wrote
there, with its size and mtime; a file that changed since counts as the user's, except hard
links of sealed cache files (see :mod:`ropefem.folders`).
"""

from __future__ import annotations

import json
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from . import __version__
from .fsops import walk
from .io import write_json

__all__ = ["MARKER", "STAGING_FLAG", "read_marker", "owned_files", "unowned_entries", "write_marker"]

#: marker file of every folder ropefem publishes (JSON: command, case, files)
MARKER = ".ropefem.json"
#: present in a staging folder until its marker is written: everything in it is ropefem's
STAGING_FLAG = ".ropefem-staging"


def _stamp(path: Path) -> list[int]:
    st = path.lstat()
    return [st.st_size, st.st_mtime_ns]


def _listing(path: Path) -> list[int]:
    """A file's marker entry: size, mtime (ns), and for a hard link of a cached file its inode."""
    st = path.lstat()
    return [st.st_size, st.st_mtime_ns, int(st.st_ino) if st.st_nlink > 1 else 0]


def read_marker(folder: Path) -> dict[str, Any] | None:
    """The marker of ``folder`` (None when absent or not ropefem's)."""
    path = folder / MARKER
    try:
        if not stat.S_ISREG(path.lstat().st_mode):
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(data, dict) or data.get("tool") != "ropefem" or not isinstance(data.get("files", {}), dict):
        return None
    return data


def owned_files(folder: Path, marker: dict[str, Any] | None) -> set[str]:
    """Files of ``folder`` that ropefem wrote and nobody changed since (size and mtime as listed)."""
    if marker is None:
        return set()
    owned = {MARKER}
    for rel, st in marker.get("files", {}).items():
        try:
            # a file shared with the cache (hard link) is owned by being listed: the cache's seal
            # guards its content, and a damaged cache entry must not block the run that repairs it
            now = (folder / rel).lstat()
            same = [now.st_size, now.st_mtime_ns] == list(st[:2])
            linked = len(st) > 2 and st[2] and int(now.st_ino) == int(st[2])  # still that cache link
            if same or linked:
                owned.add(rel)
        except (OSError, TypeError):
            continue
    return owned


def unowned_entries(folder: Path) -> tuple[list[str], list[str], dict[str, Any] | None]:
    """(entries ropefem did not write, folders holding none of ropefem's files, marker)."""
    marker = read_marker(folder)
    owned = owned_files(folder, marker)
    files, dirs = walk(folder)
    foreign = [f for f in files if f not in owned]
    keep_dirs = [d for d in dirs if not any(o.startswith(d + "/") for o in owned)]
    return foreign, keep_dirs, marker


def write_marker(tmp: Path, command: str, kept: Iterable[str], info: dict[str, Any]) -> None:
    """Write the marker of the staging folder ``tmp``: every file in it is listed as ropefem's."""
    files, _ = walk(tmp)
    listed = {f: _listing(tmp / f) for f in files if f not in (STAGING_FLAG, MARKER)}
    write_json(
        tmp / MARKER,
        {
            "tool": "ropefem",
            "version": __version__,
            "command": command,
            **info,
            "files": listed,
            "kept": sorted(kept),
        },
    )
