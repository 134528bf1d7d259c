"""Per-band intervals through the shaker simulator (issue 22): each band's variance from its own residual level
(the lag-0 sum, made unbiased for the within-band fit) times the lag inflation of the errors' correlation, and the
expectation that makes the lag-0 sum unbiased (:func:`frfid.engine.hac.projection_bias`) against a Monte Carlo truth.
"""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np

from frfid.engine import identify
from frfid.engine.fit import LineStats, fit_part
from frfid.engine.hac import _leverage, _scores, lag_inflation, projection_bias
from tests.bands_cases import grounded_mount, model_force_noise, shaker_mount, zener
from tests.coverage_checks import coverage_failures
from tests.shaker_cases import LAB
from tests.systematic_cases import REALISTIC


def _blocks_problem(rng: np.random.Generator) -> tuple[LineStats, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One connection, three bands of 8, 20 and 60 lines with weights spread over two decades and off the inverse
    variances by a factor ~2; the bands' one-hot basis and a quadratic per band (the residual fit)."""
    sizes = (8, 20, 60)
    n = sum(sizes)
    blocks = np.repeat(np.arange(3), sizes)
    omega = 2 * np.pi * np.linspace(50.0, 500.0, n)
    w = np.exp(rng.normal(0.0, 1.2, n))
    w[[3, 30]] *= 40.0  # a line that carries much of its band
    var = np.exp(rng.normal(0.0, 0.7, n)) / w  # weights not the inverse variances (frfid's are smoothed)
    B = np.ones((1, 1))
    ls = LineStats.build(omega, np.zeros((n, 1), complex), w[:, None], var[:, None], np.zeros((n, 0), complex), B,
                         np.zeros((0, 2), dtype=np.intp), ((0,),))
    basis = (blocks[:, None] == np.arange(3)[None, :]).astype(float)
    x = np.concatenate([np.linspace(-1.0, 1.0, m) for m in sizes])
    resid_basis = np.column_stack([basis[:, b] * x**d for b in range(3) for d in range(3)])
    return ls, B, blocks, basis, resid_basis


def test_projection_bias_is_the_expectation_of_the_lag0_score_sum() -> None:
    """κ (the expectation of a band's lag-0 score sum over its truth, under the noise model) against 4,000
    simulated noise draws: the Monte Carlo mean of Σ g² / truth equals κ within 4 Monte Carlo standard errors in
    every band, and in some band κ differs from 1 by more than that (HC2's per-line leverage makes the sum
    unbiased only where the weights are the inverse variances and no leverage reaches the cap: the test can
    tell κ from 1)."""
    rng = np.random.default_rng(11)
    ls, B, blocks, basis, resid_basis = _blocks_problem(rng)
    n = blocks.size
    h = np.ones(n)
    used = h > 0
    fr = fit_part(ls, h, resid_basis, "re")
    lev = _leverage(ls, h, resid_basis, fr.Ninv)
    kappa = projection_bias(ls, h, basis, resid_basis, fr.Ninv, lev, used, blocks)
    truth = np.array([np.sum(ls.w[blocks == b, 0] ** 2 * ls.var[blocks == b, 0] / 2.0) for b in range(3)])
    draws = 4000
    ratios = np.zeros((draws, 3))
    sd = np.sqrt(ls.var[:, 0] / 2.0)
    for k in range(draws):
        z = (sd * rng.standard_normal(n))[:, None] + 0j
        alt = replace(ls, z=z, y=(ls.w * z).real @ B + 0j)
        theta = fit_part(alt, h, resid_basis, "re", with_m=False).theta
        r = z - (resid_basis @ theta) @ B.T
        g = _scores(alt, B, h, basis, r.real, lev)
        ratios[k] = np.sum(g**2, axis=0) / truth
    mean, se = ratios.mean(axis=0), ratios.std(axis=0) / np.sqrt(draws)
    assert np.all(np.abs(mean - kappa) < 4 * se), (mean, kappa, se)
    assert np.any(np.abs(kappa - 1.0) > 4 * se), (kappa, se)


def test_lag_inflation_is_the_variance_of_a_correlated_sum() -> None:
    """``1 + 2 Σ_k ρ_k Σ a_t a_{t+k} / Σ a²`` against the exact variance of a weighted sum of MA(1) errors (lag-1
    correlation 0.4), with a gap in the grid (no lag pair across it)."""
    idx = np.r_[np.arange(30), np.arange(32, 60)]
    a = np.exp(np.random.default_rng(3).normal(0.0, 0.5, idx.size))[:, None]
    rho = np.array([0.4])
    R = np.eye(idx.size) + 0.4 * (np.abs(idx[:, None] - idx[None, :]) == 1)
    exact = float(a[:, 0] @ R @ a[:, 0] / np.sum(a**2))
    np.testing.assert_allclose(lag_inflation(a, idx, rho), [exact], rtol=1e-12)


def test_ok_bands_cover_their_truth_through_the_shaker() -> None:
    """The Zener mount grounded, shaker tests with coherence (Hann frames stated, the smoothing undone), 24 runs:
    the band values of Re k whose status is ``ok``, pooled, cover the true band values as a 95 % interval may
    (two-sided binomial, family-wise 0.002), no error exceeds 4.5 standard errors and the errors over their
    standard errors spread by less than 1.3. Before (the band's own residual sum over two lags), these 12 runs:
    88.5 % of 104, largest error 4.84 standard errors, spread 1.41 (60 runs: 86.5 % of 534, errors up to 32);
    after: 96.7 % of 123, at most 3.11, spread 0.88."""
    case = shaker_mount(zener(), "m", test=replace(REALISTIC, response_noise=LAB))
    rng = np.random.default_rng(4)
    hit, z = [], []
    for _ in range(12):
        conn, free = case.draw(rng, LAB, True)
        bs = identify(conn, free, [case.connection], bands=("third-octave", ())).bands
        truth = bs.true_values([case.law])[:, 0]
        for b, be in enumerate(bs.estimates[case.connection.name]):
            if be.status == "ok":
                k = be.parameters["stiffness"]
                hit.append(k.contains(truth[b].real))
                z.append((k.value - truth[b].real) / k.std_error)
    assert len(hit) > 80
    assert not coverage_failures({"ok bands, Re k": (float(np.mean(hit)), len(hit))}), (np.mean(hit), len(hit))
    assert float(np.max(np.abs(z))) < 4.5, np.max(np.abs(z))
    assert float(np.std(z)) < 1.3, np.std(z)


def test_an_h1_bias_nothing_resolves_is_flagged_on_band_values_with_the_bound_the_coherence_gives() -> None:
    """Model-matched noise with coherence at 5 % (force-noise ratio 20 × 0.05² = 5 %): no line's coherence is high
    enough to resolve the ratio, nothing is corrected, and the band values — tight where the whole-band ones are
    not (a constant misfits the Zener mount) — are 5 % high. Each run must say so, with a bound within a factor
    2 of the truth; declared, the warning goes."""
    case = grounded_mount(zener(), "zener")
    rng = np.random.default_rng(100)
    for _ in range(3):
        conn, free = case.draw(rng, 0.05, True)
        res = identify(conn, free, [case.connection], bands=("third-octave", ()))
        text = [w for w in res.warnings if "H1 estimator" in w]
        assert len(text) == 1 and "zener" not in text[0] and "3Z+ in" in text[0]
        bound = float(re.search(r"up to ([0-9.]+) %", text[0]).group(1)) / 100
        assert model_force_noise(0.05) / 2 <= bound <= 2 * model_force_noise(0.05)
        declared = identify(conn, free, [case.connection], bands=("third-octave", ()),
                            force_noise=model_force_noise(0.05))
        assert not any("H1 estimator" in w for w in declared.warnings)
    fractional = identify(conn, free, [case.connection], model="fractional")  # its k0 and k∞ are scaled too
    text = [w for w in fractional.warnings if "H1 estimator" in w]
    assert len(text) == 1 and re.search(r"3Z\+ k(0|_inf)", text[0])
