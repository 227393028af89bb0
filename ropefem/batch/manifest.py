"""The batch manifest (``OUT/manifest.jsonl``, append-only) and the status of each case."""

from __future__ import annotations

import fcntl
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def _manifest_append(path: Path, record: dict[str, Any]) -> None:
    """One JSON line, appended with a single write under an exclusive lock."""

    line = (json.dumps(record, sort_keys=True, default=str) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        os.write(fd, line)
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def read_manifest(out_root: Path) -> list[dict[str, Any]]:
    path = Path(out_root) / "manifest.jsonl"
    if not path.is_file():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:  # a line cut by a kill: ignore it
            continue
    return records


def case_status(out_root: Path, ids: Sequence[str]) -> dict[str, str]:
    """done (results on disk) / failed (last attempt failed) / pending, per case id."""
    last: dict[str, str] = {}
    for rec in read_manifest(out_root):
        if rec.get("event") in ("done", "failed"):
            last[rec["id"]] = rec["event"]
    out = {}
    for cid in ids:
        if (Path(out_root) / "cases" / cid / "results.json").is_file():
            out[cid] = "done"
        else:
            out[cid] = "failed" if last.get(cid) == "failed" else "pending"
    return out
