"""Are the intervals honest? Monte Carlo coverage of the 95 % intervals against the known truth.

Fast versions run in ``make test``; ``pytest -m slow tests/test_engine_coverage.py`` runs the larger ones.
Measured numbers are in the comments (seeded: they are what these tests see).
"""

from __future__ import annotations

import numpy as np
import pytest

import frfid.engine.lines as lines_stage
from frfid.engine.noise import loo_smooth
from tests.coverage_checks import coverage_failures, interval_failures
from tests.engine_cases import joined, monte_carlo, one_spring, paper, three_springs


def _check(stats: dict) -> None:
    """Coverage of the intervals and of the half-width intervals in their two-sided binomial ranges (family-wise
    over every parameter: :mod:`tests.coverage_checks`), no bias, and predicted se about the observed scatter."""
    full = {f"{c} {p}": st.cells[0] for c, ps in stats.items() for p, st in ps.items()}
    half = {f"{c} {p}": st.cells[1] for c, ps in stats.items() for p, st in ps.items()}
    failures = interval_failures(full, half)
    assert not failures, "; ".join(failures)
    for conn, params in stats.items():
        for p, st in params.items():
            assert abs(st.bias) < 0.5 * st.sd, f"{conn} {p}: bias {st.bias:+.4f} vs sd {st.sd:.4f}"
            assert 0.8 < st.mean_se / st.sd < 1.25, f"{conn} {p}: predicted se {st.mean_se:.4f} vs sd {st.sd:.4f}"


def test_coverage_2_percent_noise_200_datasets() -> None:
    # measured: k 0.945, d 0.950 (bias < 0.1 sd, predicted se / sd 1.0–1.1); the relative model on relative noise
    # (the default without coherence, the floor model, on the same data: tests/test_noise_floor.py)
    _check(monte_carlo(one_spring(400), 0.02, 200, seed=1, noise="relative"))


def test_coverage_5_percent_noise_200_datasets() -> None:
    # measured: k 0.965, d 0.960
    _check(monte_carlo(one_spring(400), 0.05, 200, seed=2))


def test_weights_from_the_noisy_line_itself_are_over_confident(monkeypatch: pytest.MonkeyPatch) -> None:
    """docs/method.md, "Weights and noise propagation": weights computed from the very FRFs being averaged
    correlate with their noise.

    One grounded spring, 5 % complex noise, 1600 lines, 200 datasets (measured): naive weights k bias −0.21 %
    at sd 0.13 %, coverage 0.61; weights from the neighbouring lines (the line itself left out), the default,
    bias −0.01 %, coverage 0.975. The test runs 120 datasets.
    """
    case = one_spring(1600)
    smoothed = monte_carlo(case, 0.05, 120, seed=3)["1Z+"]["stiffness"]
    monkeypatch.setattr(lines_stage, "WEIGHTING", "naive")
    naive = monte_carlo(case, 0.05, 120, seed=3)["1Z+"]["stiffness"]
    assert naive.coverage < 0.80
    assert naive.bias < -1.0 * naive.sd
    assert not coverage_failures({"smoothed": (smoothed.coverage, smoothed.n)})
    assert abs(smoothed.bias) < 0.25 * smoothed.sd


# ---------------------------------------------------------------------- slow: the larger cases
@pytest.mark.slow
@pytest.mark.parametrize("level", [0.02, 0.05])
def test_coverage_three_springs(level: float) -> None:
    _check(monte_carlo(three_springs(), level, 200, seed=10))


@pytest.mark.slow
def test_coverage_two_beams_joined() -> None:
    _check(monte_carlo(joined(), 0.02, 200, seed=11))


@pytest.mark.slow
def test_coverage_coherence_with_noise_floor() -> None:
    # 11Z+'s damping interval is ~10 % wide here under both covariances (se / sd 1.11 residual-based, 1.10
    # model-based): 199 and 197 of 200 covered. Lowest cell: 19Z+ k, 0.905 (model-based 0.930).
    _check(monte_carlo(three_springs(), 0.01, 200, seed=12, coherence=(0.05, 20)))


@pytest.mark.slow
def test_paper_table_200_repetitions() -> None:
    """An independent reference run (±10 % magnitude noise, 200 repetitions): plain mean 1106 ± 485, median 999.0 ± 5.9,
    weighted 997.6 ± 2.1 lbf/in. Measured here: 1003.3 ± 2.1 lbf/in (the +0.33 % is the second-order bias of
    real, i.e. non-circular, noise: E[1/(1+α)] = 1 + var α; circular noise has none; the engine warns)."""
    st = monte_carlo(paper(), 0.10, 200, seed=13, kind="magnitude")["1Z+"]["stiffness"]
    assert abs(st.bias) < 0.006 and st.sd < 0.004 and st.max_abs < 0.015


@pytest.mark.slow
def test_weighting_candidates_monte_carlo() -> None:
    """The weighting decision of docs/method.md (section 5) by Monte Carlo, on the estimator stripped to one
    grounded spring.

    Weights 1/(|Zc|² + |Zf|²) from: the noisy line itself (naive); the model-predicted connected state
    Zf + k + jωd, iterated (predicted); the neighbouring lines' magnitudes, the line left out (smoothed); both.
    Measured (400 datasets, 5 % noise, 800 lines): k bias −0.22 %, −0.09 %, −0.01 %, −0.01 % at sd 0.18 %;
    coverage 0.80, 0.92, 0.95, 0.95. The predicted state removes only the connected state's share of the
    correlation (the free state's noise is still in its own weights); smoothing removes both.
    """
    case = one_spring(800)
    w = 2 * np.pi * case.frequency
    hc0, hf0 = case.H_conn[:, 0, 0], case.free_parts[0][1][:, 0, 0]
    k0 = 5e5
    rng = np.random.default_rng(1)

    def loo(v: np.ndarray) -> np.ndarray:
        return loo_smooth(v, 2)

    def fit(z: np.ndarray, wt: np.ndarray, v: np.ndarray) -> tuple[float, float, float]:
        k = np.sum(wt * z.real) / np.sum(wt)
        d = np.sum(wt * w * z.imag) / np.sum(wt * w**2)
        s2 = np.sum(wt * (z.real - k) ** 2) / np.sum(wt * v / 2) * z.size / (z.size - 1)
        return k, d, s2 * np.sum(wt**2 * v / 2) / np.sum(wt) ** 2

    rows: dict[str, list[tuple[float, float]]] = {m: [] for m in ("naive", "predicted", "smoothed", "both")}
    for _ in range(400):
        n = [(rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size)) / np.sqrt(2) for _ in range(2)]
        zc, zf = 1 / (hc0 * (1 + 0.05 * n[0])), 1 / (hf0 * (1 + 0.05 * n[1]))
        z, v = zc - zf, np.abs(zc) ** 2 + np.abs(zf) ** 2
        k, d, var = fit(z, 1 / v, v)
        rows["naive"].append((k, var))
        for _it in range(3):
            k, d, var = fit(z, 1 / (np.abs(zf + k + 1j * w * d) ** 2 + np.abs(zf) ** 2), v)
        rows["predicted"].append((k, var))
        k, d, var = fit(z, 1 / (loo(np.abs(zc) ** 2) + loo(np.abs(zf) ** 2)), v)
        rows["smoothed"].append((k, var))
        for _it in range(3):
            k, d, var = fit(z, 1 / (loo(np.abs(zf + k + 1j * w * d) ** 2) + loo(np.abs(zf) ** 2)), v)
        rows["both"].append((k, var))
    cover = {}
    for m, r in rows.items():
        a = np.array(r)
        cover[m] = np.mean(np.abs(a[:, 0] - k0) < 1.96 * np.sqrt(a[:, 1]))
    assert cover["naive"] < 0.85 < cover["predicted"] < cover["smoothed"]
    assert not coverage_failures({m: (cover[m], 400) for m in ("smoothed", "both")})
