"""The ``ropefem`` command line: one sub-command per stage plus the pipeline.

Sub-commands live in ``ropefem/commands/<name>.py``, each with ``add_arguments(parser)`` and
``run(args) -> int``; they are imported only when called, so ``ropefem --help`` is instant.
Invalid input (a :class:`~ropefem.schema.CaseError`) prints one line and exits with 2.
"""

from __future__ import annotations

import os

# Set before numpy/scipy load: ropefem's parallelism is its own compiled kernels (ROPEFEM_THREADS)
# and its batch processes; BLAS/OpenMP threads spinning beside them made a P2 contact solve 12 %
# slower (65.1 s against 58.2 s at 266 k DOFs, 2 cores); `make case-1x36` took 9.2 min instead of
# 8.0 (839 against 596 CPU s). A value the user has set is kept.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402 - after the thread variables are set
import errno  # noqa: E402 - after the thread variables are set
import importlib  # noqa: E402 - after the thread variables are set
import sys  # noqa: E402 - after the thread variables are set

from .schema import CaseError, Refused  # noqa: E402 - after the thread variables are set

#: errors of a full disk or quota
_NO_SPACE = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)

#: name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "mesh": ("ropefem.commands.mesh", "build and mesh a strand (straight or over a sheave) with gmsh"),
    "solve": ("ropefem.commands.solve", "solve the strand with contact (scikit-fem)"),
    "dynamics": ("ropefem.commands.dynamics", "dragline front-end dynamics -> rope-load history"),
    "fatigue": ("ropefem.commands.fatigue", "stresses + load history -> SIF, safety factors, life"),
    "run": ("ropefem.commands.run", "the whole pipeline for one case, with a report"),
    "batch": ("ropefem.commands.batch", "parameter sweeps on dask.distributed, resumable"),
    "spec": ("ropefem.commands.spec", "print the case-file reference (every key, unit, default)"),
    "clean": ("ropefem.commands.clean", "remove what ropefem wrote in output folders and caches, nothing else"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ropefem", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        try:
            importlib.import_module(module).add_arguments(p)
        except ModuleNotFoundError as exc:  # a stage not built yet
            if exc.name != module:
                raise
            p.set_defaults(_missing=True)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    if getattr(args, "_missing", False):
        print(f"ropefem {args.command}: this stage is not available in this build", file=sys.stderr)
        return 2
    try:
        return int(importlib.import_module(args._module).run(args) or 0)
    except (CaseError, Refused) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        if exc.errno not in _NO_SPACE:
            raise
        print(
            f"error: {exc.strerror} ({exc.filename or 'while writing'}): nothing half-written was left; "
            "free space or choose another --out / --cache",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
