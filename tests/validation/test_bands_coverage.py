"""Per-band and fractional-model intervals against frequency-dependent mounts: Monte Carlo (``make validate``).

200 datasets per configuration (2 % and 5 % noise; relative noise without coherence, and noise with a floor and
its coherence): each band's intervals of Re k and Im k must cover the true band value (the fit's weighted average
of the true k over the band's used lines, ``BandSet.true_values``) at a rate inside the binomial range a true
95 % leaves with probability 0.2 % (0.895–0.99 for 200), and on average over the bands within 93–97 %; the
fractional model's intervals must cover k0, k∞, τ and α in the same range; the frequency-trend warning must fire
on the Zener mount and stay quiet (≤ 5 %) on a constant Kelvin–Voigt spring.
"""

from __future__ import annotations

import numpy as np
import pytest

from frfid.simulate import kelvin_voigt
from tests.bands_cases import (
    KV,
    ZENER,
    band_coverage,
    fractional_coverage,
    grounded_mount,
    pair_mount,
    trend_rate,
    zener,
)
from tests.validation.montecarlo import coverage_bounds

RUNS = 200
CONFIGS = [(0.02, False), (0.05, False), (0.02, True), (0.05, True)]


@pytest.mark.slow
@pytest.mark.parametrize(("level", "coherence"), CONFIGS)
@pytest.mark.parametrize("mount", ["grounded", "pair"])
def test_band_coverage(level: float, coherence: bool, mount: str) -> None:
    case = grounded_mount(zener(), "zener") if mount == "grounded" else pair_mount(zener(), "zener pair")
    r = band_coverage(case, RUNS, level, coherence, seed=100)
    live = r["count"] >= 0.9 * RUNS
    assert live.sum() >= 10
    assert r["trend"] == 1.0
    for key in ("k", "imag"):
        for c, n, cov in zip(r["centre"][live], r["count"][live], r[key][live], strict=True):
            lo, hi = coverage_bounds(int(n))
            assert lo <= cov <= hi, f"{mount} {level} {coherence} band {c:g} Hz {key}: coverage {cov:.3f}"
        assert 0.93 <= float(np.mean(r[key][live])) <= 0.97


@pytest.mark.slow
@pytest.mark.parametrize(("level", "coherence"), CONFIGS)
@pytest.mark.parametrize("mount", ["grounded", "pair"])
def test_fractional_coverage(level: float, coherence: bool, mount: str) -> None:
    case = grounded_mount(zener(), "zener") if mount == "grounded" else pair_mount(zener(), "zener pair")
    cov = fractional_coverage(case, ZENER, RUNS, level, coherence, seed=200)
    lo, hi = coverage_bounds(RUNS)
    for key in ZENER:
        assert lo <= cov[key] <= hi, f"{level} {coherence} {key}: coverage {cov[key]:.3f}"
    assert cov["misfit"] <= 0.05


@pytest.mark.slow
@pytest.mark.parametrize(("level", "coherence"), CONFIGS)
def test_trend_false_alarms(level: float, coherence: bool) -> None:
    assert trend_rate(grounded_mount(kelvin_voigt(*KV), "kv"), RUNS, level, coherence, seed=300) <= 0.05
