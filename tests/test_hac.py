"""The residual-based covariance (frfid/engine/hac.py): lags from the residuals, and intervals that neither over- nor
under-cover on H1 data whose errors are correlated between neighbouring lines (Hann window)."""

from __future__ import annotations

import numpy as np
import pytest

from frfid.engine import identify
from frfid.engine.hac import residual_lags
from tests.coverage_checks import hits, interval_failures
from tests.shaker_cases import LAB, ShakerTest, grounded, joined, monte_carlo


def _ma(rng: np.random.Generator, n: int, kernel: list[float], cols: int = 4) -> np.ndarray:
    e = rng.standard_normal((n + len(kernel), cols))
    return np.stack([np.convolve(e[:, j], kernel, mode="valid")[:n] for j in range(cols)], axis=1)


def test_residual_lags_follow_the_correlation_length() -> None:
    """Over 10 seeds: the median number of lags is the true correlation length (an occasional lag too many is by
    design: it costs a little noise, where a lag too few would bias the variance low)."""
    idx = np.arange(2000)
    for kernel, q in (([1.0], 0), ([1.0, 1.0], 1), ([1.0, 1.0, 1.0, 1.0], 3)):
        lags = [residual_lags(_ma(np.random.default_rng(s), 2000, kernel), idx) for s in range(10)]
        assert int(np.median(lags)) == q, (kernel, lags)
        assert sum(x >= q for x in lags) >= 9, (kernel, lags)
    # a gap in the grid: rows next to each other but two lines apart in the grid are not lag-1 neighbours
    u = _ma(np.random.default_rng(1), 4000, [1.0, 1.0])
    assert residual_lags(u[::2], np.arange(4000)[::2]) == 0


def _ratio(run, name: str, p: str = "stiffness") -> float:
    t = run.tallies[(name, p)]
    return float(np.sqrt(np.mean(np.square(t.se))) / np.std(t.err))


def test_soft_springs_are_not_over_covered_on_windowed_h1_data() -> None:
    """Hann-windowed H1 (neighbouring lines' errors correlated, ρ₁ ≈ 0.4, ρ₂ ≈ 0.03): the model-based covariance's
    AR(1) inflation and shared noise scale made the 1e6 N/m spring's k interval 1.6–1.9× too wide (coverage 100 %,
    docs/noise.md); from the residuals it is about right. Measured with 40 runs: model 1.69, empirical 1.08."""
    case, test = grounded(), ShakerTest(response_noise=LAB, coherence=False)
    emp = monte_carlo(case, test, 40, seed=21)
    model = monte_carlo(case, test, 40, seed=21, covariance="model")
    assert _ratio(model, "11Z+") > 1.35  # the defect this replaces: the test can tell them apart
    _calibrated(emp)


def _calibrated(run) -> None:
    """Predicted se / observed sd per parameter within what 40 runs can tell (the sd itself is uncertain by
    ~11 %), and about 1 on average over the parameters (150 runs: 0.90–1.10, docs/noise.md)."""
    ratios = {k: _ratio(run, *k) for k in run.tallies}
    for k, r in ratios.items():
        assert 0.7 < r < 1.5, (k, r)
    assert 0.8 < float(np.exp(np.mean(np.log(list(ratios.values()))))) < 1.25, ratios


def test_pair_connections_keep_their_coverage() -> None:
    run = monte_carlo(joined(), ShakerTest(response_noise=LAB, coherence=False), 40, seed=22)
    _calibrated(run)
    for t in run.tallies.values():
        assert t.undetermined == 0
    failures = interval_failures({f"{c} {p}": hits(t.covered) for (c, p), t in run.tallies.items()},
                                 {f"{c} {p}": hits(t.half) for (c, p), t in run.tallies.items()})
    assert not failures, "; ".join(failures)


def test_exact_data_and_the_model_option() -> None:
    """The option changes only the interval, never the estimate; an unknown name is refused."""
    case = grounded(256)
    conn, frees = case.draw(ShakerTest(response_noise=LAB, coherence=False), np.random.default_rng(3))
    a = identify(conn, frees, case.connections)
    b = identify(conn, frees, case.connections, covariance="model")
    for ca, cb in zip(a.connections, b.connections, strict=True):
        assert ca["stiffness"].value == cb["stiffness"].value  # the estimate is the same; only its interval differs
        assert 0.3 < ca["stiffness"].std_error / cb["stiffness"].std_error < 3.0
    used = a.diagnostics["covariance_method"]
    assert used["used"] == "empirical" and 0 <= used["lags"] < 10
    assert b.diagnostics["covariance_method"]["used"] == "model"
    with pytest.raises(ValueError, match="covariance"):
        identify(conn, frees, case.connections, covariance="sandwich")


def test_a_smooth_misfit_keeps_the_model_based_covariance() -> None:
    """A frequency-dependent mount fitted with a constant model: its residuals stay correlated ten lines apart
    (ρ ≈ 0.96). A truncated lag sum would understate that, so the AR(1)-inflated model-based covariance is kept
    (and the connection is marked unreliable by the setup checks)."""
    from pathlib import Path

    from frfid.io import read

    root = Path(__file__).resolve().parents[1] / "sample_data"
    conn, free = read(root / "mount_conn.uff"), read(root / "mount_free.uff")
    a = identify(conn, free)  # no connection given: the mount's two grounds are found from the data
    b = identify(conn, free, covariance="model")
    for ca, cb in zip(a.connections, b.connections, strict=True):
        assert not ca.interval_reliable
        assert ca["stiffness"].std_error == pytest.approx(cb["stiffness"].std_error, rel=1e-12)
    method = a.diagnostics["covariance_method"]
    assert (method["requested"], method["used"], method["lags"]) == ("empirical", "model", 10)
    assert "smooth misfit" in method["reason"]


def test_the_covariance_option_reaches_the_engine_from_a_check_file(tmp_path) -> None:
    from pathlib import Path

    from frfid.checkfile import load
    from frfid.errors import InputError

    root = Path(__file__).resolve().parents[1] / "sample_data"
    for name in ("mounts_conn.uff", "mounts_free.uff"):
        (tmp_path / name).symlink_to(root / name)
    text = ('[[dataset]]\nname = "m"\nconnected = "mounts_conn.uff"\nfree = "mounts_free.uff"\n'
            'ground = ["3Z+"]\ncovariance = "{}"\n')
    (tmp_path / "c.toml").write_text(text.format("model"))
    assert load(tmp_path / "c.toml")[0].options.covariance == "model"
    (tmp_path / "c.toml").write_text(text.format("sandwich"))
    with pytest.raises(InputError, match='"empirical" or "model"'):
        load(tmp_path / "c.toml")
