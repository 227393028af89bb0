"""``make bench``: run every ``bench/bench_*.py`` and write their figures to ``--out``.

Each module provides ``run(out_dir: pathlib.Path) -> dict``; the dicts are gathered into
``<out>/bench.json`` and each module may also write its own tables/plots.
``--only NAME`` runs a subset (e.g. ``--only mesh``).
"""

import platform

from bench._runner import run_modules

if __name__ == "__main__":
    run_modules(
        "bench_",
        "python -m bench",
        "results/bench",
        "bench.json",
        {"machine": {"python": platform.python_version(), "node": platform.machine()}},
    )
