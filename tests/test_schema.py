"""The case validator: every bad input is one line naming key, value and allowed range."""

import math

import pytest

from ropefem.schema import CaseError, Int, Num, NumList, Section, Str, Table, validate

SPEC = Section(
    {
        "d_m": Num("m", gt=0.0, le=1.0),
        "n": Int(default=3, ge=1),
        "kind": Str(default="a", choices=("a", "b")),
        "xs": NumList(Num("s", ge=0.0), default=None, increasing=True),
        "sub": Section({"e_Pa": Num("Pa", default=2e11, gt=0.0)}, default={}),
        "layers": Table(Section({"k": Num("", ge=0.0)}), default=None),
    }
)


def test_defaults_filled():
    out = validate(SPEC, {"d_m": 0.5})
    assert out == {"d_m": 0.5, "n": 3, "kind": "a", "xs": None, "sub": {"e_Pa": 2e11}, "layers": None}


@pytest.mark.parametrize(
    "data, path, problem",
    [
        ({}, "d_m", "missing key"),
        ({"d_m": -1.0}, "d_m", "out of range"),
        ({"d_m": math.nan}, "d_m", "non-finite"),
        ({"d_m": math.inf}, "d_m", "non-finite"),
        ({"d_m": "5 mm"}, "d_m", "expected a number"),
        ({"d_m": True}, "d_m", "expected a number"),
        ({"d_m": 0.5, "n": 2.5}, "n", "expected an integer"),
        ({"d_m": 0.5, "kind": "c"}, "kind", "unknown choice"),
        ({"d_m": 0.5, "bogus": 1}, "bogus", "unknown key"),
        ({"d_m": 0.5, "sub": {"e_Pa": 0}}, "sub.e_Pa", "out of range"),
        ({"d_m": 0.5, "xs": [0.0, 2.0, 1.0]}, "xs", "not increasing"),
        ({"d_m": 0.5, "layers": [{"k": 1.0}, {"k": -2.0}]}, "layers[1].k", "out of range"),
    ],
)
def test_errors_name_the_key(data, path, problem):
    with pytest.raises(CaseError) as err:
        validate(SPEC, data)
    msg = str(err.value)
    assert err.value.path == path
    assert msg.startswith(path + ":") and problem in msg and "allowed:" in msg
    assert "\n" not in msg
