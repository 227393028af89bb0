"""Content-hash keys for cached artifacts (meshes, solutions, load histories)."""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

__all__ = ["content_hash", "cache_root"]

#: Bump when a change to the code alters cached artifacts, so stale ones are not reused.
CACHE_VERSION = "2"   # 2: Newton first-contact rule (same answers, other iteration histories)


def content_hash(kind: str, payload: Any, length: int = 16) -> str:
    """Stable hex key of ``payload`` (any JSON-serialisable data) for artifact ``kind``."""
    text = json.dumps({"kind": kind, "version": CACHE_VERSION, "payload": payload}, sort_keys=True,
                      separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def cache_root() -> Path:
    """Folder holding cached artifacts: ``$ROPEFEM_CACHE`` or ``.ropefem-cache`` in the cwd."""
    return Path(os.environ.get("ROPEFEM_CACHE", ".ropefem-cache"))
