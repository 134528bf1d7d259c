"""Centre line, sigma, control limits and capability of one parameter across runs (pure Python: a batch has
tens to thousands of runs, not millions).

Notes
-----
Individuals chart (I chart), the usual chart for one measurement per part:

- **Centre line**: the mean of the baseline runs' estimates.
- **Within sigma** (short-term, run to run): the mean moving range over consecutive available runs divided by
  d2 = 2/√π ≈ 1.128 (the mean range of two normal values in σ units): σ_within = MR̄ / 1.128. Consecutive means
  consecutive in the chart's order with gaps skipped. Unlike the standard deviation it is not inflated by a step
  or a drift, which is why control limits use it.
- **Overall sigma** (long-term): the sample standard deviation (n − 1) of the runs.
- **Control limits**: centre ± 3 σ_within (and the 1σ and 2σ zones the rules read).
- **Capability** against a specification [LSL, USL]: Cp = (USL − LSL) / 6σ_within,
  Cpk = min(USL − μ, μ − LSL) / 3σ_within (the potential capability, with the short-term scatter), and Pp, Ppk
  the same with σ_overall (the performance actually delivered). μ and both sigmas are those of every run of the
  chart, not the baseline: capability describes the batch produced. A one-sided specification has no Cp / Pp,
  and Cpk / Ppk of its one side.
"""

from __future__ import annotations

import itertools
import math
import statistics
from collections.abc import Sequence

D2 = 2.0 / math.sqrt(math.pi)
"""d2 for subgroups of two: E|x1 − x2| / σ = 2/√π ≈ 1.128 for normal x."""


def mean(values: Sequence[float]) -> float | None:
    return math.fsum(values) / len(values) if values else None


def moving_ranges(values: Sequence[float]) -> list[float]:
    """``|x[i] − x[i−1]|`` over consecutive values (same unit as the values)."""
    return [abs(b - a) for a, b in itertools.pairwise(values)]


def sigma_within(values: Sequence[float]) -> float | None:
    """MR̄ / d2 (same unit as the values); None for fewer than two values."""
    mr = moving_ranges(values)
    return math.fsum(mr) / len(mr) / D2 if mr else None


def sigma_overall(values: Sequence[float]) -> float | None:
    """Sample standard deviation (n − 1); None for fewer than two values."""
    return statistics.stdev(values) if len(values) >= 2 else None


def index(lo: float | None, hi: float | None, mu: float | None, sigma: float | None) -> tuple[float | None,
                                                                                              float | None]:
    """``(Cp, Cpk)`` of a process of mean ``mu`` and sigma ``sigma`` against ``[lo, hi]`` (either may be None:
    one-sided, then Cp is None); None where it is not defined (no sigma, or a zero sigma)."""
    if mu is None or sigma is None or not sigma > 0 or (lo is None and hi is None):
        return None, None
    cp = (hi - lo) / (6 * sigma) if lo is not None and hi is not None else None
    sides = [x for x in ((hi - mu) / (3 * sigma) if hi is not None else None,
                         (mu - lo) / (3 * sigma) if lo is not None else None) if x is not None]
    return cp, min(sides)


def capability(values: Sequence[float], lo: float | None, hi: float | None) -> dict[str, float | None]:
    """``cp``, ``cpk`` (within sigma), ``pp``, ``ppk`` (overall sigma) of ``values`` against ``[lo, hi]``
    (dimensionless), with the ``mean``, ``sigma_within`` and ``sigma_overall`` they used (value units)."""
    mu = mean(values)
    sw, so = sigma_within(values), sigma_overall(values)
    cp, cpk = index(lo, hi, mu, sw)
    pp, ppk = index(lo, hi, mu, so)
    return {"mean": mu, "sigma_within": sw, "sigma_overall": so, "cp": cp, "cpk": cpk, "pp": pp, "ppk": ppk}


def standardised(values: Sequence[float], centre: float, sigma: float) -> list[float]:
    """``(x − centre) / sigma``; with a zero sigma, ±inf off the centre and 0 on it."""
    if sigma > 0:
        return [(x - centre) / sigma for x in values]
    return [math.copysign(math.inf, x - centre) if x != centre else 0.0 for x in values]


def change_point(values: Sequence[float]) -> tuple[int, float, float] | None:
    """The single step that best explains ``values`` as two levels: ``(m, mean before, mean after)`` with the
    step between ``values[m − 1]`` and ``values[m]`` (least squares: the split maximising
    m (n − m) (x̄₁ − x̄₂)² / n, the sum of squares it explains); None for fewer than 4 values.

    Notes
    -----
    An estimate of *where*, not a test of *whether*: the trend reports it only for a parameter some rule
    flagged, to say where the level most likely moved (for a retrospective chart whose limits include the
    step, the rules fire on both sides of it). Prefix sums: O(n).
    """
    n = len(values)
    if n < 4:
        return None
    total = math.fsum(values)
    best, best_m, acc = -1.0, 0, 0.0
    for m in range(1, n):
        acc += values[m - 1]
        a, b = acc / m, (total - acc) / (n - m)
        score = m * (n - m) * (a - b) ** 2 / n
        if score > best:
            best, best_m = score, m
    before = math.fsum(values[:best_m]) / best_m
    after = math.fsum(values[best_m:]) / (n - best_m)
    return best_m, before, after
