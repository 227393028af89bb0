"""Folders ropefem owns: claiming, locking, staging and publishing output folders.

Every command that writes a folder (``run``, ``mesh``, ``solve``, ``dynamics``, ``fatigue``,
``batch``) goes through this module, and so does the artifact cache:

* **Ownership.** A folder ropefem publishes carries :data:`MARKER` (``.ropefem.json``), which
  names the command, the case and every file ropefem wrote there (with its size and mtime; a
  file that changed since counts as the user's, except hard links of sealed cache files).
  ropefem writes only into a new or empty folder or one that carries the marker; a folder
  holding anything else is refused before any work (:func:`claim_output`) unless
  ``overwrite=True``, and even then the files ropefem did not write are kept, never deleted
  (the marker and the ownership scan are :mod:`ropefem.folder_marker`).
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
* **Locking.** One process at a time writes an output folder; a second one is refused
  (:mod:`ropefem.folder_locks`).
* **Permissions.** Files and folders get the modes of the user's umask, like any file the user
  creates (temporary files start private; they are opened up before they are published).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .folder_locks import LOCK_TAG, BusyError, drop_stale_lock, folder_lock
from .folder_marker import MARKER, STAGING_FLAG, owned_files, read_marker, unowned_entries, write_marker
from .fsops import OLD_TAG, TMP_TAG, fault_point, make_dir, private_tempdir_mode, same_inode, swap, walk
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

#: lock file of a batch, inside its folder
BATCH_LOCK = ".batch.lock"
#: marker of a cache folder (ropefem.cache): never an output folder
CACHE_MARKER = ".ropefem-cache.json"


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
    foreign, _, marker = unowned_entries(final)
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


# ----------------------------------------------------------------------------- publishing


def _new_staging(final: Path) -> Path:
    make_dir(final.parent)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}{TMP_TAG}", dir=final.parent))
    private_tempdir_mode(tmp)
    (tmp / STAGING_FLAG).touch()
    return tmp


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
    owned = owned_files(old, read_marker(old))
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
    with folder_lock(final, claim.option):
        recover(final)
        if final.exists() or final.is_symlink():  # check again under the lock: another process may have written it
            claim = claim_output(final, claim.command, overwrite=claim.overwrite, option=claim.option)
        tmp = _new_staging(final)
        try:
            yield tmp
            keep, keep_dirs = unowned_entries(final)[:2] if final.exists() else ([], [])
            claim.keep = keep
            write_marker(tmp, claim.command, claim.keep, info)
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
            with folder_lock(parent / name, "--out"):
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
