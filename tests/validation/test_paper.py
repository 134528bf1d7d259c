"""The source paper's results (its Figs 4–7) reproduced with frfid, asserted against the known truth.

Data: the paper's eq. (15) modal series (4000 lines, 1–4000 rad/s, in/lbf), and for the stiff case of Fig. 7
(which the paper gives no series for) frfid's FE model of the same tube. Measured numbers are quoted in the
comments (the runs are seeded: they are what these tests see); docs/validation.md collects them.
"""

from __future__ import annotations

import numpy as np
import pytest

from frfid.engine import identify
from tests.validation import montecarlo as mc
from tests.validation import paper as pp

K = pp.K
W = pp.W


# ---------------------------------------------------------------------- Fig. 4: exact data
def test_fig4_exact_series_k_is_1000_except_isolated_peaks_at_the_antiresonances() -> None:
    r = pp.fig4()
    # the per-line values are the paper's eq. (15) itself
    sc = mc.paper_series()
    direct = (1.0 / sc.H_conn[:, 0, 0] - 1.0 / sc.free_parts[0][1][:, 0, 0]).real
    np.testing.assert_allclose(r.k, direct, rtol=1e-9)
    # measured: 92.1 % of the lines within 2 %, 97.7 % within 5 %; only 77 % within 1 %: the published series is
    # truncated after 11 modes and rounded to 7 digits, and its k(ω) drifts slowly to ≈ 978 at 4000 rad/s (the FE
    # model, exact to round-off, has every line within 1e-6: see the next test)
    assert r.within[0.02] > 0.90
    assert r.within[0.05] > 0.97
    # the lines off by more than 5 % sit at the antiresonances: 91 lines, all within 45 rad/s of a zero of H
    # (371.2, 1199.9, 2497.5 rad/s — the same for both states: the zeros of a point receptance are the
    # resonances with that DOF held, whatever the spring on it)
    np.testing.assert_allclose(r.zeros, [371.19, 1199.91, 2497.47], atol=0.01)
    np.testing.assert_allclose(pp.antiresonances("connected"), r.zeros, atol=0.005)  # to the series' 7 digits
    assert r.off_dist < 45.0
    assert r.n_off < 0.03 * W.size
    dev = np.abs(r.k / K - 1.0)
    for z in r.zeros:  # a cluster at every antiresonance, peaking within a line of it
        near = np.abs(W - z) < 45.0
        assert dev[near].max() > 0.5  # a peak, not a wiggle
        assert abs(W[near][np.argmax(dev[near])] - z) < 1.0
    # and the estimate: measured 999.97 lbf/in (−0.003 %)
    assert abs(r.k_hat / K - 1.0) < 0.0005


def test_fig4_exact_fe_model_is_exact_on_every_line() -> None:
    sc = mc.paper_fe(K)
    res = sc.identify()
    assert np.all(np.abs(pp.per_line_k(res, sc) / K - 1.0) < 1e-6)
    assert abs(pp.k_hat(res, sc) / K - 1.0) < 1e-9


# ---------------------------------------------------------------------- Fig. 5: 1 % error in a resonance
# (free antiresonance, shifted connected antiresonance, measured relative error of the estimate): 1000.06,
# 1002.60, 1001.04 lbf/in, with 613, 1031, 1342 of the 4000 lines rejected as outliers (the engine's working tree
# of this writing; earlier versions gave 999.69, 1001.57, 1000.81)
FIG5 = {1: (371.19, 372.64, +0.0001), 2: (371.19, 373.24, +0.0026), 3: (1199.91, 1209.82, +0.0010)}


@pytest.mark.parametrize("mode", [1, 2, 3])
def test_fig5_resonance_error_gives_double_peaks_and_a_close_estimate(mode: int) -> None:
    """The paper's Fig. 5: a 1 % error in the mode-th non-rigid natural frequency of H_conn.

    The error moves the connected state's antiresonances away from the free state's (they coincide for exact
    data), so k(ω) = 1/H_conn − 1/H_free gets a pole at each: two peaks with a sign-reversed band between them,
    at the antiresonance next to the shifted resonance (Fig. 5(d): 1100–1300 rad/s for the 3rd mode).
    """
    r = pp.fig5(mode)
    a, b, err_measured = FIG5[mode]
    assert r.zero_free == pytest.approx(a, abs=0.01) and r.zero_conn == pytest.approx(b, abs=0.01)
    assert len(r.poles) == 2, r.poles  # two peaks ...
    assert abs(r.poles[0] - a) < 1.0 and abs(r.poles[1] - b) < 1.0  # ... at the two antiresonances
    between = (W > a + 0.5) & (W < b - 0.5)
    assert between.any() and np.all(r.k[between] < 0)  # separated by a sign-reversed band
    # the estimate stays close
    err = r.k_hat / K - 1.0
    assert abs(err) < 0.005
    assert err == pytest.approx(err_measured, abs=0.002)


def test_fig5_exact_series_has_single_peaks_only() -> None:
    k = pp.fig4().k
    assert np.all(k > 0)  # k(ω) never changes sign ...
    assert len(pp.pole_crossings(W, k, big=100 * K)) == 0  # ... so no pole pair


def test_fig5_double_peak_lines_are_kept_out_of_the_fit() -> None:
    sc = mc.paper_series((3, 0.01))
    res = sc.identify()
    between = (W > 1200.5) & (W < 1209.5)
    assert not res.per_line.used[between].any()


# ---------------------------------------------------------------------- Fig. 6: ±10 % magnitude noise
def test_fig6_magnitude_noise_estimate_within_1_5_percent_and_plain_mean_fails() -> None:
    a = pp.fig6(20, seed=606)
    assert np.abs(a[:, 3] / K - 1.0).max() < 0.015  # measured: max 0.87 %, mean +0.34 %
    assert np.mean(np.abs(a[:, 0] / K - 1.0)) >= 0.10  # plain mean of k(ω): measured 39 % mean |error|
    assert np.median(np.abs(a[:, 1] / K - 1.0)) < 0.01  # the median is robust, but ...
    assert a[:, 3].std() < a[:, 1].std()  # ... scatters more than the fit (measured 2.1 vs 6.3 lbf/in)


def noncircular_bias_is_flagged(a: np.ndarray) -> bool:
    """Magnitude-only noise is real, not circular: 1/(1 + α) has a second-order bias + var α ≈ +0.33 % which the
    first-order interval does not contain. Accept honest intervals or a warning on every result."""
    return a[:, 5].mean() >= 0.90 or bool(a[:, 6].all())


@pytest.mark.slow
def test_fig6_table_200_repetitions() -> None:
    """The per-line averages against frfid's fit (docs/validation.md prints the numbers: block paper-fig6, seed 6,
    mean and std of each estimator; frfid's interval covers 1000 in ~60 % of the repetitions, every result warning
    that magnitude-only noise has a second-order bias not in the intervals)."""
    a = pp.fig6(200, seed=6)
    mean, sd = a.mean(axis=0), a.std(axis=0, ddof=1)
    assert abs(mean[0] / K - 1) > 0.02 and sd[0] > 200  # plain mean: useless
    assert abs(mean[1] / K - 1) < 0.003 and 3 < sd[1] < 10  # median: measured mean 999.3, std 5.9
    assert abs(mean[2] / K - 1) < 0.005 and sd[2] < 3.5  # weighted: measured mean 997.5, std 2.2
    assert abs(mean[3] / K - 1) < 0.006 and sd[3] < 3.5  # frfid
    assert np.abs(a[:, 3] / K - 1).max() < 0.015
    assert sd[3] < 0.5 * sd[1]
    assert 0.8 < np.mean(a[:, 4]) / sd[3] < 1.25  # the std error is right; the bias is second order
    assert noncircular_bias_is_flagged(a)


# ---------------------------------------------------------------------- Fig. 7: a very stiff connection
def test_fig7_stiff_connection_interval_is_wider_and_honest() -> None:
    (soft, _), (stiff, _) = pp.fig7(1e3, 10, seed=71), pp.fig7(1e6, 10, seed=72)
    # measured (10 datasets): median relative std error 0.042 % at 1e3, 0.63 % at 1e6 lbf/in (15x wider); rms
    # error 0.035 % and 0.72 %; max |z| 1.9 and 2.2
    assert np.median(stiff.rel_se) > 5 * np.median(soft.rel_se)
    assert stiff.rms > 3 * soft.rms
    for pr in (soft, stiff):
        z = pr.rel_err / pr.rel_se
        assert np.all(np.abs(z) < 3.5), z
        assert pr.coverage() >= 0.8
    assert stiff.max_abs < 0.03  # still a useful value


def test_fig7_stiff_dataset_keeps_its_lines() -> None:
    """The 7th dataset of seed 74 (k = 1e6 lbf/in) is fitted from ~1000 lines like its neighbours.

    A regression test: an earlier engine (its entry-nonlinearity screen, a hard threshold the stiff DOF's
    predicted inverse error hovers around) zeroed the only entry on all but 3–9 of the 1280 lines in ~12 % of these
    datasets without calling the connection undetermined: here 3 lines, k = 1.106e6 lbf/in (+10.6 %) with a std
    error of 1.6 %. Now (measured): 1072 lines, −0.36 % ± 0.55 %."""
    sc = mc.paper_fe(1e6)
    rng = np.random.default_rng(74)
    for _ in range(7):
        conn, frees = sc.data(pp.FIG7_NOISE, rng)
    res = identify(conn, frees, sc.connections)
    assert res.lines["used"] > 0.5 * res.lines["total"]
    assert abs(pp.k_hat(res, sc) / 1e6 - 1.0) < 0.03


@pytest.mark.slow
def test_fig7_200_datasets() -> None:
    """Measured: 1e3 lbf/in bias +0.002 %, sd 0.041 %, se 0.041 %, coverage 95.5 %; 1e6 lbf/in bias −0.06 %,
    sd 0.65 %, se 0.62 %, coverage 94.5 %, no dataset fitted from < 10 % of its lines (an earlier engine: 24 of
    200, coverage 90.5 %, predicted se / observed sd 1.7)."""
    (soft, _), (stiff, run) = pp.fig7(1e3, 200, seed=73), pp.fig7(1e6, 200, seed=74)
    assert stiff.mean_se > 8 * soft.mean_se
    from tests.coverage_checks import interval_failures

    failures = interval_failures({"1e3": (soft.coverage(), soft.n), "1e6": (stiff.coverage(), stiff.n)},
                                 {"1e3": (soft.coverage(0.5), soft.n), "1e6": (stiff.coverage(0.5), stiff.n)})
    assert not failures, "; ".join(failures)
    for pr in (soft, stiff):
        assert abs(pr.bias) < 0.3 * pr.sd
    assert soft.mean_se / soft.sd == pytest.approx(1.0, abs=0.2)
    assert run.collapsed == 0
    assert stiff.mean_se / stiff.sd == pytest.approx(1.0, abs=0.2)
