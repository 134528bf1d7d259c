"""CI gates: expectation parsing and evaluation against a report."""

from __future__ import annotations

import math

import pytest

from frfid.checks import evaluate, parse_expectation, parse_max_rel_ci, parse_range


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
    missing = evaluate(r, [parse_expectation("9Z+.k=0:1")])
    assert not missing["passed"] and "no connection named" in missing["items"][0]["message"]
    rel = evaluate(r, [], [parse_max_rel_ci("k=0.05")])
    assert [i["passed"] for i in rel["items"]] == [True, False]  # 10/1000 ok, 100/500 too wide
    rel_all = evaluate(r, [], [parse_max_rel_ci("0.2")])
    assert len(rel_all["items"]) == 4 and not rel_all["passed"]  # damping of 1Z+: 1/2 = 0.5
    mass = evaluate(r, [parse_expectation("m=0:1")])
    assert not mass["passed"] and "no mass" in mass["items"][0]["message"]
