"""Per-band and fractional-model intervals against frequency-dependent mounts: Monte Carlo (``make validate``).

200 datasets per configuration (2 % and 5 % noise; relative noise without coherence, and noise with a floor and
its coherence): each band's intervals of Re k and Im k must cover the true band value (the fit's weighted average
of the true k over the band's used lines, ``BandSet.true_values``) at rates a true 95 % would give — every band
inside its binomial range at a family-wise 0.2 % over the cell's band values, the bands' coverages scattered about
95 % no more than binomial noise allows (χ² at 0.2 %; both in ``calibration_failures``) — and on average over the
bands within 93–97 %; the fractional model's intervals must cover k0, k∞, τ and α by the same tests; the
frequency-trend warning must fire on the Zener mount and stay quiet (≤ 5 %) on a constant Kelvin–Voigt spring.
With coherence the simulated noise is force-channel noise, which H1 carries as a bias (5 % at 5 %): those cells
declare its ratio (``force_noise``), as a user who knows the sensor would; undeclared, the runs are flagged
(``tests/test_band_intervals.py``).
"""

from __future__ import annotations

import numpy as np
import pytest

from frfid.engine import identify
from frfid.engine.bands import parse_bands
from frfid.simulate import kelvin_voigt
from tests.bands_cases import (
    KV,
    ZENER,
    band_coverage,
    fractional_coverage,
    grounded_mount,
    model_force_noise,
    pair_mount,
    trend_rate,
    zener,
)
from tests.validation.montecarlo import calibration_failures

RUNS = 200
CONFIGS = [(0.02, False), (0.05, False), (0.02, True), (0.05, True)]


@pytest.mark.slow
@pytest.mark.parametrize(("level", "coherence"), CONFIGS)
@pytest.mark.parametrize("mount", ["grounded", "pair"])
def test_band_coverage(level: float, coherence: bool, mount: str) -> None:
    case = grounded_mount(zener(), "zener") if mount == "grounded" else pair_mount(zener(), "zener pair")
    r = band_coverage(case, RUNS, level, coherence, seed=100,
                      force_noise=model_force_noise(level) if coherence else None)
    live = r["count"] >= 0.9 * RUNS
    assert live.sum() >= 10
    assert r["trend"] == 1.0
    labels = [f"{mount} {level} {coherence} band {c:g} Hz {key}" for key in ("k", "imag") for c in r["centre"][live]]
    cov = np.concatenate([r["k"][live], r["imag"][live]])
    failures = calibration_failures(cov, np.tile(r["count"][live], 2), labels)
    assert not failures, "; ".join(failures)
    for key in ("k", "imag"):
        assert 0.93 <= float(np.mean(r[key][live])) <= 0.97


@pytest.mark.slow
@pytest.mark.parametrize(("level", "coherence"), CONFIGS)
@pytest.mark.parametrize("mount", ["grounded", "pair"])
def test_fractional_coverage(level: float, coherence: bool, mount: str) -> None:
    case = grounded_mount(zener(), "zener") if mount == "grounded" else pair_mount(zener(), "zener pair")
    cov = fractional_coverage(case, ZENER, RUNS, level, coherence, seed=200,
                              force_noise=model_force_noise(level) if coherence else None)
    failures = calibration_failures([cov[key] for key in ZENER], [RUNS] * len(ZENER),
                                    [f"{mount} {level} {coherence} {key}" for key in ZENER])
    assert not failures, "; ".join(failures)
    assert cov["misfit"] <= 0.05


@pytest.mark.slow
@pytest.mark.parametrize(("level", "coherence"), [(0.02, False), (0.05, True)])
@pytest.mark.parametrize("bands", ["octave", "10,100,1000"])
def test_wide_band_coverage(level: float, coherence: bool, bands: str) -> None:
    """Octave and decade bands, across which the Zener stiffness changes by up to ~40 %: coverage in the binomial
    range, and the predicted standard errors match the estimates' scatter (0.85–1.15; the change of k inside a band
    is not noise)."""
    case = grounded_mount(zener(), "zener")
    spec = parse_bands(bands)
    rng = np.random.default_rng(400)
    err, se, hit = [], [], []
    for _ in range(RUNS):
        conn, free = case.draw(rng, level, coherence)
        bs = identify(conn, free, [case.connection], bands=spec,
                      force_noise=model_force_noise(level) if coherence else None).bands
        truth = bs.true_values([case.law])[:, 0]
        e, s, h = [], [], []
        for b, t in zip(bs.estimates[case.connection.name], truth, strict=True):
            for key, value in (("stiffness", t.real), ("imag", t.imag)):
                # a weakly determined band's interval must be honest too (most of 10–100 Hz is left out)
                p = b.parameters.get(key) if b.status in ("ok", "misfit", "weakly_determined") else None
                e.append(p.value - value if p else np.nan)
                s.append(p.std_error if p else np.nan)
                h.append(p.contains(value) if p else np.nan)
        err.append(e), se.append(s), hit.append(h)
    err, se, hit = np.array(err), np.array(se), np.array(hit)
    live = np.mean(np.isfinite(err), axis=0) >= 0.9
    assert live.sum() >= 4
    cols = np.nonzero(live)[0]
    n_ok = [int(np.isfinite(err[:, j]).sum()) for j in cols]
    cov = [float(np.nanmean(hit[np.isfinite(err[:, j]), j])) for j in cols]
    failures = calibration_failures(cov, n_ok, [f"{bands} value {j}" for j in cols])
    assert not failures, "; ".join(failures)
    for j in cols:
        ok = np.isfinite(err[:, j])
        ratio = float(np.std(err[ok, j]) / np.sqrt(np.mean(se[ok, j] ** 2)))
        assert 0.85 <= ratio <= 1.15, (bands, j, ratio)


@pytest.mark.slow
@pytest.mark.parametrize(("level", "coherence"), CONFIGS)
def test_trend_false_alarms(level: float, coherence: bool) -> None:
    assert trend_rate(grounded_mount(kelvin_voigt(*KV), "kv"), RUNS, level, coherence, seed=300) <= 0.05
