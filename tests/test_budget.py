"""Uncertainty budget: declared type-B terms combined with the statistical one, proven by Monte Carlo."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest

from frfid.engine import Connection, identify
from frfid.engine.quantiles import t_ppf
from frfid.errors import InputError
from tests.conftest import TRUTH, two_mounts
from tests.coverage_checks import coverage_failures, half_level, hits, interval_failures
from tests.validation.montecarlo import coverage_bounds

GROUNDS = [Connection.ground(d) for d in TRUTH]


def _errors(runs: int, u: float, rng: np.random.Generator) -> np.ndarray:
    """``runs`` calibration errors of standard deviation ``u``: normal quantiles in random order (stratified, so
    the coverage measures the interval, not the luck of 100 draws)."""
    q = np.array([t_ppf((i + 0.5) / runs, math.inf) for i in range(runs)])
    return u * rng.permutation(q)


@dataclass
class Budgeted:
    """Per run and connection: the stiffness error, and whether the statistical and the total interval (and the
    total one shrunk to half its width) hold the truth."""

    err: np.ndarray
    u_total: np.ndarray
    stat: np.ndarray
    total: np.ndarray
    total_half: np.ndarray

    @property
    def n(self) -> int:
        return self.err.size


def _coverage(terms: dict[str, float], scale_conn, scale_free, runs: int = 100) -> Budgeted:
    """Both connections' stiffness over ``runs`` datasets; ``scale_conn(e)`` / ``scale_free(e)`` give each
    state's factor from the run's drawn error ``e``."""
    rng = np.random.default_rng(21)
    errs = _errors(runs, 1.0, rng)
    rows = []
    for e in errs:
        conn, free = two_mounts(noise=0.005, seed=int(rng.integers(1 << 31)), n_lines=200)
        a, b = scale_conn(e), scale_free(e)
        res = identify(replace(conn, values=conn.values * a), replace(free, values=free.values * b), GROUNDS,
                       uncertainty=terms)
        for c in res.connections:
            k, t = c["stiffness"], TRUTH[c.name][0]
            lo, hi = c.budget["stiffness"]["ci"]
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            rows.append((k.value - t, c.budget["stiffness"]["std_uncertainty"], k.contains(t), lo <= t <= hi,
                         abs(t - mid) <= 0.5 * half))
    a = np.array(rows, dtype=float)
    return Budgeted(a[:, 0], a[:, 1], a[:, 2].astype(bool), a[:, 3].astype(bool), a[:, 4].astype(bool))


def test_shared_calibration_scales_k_and_the_total_interval_covers() -> None:
    """Same sensors in both states, calibration error a ~ N(0, 1 %): k scales by 1/(1+a); only the total
    interval (statistical ⊕ calibration) covers the truth at its level."""
    b = _coverage({"calibration": 0.01}, lambda e: 1.0 + 0.01 * e, lambda e: 1.0 + 0.01 * e)
    assert b.stat.mean() < 0.5  # measured 10 %
    # measured: total 96 %, half-width 68.5 %, rms(error / u_c) 0.99
    failures = interval_failures({"total": hits(b.total)}, {"total": hits(b.total_half)})
    assert not failures, "; ".join(failures)
    assert 0.8 < float(np.sqrt(np.mean((b.err / b.u_total) ** 2))) < 1.2


def test_per_state_calibration_is_propagated_through_both_inverses() -> None:
    """A calibration error of the connected state alone does not scale Zc: it is propagated through H_c⁻¹.

    Such an error is frequency dependent (−a H_c⁻¹), so part of it also shows in the fit's residuals and widens
    the statistical term: the total interval is a little conservative here (measured: 99.5 % of 200 covered,
    rms(error / u_c) 0.91, half-width intervals 68 %). The calibration errors are stratified normal quantiles (none
    beyond ±2.6 σ), so the full coverage has no binomial upper bound; the width is tested two-sided by the
    half-width intervals' coverage and by the observed error against the predicted total uncertainty."""
    b = _coverage({"calibration_connected": 0.005}, lambda e: 1.0 + 0.005 * e, lambda e: 1.0)
    assert b.stat.mean() < 0.6
    assert b.total.mean() >= coverage_bounds(b.n)[0]
    assert not coverage_failures({"total half-width": hits(b.total_half)}, half_level())
    assert 0.8 < float(np.sqrt(np.mean((b.err / b.u_total) ** 2))) < 1.2


def test_budget_entries_and_gum_combination() -> None:
    conn, free = two_mounts(noise=0.005, seed=1, n_lines=200)
    res = identify(conn, free, GROUNDS, uncertainty={"calibration": 0.01, "type_b": 0.002})
    for c in res.connections:
        for name, est in c.parameters.items():
            b = c.budget[name]
            u = np.sqrt(est.std_error**2 + (0.01 * est.value) ** 2 + (0.002 * est.value) ** 2)
            assert b["std_uncertainty"] == pytest.approx(u, rel=1e-12)
            assert b["components"]["statistical"] == est.std_error
            nu_a = est.dof if est.dof is not None else res.diagnostics["t_dof"]  # the parameter's own
            dof = nu_a * (u / est.std_error) ** 4  # Welch–Satterthwaite, ν_B = ∞
            assert b["effective_dof"] == pytest.approx(dof, rel=1e-9)
            assert b["ci"][1] - b["ci"][0] == pytest.approx(2 * b["coverage_factor"] * u, rel=1e-12)
            assert b["ci"][1] - b["ci"][0] > est.ci[1] - est.ci[0]
    hyst = identify(conn, free, GROUNDS, model="hysteretic", uncertainty={"calibration": 0.01})
    assert hyst.connections[0].budget["loss_factor"]["components"]["calibration"] == 0.0  # a ratio: unaffected
    plain = identify(conn, free, GROUNDS)
    assert all(not c.budget for c in plain.connections)
    with pytest.raises(InputError, match="calibration"):
        identify(conn, free, GROUNDS, uncertainty={"calibration": -0.1})
    with pytest.raises(InputError, match="unknown uncertainty term"):
        identify(conn, free, GROUNDS, uncertainty={"calibraton": 0.1})
