"""The pure-Python quantiles of :mod:`frfid.engine.quantiles` against ``scipy.special`` (which the engine no longer
imports), their edge cases, and that using them does not import scipy."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import special

from frfid.engine import quantiles as qt

REL_TOL = 1e-10
NUS = sorted({*np.geomspace(0.5, 1e5, 41).tolist(), 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0, 7.3, 79.9, 80.0, 80.1,
              99.5, 1234.5, 1e5})  # 80 = 2 × the switch to Temme's expansion
QS = (1e-8, 1e-4, 0.01, 0.1, 0.5, 0.9, 0.99, 0.999)
PS = (1e-12, 1e-9, 1e-6, 1e-3, 0.1, 0.5)
DFS = sorted({*np.geomspace(1.0, 1e7, 43).tolist(), 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 999.0, 1000.0, 1001.0})
T_QS = (0.5, 0.6, 0.75, 0.9, 0.95, 0.975, 0.995, 0.9995)
T_LOWER_QS = (1e-10, 5e-4, 0.025, 0.1, 0.4)


def _rel(got: float, want: float) -> float:
    return 0.0 if got == want else abs(got - want) / abs(want)


def _worst(cases) -> tuple[float, object]:
    return max(((_rel(got, want), args) for got, want, args in cases), key=lambda e: e[0])


def test_chi2_ppf_matches_scipy() -> None:
    err, at = _worst((qt.chi2_ppf(q, nu), 2.0 * float(special.gammaincinv(nu / 2.0, q)), (q, nu))
                     for nu in NUS for q in QS)
    assert err <= REL_TOL, f"chi2_ppf relative error {err:.2e} at (q, nu) = {at}"


def test_chi2_isf_matches_scipy() -> None:
    err, at = _worst((qt.chi2_isf(p, nu), 2.0 * float(special.gammainccinv(nu / 2.0, p)), (p, nu))
                     for nu in NUS for p in PS)
    assert err <= REL_TOL, f"chi2_isf relative error {err:.2e} at (p, nu) = {at}"


def test_gamma_median_matches_scipy() -> None:
    err, at = _worst((qt.gamma_median(k), float(special.gammaincinv(k, 0.5)), k) for k in NUS)
    assert err <= REL_TOL, f"gamma_median relative error {err:.2e} at k = {at}"


def test_t_ppf_matches_scipy() -> None:
    err, at = _worst((qt.t_ppf(q, df), float(special.stdtrit(df, q)), (q, df))
                     for df in DFS for q in T_QS + T_LOWER_QS)
    assert err <= REL_TOL, f"t_ppf relative error {err:.2e} at (q, df) = {at}"


def test_far_tails_match_scipy() -> None:
    """Well beyond what the engine asks for: tiny probabilities on both tails."""
    cases = [(qt.chi2_isf(p, nu), 2.0 * float(special.gammainccinv(nu / 2.0, p)), ("isf", p, nu))
             for nu in (0.5, 1.0, 3.0, 30.0, 300.0, 3000.0) for p in (1e-300, 1e-100, 1e-30)]
    cases += [(qt.chi2_ppf(q, nu), 2.0 * float(special.gammaincinv(nu / 2.0, q)), ("ppf", q, nu))
              for nu in (0.5, 1.0, 3.0, 30.0, 300.0, 3000.0) for q in (1e-100, 1e-30, 1 - 1e-12)]
    cases += [(qt.t_ppf(q, df), float(special.stdtrit(df, q)), ("t", q, df))
              for df in (1.5, 3.0, 30.0, 3000.0, 1e6) for q in (1e-100, 1e-30, 1 - 1e-12)]
    err, at = _worst(cases)
    assert err <= REL_TOL, f"relative error {err:.2e} at {at}"


def test_t_ppf_close_to_the_centre() -> None:
    """Near q = 1/2 the quantile keeps its relative accuracy (scipy's loses some there): compare with the Cauchy
    closed form at df just off 1, which takes the general path."""
    for q in (0.5 + 2.0**-40, 0.5 + 1e-6, 0.5 - 1e-6, 0.25, 0.75, 0.999):
        want = 1.0 / math.tan(math.pi * (1.0 - q)) if q > 0.75 else math.tan(math.pi * (q - 0.5))
        assert _rel(qt.t_ppf(q, 1.0 + 1e-12), want) < 1e-11
        assert _rel(qt.t_ppf(q, 1.0), want) < 1e-14


def test_symmetry_and_consistency() -> None:
    for df in (1.0, 2.0, 2.7, 40.0, 5e3, 1e7):
        for q in (0.6, 0.9, 0.9995):
            assert qt.t_ppf(1.0 - q, df) == -qt.t_ppf(q, df)  # 1 - q is exact for q >= 1/2
    for nu in (0.5, 3.0, 200.0, 1e5):
        for q in (0.5, 0.9, 0.999):
            assert _rel(qt.chi2_isf(1.0 - q, nu), qt.chi2_ppf(q, nu)) < 1e-14
        assert _rel(qt.gamma_median(nu / 2.0), qt.chi2_ppf(0.5, nu) / 2.0) < 1e-14
    qs = np.linspace(0.01, 0.99, 99)
    for nu in (0.5, 7.0, 81.0, 5e4):
        xs = [qt.chi2_ppf(q, nu) for q in qs]
        assert all(b > a for a, b in itertools.pairwise(xs))


def test_edges() -> None:
    assert qt.chi2_ppf(0.0, 3.0) == 0.0 and qt.chi2_ppf(-0.1, 3.0) == 0.0
    assert qt.chi2_ppf(1.0, 3.0) == math.inf and qt.chi2_ppf(1.5, 3.0) == math.inf
    assert qt.chi2_isf(0.0, 3.0) == math.inf and qt.chi2_isf(1.0, 3.0) == 0.0
    assert qt.t_ppf(0.0, 5.0) == -math.inf and qt.t_ppf(1.0, 5.0) == math.inf
    assert qt.t_ppf(0.5, 5.0) == 0.0 and qt.t_ppf(0.5, 1e7) == 0.0
    assert _rel(qt.t_ppf(0.975, math.inf), float(special.ndtri(0.975))) < 1e-15
    assert _rel(qt.t_ppf(1e-20, math.inf), float(special.ndtri(1e-20))) < 1e-15
    assert qt.chi2_ppf(1e-300, 0.5) == 0.0  # the quantile (~1e-2400) underflows
    assert qt.t_ppf(1e-300, 0.5) == -math.inf  # ... or (~1e-600) overflows
    for value in (qt.chi2_ppf(np.float64(0.9), np.int64(4)), qt.chi2_isf(0.1, 4), qt.gamma_median(2),
                  qt.t_ppf(np.float32(0.975), 10)):
        assert type(value) is float


@pytest.mark.parametrize("call", [
    lambda: qt.chi2_ppf(0.5, 0.0), lambda: qt.chi2_ppf(0.5, -1.0), lambda: qt.chi2_ppf(0.5, math.nan),
    lambda: qt.chi2_ppf(0.5, math.inf), lambda: qt.chi2_ppf(math.nan, 3.0), lambda: qt.chi2_isf(0.5, 0.0),
    lambda: qt.chi2_isf(math.nan, 3.0), lambda: qt.gamma_median(0.0), lambda: qt.gamma_median(-2.0),
    lambda: qt.gamma_median(math.inf), lambda: qt.t_ppf(0.9, 0.0), lambda: qt.t_ppf(0.9, -3.0),
    lambda: qt.t_ppf(0.9, math.nan), lambda: qt.t_ppf(math.nan, 3.0),
])
def test_invalid_arguments(call) -> None:
    with pytest.raises(ValueError, match="must be"):
        call()


def test_does_not_import_scipy() -> None:
    code = ("import sys, frfid.engine, frfid.engine.quantiles as q; q.t_ppf(0.975, 10); q.chi2_ppf(0.5, 3); "
            "q.chi2_isf(1e-6, 30); q.gamma_median(2.5); assert 'scipy' not in sys.modules, 'scipy imported'")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, timeout=120)
