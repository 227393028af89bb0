"""One process at a time writes an output folder: a non-blocking lock file beside it.

A second process is refused (:class:`BusyError`) rather than made to wait; the lock file is
removed afterwards, and one left by a killed writer is dropped by :func:`drop_stale_lock`.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .fsops import file_mode
from .schema import Refused

__all__ = ["LOCK_TAG", "BusyError", "folder_lock", "drop_stale_lock"]

LOCK_TAG = ".ropefem-lock"


class BusyError(Refused):
    """Another ropefem process is writing the same folder."""


def _is_open_file(path: Path, fd: int) -> bool:
    """Whether ``path`` still names the file open as ``fd`` (a lock file may be removed and made
    anew by another process between our open and our flock)."""
    try:
        return os.stat(path, follow_symlinks=False).st_ino == os.fstat(fd).st_ino
    except FileNotFoundError:
        return False


@contextmanager
def folder_lock(final: Path, option: str = "--out") -> Iterator[None]:
    """The output folder's lock (non-blocking; :class:`BusyError` while another process holds it):
    a lock file beside ``final``, removed afterwards."""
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
