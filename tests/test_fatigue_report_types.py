"""Typed fatigue report: to_json/from_json round trip on real assess() output, and the same report
from results.json dicts as from typed FEResults."""

import json

import pytest
from test_fatigue_assess import _case, _history, _linear_fe

from ropefem.fatigue import FatigueReport, assess, load_levels
from ropefem.fatigue.report_types import Governing, WireFatigue
from ropefem.fem.results import FEResults


def _solutions(kind):
    """Results dicts at the load levels: plain, one wire above yield, none with a life, and with
    withheld von Mises, a sheave body and FE flags (a record and a plain sentence)."""
    case, h = _case(), _history()
    levels = load_levels(case, h)
    fe = _linear_fe(case, kv_boost=(3, 4.0) if kind == "one_above_yield" else None)
    sols = {T: fe(T) for T in levels}
    if kind == "none_reported":  # every wire's hot-spot von Mises above yield at the peak
        for r in sols.values():
            for w in r["wires"]:
                w["max_von_mises_Pa"] *= 6.0
    if kind == "withheld_and_flags":
        sols[max(levels)]["wires"][2]["max_von_mises_Pa"] = None
        for r in sols.values():
            sheave = {"id": 7, "name": "sheave", "layer": -1, "axial_force_N": None, "max_von_mises_Pa": 1e8}
            r["wires"].append(sheave | {"location_m": [0.0, 0.0, 0.0]})
            r["flags"] = [{"where": "wire_1_2", "quantity": "max_von_mises_Pa", "reason": "above yield"}, "a sentence"]
    return case, h, sols


KINDS = ("plain", "one_above_yield", "none_reported", "withheld_and_flags")


@pytest.mark.parametrize("kind", KINDS)
def test_round_trip_through_fatigue_json(kind, tmp_path):
    case, h, sols = _solutions(kind)
    rep = assess(case, h, sols, progress=False)
    d = rep.to_json()
    assert rep.data == d
    assert FatigueReport.from_json(d).to_json() == d
    rep.write(tmp_path / "a")
    text = (tmp_path / "a" / "fatigue.json").read_text()
    back = FatigueReport.from_json(json.loads(text))
    assert back.to_json() == json.loads(text)
    back.write(tmp_path / "b")  # read back: no plot inputs, so fatigue.json alone, byte for byte
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == ["fatigue.json"]
    assert (tmp_path / "b" / "fatigue.json").read_text() == text


@pytest.mark.parametrize("kind", KINDS)
def test_dict_and_typed_solutions_give_the_same_report(kind):
    case, h, sols = _solutions(kind)
    from_dicts = assess(case, h, sols, progress=False).to_json()
    typed = {T: FEResults.from_json(r) for T, r in sols.items()}
    assert assess(case, h, typed, progress=False).to_json() == from_dicts


def test_typed_parts_and_flags():
    case, h, sols = _solutions("withheld_and_flags")
    rep = assess(case, h, sols, progress=False)
    assert isinstance(rep.governing, Governing) and all(isinstance(w, WireFatigue) for w in rep.wires)
    assert [w.name for w in rep.wires] == [f"wire_{int(i > 0)}_{i}" for i in range(7)]  # sheave dropped
    w2 = rep.wires[2]
    assert not w2.life.reported and w2.to_json()["life_status"] == w2.life.life_status
    assert rep.summary.wires_not_reported == rep.governing.wires_not_reported == 1
    # a plain-sentence FE flag keeps its text; a record is written where: reason
    top = max(sols)
    assert f"FE at {top} N: a sentence" in rep.flags and f"FE at {top} N: wire_1_2: above yield" in rep.flags


def test_not_a_results_json_is_refused_with_the_level():
    case, h, sols = _solutions("plain")
    bad = min(sols)
    sols[bad]["wires"][0]["max_stress"] = 1.0  # no such key in results.json
    with pytest.raises(ValueError, match=f"FE results at {bad} N are not a results.json"):
        assess(case, h, sols, progress=False)
