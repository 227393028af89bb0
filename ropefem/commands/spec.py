"""``ropefem spec``: the case-file reference generated from the stage specs."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--kind",
        choices=("strand", "machine"),
        default="strand",
        help="strand case (default) or machine (dynamics) case",
    )


def run(args: argparse.Namespace) -> int:
    from ..case import MACHINE_CASE_SPEC, _resolve, strand_case_spec
    from ..schema import reference_rows

    spec = strand_case_spec() if args.kind == "strand" else _resolve(MACHINE_CASE_SPEC)
    print("| key | unit / allowed | default | meaning |")
    print("|---|---|---|---|")
    for key, allowed, default, doc in reference_rows(spec):
        print(f"| `{key}` | {allowed} | {default} | {doc} |")
    return 0
