"""Two-sided binomial acceptance for Monte Carlo coverage tests: intervals too narrow *and* too wide must fail.

A coverage test counts, over ``n`` datasets, how often a parameter's 95 % interval holds the truth. A true 95 %
leaves the count in a binomial range; the range is computed here for every cell of a test together
(:func:`tests.validation.montecarlo.calibration_failures`: Bonferroni over the cells plus a χ² test of their
scatter), at a family-wise false-alarm rate :data:`ALPHA` per test. The tests are seeded, so a run of the suite
either passes or not; :data:`ALPHA` is the chance that a change which leaves the intervals honest but moves the
random numbers (a refactor that reorders an operation) trips a test: with ~20 coverage tests, ~4 % of such changes
trip one.

With few datasets the upper end of that range is 100 % (30 datasets: 0.95³⁰ = 21 % of honest runs cover every
time), so an interval far too wide still passes. The same intervals shrunk to half their width about their
centre cover with probability ``2 Φ(½ z) − 1 ≈ 67.3 %`` when they are honest, and ~95 % when they are twice too
wide: :func:`interval_failures` tests both levels, each two-sided, so a test with 30 datasets still catches
intervals too wide.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from tests.validation.montecarlo import calibration_failures

ALPHA = 0.002
"""Family-wise false-alarm rate of one coverage test (all its cells and both levels together)."""
HALF = 0.5
"""The shrunken interval: this fraction of the half-width."""


def half_level(p: float = 0.95, dof: float = math.inf) -> float:
    """Coverage of an honest ``p`` interval (Student t on ``dof``) shrunk to :data:`HALF` of its width."""
    from scipy.stats import norm, t

    if math.isinf(dof):
        return float(2 * norm.cdf(HALF * norm.ppf(0.5 + p / 2)) - 1)
    return float(2 * t.cdf(HALF * t.ppf(0.5 + p / 2, dof), dof) - 1)


def coverage_failures(cells: Mapping[str, tuple[float, int]], p: float = 0.95, alpha: float = ALPHA) -> list[str]:
    """Cells ``{label: (coverage, datasets)}`` against a true coverage ``p``, two-sided, family-wise ``alpha``."""
    labels = list(cells)
    return calibration_failures([cells[k][0] for k in labels], [cells[k][1] for k in labels], labels, p, alpha)


def interval_failures(full: Mapping[str, tuple[float, int]], half: Mapping[str, tuple[float, int]],
                      p: float = 0.95, alpha: float = ALPHA, dof: float = math.inf) -> list[str]:
    """Both levels: the intervals' coverage against ``p`` and the half-width intervals' against
    :func:`half_level` (``alpha`` shared between the two)."""
    out = coverage_failures(full, p, alpha / 2)
    out += [f"half-width: {m}" for m in coverage_failures(half, half_level(p, dof), alpha / 2)]
    return out


def hits(covered: Sequence[bool]) -> tuple[float, int]:
    """``(coverage, count)`` of a list of per-dataset coverage flags."""
    n = len(covered)
    return (sum(bool(c) for c in covered) / n if n else math.nan), n
