"""Low-level file-system operations ropefem's folders rely on: atomic renames (``renameat2``
exchange and no-replace, with a two-rename fallback), fault points for kill tests, folder modes,
walking a tree without following links, advisory locks.  No policy here: which folders may be
written is :mod:`ropefem.folders`."""

from __future__ import annotations

import ctypes
import errno
import fcntl
import os
import signal
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .io import dir_mode, file_mode

__all__ = [
    "TMP_TAG",
    "OLD_TAG",
    "private_tempdir_mode",
    "make_dir",
    "fault_point",
    "walk",
    "same_inode",
    "swap",
    "file_lock",
    "file_mode",
]

#: name parts of a staging folder and of a replaced folder beside the target
TMP_TAG = ".ropefem-tmp-"
OLD_TAG = ".ropefem-old-"

_RENAME_NOREPLACE, _RENAME_EXCHANGE, _AT_FDCWD = 1, 2, -100


def private_tempdir_mode(path: Path) -> Path:
    """``mkdtemp`` makes folders 0700: give ``path`` the umask's mode, as ``mkdir`` would."""
    os.chmod(path, dir_mode())
    return path


def make_dir(path: Path) -> Path:
    """``mkdir -p`` (modes from the umask)."""
    path.mkdir(parents=True, exist_ok=True)
    return path


# ----------------------------------------------------------------------------- fault injection


def fault_point(name: str) -> None:
    """Kill this process (SIGKILL) here when ``$ROPEFEM_FAULT`` names this point (tests only)."""
    if os.environ.get("ROPEFEM_FAULT") == name:
        os.kill(os.getpid(), signal.SIGKILL)


# ----------------------------------------------------------------------------- rename primitives


def _renameat2(src: Path, dst: Path, flags: int) -> bool:
    """``renameat2(src, dst, flags)``; False where the kernel, libc or filesystem lacks it (or
    ``$ROPEFEM_RENAME_EXCHANGE=0`` asks for the two-rename fallback, for its tests)."""
    fn = getattr(_libc(), "renameat2", None)
    if fn is None or os.environ.get("ROPEFEM_RENAME_EXCHANGE") == "0":
        return False
    if fn(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), flags) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(dst))


_LIBC: Any = None


def _libc() -> Any:
    global _LIBC
    if _LIBC is None:
        try:
            _LIBC = ctypes.CDLL(None, use_errno=True)
        except OSError:
            _LIBC = False
    return _LIBC or object()


def _move_new(src: Path, dst: Path) -> None:
    """Rename ``src`` to ``dst``, which must not exist (never replaces a folder that appeared)."""
    if not _renameat2(src, dst, _RENAME_NOREPLACE):
        if dst.exists() or dst.is_symlink():
            raise FileExistsError(errno.EEXIST, "appeared while publishing", str(dst))
        os.rename(src, dst)


def walk(root: Path) -> tuple[list[str], list[str]]:
    """(entries that are not folders, folders) below ``root``, relative POSIX paths; links are
    listed, never followed."""
    files: list[str] = []
    dirs: list[str] = []
    for top, dnames, fnames in os.walk(root, followlinks=False):
        rel = Path(top).relative_to(root)
        for d in list(dnames):
            if os.path.islink(os.path.join(top, d)):  # a link to a folder is an entry, not a folder
                dnames.remove(d)
                fnames.append(d)
            else:
                dirs.append((rel / d).as_posix())
        files += [(rel / f).as_posix() for f in fnames]
    return sorted(files), sorted(dirs)


def same_inode(a: Path, b: Path) -> bool:
    try:
        sa, sb = a.lstat(), b.lstat()
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def swap(tmp: Path, final: Path) -> Path | None:
    """Put ``tmp`` at ``final``; returns where the old folder now is (None if there was none)."""
    if not final.exists():
        _move_new(tmp, final)
        return None
    fault_point("publish:before-exchange")
    if _renameat2(tmp, final, _RENAME_EXCHANGE):
        fault_point("publish:after-exchange")
        return tmp
    old = Path(tempfile.mkdtemp(prefix=f".{final.name}{OLD_TAG}", dir=final.parent))
    os.rmdir(old)
    os.rename(final, old)
    fault_point("publish:between-renames")
    os.rename(tmp, final)
    fault_point("publish:after-exchange")
    return old


@contextmanager
def file_lock(path: Path) -> Iterator[None]:
    """Exclusive advisory lock (``flock``) on ``path`` (kept in the cache); blocks until free."""
    make_dir(path.parent)
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, file_mode())
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
