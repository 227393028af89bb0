"""The artifact cache: content-hash keys, the cache folder ropefem owns, sealed entries.

* :func:`content_hash` keys every artifact (meshes, solutions, load histories) by exactly the
  inputs it depends on.
* :func:`cache_root` / :func:`checked_cache`: the cache folder (``$ROPEFEM_CACHE`` or
  ``.ropefem-cache`` in the working directory) carries :data:`CACHE_MARKER`; ropefem uses a
  folder as its cache only when it is new, empty, marked, or laid out as a ropefem cache.
* :func:`seal` / :func:`check_entry`: each entry folder lists the size and SHA-256 of its files
  in :data:`ENTRY_SEAL`; an entry that is truncated, altered or unsealed is not used (the
  caller rebuilds it).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .folders import CACHE_MARKER, check_free_space, refused_place
from .fsops import TMP_TAG, make_dir, private_tempdir_mode, swap
from .io import write_json
from .schema import CaseError

__all__ = [
    "content_hash",
    "cache_root",
    "default_cache_dir",
    "checked_cache",
    "seal",
    "check_entry",
    "CACHE_MARKER",
    "ENTRY_SEAL",
    "CACHE_VERSION",
    "CACHE_LAYOUT",
    "foreign_entries",
    "staged",
    "publish_dir",
    "link_tree",
]

#: Bump when a change to the code alters cached artifacts, so stale ones are not reused.
CACHE_VERSION = "2"  # 2: Newton first-contact rule (same answers, other iteration histories)

#: per entry: {"files": {name: {"size": bytes, "sha256": hex}}}
ENTRY_SEAL = ".ropefem-entry.json"
#: the folders a ropefem cache holds (an older cache without a marker is recognised by them)
CACHE_LAYOUT = {"loads", "meshes", "solutions", "locks", "dynamics", CACHE_MARKER}

_checked: set[Path] = set()


def content_hash(kind: str, payload: Any, length: int = 16) -> str:
    """Stable hex key of ``payload`` (any JSON-serialisable data) for artifact ``kind``."""
    text = json.dumps(
        {"kind": kind, "version": CACHE_VERSION, "payload": payload}, sort_keys=True, separators=(",", ":"), default=str
    )
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def default_cache_dir() -> str:
    """``$ROPEFEM_CACHE`` or ``.ropefem-cache`` (in the working directory)."""
    return os.environ.get("ROPEFEM_CACHE") or ".ropefem-cache"


def cache_root() -> Path:
    """The checked cache folder (created if new): ``$ROPEFEM_CACHE`` or ``.ropefem-cache`` in the cwd."""
    return checked_cache(default_cache_dir())


def checked_cache(folder: str | os.PathLike, option: str = "--cache", create: bool = True) -> Path:
    """``folder`` as ropefem's cache (resolved; with ``create``, made with its marker if new).

    :class:`CaseError` if it is a place never to write (``/``, the home directory, the working
    directory or above it) or a folder holding other files than a ropefem cache.
    """
    path = Path(folder).resolve()
    if path in _checked and (path / CACHE_MARKER).is_file():
        return path
    place = refused_place(path)
    allowed = "a new or empty folder, or a ropefem cache (it holds .ropefem-cache.json)"
    if place is not None:
        raise CaseError(option, str(folder), allowed + ", not " + place, f"refused as a cache folder ({place})")
    if path.exists() and not path.is_dir():
        raise CaseError(option, str(folder), allowed, "exists and is not a folder")
    check_free_space(path, option, folder)
    if path.is_dir() and not (path / CACHE_MARKER).is_file():
        other = sorted(p.relative_to(path).as_posix() for p in foreign_entries(path))
        if other:
            shown = ", ".join(other[:3]) + (f", ... ({len(other)} in all)" if len(other) > 3 else "")
            raise CaseError(option, str(folder), allowed, f"holds files that are not a ropefem cache ({shown})")
    if not create and not (path / CACHE_MARKER).is_file():
        return path
    if not (path / CACHE_MARKER).is_file():
        path.mkdir(parents=True, exist_ok=True)
        write_json(path / CACHE_MARKER, {"tool": "ropefem", "kind": "cache", "version": CACHE_VERSION})
    _checked.add(path)
    return path


def _is_entry(p: Path) -> bool:
    """Whether ``p`` (in a layout folder of a cache) is one of ropefem's: a sealed entry, a staging
    folder, a lock file in ``locks/``, or a derived-equations folder in ``dynamics/``."""
    if p.is_symlink():
        return False
    kind = p.parent.name
    if kind == "locks":
        return p.is_file() and p.name.endswith(".lock")
    if kind == "dynamics":
        return p.is_dir() and all(c in "0123456789abcdef" for c in p.name)
    return p.is_dir() and ((p / ENTRY_SEAL).is_file() or TMP_TAG in p.name)


def foreign_entries(folder: Path) -> list[Path]:
    """What in the cache folder ``folder`` is not the cache's: top-level names outside its layout,
    and entries of its layout folders that are not cache entries."""
    out = []
    for p in folder.iterdir():
        if p.name == CACHE_MARKER:
            continue
        if p.name not in CACHE_LAYOUT or not p.is_dir() or p.is_symlink():
            out.append(p)
            continue
        out += [c for c in p.iterdir() if not _is_entry(c)]
    return sorted(out)


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _entry_files(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file() and p.name != ENTRY_SEAL)


def seal(folder: Path) -> None:
    """Record the size and SHA-256 of every file of the cache entry ``folder`` (before publishing)."""
    files = {
        rel: {"size": (folder / rel).stat().st_size, "sha256": _digest(folder / rel)} for rel in _entry_files(folder)
    }
    write_json(folder / ENTRY_SEAL, {"files": files})


def check_entry(folder: Path, required: tuple[str, ...] = ()) -> str | None:
    """Why the cache entry ``folder`` must not be used (None when it is complete and intact)."""
    try:
        listed = json.loads((folder / ENTRY_SEAL).read_text())["files"]
    except FileNotFoundError:
        return "no seal" if folder.is_dir() else "missing"
    except (OSError, ValueError, KeyError, TypeError):
        return "unreadable seal"
    for name in required:
        if name not in listed:
            return f"{name} not in the seal"
    for rel, want in listed.items():
        path = folder / rel
        try:
            size = path.stat().st_size
        except OSError:
            return f"{rel} missing"
        if size != want.get("size"):
            return f"{rel} is {size} bytes, sealed at {want.get('size')}"
        if _digest(path) != want.get("sha256"):
            return f"{rel} altered (SHA-256 differs from the seal)"
    return None


def publish_dir(staging: Path, final: Path) -> Path:
    """Put the finished folder ``staging`` at ``final`` atomically; the folder it replaces (a
    cache entry: ropefem's alone) is removed."""
    old = swap(staging, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return final


@contextmanager
def staged(final: Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``final`` (a cache entry); publish it on success.

    Call it holding the entry's :func:`file_lock`: staging folders of the same entry that a
    killed process left behind are removed first.
    """
    make_dir(final.parent)
    for left in [p for p in final.parent.iterdir() if p.name.startswith(f".{final.name}{TMP_TAG}")]:
        shutil.rmtree(left, ignore_errors=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}{TMP_TAG}", dir=final.parent))
    private_tempdir_mode(tmp)
    try:
        yield tmp
        publish_dir(tmp, final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def link_tree(src: Path, dst: Path) -> None:
    """Copy ``src`` into ``dst`` with hard links where possible (cached files are never modified
    in place - every writer replaces them atomically - so sharing inodes is safe)."""
    make_dir(dst)
    for item in sorted(src.iterdir()):
        target = dst / item.name
        if item.is_dir():
            link_tree(item, target)
            continue
        try:
            os.link(item, target)
        except OSError:
            shutil.copy2(item, target)
