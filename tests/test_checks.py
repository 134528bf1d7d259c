"""CI gates: expectation parsing and evaluation against a report."""

from __future__ import annotations

import math

import pytest

from frfid.checks import evaluate, parse_expectation, parse_max_rel_ci, parse_range
from frfid.errors import InputError


def test_parse() -> None:
    e = parse_expectation("11Z+.k=9.5e5:1.05e6")
    assert (e.connection, e.parameter, e.low, e.high) == ("11Z+", "stiffness", 9.5e5, 1.05e6)
    e = parse_expectation("21Z+:101Z+.d=:100")
    assert (e.connection, e.parameter, e.low, e.high) == ("21Z+:101Z+", "damping", -math.inf, 100.0)
    assert parse_range("-5:") == (-5.0, math.inf)
    for bad in ("k", "k=5", "q=1:2", "k=2:1", "k=a:b", "k=:"):
        with pytest.raises(ValueError):
            parse_expectation(bad)
    assert parse_max_rel_ci("0.05").parameter == "*"
    lim = parse_max_rel_ci("1Z+.k=0.1")
    assert (lim.connection, lim.parameter, lim.high) == ("1Z+", "stiffness", 0.1)
    with pytest.raises(ValueError):
        parse_max_rel_ci("-1")


def _report() -> dict:
    def est(v: float, half: float) -> dict:
        return {"value": v, "ci": [v - half, v + half], "std_error": half / 2}
    return {"settings": {"model": "kd"},
            "connections": [{"name": "1Z+", "stiffness": est(1000.0, 10.0), "damping": est(2.0, 1.0)},
                            {"name": "2Z+", "stiffness": est(500.0, 100.0), "damping": est(1.0, 0.1)}]}


def test_evaluate() -> None:
    r = _report()
    ok = evaluate(r, [parse_expectation("1Z+.k=990:1010")])
    assert ok["passed"] and len(ok["items"]) == 1
    bad = evaluate(r, [parse_expectation("k=900:1100")])
    assert not bad["passed"]
    assert [i["passed"] for i in bad["items"]] == [True, False]
    assert "outside" in bad["items"][1]["message"]
    with pytest.raises(InputError, match="no connection named '9Z"):  # a bad invocation (exit 2), not a failure
        evaluate(r, [parse_expectation("9Z+.k=0:1")])
    with pytest.raises(InputError, match="no connection named"):
        evaluate(r, [], [parse_max_rel_ci("9Z+.k=0.1")])
    assert evaluate(r, [parse_expectation("1z+.k=990:1010")])["passed"]  # the DOF name as the reader spells it
    rel = evaluate(r, [], [parse_max_rel_ci("k=0.05")])
    assert [i["passed"] for i in rel["items"]] == [True, False]  # 10/1000 ok, 100/500 too wide
    rel_all = evaluate(r, [], [parse_max_rel_ci("0.2")])
    assert len(rel_all["items"]) == 4 and not rel_all["passed"]  # damping of 1Z+: 1/2 = 0.5
    with pytest.raises(InputError, match="no mass"):
        evaluate(r, [parse_expectation("m=0:1")])


def test_not_determined_and_unreliable_fail() -> None:
    r = _report()
    r["connections"][0]["stiffness"] = {"value": 1000.0, "ci": [None, None], "std_error": None}
    got = evaluate(r, [parse_expectation("1Z+.k=1:1e13")], [parse_max_rel_ci("1Z+.k=10")])
    assert not got["passed"]
    assert [i["verdict"] for i in got["items"]] == ["not determined", "not determined"]
    r = _report()
    r["connections"][1]["interval_reliable"] = False
    r["connections"][1]["reasons"] = ["systematic misfit: adjacent lines' residuals are correlated (ρ = 0.98)"]
    got = evaluate(r, [parse_expectation("2Z+.k=0:1e9")], [parse_max_rel_ci("2Z+.k=10")])
    assert [i["verdict"] for i in got["items"]] == ["unreliable", "unreliable"] and not got["passed"]
    assert all("ρ = 0.98" in i["message"] for i in got["items"])
    got = evaluate(r, [parse_expectation("2Z+.k=0:1")])
    assert got["items"][0]["verdict"] == "unreliable"  # outside, but an untrustworthy interval shows nothing
    r["connections"][1]["stiffness"]["total"] = {"ci": [0.0, 1000.0]}
    got = evaluate(_report(), [], [parse_max_rel_ci("2Z+.k=0.5")])
    assert got["passed"]  # 100/500 statistical
    r2 = _report()
    r2["connections"][1]["stiffness"]["total"] = {"ci": [0.0, 1000.0]}
    got = evaluate(r2, [], [parse_max_rel_ci("2Z+.k=0.5")])
    assert not got["passed"] and got["items"][0]["interval"] == "total"  # the total interval is judged
