"""Run -> LoadHistory, the dynamics.json summary (peaks, limits, flags) and loads.png."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ropefem.io import atomic_path, write_json

from .history import LoadHistory
from .params import IDX

__all__ = ["history_from_run", "summary", "write_outputs", "plot"]


def history_from_run(case: dict, run) -> LoadHistory:
    m, sched, d = run.machine, run.schedule, run.data
    t = run.t
    q, lam = run.q, run.lam
    Td = -lam[:, 1]
    Th = -lam[:, 2]
    scale = sched.scale
    phase = run.phase
    dig = phase == "dig"
    cyc = case["cycle"]
    # slack of the ropes that are not length-controlled: paid out minus geometric chord (m)
    hoist_slack = np.where(dig, d["lh_geo0"] + cyc["hoist_speed_dig_m_s"] / scale * t - d["lh_geo"], 0.0)
    drag_pay = np.array([sched.drag(tt)[0] for tt in t])
    drag_slack = np.where(phase == "dump", drag_pay - q[:, 1], 0.0)
    H1 = d["H1"]
    cut = np.where(dig, m.cut_force_N, 0.0)
    clearance = (d["P"] - m.p[[_i("xA"), _i("yA")]]) @ m.bank_n
    extra = {
        "swing_torque_Nm": lam[:, 0],
        "swing_angle_rad": q[:, 0],
        "drag_length_m": q[:, 1],
        "hoist_length_m": q[:, 2],
        "hoist_drum_length_m": d["lh_geo"],
        "drag_angle_rad": q[:, 3],
        "hoist_angle_rad": q[:, 4],
        "rigging_angle_rad": q[:, 5],
        "bucket_x_m": H1[:, 0],
        "bucket_y_m": H1[:, 1],
        "bucket_X_m": H1[:, 0] * np.cos(q[:, 0]),
        "bucket_Z_m": -H1[:, 0] * np.sin(q[:, 0]),
        "bucket_mass_kg": d["m_bucket"],
        "cutting_force_N": cut,
        "bank_reaction_N": lam[:, 5],
        "bank_clearance_m": np.where(dig, 0.0, clearance),
        "hoist_slack_m": hoist_slack,
        "drag_slack_m": drag_slack,
        "constraint_residual_m": d["residual_m"],
    }
    W = d["W"]
    E = d["T"] + d["V"]
    energy = {
        "actuator_work_J": float(W[-1, 0] - W[0, 0]),
        "delta_kinetic_plus_potential_J": float(E[-1] - E[0]),
        "dissipated_J": float(-(W[-1, 1] - W[0, 1])),
        "mass_change_J": float(-(W[-1, 2] - W[0, 2])),
    }
    bal = energy["delta_kinetic_plus_potential_J"] + energy["dissipated_J"] + energy["mass_change_J"]
    energy["balance_rel_error"] = float(
        abs(energy["actuator_work_J"] - bal) / max(abs(energy["actuator_work_J"]), 1e-30)
    )
    from .codegen import derivation_key

    meta = {
        "machine": case["name"],
        "limits": dict(m.limits),
        "energy": energy,
        "time_scale": scale,
        "derivation": derivation_key(),
        "cutting_force_N": m.cut_force_N,
        "phases": [[n, a, b] for n, a, b in sched.bounds],
        "geometry": m.info,
    }
    return LoadHistory(
        t_s=t, phase=np.asarray(phase, dtype=object), drag_tension_N=Td, hoist_tension_N=Th, extra=extra, meta=meta
    )


def _i(k):

    return IDX[k]


def _peak(t, x, phase, absolute=False):
    y = np.abs(x) if absolute else x
    i = int(np.argmax(y))
    return {"value": float(x[i]), "t_s": float(t[i]), "phase": str(phase[i])}


def summary(h: LoadHistory) -> dict:
    """dynamics.json content: peaks with their times, limits, flags (deterministic; no timings)."""
    t, ph, ex = h.t_s, h.phase, h.extra
    lim = h.meta["limits"]
    peaks = {
        "drag_tension_N": _peak(t, h.drag_tension_N, ph),
        "hoist_tension_N": _peak(t, h.hoist_tension_N, ph),
        "swing_torque_Nm": _peak(t, ex["swing_torque_Nm"], ph, absolute=True),
        "cutting_force_N": _peak(t, ex["cutting_force_N"], ph),
        "bank_reaction_N": _peak(t, ex["bank_reaction_N"], ph),
    }
    dig = ph == "dig"
    flags = []
    if peaks["drag_tension_N"]["value"] > lim["drag_N"]:
        flags.append(
            f"drag tension {peaks['drag_tension_N']['value']:.4g} N above the machine limit {lim['drag_N']:.4g} N "
            f"at t = {peaks['drag_tension_N']['t_s']:.2f} s"
        )
    if peaks["hoist_tension_N"]["value"] > lim["hoist_N"]:
        flags.append(
            f"hoist tension {peaks['hoist_tension_N']['value']:.4g} N above the machine limit {lim['hoist_N']:.4g} N "
            f"at t = {peaks['hoist_tension_N']['t_s']:.2f} s"
        )
    for name, col in (("drag", h.drag_tension_N), ("hoist", h.hoist_tension_N)):
        neg = col < -1.0
        if np.any(neg):
            flags.append(
                f"{name} rope would push (tension {col.min():.4g} N at t = {t[np.argmin(col)]:.2f} s): "
                "a rigid-rope result, the rope would go slack there"
            )
    if np.any(dig & (ex["bank_reaction_N"] < 0)):
        flags.append("bucket lifts off the bank while digging (negative bank reaction)")
    for name in ("hoist_slack_m", "drag_slack_m"):
        if np.any(ex[name] < -1e-6):
            flags.append(f"{name.split('_')[0]} rope assumed slack but taut ({ex[name].min():.3g} m)")
    # 5 cm: below that a point-mass bucket's base point dipping under a planar bank is noise
    if np.any(ex["bank_clearance_m"][~dig] < -0.05):
        i = int(np.argmin(np.where(dig, np.inf, ex["bank_clearance_m"])))
        flags.append(
            f"bucket below the bank line while hanging ({ex['bank_clearance_m'][i]:.3g} m at t = {t[i]:.2f} s)"
        )
    res = float(np.max(ex["constraint_residual_m"]))
    return {
        "machine": h.meta["machine"],
        "duration_s": h.duration_s,
        "samples": int(len(t)),
        "phases": h.meta["phases"],
        "peaks": peaks,
        "limits": {"drag_N": lim["drag_N"], "hoist_N": lim["hoist_N"]},
        "limit_utilisation": {
            "drag": peaks["drag_tension_N"]["value"] / lim["drag_N"],
            "hoist": peaks["hoist_tension_N"]["value"] / lim["hoist_N"],
        },
        "cutting_force_Fct_N": h.meta["cutting_force_N"],
        "max_constraint_residual_m": res,
        "energy": h.meta["energy"],
        "flags": flags,
        "derivation": h.meta["derivation"],
        "time_scale": h.meta["time_scale"],
    }


def plot(h: LoadHistory, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, ex = h.t_s, h.extra
    fig, ax = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    ax[0].plot(t, h.drag_tension_N / 1e3, label="drag")
    ax[0].plot(t, h.hoist_tension_N / 1e3, label="hoist")
    lim = h.meta["limits"]
    ax[0].axhline(lim["drag_N"] / 1e3, ls="--", c="C0", lw=0.8, label="drag limit")
    ax[0].axhline(lim["hoist_N"] / 1e3, ls="--", c="C1", lw=0.8, label="hoist limit")
    ax[0].set_ylabel("rope tension (kN)")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(t, ex["swing_torque_Nm"] / 1e6, c="C2")
    ax[1].set_ylabel("swing torque (MN m)")
    ax2 = ax[1].twinx()
    ax2.plot(t, np.degrees(ex["swing_angle_rad"]), c="C3", lw=0.8)
    ax2.set_ylabel("swing angle (deg)", color="C3")
    ax[2].plot(t, ex["drag_length_m"], label="drag length")
    ax[2].plot(t, ex["hoist_length_m"], label="hoist free length")
    ax[2].plot(t, ex["bucket_y_m"], label="bucket height")
    ax[2].set_ylabel("m")
    ax[2].set_xlabel("t (s)")
    ax[2].legend(loc="upper right", fontsize=8)
    for a in ax:
        for n, t0, t1 in h.meta["phases"]:
            a.axvline(t0, c="0.8", lw=0.6)
        a.grid(alpha=0.3)
    for n, t0, t1 in h.meta["phases"]:
        ax[0].text(0.5 * (t0 + t1), ax[0].get_ylim()[1] * 0.95, n, ha="center", va="top", fontsize=8)
    fig.suptitle(f"{h.meta['machine']}: one duty cycle")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return Path(path)


def write_outputs(h: LoadHistory, out_dir: str | Path) -> dict:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    h.write_csv(out / "loads.csv")
    s = summary(h)
    write_json(out / "dynamics.json", s)
    plot(h, out / "loads.png")
    return s
