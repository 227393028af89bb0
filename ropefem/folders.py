"""Folders ropefem owns: claiming, locking, staging and publishing output folders.

Every command that writes a folder (``run``, ``mesh``, ``solve``, ``dynamics``, ``fatigue``,
``batch``) goes through this module, and so does the artifact cache:

* **Ownership.** A folder ropefem publishes carries :data:`MARKER` (``.ropefem.json``), which
  names the command, the case and every file ropefem wrote there (with its size and mtime; a
  file that changed since counts as the user's, except hard links of sealed cache files).
  ropefem writes only into a new or empty folder or one that carries the marker; a folder
  holding anything else is refused before any work (:func:`claim_output`) unless
  ``overwrite=True``, and even then the files ropefem did not write are kept, never deleted.
  The working directory, the home directory, ``/`` and any folder above the working directory
  are refused outright, and so is an output path that is itself a symbolic link.
* **Staging and publishing.** The new folder is assembled under a temporary name beside the
  target (:func:`output_folder`), the files to keep are hard-linked into it, and it is then
  swapped with the old one in one ``renameat2(RENAME_EXCHANGE)`` system call: at every instant
  the target is the complete old folder or the complete new one.  Where the kernel or the
  filesystem cannot exchange, two renames are used and an interrupted publish is rolled back
  by the next command that touches the folder (:func:`recover`).
* **Removal.** ropefem removes only what it wrote: a folder it staged, the files a marker
  lists (unchanged since), and hard links of kept files that also stand in the new folder.
* **Locking.** One process at a time writes an output folder; a second one is refused.
* **Permissions.** Files and folders get the modes of the user's umask, like any file the user
  creates (temporary files start private; they are opened up before they are published).
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .fsops import OLD_TAG, TMP_TAG, fault_point, file_mode, make_dir, private_tempdir_mode, same_inode, swap, walk
from .io import write_json
from .progress import status
from .schema import CaseError

__all__ = [
    "MARKER",
    "LOCK_TAG",
    "discard",
    "drop_stale_lock",
    "folder_lock",
    "BATCH_LOCK",
    "CACHE_MARKER",
    "OutputClaim",
    "BusyError",
    "claim_output",
    "check_apart",
    "output_folder",
    "recover",
    "recover_leftovers",
    "claim_batch_folder",
    "read_marker",
    "refused_place",
    "check_free_space",
    "min_free_bytes",
]

#: marker file of every folder ropefem publishes (JSON: command, case, files)
MARKER = ".ropefem.json"
#: present in a staging folder until its marker is written: everything in it is ropefem's
STAGING_FLAG = ".ropefem-staging"
LOCK_TAG = ".ropefem-lock"
#: lock file of a batch, inside its folder
BATCH_LOCK = ".batch.lock"
#: marker of a cache folder (ropefem.cache): never an output folder
CACHE_MARKER = ".ropefem-cache.json"


class BusyError(CaseError):
    """Another ropefem process is writing the same folder."""


# ----------------------------------------------------------------------------- scanning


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


def _owned(folder: Path, marker: dict[str, Any] | None) -> set[str]:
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


def _foreign(folder: Path) -> tuple[list[str], list[str], dict[str, Any] | None]:
    """(entries ropefem did not write, folders holding none of ropefem's files, marker)."""
    marker = read_marker(folder)
    owned = _owned(folder, marker)
    files, dirs = walk(folder)
    foreign = [f for f in files if f not in owned]
    keep_dirs = [d for d in dirs if not any(o.startswith(d + "/") for o in owned)]
    return foreign, keep_dirs, marker


# ----------------------------------------------------------------------------- claiming


def refused_place(final: Path) -> str | None:
    """Why ``final`` (absolute) may never be written by ropefem, or None."""
    cwd = Path.cwd().resolve()
    try:
        home: Path | None = Path.home().resolve()
    except RuntimeError:  # no home directory known
        home = None
    if final == Path(final.anchor):
        return "the root folder"
    if home is not None and final == home:
        return "the home directory"
    if final == cwd:
        return "the working directory"
    if final in cwd.parents:
        return "a folder above the working directory"
    return None


def _absolute(folder: str | os.PathLike) -> Path:
    """``folder`` made absolute with its parent resolved but its last part kept (so a link there
    is seen as a link)."""
    p = Path(os.path.abspath(os.fspath(folder)))
    if p.name in ("", ".", ".."):
        return p.resolve()
    return p.parent.resolve() / p.name


@dataclass
class OutputClaim:
    """An output folder checked before any work: where, for which command, what to keep."""

    path: Path  # absolute; its parent resolved
    command: str
    overwrite: bool = False
    option: str = "--out"
    keep: list[str] = field(default_factory=list)  # files ropefem did not write (kept)


def _describe(names: Sequence[str], n: int = 3) -> str:
    shown = ", ".join(names[:n])
    return shown + (f", ... ({len(names)} in all)" if len(names) > n else "")


_ALLOWED = (
    "a new or empty folder, or one ropefem wrote (it holds .ropefem.json); --overwrite writes "
    "beside other files and keeps them"
)


def _checked_path(folder: str | os.PathLike, option: str) -> Path:
    """``folder`` made absolute; :class:`CaseError` for a place ropefem never writes, a link, a file."""
    final = _absolute(folder)
    place = refused_place(final)
    if place is not None:
        raise CaseError(
            option,
            str(folder),
            "a folder below the working directory or elsewhere, not " + place,
            f"refused as an output folder ({place})",
        )
    if final.is_symlink():
        raise CaseError(
            option, str(folder), "a real folder (ropefem does not write through symbolic links)", "is a symbolic link"
        )
    if final.exists() and not final.is_dir():
        raise CaseError(option, str(folder), _ALLOWED, "exists and is not a folder")
    if final.is_dir() and os.path.ismount(final):
        raise CaseError(
            option,
            str(folder),
            "a folder inside a mounted filesystem, not its mount point",
            "is a mount point (it cannot be replaced)",
        )
    parent = final.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise CaseError(option, str(folder), "a folder in a directory you can write", f"cannot write in {parent}")
    if (final / CACHE_MARKER).exists():
        raise CaseError(
            option,
            str(folder),
            "a folder that is not ropefem's cache (choose another --out)",
            "is a ropefem cache folder",
        )
    return final


def min_free_bytes() -> int:
    """Free space an output or cache folder's device must have before work starts
    (``$ROPEFEM_MIN_FREE_BYTES``, default 64 MiB)."""
    try:
        return max(0, int(os.environ.get("ROPEFEM_MIN_FREE_BYTES", 64 << 20)))
    except ValueError:
        return 64 << 20


def check_free_space(final: Path, option: str, shown: Any) -> None:
    """:class:`CaseError` when the device of ``final`` has less than :func:`min_free_bytes` free."""
    need = min_free_bytes()
    probe = final
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    free = shutil.disk_usage(probe).free
    if free < need:
        raise CaseError(
            option,
            str(shown),
            f"a folder on a device with at least {need / 2**20:.0f} MiB free ($ROPEFEM_MIN_FREE_BYTES)",
            f"only {free / 2**20:.2f} MiB free on its device:",
        )


def check_apart(out: Path, cache: Path) -> None:
    """:class:`CaseError` when the output folder and the cache folder overlap (one inside the other):
    publishing the output would move the cache, and cleaning one would touch the other."""
    out, cache = out.resolve(), cache.resolve()
    if out == cache or cache.is_relative_to(out) or out.is_relative_to(cache):
        raise CaseError(
            "--cache",
            str(cache),
            f"a folder outside the output folder {out} (and not holding it)",
            "overlaps the output folder:",
        )


def claim_output(
    folder: str | os.PathLike,
    command: str,
    *,
    overwrite: bool = False,
    option: str = "--out",
    writes: Sequence[str] = (),
) -> OutputClaim:
    """Check that ropefem may write ``folder`` (before any work); :class:`CaseError` if not.

    ``writes``: the top-level names the command writes; a file ropefem did not write there is
    refused even with ``overwrite`` (it would be replaced).
    """
    final = _checked_path(folder, option)
    check_free_space(final, option, folder)
    claim = OutputClaim(path=final, command=command, overwrite=overwrite, option=option)
    if not final.exists():
        return claim
    foreign, _, marker = _foreign(final)
    clash = [f for f in foreign if f.split("/", 1)[0] in set(writes)]
    if clash:
        raise CaseError(
            option,
            str(folder),
            "a folder without files of its own where ropefem writes its outputs "
            f"({', '.join(sorted(writes))}); move them or choose another folder",
            f"holds files ropefem did not write (or that changed since) in its output places ({_describe(clash)})",
        )
    accepted = set(marker.get("kept", [])) if marker else set()  # kept by an earlier --overwrite
    new = [f for f in foreign if f not in accepted]
    if new and not overwrite:
        raise CaseError(
            option, str(folder), _ALLOWED, f"holds {len(new)} file(s) ropefem did not write ({_describe(new)})"
        )
    claim.keep = foreign
    return claim


# ----------------------------------------------------------------------------- locking


def _is_open_file(path: Path, fd: int) -> bool:
    """Whether ``path`` still names the file open as ``fd`` (a lock file may be removed and made
    anew by another process between our open and our flock)."""
    try:
        return os.stat(path, follow_symlinks=False).st_ino == os.fstat(fd).st_ino
    except FileNotFoundError:
        return False


@contextmanager
def _folder_lock(final: Path, option: str) -> Iterator[None]:
    """Exclusive, non-blocking lock of ``final`` (a lock file beside it, removed afterwards)."""
    path = final.parent / f".{final.name}{LOCK_TAG}"
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, file_mode())
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise BusyError(
                option,
                str(final),
                "a folder no other ropefem process is writing",
                "another ropefem process is writing this folder",
            ) from None
        if _is_open_file(path, fd):  # the holder before us may have removed it: then lock the new one
            break
        os.close(fd)
    try:
        yield
    finally:
        try:
            os.unlink(path)
        finally:
            os.close(fd)


@contextmanager
def folder_lock(final: Path, option: str = "--out") -> Iterator[None]:
    """The output folder's lock (non-blocking; :class:`BusyError` while another process holds it)."""
    with _folder_lock(final, option):
        yield


def drop_stale_lock(path: Path) -> bool:
    """Remove the folder lock file ``path`` if no process holds it (a killed writer's); True if removed."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOFOLLOW)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return False
    try:
        if _is_open_file(path, fd):
            os.unlink(path)
            return True
        return False
    finally:
        os.close(fd)


# ----------------------------------------------------------------------------- publishing


def _new_staging(final: Path) -> Path:
    make_dir(final.parent)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}{TMP_TAG}", dir=final.parent))
    private_tempdir_mode(tmp)
    (tmp / STAGING_FLAG).touch()
    return tmp


def _write_marker(tmp: Path, claim: OutputClaim, info: dict[str, Any]) -> None:
    from . import __version__

    files, _ = walk(tmp)
    listed = {f: _listing(tmp / f) for f in files if f not in (STAGING_FLAG, MARKER)}
    write_json(
        tmp / MARKER,
        {
            "tool": "ropefem",
            "version": __version__,
            "command": claim.command,
            **info,
            "files": listed,
            "kept": sorted(claim.keep),
        },
    )


def _link_kept(final: Path, tmp: Path, keep: Sequence[str], keep_dirs: Sequence[str], option: str) -> None:
    """Hard-link the files ``keep`` (ropefem did not write them) from ``final`` into ``tmp``."""
    for d in keep_dirs:
        (tmp / d).mkdir(parents=True, exist_ok=True)
        _copy_owner_and_mode(final / d, tmp / d)
    for rel in keep:
        dst = tmp / rel
        if dst.exists() or dst.is_symlink():
            raise CaseError(
                option,
                str(final),
                "a folder without files of its own where ropefem writes",
                f"holds a file ropefem did not write at one of its output paths ({rel})",
            )
        dst.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.link(final / rel, dst, follow_symlinks=False)
        except OSError as exc:
            raise CaseError(
                option,
                str(final),
                "a folder on a filesystem with hard links, or a new folder",
                f"cannot keep {rel} beside the new output ({exc.strerror})",
            ) from None


def _copy_owner_and_mode(src: Path, dst: Path) -> None:
    """Give the folder ``dst`` the mode and times of ``src``, and its owner when running as root."""
    shutil.copystat(src, dst, follow_symlinks=False)
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        st = src.lstat()
        os.chown(dst, st.st_uid, st.st_gid, follow_symlinks=False)


def discard(old: Path, final: Path) -> list[str]:
    """Remove what ropefem wrote in ``old`` (a replaced or abandoned folder); returns what is
    left (files that are neither ropefem's nor kept in ``final``) - those stay where they are."""
    if (old / STAGING_FLAG).exists():  # never published, holds only ropefem's files
        shutil.rmtree(old, ignore_errors=True)
        return []
    owned = _owned(old, read_marker(old))
    files, dirs = walk(old)
    left = []
    for rel in files:
        if rel == MARKER:
            continue
        path = old / rel
        if rel in owned or same_inode(path, final / rel):
            path.unlink()
            fault_point("publish:removing-old")
        else:
            left.append(rel)
    if not left:
        (old / MARKER).unlink(missing_ok=True)
    for d in sorted(dirs, key=lambda s: -s.count("/")):
        try:
            (old / d).rmdir()
        except OSError:
            pass
    try:
        old.rmdir()
    except OSError:
        pass
    return left


def recover(final: Path) -> None:
    """Finish or roll back an interrupted publish of ``final`` and drop abandoned staging folders.

    With the two-rename fallback a kill between the renames leaves ``final`` missing and the
    old folder under a temporary name: it is put back.  Leftover staging folders and replaced
    folders beside ``final`` are removed (only what ropefem wrote in them).
    """
    parent = final.parent
    if not parent.is_dir():
        return
    olds = sorted(p for p in parent.iterdir() if p.name.startswith(f".{final.name}{OLD_TAG}"))
    if not (final.exists() or final.is_symlink()) and olds:
        os.rename(olds[-1], final)
        olds = olds[:-1]
    for p in [*olds, *(p for p in parent.iterdir() if p.name.startswith(f".{final.name}{TMP_TAG}"))]:
        if (
            p.is_dir()
            and not p.is_symlink()
            and (read_marker(p) is not None or (p / STAGING_FLAG).exists() or not any(p.iterdir()))
        ):
            discard(p, final)


@contextmanager
def output_folder(claim: OutputClaim, **info: Any) -> Iterator[Path]:
    """Yield a staging folder for ``claim``; on success publish it at ``claim.path`` atomically.

    ``info`` goes into the marker (e.g. ``case=``, ``case_id=``).  On an exception the staging
    folder is dropped and the old folder stays as it was.  Files that appear in the old folder
    while the command runs are kept like the others.
    """
    final = claim.path
    make_dir(final.parent)
    with _folder_lock(final, claim.option):
        recover(final)
        if final.exists() or final.is_symlink():  # check again under the lock: another process may have written it
            claim = claim_output(final, claim.command, overwrite=claim.overwrite, option=claim.option)
        tmp = _new_staging(final)
        try:
            yield tmp
            keep, keep_dirs = _foreign(final)[:2] if final.exists() else ([], [])
            claim.keep = keep
            _write_marker(tmp, claim, info)
            (tmp / STAGING_FLAG).unlink()
            if keep or keep_dirs:
                _link_kept(final, tmp, keep, keep_dirs, claim.option)
            if final.is_dir():  # the folder keeps its mode (and, for root, its owner)
                _copy_owner_and_mode(final, tmp)
            try:
                old = swap(tmp, final)
            except FileExistsError:
                raise CaseError(
                    claim.option,
                    str(final),
                    "a folder nothing else creates while ropefem writes it",
                    "appeared while the output was published",
                ) from None
            if keep:
                status(f"{final}: kept {len(keep)} file(s) ropefem did not write ({_describe(keep)})")
            if old is not None:
                left = discard(old, final)
                if left:
                    status(f"kept {len(left)} file(s) that appeared in {final} while it was written, in {old}")
        finally:
            if tmp.exists() and (tmp / STAGING_FLAG).exists():
                shutil.rmtree(tmp, ignore_errors=True)
            elif tmp.exists():
                discard(tmp, final)


def recover_leftovers(parent: Path) -> None:
    """:func:`recover` every output folder in ``parent`` that an interrupted publish left traces of."""
    if not parent.is_dir():
        return
    names = set()
    for p in parent.iterdir():
        if p.name.startswith(".") and p.name.endswith(LOCK_TAG) and p.is_file():
            drop_stale_lock(p)
            continue
        for tag in (TMP_TAG, OLD_TAG):
            if p.name.startswith(".") and tag in p.name:
                names.add(p.name[1 : p.name.index(tag)])
    for name in sorted(names):
        try:
            with _folder_lock(parent / name, "--out"):
                recover(parent / name)
        except BusyError:  # a live process is writing it: its staging folder is not a leftover
            continue


def claim_batch_folder(folder: str | os.PathLike, batch: str, *, overwrite: bool = False, create: bool = True) -> Path:
    """Check (and with ``create``, mark) the output folder of a batch; returns its absolute path.

    A batch writes its folder case by case and deletes nothing, so the rule is: a new or empty
    folder, or one marked by a batch; anything else needs ``overwrite`` (other files are kept).
    """
    final = _checked_path(folder, "--out")
    check_free_space(final, "--out", folder)
    marker = read_marker(final) if final.is_dir() else None
    if marker is not None and marker.get("command") == "batch":
        return final
    if marker is not None and not overwrite:
        raise CaseError(
            "--out",
            str(folder),
            "a new or empty folder, or one a batch wrote; --overwrite writes beside the other files and keeps them",
            f"holds the output of 'ropefem {marker.get('command')}'",
        )
    files = [f for f in (walk(final)[0] if final.is_dir() else []) if f != BATCH_LOCK]
    places = ("cases", "manifest.jsonl", "batch.json", "summary.csv", "plots", ".accounting", MARKER)
    clash = [f for f in files if f.split("/", 1)[0] in places]
    if clash:
        raise CaseError(
            "--out",
            str(folder),
            f"a folder without files of its own where a batch writes ({', '.join(places[:-1])}); "
            "move them or choose another folder",
            f"holds files ropefem did not write in a batch's places ({_describe(clash)})",
        )
    if files and not overwrite:
        raise CaseError(
            "--out",
            str(folder),
            "a new or empty folder, or one a batch wrote (it holds .ropefem.json); "
            "--overwrite writes beside other files and keeps them",
            f"holds {len(files)} file(s) ropefem did not write ({_describe(files)})",
        )
    if create:
        make_dir(final)
        write_json(
            final / MARKER, {"tool": "ropefem", "command": "batch", "batch": batch, "files": {}, "kept": sorted(files)}
        )
    return final
