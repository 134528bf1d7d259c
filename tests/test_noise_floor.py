"""The noise model for files without coherence (relative + additive floor, engine/noisefloor.py), checked on
simulated shaker tests (frfid/shaker.py: H1 from Hann-windowed frames, additive noise on every channel).

Fast versions run in ``make test``; the 150-realisation runs are ``slow`` (``make validate``). Measured numbers
(seeded) are in docs/noise.md and in the comments.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frfid.engine import identify
from frfid.engine.noisefloor import fit_entries, sensor_power, triple_centres
from frfid.shaker import ShakerTest
from tests.coverage_checks import hits, interval_failures
from tests.shaker_cases import LAB, NOISY, ShakerRun, grounded, joined, monte_carlo


def _smooth_frf(n: int) -> np.ndarray:
    """A smooth 2 × 2 FRF matrix over ``n`` lines (varies by two decades, no sharp resonance)."""
    x = np.linspace(0.0, 1.0, n)
    h = np.exp(-4.0 * x) * (1.0 + 0.5j * x)
    H = np.zeros((n, 2, 2), complex)
    H[:, 0, 0], H[:, 1, 1], H[:, 0, 1], H[:, 1, 0] = h, 2 * h[::-1], 0.3 * h, 0.3 * h
    return H


def _triples(H: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    c = triple_centres(H.shape[0])
    return H[c - 1], H[c], H[c + 1]


@pytest.mark.parametrize("rel,add", [(0.01, 0.0), (0.0, 1e-3), (0.01, 1e-3)])
def test_the_floor_fit_recovers_relative_and_additive_noise(rel: float, add: float) -> None:
    rng = np.random.default_rng(3)
    H = _smooth_frf(2000)
    var = rel**2 * np.abs(H) ** 2 + add**2
    Hn = H + np.sqrt(var / 2) * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape))
    a, b, rough = fit_entries(*_triples(Hn))
    pred = a[None] * np.abs(H) ** 2 + b[None]
    ratio = pred / var
    # the predicted variance follows the true one over two decades of |H| (within ±35 % on 95 % of the lines;
    # a pure relative model would be off by up to 1e4 where the floor dominates)
    assert np.quantile(np.abs(np.log(ratio)), 0.95) < np.log(1.35)
    assert rough < 0.05


def test_a_coarse_grid_falls_back_to_the_relative_model() -> None:
    """Five modes over 60 lines: the FRFs change shape between neighbouring lines, their roughness is not noise."""
    from frfid.engine import Connection
    from tests.conftest import TRUTH, two_mounts

    conn, free = two_mounts(n_lines=60)
    res = identify(conn, [free], [Connection.ground(d) for d in TRUTH])
    assert res.noise_model == "relative"
    assert any("noise floor cannot be estimated" in n for n in res.notices)
    conn, free = two_mounts(n_lines=400)
    assert identify(conn, [free], [Connection.ground(d) for d in TRUTH]).noise_model == "floor"


def test_the_sensor_floor_is_flat_in_the_file_quantity() -> None:
    from frfid.engine.inputs import align
    from frfid.simulate import to_frfdata

    f = np.array([10.0, 20.0])
    H = np.ones((2, 1, 1), complex)
    for q, p in (("receptance", 0), ("mobility", 2), ("accelerance", 4)):
        conn, _, _ = align(to_frfdata(f, H, ["1Z+"], quantity=q), [to_frfdata(f, H, ["1Z+"], quantity=q)], False)
        w = 2 * np.pi * f
        np.testing.assert_allclose(sensor_power(conn, slice(0, 2)), w**p)


def test_the_shaker_h1_is_biased_low_by_the_force_noise() -> None:
    """H1 = S_xf / S_ff with S_ff holding the force noise: low by ≈ its power ratio (docs/method.md §8); no window,
    no response noise, so nothing else moves it."""
    rng = np.random.default_rng(0)
    G = np.ones((4002, 1, 1), complex)
    test = ShakerTest(averages=200, response_noise=0.0, force_noise=0.3, window="rect")
    H1, coh = test.estimate(G, 0.0, rng)
    assert np.mean(H1.real) == pytest.approx(1 / (1 + 0.09), rel=0.01)
    assert np.mean(coh) == pytest.approx(1 / (1 + 0.09), rel=0.01)


def test_the_hann_window_correlates_neighbouring_lines() -> None:
    rng = np.random.default_rng(1)
    G = np.full((8002, 1, 1), 1.0 + 0j)
    err = {}
    for win in ("hann", "rect"):
        H1, _ = ShakerTest(averages=10, response_noise=0.0, force_noise=0.0, window=win).estimate(G, 0.3, rng)
        e = H1[:, 0, 0] - 1.0
        err[win] = float(np.real(np.mean(e[1:] * e[:-1].conj())) / np.mean(np.abs(e) ** 2))
    assert abs(err["rect"]) < 0.05
    assert 0.3 < err["hann"] < 0.6  # (−1/4 · 1/2 · 2)² / (3/8)² = 4/9 for the H1 error


def test_the_shaker_coherence_is_estimated_from_the_averages() -> None:
    """Exact FRF, no noise at all: coherence 1; with response noise it scatters like an estimate from n frames."""
    rng = np.random.default_rng(2)
    G = np.ones((2002, 1, 1), complex)
    _, coh = ShakerTest(averages=8, response_noise=0.0, force_noise=0.0).estimate(G, 0.0, rng)
    np.testing.assert_allclose(coh, 1.0)
    _, coh = ShakerTest(averages=8, response_noise=0.0, force_noise=0.0, window="rect").estimate(G, 1.0, rng)
    # true coherence 1/2; the estimate from 8 frames is biased high and spread (not the true value on every line)
    assert 0.5 < np.mean(coh) < 0.62 and np.std(coh) > 0.1


def test_on_purely_relative_noise_the_floor_model_stays_calibrated() -> None:
    """The default without coherence on data whose noise *is* proportional to |H| (frfid.simulate.add_noise): the
    fit finds (nearly) no floor; coverage within the binomial range of a true 95 % (measured 0.990, se/sd 1.06;
    the relative model: 0.945)."""
    from tests.engine_cases import monte_carlo as mc_engine
    from tests.engine_cases import one_spring

    st = mc_engine(one_spring(400), 0.02, 200, seed=1)["1Z+"]
    failures = interval_failures({p: st[p].cells[0] for p in st}, {p: st[p].cells[1] for p in st})
    assert not failures, "; ".join(failures)
    for p in ("stiffness", "damping"):
        assert 0.8 < st[p].mean_se / st[p].sd < 1.25, st[p]
        assert abs(st[p].bias) < 0.3 * st[p].sd


def _pooled(run: ShakerRun) -> tuple[float, int]:
    cov = [c for t in run.tallies.values() for c in t.covered]
    return (float(np.mean(cov)) if cov else float("nan")), sum(t.undetermined for t in run.tallies.values())


def _interval_failures(run: ShakerRun) -> list[str]:
    """Every parameter's coverage, and its half-width intervals', in the two-sided binomial ranges
    (:mod:`tests.coverage_checks`)."""
    full = {f"{c} {p}": hits(t.covered) for (c, p), t in run.tallies.items()}
    half = {f"{c} {p}": hits(t.half) for (c, p), t in run.tallies.items()}
    return interval_failures(full, half)


def test_without_coherence_the_stiff_spring_is_determined_and_covered() -> None:
    """The issue's case at the noisier level: the relative model leaves every connection not determined (150 of
    150 runs, docs/noise.md); the floor model determines all with honest intervals."""
    case = grounded()
    test = ShakerTest(response_noise=NOISY, coherence=False)
    run = monte_carlo(case, test, 30, seed=7)
    assert run.noise_models == {"floor"}
    _, undetermined = _pooled(run)
    assert undetermined == 0  # measured coverage 0.978 (pooled over the 6 parameters)
    failures = _interval_failures(run)
    assert not failures, "; ".join(failures)
    rel = monte_carlo(case, test, 5, seed=7, noise="relative")
    assert _pooled(rel)[1] >= 20  # of 30 parameter results


def test_without_coherence_pair_connections_are_covered() -> None:
    case = joined()
    run = monte_carlo(case, ShakerTest(response_noise=LAB, coherence=False), 30, seed=8)
    _, undetermined = _pooled(run)
    # without coherence the H1 bias cannot be estimated: the stiff pair's interval (< 0.1 %) is named in a warning
    # on every run; anything else said is a false alarm
    h1 = [w for w in run.warnings if "H1 estimator's bias" in w]
    assert len(h1) == run.runs and all("9Z+:111Z+ stiffness" in w for w in h1)
    assert undetermined == 0 and len(run.warnings) - len(h1) <= 2  # measured coverage 0.967
    failures = _interval_failures(run)
    assert not failures, "; ".join(failures)
    for (c, p), t in run.tallies.items():
        e = np.array(t.err)
        assert abs(e.mean()) < 0.8 * e.std(), f"{c} {p}"  # H1's own biases are small, not 0 (docs/method.md §8)
        assert 0.7 < np.sqrt(np.mean(np.square(t.se))) / e.std() < 1.6, f"{c} {p}"


# ---------------------------------------------------------------------- slow: 150 realisations
SLOW_CASES = [(grounded, LAB, False), (grounded, NOISY, False), (joined, LAB, False), (joined, NOISY, False),
              (grounded, LAB, True), (grounded, NOISY, True), (joined, LAB, True)]


@pytest.mark.slow
@pytest.mark.parametrize("case,level,coherence", SLOW_CASES,
                         ids=[f"{c.__name__}-{'lab' if lv == LAB else 'noisy'}-{'coh' if h else 'nocoh'}"
                              for c, lv, h in SLOW_CASES])
def test_shaker_coverage_150_realisations(case, level: float, coherence: bool) -> None:
    run = monte_carlo(case(), ShakerTest(response_noise=level, coherence=coherence), 150, seed=1)
    assert run.noise_models == ({"coherence"} if coherence else {"floor"})
    failures = _interval_failures(run)
    assert not failures, "; ".join(failures)
    for (c, p), t in run.tallies.items():
        print(f"{c} {p}: {t}")
        assert t.undetermined == 0, f"{c} {p}"
        e = np.array(t.err)
        ratio = np.sqrt(np.mean(np.square(t.se))) / e.std()
        # residual-based covariance: 0.91–1.08 over the cells of docs/noise.md (the model-based one reached 1.84)
        assert 0.8 < ratio < 1.25, f"{c} {p}: predicted se / observed sd {ratio:.2f}"
        # H1's own systematic errors (force noise: k high by ~its power ratio; leakage) are small, not 0: measured
        # +0.32 sd on 11Z+ at lab noise (+0.031 %)
        assert abs(e.mean()) < 0.5 * e.std(), f"{c} {p}"
    # false alarms on a correct set-up
    assert run.warned <= 0.05 * run.runs, run.warnings[:5]


@pytest.mark.parametrize("scenario", ["grounded", "lap_joint"])
def test_magnitude_only_noise_on_damped_structures_is_flagged(scenario: str) -> None:
    """The paper's ±10 % uniform magnitude noise on damped FE cases: its second-order bias (+var α ≈ +0.33 %) is
    not in the intervals, so every result says so; circular noise of the same size, and shaker data, never."""
    from tests.validation import montecarlo as mc

    sc = getattr(mc, scenario)()
    rng = np.random.default_rng(3)

    def flagged(noise) -> int:
        return sum(any("magnitude-only" in w or "far from circular" in w for w in sc.identify(noise, rng).warnings)
                   for _ in range(5))

    assert flagged(mc.Noise("magnitude", 0.10)) == 5
    assert flagged(mc.Noise("complex", 0.05)) == 0
    # per connection: an interval whose bias bound ε²|θ| exceeds half its standard error is marked unreliable —
    # the tightest (relative) intervals, not the wide ones (grounded: 15Z+ and 25Z+ at ±0.3–0.5 %, not 1Z+ at ±1.2 %)
    for noise, expect in ((mc.Noise("magnitude", 0.10), True), (mc.Noise("complex", 0.05), False)):
        res = sc.identify(noise, rng)
        rel = {cr.name: cr["stiffness"].std_error / abs(cr["stiffness"].value) for cr in res.connections}
        marked = {cr.name for cr in res.connections if any("non-circular" in r for r in cr.reasons)}
        if expect:
            assert min(rel, key=rel.get) in marked
            assert all(rel[m] <= rel[u] for m in marked for u in set(rel) - marked)
        else:
            assert not marked


def test_shaker_noise_is_circular() -> None:
    rng = np.random.default_rng(4)
    case = grounded()
    for level in (LAB, NOISY):
        conn, frees = case.draw(ShakerTest(response_noise=level, coherence=False), rng)
        res = identify(conn, frees, case.connections)
        assert not any("magnitude-only" in w for w in res.warnings)


def test_a_declared_type_b_term_carries_the_magnitude_only_bias() -> None:
    """The paper's noisy sample (±10 % magnitude-only noise): k is marked unreliable, the reason says which
    --type-b would carry the bias; with a type-B term of at least ε² declared the mark goes (the total interval
    holds the bias), and the damping's own misfit mark stays."""
    from frfid.pipeline import IdentifyOptions, identify_files

    root = Path(__file__).resolve().parents[1] / "sample_data"
    args = (root / "paper_noisy_conn.uff", [root / "paper_noisy_free.uff"])
    bare = identify_files(*args, IdentifyOptions(units="file")).result.connections[0]
    why = [r for r in bare.reasons if "non-circular" in r]
    assert why and "stiffness" in bare.unreliable and "--type-b 0.0031" in why[0]
    declared = identify_files(*args, IdentifyOptions(units="file", type_b=0.0035)).result.connections[0]
    assert not any("non-circular" in r for r in declared.reasons)
    assert "stiffness" not in declared.unreliable and "damping" in declared.unreliable
    assert "total" in declared.budget["stiffness"]["kind"]
