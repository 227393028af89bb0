"""``make verify``: run every ``bench/verify_*.py`` study (mesh convergence etc.).

Each module provides ``run(out_dir: pathlib.Path) -> dict`` and writes its own tables;
the dicts are gathered into ``<out>/verify.json``.
"""

from bench._runner import run_modules

if __name__ == "__main__":
    run_modules("verify_", "python -m bench.verify", "results/verify", "verify.json")
