"""CLI sub-commands; see :mod:`ropefem.cli`."""

from __future__ import annotations

import argparse

OVERWRITE_HELP = (
    "also write into a folder holding files ropefem did not write (they are kept, never deleted; "
    "a folder ropefem wrote, marked by .ropefem.json, is replaced without this)"
)


def add_output_arguments(p: argparse.ArgumentParser, *, required: bool = True, default: str = "") -> None:
    """``--out DIR`` and ``--overwrite`` of every command that writes a folder."""
    p.add_argument(
        "--out", required=required, default=None, help="output folder" + (f" (default {default})" if default else "")
    )
    p.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
