"""The trend's statistics on sequences with known answers: each out-of-control rule firing and not firing at
its exact boundary, the rules' false-alarm rates against their analytic per-point probabilities (two-sided
binomial bounds), Cp/Cpk/Pp/Ppk against closed forms, the change point."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frfid.trend import rules, stats


def fired(rule: str, z: list[float]) -> list[int]:
    return [i for i, _ in rules.fire(rule, z)]


# ---------------------------------------------------------------------------------------------- boundaries
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_we1_boundary(side: float) -> None:
    assert fired("we1", [0.0, side * 3.0, 0.0]) == []               # on the limit: not beyond
    assert fired("we1", [0.0, side * 3.000001, 0.0]) == [1]
    assert rules.fire("we1", [side * 3.5]) == [(0, int(side))]


def test_we2_boundary() -> None:
    assert fired("we2", [2.1, 0.0, 2.1]) == [2]                     # 2 of 3
    assert fired("we2", [2.1, 0.0, 0.0, 2.1]) == []                 # 2 of 4: not within 3
    assert fired("we2", [2.0, 0.0, 2.1]) == []                      # 2.0 is on the 2σ line, not beyond
    assert fired("we2", [2.1, -2.1, 0.0]) == []                     # opposite sides
    assert fired("we2", [-2.1, 1.0, -2.5]) == [2]
    assert fired("we2", [2.1, 2.1]) == [1]                          # two of the first three, whatever comes next
    assert fired("we2", [2.1, 2.1, 0.0]) == [1]                     # the rule names the point that completes it


def test_we3_boundary() -> None:
    assert fired("we3", [1.1, 1.1, 0.0, 1.1, 1.1]) == [4]           # 4 of 5
    assert fired("we3", [1.1, 1.1, 0.0, 0.0, 1.1]) == []            # 3 of 5
    assert fired("we3", [1.0, 1.1, 1.1, 0.0, 1.1]) == []            # 1.0 is on the line
    assert fired("we3", [1.1, 1.1, 1.1, 0.0, 1.1]) == [4]
    assert fired("we3", [1.1, 1.1, 1.1, 0.0, 0.0, 1.1]) == []       # the first of the four is six points back
    assert fired("we3", [-1.5] * 4) == [3]


def test_we4_boundary() -> None:
    assert fired("we4", [0.1] * 7) == []
    assert fired("we4", [0.1] * 8) == [7]
    assert fired("we4", [0.1] * 9) == [7, 8]
    assert fired("we4", [0.1] * 7 + [0.0] + [0.1]) == []             # a point on the centre line ends the run
    assert fired("we4", [0.1] * 4 + [-0.1] + [0.1] * 7) == []
    assert fired("we4", [-3.0] * 8) == [7]


def test_trend_boundary() -> None:
    assert fired("trend", [0, 1, 2, 3, 4]) == []                     # 5 rising
    assert fired("trend", [0, 1, 2, 3, 4, 5]) == [5]                 # 6 rising
    assert fired("trend", [5, 4, 3, 2, 1, 0]) == [5]                 # 6 falling
    assert fired("trend", [0, 1, 2, 2, 3, 4, 5, 6]) == []            # a tie ends it: 2,3,4,5,6 is 5
    assert fired("trend", [0, 1, 2, 2, 3, 4, 5, 6, 7]) == [8]
    assert fired("trend", [0, 1, 2, 3, 4, 3, 2, 1, 0, -1]) == [9]    # 4 3 2 1 0 -1


def test_parse_rules() -> None:
    assert rules.parse_rules("we1,WE2") == ("we1", "we2")
    assert rules.parse_rules("all") == tuple(rules.RULES)
    assert rules.parse_rules("none") == ()
    with pytest.raises(ValueError, match="we9"):
        rules.parse_rules("we1,we9")


# ---------------------------------------------------------------------------------------------- false alarms
def _phi(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2))


P1, P2 = _phi(-1.0), _phi(-2.0)
ANALYTIC = {
    "we1": (1, 2 * _phi(-3.0)),
    "we2": (3, 2 * P2 * (1 - (1 - P2) ** 2)),
    "we3": (5, 2 * P1 * (4 * P1**3 * (1 - P1) + P1**4)),
    "we4": (8, 2 * 0.5**8),
    "trend": (6, 2 / math.factorial(6)),
}
"""Per-point probability that a rule fires at a point of an in-control chart with known centre and σ (iid
normal): rule, window length, probability. we1 2Φ(−3) = 0.27 %; we2 0.20 %; we3 0.28 %; we4 2/2⁸ = 0.78 %;
trend 2/6! = 0.28 %."""


@pytest.mark.parametrize("rule", list(ANALYTIC))
def test_false_alarm_rate(rule: str) -> None:
    """Each rule at the last point of independent in-control windows fires at its analytic rate (windows are
    independent, so the count is binomial; bounds at a two-sided 1e-6)."""
    from scipy.stats import binom

    m, p = ANALYTIC[rule]
    n = 60_000
    z = np.random.default_rng(2024).standard_normal((n, m)).tolist()
    count = sum(1 for w in z if any(i == m - 1 for i, _ in rules.fire(rule, w)))
    lo, hi = binom.ppf(5e-7, n, p), binom.isf(5e-7, n, p)
    assert lo <= count <= hi, (rule, count, n * p)


# ---------------------------------------------------------------------------------------------- capability
def test_sigma_and_capability_closed_form() -> None:
    x = [10.0, 12.0] * 5                   # MR̄ = 2, σ_within = 2 / (2/√π) = √π; σ_overall = √(10/9)
    assert stats.sigma_within(x) == pytest.approx(math.sqrt(math.pi), rel=1e-12)
    assert stats.sigma_overall(x) == pytest.approx(math.sqrt(10 / 9), rel=1e-12)
    cap = stats.capability(x, 5.0, 20.0)   # mean 11: 6 to LSL, 9 to USL
    assert cap["mean"] == pytest.approx(11.0)
    assert cap["cp"] == pytest.approx(15 / (6 * math.sqrt(math.pi)), rel=1e-12)
    assert cap["cpk"] == pytest.approx(6 / (3 * math.sqrt(math.pi)), rel=1e-12)
    assert cap["pp"] == pytest.approx(15 / (6 * math.sqrt(10 / 9)), rel=1e-12)
    assert cap["ppk"] == pytest.approx(6 / (3 * math.sqrt(10 / 9)), rel=1e-12)
    upper = stats.capability(x, None, 20.0)  # one-sided: no Cp, Cpk of the upper side
    assert upper["cp"] is None and upper["cpk"] == pytest.approx(9 / (3 * math.sqrt(math.pi)), rel=1e-12)
    assert stats.capability([3.0, 3.0, 3.0], 0.0, 5.0)["cpk"] is None   # no scatter: not defined
    assert stats.capability([3.0], 0.0, 5.0)["cp"] is None


def test_within_sigma_is_not_inflated_by_a_step() -> None:
    x = [0.0, 1.0] * 10 + [10.0, 11.0] * 10   # a step of 10; within scatter ~1
    assert stats.sigma_within(x) == pytest.approx((38 + 9) / 39 / stats.D2, rel=1e-12)  # 38 ranges of 1, one of 9
    assert stats.sigma_overall(x) > 5.0


def test_change_point() -> None:
    assert stats.change_point([0.0] * 10 + [5.0] * 10) == (10, 0.0, 5.0)
    rng = np.random.default_rng(5)
    x = (rng.standard_normal(40) + np.r_[np.zeros(25), np.full(15, 3.0)]).tolist()
    m, before, after = stats.change_point(x)
    assert m == 25 and after - before == pytest.approx(3.0, abs=1.0)
    assert stats.change_point([1.0, 2.0, 3.0]) is None
