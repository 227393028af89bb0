"""``summary.csv`` and the plots of a batch."""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path
from typing import Any

from geometry.spec import strand_radius

from ..io import atomic_path, write_text
from .manifest import case_status
from .spec import Batch


def _strand_diameter_m(case: dict[str, Any]) -> float:

    return 2.0 * strand_radius(case["strand"])


def _row(batch: Batch, i: int, status: str, out_root: Path) -> dict[str, Any]:
    cid, case = batch.ids[i], batch.cases[i]
    row: dict[str, Any] = {"id": cid, "status": status, **batch.params[i]}
    pl = case["placement"]
    row["D_over_d"] = pl["sheave_pitch_diameter_m"] / _strand_diameter_m(case) if pl["kind"] == "sheave" else None
    res_path = out_root / "cases" / cid / "results.json"
    if status == "done" and res_path.is_file():
        res = json.loads(res_path.read_text())
        levels = res.get("levels") or []
        top = max(levels, key=lambda lv: lv["axial_force_N"] or 0.0) if levels else {}
        row.update(
            {
                "axial_force_N": top.get("axial_force_N"),
                "max_von_mises_Pa": top.get("max_von_mises_Pa"),
                "max_principal_Pa": top.get("max_principal_Pa"),
                "converged": all(bool(lv.get("converged")) for lv in levels) if levels else None,
                "newton_iterations": top.get("newton_iterations"),
                "n_flags": len(res.get("flags") or []),
            }
        )
        fat = res.get("fatigue") or {}
        summ = fat.get("summary", {}) if isinstance(fat.get("summary"), dict) else {}
        for k in sorted(summ):
            if isinstance(summ[k], (int, float)) and not isinstance(summ[k], bool):
                row[f"fatigue.{k}"] = summ[k]
    return row


def write_summary(batch: Batch, out_root: Path) -> tuple[Path, list[Path]]:
    """``summary.csv`` (one row per case, in expansion order) and plots of the peak von Mises
    against each swept number (and against D/d when the sheave diameter is swept)."""
    status = case_status(out_root, batch.ids)
    rows = [_row(batch, i, status[cid], out_root) for i, cid in enumerate(batch.ids)]
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else (repr(r[k]) if isinstance(r[k], float) else r[k])) for k in cols})
    csv_path = write_text(out_root / "summary.csv", buf.getvalue())
    return csv_path, _plots(batch, rows, out_root / "plots")


def _plots(batch: Batch, rows: list[dict[str, Any]], folder: Path) -> list[Path]:
    done = [r for r in rows if r["status"] == "done" and r.get("max_von_mises_Pa") is not None]
    xs: list[tuple[str, str]] = []
    for key, values in batch.sweep.items():
        if len(set(values)) > 1 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            xs.append((key, key))
    if "placement.sheave_pitch_diameter_m" in batch.sweep and any(r["D_over_d"] for r in done):
        xs.append(("D_over_d", "D/d (d = strand diameter)"))
    if not done or not xs:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for col, label in xs:
        others = [
            k for k in batch.sweep if k != col and not (col == "D_over_d" and k == "placement.sheave_pitch_diameter_m")
        ]
        groups: dict[tuple, list[dict[str, Any]]] = {}
        for r in done:
            groups.setdefault(tuple(r[k] for k in others), []).append(r)
        fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100)
        for gkey, grp in sorted(groups.items(), key=lambda kv: repr(kv[0])):
            grp = sorted(grp, key=lambda r: r[col])
            lab = (
                ", ".join(
                    f"{k.split('.')[-1]}={v:g}" if isinstance(v, float) else f"{k.split('.')[-1]}={v}"
                    for k, v in zip(others, gkey)
                )
                or None
            )
            ax.plot([r[col] for r in grp], [r["max_von_mises_Pa"] / 1e6 for r in grp], "o-", label=lab)
        ax.set_xlabel(label)
        ax.set_ylabel("peak von Mises at top load (MPa)")
        ax.set_title(f"{batch.name}: peak von Mises against {label}")
        ax.grid(alpha=0.3)
        if len(groups) > 1:
            ax.legend(fontsize=8)
        fig.tight_layout()
        safe = re.sub(r"[^A-Za-z0-9_]+", "_", col).strip("_")
        path = folder / f"von_mises_vs_{safe}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, metadata={"Software": None})
        plt.close(fig)
        written.append(path)
    return written
