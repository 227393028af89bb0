"""``ropefem clean PATH...``: remove what ropefem wrote there, never anything else.

An output folder loses the files its marker lists (a batch folder its own files and cases), a
cache its entries; folders inside an unmarked folder (``results/``) are cleaned by their own
markers.  What is left (files ropefem did not write) is listed.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("paths", nargs="+", help="output folders, folders holding them (results/), or caches")


def run(args: argparse.Namespace) -> int:
    from ..cache import CACHE_MARKER
    from ..clean import remove_cache, remove_owned
    from ..folders import refused_place
    from ..schema import CaseError

    left: list[str] = []
    for raw in args.paths:
        path = Path(raw).absolute()
        place = refused_place(path.resolve())
        if place is not None:
            raise CaseError("paths", raw, "output folders or caches ropefem wrote", f"refused ({place})")
        left += remove_cache(path) if (path / CACHE_MARKER).is_file() else remove_owned(path)
    for item in left:
        print(f"kept (not written by ropefem): {item}")
    return 0
