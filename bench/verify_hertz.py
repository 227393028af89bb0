"""Two parallel cylinders (Hertz line contact) under refinement: the curved P2 geometry with the
augmented Lagrangian against the plain penalty, at h = b/4, b/8, b/16 near the contact.

Reference: Hertz (Johnson, *Contact Mechanics*, 1985, ch. 4): b = sqrt(4 P' R / (pi E*)),
p0 = 2 P' / (pi b). b from the pressure's second moment, p0 from an ellipse fit of p^2 to the
facet-averaged pressures above 0.2 p_max (the estimators of tests/test_contact_hertz.py). The
observed order of each error over the three meshes is log2(e_h / e_h/2) where both errors are
above 1e-4 and None otherwise. With the augmented Lagrangian the remaining errors (a few 0.1 %)
are set by its stopping test (5 % RMS pressure change) and the estimators, not by h, so its
"orders" carry no meaning; the penalty's errors fall slowly with h (eps = 10 E / h stiffens).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ropefem.verification.hertz import solve_hertz_cylinders as solve

DIVISIONS = (4, 8, 16)


def observed_order(errors: list[float]) -> list[float | None]:
    out: list[float | None] = []
    for a, b in zip(errors, errors[1:]):
        out.append(math.log2(abs(a) / abs(b)) if min(abs(a), abs(b)) > 1e-4 else None)
    return out


def run(out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for curved, augmented in ((True, True), (False, False), (True, False)):
        for div in DIVISIONS:
            rows.append(solve(div, curved, augmented))
    rows.append(solve(8, True, True, penalty_factor=30.0))
    series = {}
    for key in ("curved/augmented Lagrangian", "linear/penalty", "curved/penalty"):
        geo, con = key.split("/")
        sel = [r for r in rows if r["geometry"] == geo and r["contact"] == con and r["penalty_factor"] == 10.0]
        series[key] = {q: observed_order([r[q] for r in sel]) for q in ("err_b", "err_p0")}
    data = {"rows": rows, "observed_order": series}
    (out / "verify_hertz.json").write_text(json.dumps(data, indent=2) + "\n")
    lines = [
        "| geometry | contact | h/b | DOFs | Newton | updates | b | p0 | penetration (m) | time (s) |",
        "|" + "---|" * 10,
    ]
    for r in rows:
        lines.append(
            f"| {r['geometry']} | {r['contact']} (x{r['penalty_factor']:g}) | {r['h_over_b']:.4g} | {r['dofs']} | "
            f"{r['newton_iterations']} | {r['augmentations']} | {100 * r['err_b']:+.2f} % | "
            f"{100 * r['err_p0']:+.2f} % | "
            f"{r['penetration_max_m']:.2e} | {r['newton_s']:.1f} |"
        )
    (out / "verify_hertz.md").write_text("\n".join(lines) + "\n")
    return data
