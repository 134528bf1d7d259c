"""The FRF estimator's own systematic errors on realistic shaker tests: Monte Carlo (``make validate``).

150 shaker tests per cell (``tests/systematic_cases.py``: continuous random excitation, Hann frames stated in the
files, force noise 30 dB below the force; grounded and pair, lab and noisy response noise, with and without
coherence): every k and d covered by its 95 % headline interval at a rate a true 95 % gives over 150 runs
(two-sided binomial, family-wise over the cell's parameters) and within 90–98 %; the trend warning on these
constant springs and the FRF-level check's warning each on at most 5 % and 2 % of the runs (one-sided binomial
at the same level); the estimated force-noise ratio within a factor 2 of the truth on at least 95 % of the
columns. The cells without coherence at −30 dB are expected to fail for the stiff connections (the H1 bias is
not estimated without coherence, repeats or a declared ratio: docs/noise.md) and are asserted with the
force-noise ratio declared, as a user who knows it would give it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import binom

from tests.shaker_cases import LAB, NOISY, grounded, joined
from tests.systematic_cases import REALISTIC, monte_carlo
from tests.validation.montecarlo import calibration_failures

RUNS = 150
ALPHA = 0.002


def _most(n: int, p: float) -> int:
    """The most runs out of ``n`` a true rate ``p`` exceeds with probability at most ``ALPHA``."""
    return int(binom.isf(ALPHA, n, p))


@pytest.mark.slow
@pytest.mark.parametrize("coherence", [True, False])
@pytest.mark.parametrize("level", [LAB, NOISY])
@pytest.mark.parametrize("make", [grounded, joined])
def test_realistic_shaker_coverage(make, level: float, coherence: bool) -> None:
    case = make()
    test = replace(REALISTIC, response_noise=level, coherence=coherence)
    kw = {} if coherence else {"force_noise": REALISTIC.force_noise**2}  # without coherence: declared
    r = monte_carlo(case, test, RUNS, seed=31, **kw)
    labels, cov, counts = [], [], []
    for (conn, p), t in r.headline.items():
        assert t.undetermined == 0
        labels.append(f"{case.name} {level} {coherence} {conn} {p}")
        cov.append(t.coverage)
        counts.append(t.n)
        assert 0.90 <= t.coverage <= 0.98, (labels[-1], t.coverage)
    failures = calibration_failures(cov, counts, labels)
    assert not failures, "; ".join(failures)
    assert r.trend <= _most(RUNS, 0.05), r.trend
    assert r.frf_alarm <= _most(RUNS, 0.02), r.frf_alarm
    if coherence:
        x = np.array(r.eps_ratios)
        assert np.mean((x >= 0.5) & (x <= 2.0)) >= 0.95, np.quantile(x, [0.05, 0.5, 0.95])


@pytest.mark.slow
def test_frf_check_loud_on_a_missing_connection() -> None:
    case = grounded()
    r = monte_carlo(case, replace(REALISTIC, response_noise=LAB), 40, seed=32, connections=case.connections[:2])
    assert r.frf_alarm == 40
