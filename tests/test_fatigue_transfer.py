"""Load-to-stress transfer: levels spanning the history, PCHIP interpolation vs a direct solve."""

import math

import numpy as np
import pytest

from dynamics.history import LoadHistory
from ropefem.case import strand_case_spec
from ropefem.fatigue import StressTransfer, load_levels, model_tension_history
from ropefem.schema import validate


def _case(**fatigue):
    return validate(
        strand_case_spec(),
        {
            "name": "t",
            "strand": {
                "construction": "1x6",
                "core_diameter_m": 0.00394,
                "layers": [{"n_wires": 6, "wire_diameter_m": 0.00373, "lay_length_m": 0.1153, "direction": "Z"}],
            },
            "placement": {"kind": "straight", "length_m": 0.1},
            "fatigue": fatigue,
        },
    )


def _history(peak=1.2e6, base=1.5e5):
    t = np.linspace(0.0, 60.0, 1201)
    drag = base + (peak - base) * np.sin(np.pi * t / 60.0) ** 4 + 3e4 * np.sin(2 * np.pi * t / 4.0) ** 2
    return LoadHistory(
        t_s=t, phase=np.array(["dig"] * t.size, dtype=object), drag_tension_N=drag, hoist_tension_N=0.5 * drag
    )


def _stand_in(T):
    """Synthetic nonlinear FE stand-in: membrane stress ~ T plus a Hertz-like contact term ~ T^(1/2)
    (line-contact peak pressure grows with the square root of the line load, Johnson 1985, Ch. 4)."""
    ws = []
    for i in range(7):
        s = T / 7.6e-5
        ws.append(
            {
                "id": i,
                "name": f"w{i}",
                "layer": int(i > 0),
                "axial_force_N": T / 7 * (0.9 if i else 1.5),
                "max_principal_Pa": s * (1.1 + 0.02 * i) + 4e6 * math.sqrt(T),
                "max_von_mises_Pa": s + 3e6 * math.sqrt(T),
            }
        )
    return {"wires": ws, "flags": []}


def test_levels_span_the_history():
    case, h = _case(n_load_levels=6), _history()
    t = model_tension_history(case, h)
    lv = load_levels(case, h)
    assert len(lv) == 6 and lv == sorted(lv)
    assert lv[-1] >= t.max() and lv[0] <= max(t.min(), 0.05 * t.max()) + 0.1


def test_transfer_reproduces_direct_solve_between_levels():
    # tolerance 2 % everywhere between the lowest and the highest solved level
    case, h = _case(n_load_levels=5), _history()
    lv = load_levels(case, h)
    tr = StressTransfer.from_solutions({T: _stand_in(T) for T in lv})
    between = np.linspace(lv[0], lv[-1], 301)
    for measure in ("max_principal_Pa", "max_von_mises_Pa"):
        got = tr(measure, between)
        ref = np.array([[w[measure] for w in _stand_in(T)["wires"]] for T in between])
        assert np.max(np.abs(got / ref - 1)) < 0.02


def test_transfer_refuses_extrapolation():
    tr = StressTransfer.from_solutions({1e3: _stand_in(1e3), 2e3: _stand_in(2e3)})
    with pytest.raises(ValueError, match="no extrapolation"):
        tr("max_principal_Pa", np.array([3e3]))


def test_transfer_with_real_fe_solve(tmp_path):
    """The same check against ropefem.fem.solve_case on a small straight 1x6 strand (2 % tolerance)."""
    import ropefem.fem as fem
    from geometry import build_mesh

    case = validate(
        strand_case_spec(),
        {
            "name": "fatigue-transfer-1x6",
            "strand": {
                "construction": "1x6",
                "core_diameter_m": 0.00394,
                "layers": [{"n_wires": 6, "wire_diameter_m": 0.00373, "lay_length_m": 0.1153, "direction": "Z"}],
            },
            "placement": {"kind": "straight", "length_m": 0.03},
            "mesh": {"elements_per_diameter": 3.0},
            "solver": {"order": 1},
        },
    )
    mesh = build_mesh(case, cache_dir=tmp_path / "cache", progress=False)  # not the shared cache
    levels = [4e3, 16e3, 28e3, 40e3]
    sols = {T: fem.solve_case(case, mesh, axial_force_N=T, progress=False).results.to_json() for T in levels}
    tr = StressTransfer.from_solutions(sols)
    T_mid = 22e3
    direct = fem.solve_case(case, mesh, axial_force_N=T_mid, progress=False).results.to_json()
    for measure in ("max_von_mises_Pa", "axial_force_N", "max_principal_Pa"):
        assert all(measure in w for w in direct["wires"]), f"FE results lack {measure} (docs/architecture.md)"
        got = tr(measure, np.array([T_mid]))[0]
        ref = np.array([w[measure] for w in direct["wires"]])
        assert np.max(np.abs(got / ref - 1)) < 0.02
