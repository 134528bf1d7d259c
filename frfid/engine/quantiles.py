"""The few distribution quantiles the engine needs, in pure Python.

Why not ``scipy.special``: importing it costs about 0.15 s, most of the command-line start-up, for four scalar
functions. These use only :mod:`math` (not even :mod:`statistics`, another 13 ms) and cost 0.3-30 µs a call
(typically ~10 µs: two or three evaluations of ``P``/``Q``; scipy's ufuncs take ~1.5 µs), however large the degrees
of freedom.

Methods
-------
* Regularized incomplete gamma ``P(a, x)`` / ``Q(a, x)``: power series for ``x < a + 1``, Legendre's continued
  fraction (modified Lentz) otherwise, and for ``a >= 40`` with ``|x - a| < 0.3 a`` Temme's uniform asymptotic
  expansion (DLMF 8.12.8), whose cost does not grow with ``a`` (the series and fraction need ~``sqrt(a)`` terms
  there). The prefactor ``x^a e^-x / Γ(a)`` is taken through Stirling's series for ``a >= 10`` so that the large
  terms ``a log x``, ``x`` and ``log Γ(a)`` cancel analytically.
* Their inverses: Halley's method on ``log P`` (or ``log Q``, whichever tail holds at most 1/2) against ``log x``,
  started from Wilson–Hilferty or the small-``a`` power law. The upper tail is solved on ``Q`` itself, so
  ``chi2_isf`` is accurate for tiny ``p``; ``1 - q`` is only formed for ``q >= 1/2``, where it is exact.
* Student's t: the central part ``P(0 < T < t)`` and the tail ``P(T > t)`` from the incomplete-beta continued
  fraction (``I_y(1/2, ν/2)`` for small ``|t|``, ``I_x(ν/2, 1/2)`` otherwise, so it converges in at most a few
  dozen terms for any ``ν``); the quantile by Halley's method on ``log`` of the smaller part against ``log t``,
  started from Hill's (1970) approximation. For ``ν >= 1000`` and normal quantile ``z <= 0.12 sqrt(ν)``, Fisher's
  expansion to ``ν^-5`` instead (exact to rounding there, and it avoids the fraction's cancellation at large ``ν``).
  ``ν = 1`` and ``ν = 2`` have closed forms.

Accuracy
--------
Largest relative error against ``scipy.special`` (``tests/test_quantiles.py`` asserts 1e-10) for ``ν`` on a log
grid 0.5…1e5 with fractional values (t: 1…1e7), q in {1e-8, 1e-4, 0.01, 0.1, 0.5, 0.9, 0.99, 0.999}, p in
{1e-12, 1e-9, 1e-6, 1e-3, 0.1, 0.5}, t's q in {0.6, …, 0.9995} and their mirror images, and at 3000 random points
of the same ranges: ``chi2_ppf`` 2.1e-14 (at ``ν ≈ 0.6``, ``q = 1e-8``, a quantile of ~1e-26 that scipy itself
gets 8e-15 wrong; 7e-15 for ``ν >= 2``), ``chi2_isf`` 1e-14, ``gamma_median`` 2.4e-15, ``t_ppf`` 6e-15 (5.6e-14
next to ``q = 1/2``, scipy's error by an mpmath check). χ² tails down to 1e-300 agree to 1.2e-13. Where scipy is
wrong (``gammaincinv`` at ``ν = 1e7``, ``q = 1e-8``: 3e-7; ``stdtrit`` near ``q = 1/2`` and, by up to a factor 2,
beyond ~1e-150 for small ``df``), mpmath spot checks put these at ≤ 3e-14.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Callable

_LOG_2PI = math.log(2.0 * math.pi)
_SQRT_2PI = math.sqrt(2.0 * math.pi)
_LOG_PI = math.log(math.pi)
_LOG2 = math.log(2.0)
_SQRT2 = math.sqrt(2.0)
_EPS = 2.220446049250313e-16
_TINY = 1e-300
_MAX_TERMS = 5000  # series / continued-fraction terms; the regions they are used in need at most a few hundred
_MAX_STEPS = 200  # root-finding steps; 2-4 is the norm, the bound only guards against the unforeseen
_TEMME_A = 40.0  # Temme's expansion for a >= _TEMME_A ...
_TEMME_SIGMA = 0.3  # ... and |x - a| < _TEMME_SIGMA a (the table below is truncated for this region)
_FISHER_DF = 1e3  # t quantiles from Fisher's expansion for df >= _FISHER_DF ...
_FISHER_Z = 0.12  # ... and normal quantiles z <= _FISHER_Z sqrt(df), where its ν^-6 remainder is below 1e-16

# 2 (t^3/3 + t^5/5 + ...) = 2 t^3 Σ t^2k / (2k + 3): the odd part of log1p(s) = 2 atanh(t), highest power first
_ATANH_COEFFS = tuple(1.0 / k for k in range(23, 1, -2))
# Stirling series log Γ(a) - [(a - 1/2) log a - a + log(2π)/2] = Σ B_2k / (2k (2k-1) a^(2k-1)), highest first
_STIRLING = (-3617 / 122400, 1 / 156, -691 / 360360, 1 / 1188, -1 / 1680, 1 / 1260, -1 / 360, 1 / 12)

# Coefficients d[k][n] of Temme's c_k(η) = Σ_n d[k][n] η^n (DLMF 8.12.9-8.12.12; the table in SciPy's cephes/igam.h),
# computed exactly from c_0 = 1/(λ-1) - 1/η, c_k = c'_{k-1}/η + (-1)^k g_k / (λ-1) (g_k: Stirling's Γ* series)
# and cut where |d[k][n] η^n a^-k| < 1e-18 for a >= 40, |x - a| < 0.3 a.
_TEMME_D = (
    (-0.3333333333333333, 0.08333333333333333, -0.014814814814814815, 0.0011574074074074073, 0.0003527336860670194,
     -0.0001787551440329218, 3.919263178522438e-05, -2.185448510679992e-06, -1.85406221071516e-06,
     8.296711340953087e-07, -1.7665952736826078e-07, 6.707853543401498e-09, 1.0261809784240309e-08,
     -4.382036018453353e-09, 9.14769958223679e-10, -2.5514193994946248e-11, -5.830772132550426e-11),
    (-0.001851851851851852, -0.003472222222222222, 0.0026455026455026454, -0.0009902263374485596,
     0.00020576131687242798, -4.018775720164609e-07, -1.8098550334489977e-05, 7.64916091608111e-06,
     -1.6120900894563446e-06, 4.647127802807434e-09, 1.378633446915721e-07, -5.752545603517705e-08,
     1.1951628599778148e-08, -1.7543241719747647e-11, -1.0091543710600413e-09),
    (0.004133597883597883, -0.0026813271604938273, 0.0007716049382716049, 2.0093878600823047e-06,
     -0.0001073665322636516, 5.2923448829120125e-05, -1.2760635188618728e-05, 3.423578734096138e-08,
     1.3721957309062934e-06, -6.298992138380055e-07, 1.4280614206064242e-07, -2.0477098421990866e-10,
     -1.409252991086752e-08, 6.228974084922022e-09),
    (0.0006494341563786008, 0.00022947209362139917, -0.0004691894943952557, 0.00026772063206283885,
     -7.561801671883977e-05, -2.396505113867297e-07, 1.1082654115347302e-05, -5.6749528269915965e-06,
     1.4230900732435883e-06, -2.7861080291528143e-11, -1.6958404091930278e-07, 8.099464905388083e-08),
    (-0.0008618882909167117, 0.0007840392217200666, -0.0002990724803031902, -1.4638452578843418e-06,
     6.641498215465122e-05, -3.968365047179435e-05, 1.1375726970678419e-05, 2.507497226237533e-10,
     -1.6954149536558305e-06, 8.907507532205309e-07, -2.292934834000805e-07),
    (-0.00033679855336635813, -6.972813758365857e-05, 0.0002772753244959392, -0.00019932570516188847,
     6.797780477937208e-05, 1.419062920643967e-07, -1.3594048189768693e-05, 8.018470256334202e-06,
     -2.291481176508095e-06),
    (0.0005313079364639922, -0.0005921664373536939, 0.0002708782096718045, 7.902353232660328e-07,
     -8.153969367561969e-05, 5.61168275310625e-05, -1.8329116582843375e-05),
    (0.00034436760689237765, 5.171790908260592e-05, -0.00033493161081142234, 0.0002812695154763237,
     -0.00010976582244684731),
    (-0.0006526239185953094, 0.0008394987206720873, -0.000438297098541721),
    (-0.0005967612901927463,),
)
_TEMME = tuple(tuple(reversed(row)) for row in _TEMME_D)  # highest power first, for Horner


# --- incomplete gamma --------------------------------------------------------------------------------------------

def _log1pmx(x: float, a: float, log_x: float) -> float:
    """``log(x/a) - (x - a)/a`` (``log1p(s) - s`` with ``s = (x - a)/a``), without cancellation near ``x = a``."""
    s = (x - a) / a
    if abs(s) >= 0.3:
        return log_x - math.log(a) - s
    t = s / (2.0 + s)  # log1p(s) = 2 atanh(t), and 2t - s = -s t
    t2 = t * t
    acc = 0.0
    for c in _ATANH_COEFFS:
        acc = acc * t2 + c
    return 2.0 * t * t2 * acc - s * t


def _stirlerr(a: float) -> float:
    """``log Γ(a) - [(a - 1/2) log a - a + log(2π)/2]``, to rounding for ``a >= 10`` (where it is used)."""
    r = 1.0 / (a * a)
    acc = 0.0
    for c in _STIRLING:
        acc = acc * r + c
    return acc / a


def _log_gamma_prefix(a: float, x: float, log_x: float) -> float:
    """``log D`` with ``D = x^a e^-x / Γ(a)``, the scale of both incomplete gamma functions (``x`` times the pdf)."""
    if a < 10.0:
        return a * log_x - x - math.lgamma(a)
    return a * _log1pmx(x, a, log_x) + 0.5 * (math.log(a) - _LOG_2PI) - _stirlerr(a)


def _gamma_p_series(a: float, x: float) -> float:
    """``Σ_n x^n / ((a+1)…(a+n))``, with ``P(a, x) = D / a · series``; converges fast for ``x < a + 1``."""
    total = term = 1.0
    ap = a
    for _ in range(_MAX_TERMS):
        ap += 1.0
        term *= x / ap
        total += term
        if term < total * _EPS:
            break
    return total


def _gamma_q_fraction(a: float, x: float) -> float:
    """Legendre's continued fraction by modified Lentz, with ``Q(a, x) = D · fraction``; for ``x >= a + 1``."""
    b = x + 1.0 - a
    c = 1.0 / _TINY
    d = 1.0 / b
    h = d
    for i in range(1, _MAX_TERMS):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        if abs(d) < _TINY:
            d = _TINY
        c = b + an / c
        if abs(c) < _TINY:
            c = _TINY
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS:
            break
    return h


def _gamma_temme(a: float, x: float, lmx: float) -> float:
    """The smaller of ``P(a, x)`` (``x < a``) and ``Q(a, x)`` (``x >= a``) by Temme's uniform expansion.

    ``Q = erfc(η sqrt(a/2)) / 2 + R`` and ``P = erfc(-η sqrt(a/2)) / 2 - R``, with ``η²/2 = -lmx`` (sign of
    ``x - a``) and ``R = exp(-a η²/2) / sqrt(2πa) Σ_k c_k(η) a^-k``.
    """
    eta = math.sqrt(-2.0 * lmx)
    if x < a:
        eta = -eta
    total = 0.0
    afac = 1.0
    inv_a = 1.0 / a
    for row in _TEMME:
        ck = 0.0
        for c in row:
            ck = ck * eta + c
        term = ck * afac
        total += term
        if abs(term) <= _EPS * abs(total):
            break
        afac *= inv_a
    r = math.exp(a * lmx) / (_SQRT_2PI * math.sqrt(a)) * total
    half_erfc = 0.5 * math.erfc(abs(eta) * math.sqrt(0.5 * a))
    return half_erfc + r if x >= a else half_erfc - r


def _gamma_log_tail(a: float, x: float, log_x: float, upper: bool) -> tuple[float, float]:
    """``(log T, log D)``: ``T = Q(a, x)`` if ``upper`` else ``P(a, x)``, ``D = x^a e^-x / Γ(a)``.

    Whichever of ``P``, ``Q`` is computed directly is the one its method gives to full relative precision; the
    other is its complement (then at least ~0.2, so the complement loses nothing that matters).
    """
    if a >= _TEMME_A and abs(x - a) < _TEMME_SIGMA * a:
        lmx = _log1pmx(x, a, log_x)
        if a * lmx > -700.0:  # else exp underflows: the series / fraction below work in logarithms
            small = _gamma_temme(a, x, lmx)
            log_d = a * lmx + 0.5 * (math.log(a) - _LOG_2PI) - _stirlerr(a)
            return (math.log(small) if (x >= a) == upper else _log1m(small)), log_d
    log_d = _log_gamma_prefix(a, x, log_x)
    if x < a + 1.0:
        log_p = log_d - math.log(a) + math.log(_gamma_p_series(a, x))
        return (_log1m(math.exp(log_p)) if upper else log_p), log_d
    log_q = log_d + math.log(_gamma_q_fraction(a, x))
    return (log_q if upper else _log1m(math.exp(log_q))), log_d


def _log1m(v: float) -> float:
    """``log(1 - v)``, ``-inf`` when ``v`` rounds to 1."""
    return math.log1p(-v) if v < 1.0 else -math.inf


def _gamma_step(u: float, a: float, upper: bool) -> tuple[float, float, float]:
    """``log T`` and its first two derivatives in ``u = log x`` (``T = Q`` if ``upper`` else ``P``)."""
    x = math.exp(u)
    log_t, log_d = _gamma_log_tail(a, x, u, upper)
    g = math.exp(log_d - log_t) if log_t > -math.inf else math.inf  # dP/du = D, so g = |d log T / du|
    d1 = -g if upper else g
    return log_t, d1, d1 * (a - x) - g * g  # dD/du = D (a - x)


def _gamma_start(a: float, prob: float, upper: bool) -> float:
    """Starting ``log x`` for ``P(a, x) = prob`` (``Q`` if ``upper``), ``0 < prob <= 1/2``."""
    if a < 1.0:  # Numerical Recipes' guesses: P ≈ t x^a for x < 1, Q ≈ (1 - t) e^(1-x) beyond
        t = 1.0 - a * (0.253 + a * 0.12)
        lower = 1.0 - prob if upper else prob
        if lower < t:
            return (math.log(lower) - math.log(t)) / a
        return math.log(1.0 - math.log(prob / (1.0 - t)))
    z = _norm_ppf_lower(prob)
    if upper:
        z = -z
    w = 1.0 - 1.0 / (9.0 * a) + z / (3.0 * math.sqrt(a))  # Wilson–Hilferty: (x/a)^(1/3) is nearly normal
    if not upper:
        power = (math.log(prob) + math.lgamma(a + 1.0)) / a  # P ≈ x^a / Γ(a+1) for x << a
        if w <= 0.0:
            return power
        if power < math.log(0.3 * a):
            return min(power, math.log(a) + 3.0 * math.log(w))
    return math.log(a) + 3.0 * math.log(w) if w > 0.0 else math.log(a)


@functools.lru_cache(maxsize=4096)
def _gamma_inv(a: float, prob: float, upper: bool) -> float:
    """``x`` with ``P(a, x) = prob`` (``Q(a, x) = prob`` if ``upper``), ``0 < prob < 1``.

    Cached (a pure function of its three arguments): one identification asks for the same χ² quantiles many
    times (the robust fit's calibration asks for ``χ²_ν``'s median and 90 % point at its bracket's ends at every
    iteration)."""
    if prob > 0.5:  # solve on the tail that holds at most 1/2; 1 - prob is exact here
        prob, upper = 1.0 - prob, not upper
    u = _gamma_start(a, prob, upper)
    # Halley converges cubically with a constant ~a in u: stopping at steps of 1e-6/sqrt(a) leaves ~1e-18
    u = _solve_log(_gamma_step, (a, upper), u, upper, math.log(prob), 1e-6 / math.sqrt(1.0 + a))
    return math.exp(u)


# --- normal and Student's t ------------------------------------------------------------------------------------

def _norm_ppf_lower(p: float) -> float:
    """Approximate standard normal quantile for ``0 < p <= 1/2`` (Acklam's rational fit, relative error 1.2e-9)."""
    if p < 0.02425:
        q = math.sqrt(-2.0 * math.log(p))
        return ((((((-7.784894002430293e-03 * q - 3.223964580411365e-01) * q - 2.400758277161838e+00) * q
                   - 2.549732539343734e+00) * q + 4.374664141464968e+00) * q + 2.938163982698783e+00)
                / ((((7.784695709041462e-03 * q + 3.224671290700398e-01) * q + 2.445134137142996e+00) * q
                    + 3.754408661907416e+00) * q + 1.0))
    q = p - 0.5  # exact
    r = q * q
    return ((((((-3.969683028665376e+01 * r + 2.209460984245205e+02) * r - 2.759285104469687e+02) * r
               + 1.383577518672690e+02) * r - 3.066479806614716e+01) * r + 2.506628277459239e+00) * q
            / (((((-5.447609879822406e+01 * r + 1.615858368580409e+02) * r - 1.556989798598866e+02) * r
                 + 6.680131188771972e+01) * r - 1.328068155288572e+01) * r + 1.0))


def _norm_isf(p: float, c: float) -> float:
    """``w >= 0`` with ``P(Z > w) = p`` and ``P(0 < Z < w) = c = 1/2 - p`` (both passed accurately).

    Acklam's fit refined by two Halley steps on ``erfc`` (``p < 1/4``) or ``erf``, each to full relative precision
    on its side.
    """
    w = -_norm_ppf_lower(p)
    for _ in range(2):
        if p < 0.25:
            u = (p - 0.5 * math.erfc(w / _SQRT2)) * _SQRT_2PI * math.exp(0.5 * w * w)
        else:
            u = (0.5 * math.erf(w / _SQRT2) - c) * _SQRT_2PI * math.exp(0.5 * w * w)
        w -= u / (1.0 + 0.5 * w * u)
    return w


def _t_fisher(w: float, nu: float) -> float:
    """Fisher's (1926) expansion of the t quantile around the normal quantile ``w``, to ``ν^-5`` (A&S 26.7.5)."""
    w2 = w * w
    g1 = (w2 + 1.0) * w / 4.0
    g2 = ((5.0 * w2 + 16.0) * w2 + 3.0) * w / 96.0
    g3 = (((3.0 * w2 + 19.0) * w2 + 17.0) * w2 - 15.0) * w / 384.0
    g4 = ((((79.0 * w2 + 776.0) * w2 + 1482.0) * w2 - 1920.0) * w2 - 945.0) * w / 92160.0
    g5 = (((((27.0 * w2 + 339.0) * w2 + 930.0) * w2 - 1782.0) * w2 - 765.0) * w2 + 17955.0) * w / 368640.0
    r = 1.0 / nu
    return w + r * (g1 + r * (g2 + r * (g3 + r * (g4 + r * g5))))


def _t_log_scale(nu: float) -> float:
    """``log(Γ((ν+1)/2) / (Γ(ν/2) sqrt(νπ)))``, the log density at 0, without cancellation for large ``ν``."""
    n = 0.5 * nu
    if n < 10.0:
        return math.lgamma(n + 0.5) - math.lgamma(n) - 0.5 * (math.log(nu) + _LOG_PI)
    # log Γ(n + 1/2) - log Γ(n) = log(n)/2 + n (log1p(1/2n) - 1/2n) + stirlerr(n + 1/2) - stirlerr(n)
    return (n * _log1pmx(n + 0.5, n, math.log(n + 0.5)) + _stirlerr(n + 0.5) - _stirlerr(n)
            - 0.5 * (_LOG2 + _LOG_PI))


def _beta_fraction(a: float, b: float, x: float) -> float:
    """Continued fraction (modified Lentz) with ``I_x(a, b) = x^a (1-x)^b / (a B(a, b)) · fraction``.

    Converges fast for ``x < (a + 1) / (a + b + 2)``.
    """
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c = 1.0
    d = 1.0 - qab * x / qap
    if abs(d) < _TINY:
        d = _TINY
    d = 1.0 / d
    h = d
    for m in range(1, _MAX_TERMS):
        m2 = 2.0 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        if abs(d) < _TINY:
            d = _TINY
        c = 1.0 + aa / c
        if abs(c) < _TINY:
            c = _TINY
        d = 1.0 / d
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        if abs(d) < _TINY:
            d = _TINY
        c = 1.0 + aa / c
        if abs(c) < _TINY:
            c = _TINY
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS:
            break
    return h


def _t_step(u: float, nu: float, log_f0: float, upper: bool) -> tuple[float, float, float]:
    """``log T`` and its first two derivatives in ``u = log t`` (``t > 0``).

    ``T = P(T_ν > t)`` if ``upper`` else ``P(0 < T_ν < t)``. With ``g = t f(t)``, ``x = ν/(ν + t²)`` and
    ``y = 1 - x``: the central part is ``I_y(1/2, ν/2) / 2 = g · fraction`` and the tail ``I_x(ν/2, 1/2) / 2 =
    g · fraction / ν``.
    """
    log_r = u - 0.5 * math.log(nu)  # r = t / sqrt(ν)
    if log_r > 300.0:  # t² / ν would overflow; to rounding r² + 1 = r²
        log1p_r2 = 2.0 * log_r
        x, y, h = math.exp(-log1p_r2), 1.0, -nu
    else:
        r2 = math.exp(2.0 * log_r)
        log1p_r2 = math.log1p(r2)
        x = 1.0 / (1.0 + r2)
        y = r2 * x
        t2 = math.exp(2.0 * u)
        h = nu * (1.0 - t2) / (nu + t2)  # d log g / du
    log_g = u - 0.5 * (nu + 1.0) * log1p_r2 + log_f0
    if y * (nu + 5.0) < 3.0:  # y < (a + 1) / (a + b + 2) for I_y(1/2, ν/2)
        log_c = log_g + math.log(_beta_fraction(0.5, 0.5 * nu, y))
        log_t = _log1m(2.0 * math.exp(log_c)) - _LOG2 if upper else log_c
    else:
        log_p = log_g + math.log(_beta_fraction(0.5 * nu, 0.5, x) / nu)
        log_t = log_p if upper else _log1m(2.0 * math.exp(log_p)) - _LOG2
    g = math.exp(log_g - log_t) if log_t > -math.inf else math.inf  # |d log T / du|
    d1 = -g if upper else g
    return log_t, d1, d1 * h - g * g


def _t_start(p: float, nu: float) -> float:
    """Starting ``log t`` for the upper ``p`` point of Student's t, ``0 < p <= 1/2``: Hill (1970, CACM 396)."""
    pp = 2.0 * p  # two-sided
    if nu < 1.0:  # tail ≈ C t^-ν
        return -math.log(pp) / nu
    a = 1.0 / (nu - 0.5)
    b = 48.0 / (a * a)
    c = ((20700.0 * a / b - 98.0) * a - 16.0) * a + 96.36
    d = ((94.5 / (b + c) - 3.0) / b + 1.0) * math.sqrt(a * math.pi / 2.0) * nu
    log_y = 2.0 / nu * math.log(d * pp)
    if log_y < -700.0:  # far tail: t ≈ sqrt(ν / y)
        return 0.5 * (math.log(nu) - log_y)
    y = math.exp(log_y)
    if y > 0.05 + a:  # asymptotic inverse expansion about the normal
        x = _norm_ppf_lower(p)
        y = x * x
        if nu < 5.0:
            c += 0.3 * (nu - 4.5) * (x + 0.6)
        c = (((0.05 * d * x - 5.0) * x - 7.0) * x - 2.0) * x + b + c
        y = (((((0.4 * y + 6.3) * y + 36.0) * y + 94.5) / c - y - 3.0) / b + 1.0) * x
        y = math.expm1(a * y * y)
    else:
        y = ((1.0 / (((nu + 6.0) / (nu * y) - 0.089 * d - 0.822) * (nu + 2.0) * 3.0) + 0.5 / (nu + 4.0)) * y
             - 1.0) * (nu + 1.0) / (nu + 2.0) + 1.0 / y
    return 0.5 * (math.log(nu) + math.log(y))


# --- root finding ------------------------------------------------------------------------------------------------

def _solve_log(step_fn: Callable[..., tuple[float, float, float]], args: tuple, u: float, upper: bool,
               log_target: float, tol: float) -> float:
    """Solve ``log T(u) = log_target`` by Halley's method, ``step_fn(u, *args)`` giving ``log T`` and its first
    two derivatives; ``T`` increases with ``u`` (decreases if ``upper``).

    Here ``u`` is the log of a gamma or |t| variable, whose densities are log-concave in ``u``, so ``log T`` is
    concave and Newton converges from any start; Halley's correction is applied when modest, overshoot past a
    known bracket bisects it, and steps are capped at 50 (a factor e^50).
    """
    lo, hi = -math.inf, math.inf
    for _ in range(_MAX_STEPS):
        log_t, d1, d2 = step_fn(u, *args)
        r = log_t - log_target
        if r == 0.0:
            return u
        if (r > 0.0) != upper:
            hi = u
        else:
            lo = u
        if math.isfinite(r) and math.isfinite(d1) and d1 != 0.0:
            step = -r / d1
            corr = 1.0 + 0.5 * step * d2 / d1
            if 0.5 < corr < 2.0:
                step /= corr
            if abs(step) <= tol:
                return u + step
            step = max(-50.0, min(50.0, step))
        else:  # T under- or overflowed: head for the root
            step = 8.0 if (r < 0.0) != upper else -8.0
        new = u + step
        if not lo < new < hi:
            new = 0.5 * (lo + hi)
        if new == u:
            return u
        u = new
    return u


# --- public ------------------------------------------------------------------------------------------------------

def _probability(value: float, name: str) -> float:
    value = float(value)
    if math.isnan(value):
        raise ValueError(f"{name} must be a probability in [0, 1], got nan")
    return value


def _positive(value: float, name: str, allow_inf: bool = False) -> float:
    value = float(value)
    if not value > 0.0 or (value == math.inf and not allow_inf):
        kind = "positive" if allow_inf else "positive and finite"
        raise ValueError(f"{name} must be {kind}, got {value!r}")
    return value


def chi2_ppf(q: float, nu: float) -> float:
    """Lower-tail quantile of the χ² distribution: ``x`` with ``P(χ²_ν <= x) = q``.

    Equal to ``2 * scipy.special.gammaincinv(nu / 2, q)``.

    Parameters
    ----------
    q
        Probability; ``q <= 0`` gives 0 and ``q >= 1`` gives infinity.
    nu
        Degrees of freedom, positive and finite (fractional allowed).

    Returns
    -------
    float
        The quantile.

    Raises
    ------
    ValueError
        If ``q`` is nan or ``nu`` is not a positive finite number.
    """
    q, nu = _probability(q, "q"), _positive(nu, "nu")
    if q <= 0.0:
        return 0.0
    if q >= 1.0:
        return math.inf
    return 2.0 * _gamma_inv(0.5 * nu, q, False)


def chi2_isf(p: float, nu: float) -> float:
    """Upper-tail quantile of the χ² distribution: ``x`` with ``P(χ²_ν > x) = p``.

    Equal to ``2 * scipy.special.gammainccinv(nu / 2, p)``. Solved on the upper tail itself, so it keeps its
    relative accuracy for tiny ``p``.

    Parameters
    ----------
    p
        Probability; ``p <= 0`` gives infinity and ``p >= 1`` gives 0.
    nu
        Degrees of freedom, positive and finite (fractional allowed).

    Returns
    -------
    float
        The quantile.

    Raises
    ------
    ValueError
        If ``p`` is nan or ``nu`` is not a positive finite number.
    """
    p, nu = _probability(p, "p"), _positive(nu, "nu")
    if p <= 0.0:
        return math.inf
    if p >= 1.0:
        return 0.0
    return 2.0 * _gamma_inv(0.5 * nu, p, True)


def gamma_median(k: float) -> float:
    """Median of the Gamma(k, 1) distribution (``scipy.special.gammaincinv(k, 0.5)``).

    Parameters
    ----------
    k
        Shape, positive and finite.

    Returns
    -------
    float
        The median.

    Raises
    ------
    ValueError
        If ``k`` is not a positive finite number.
    """
    return _gamma_inv(_positive(k, "k"), 0.5, False)


def t_ppf(q: float, df: float) -> float:
    """Quantile of Student's t distribution: ``t`` with ``P(T_df <= t) = q``.

    Equal to ``scipy.special.stdtrit(df, q)``.

    Parameters
    ----------
    q
        Probability; ``q <= 0`` gives -infinity, ``q >= 1`` infinity and ``q = 0.5`` exactly 0.
    df
        Degrees of freedom, positive (fractional allowed); infinity gives the normal quantile.

    Returns
    -------
    float
        The quantile.

    Raises
    ------
    ValueError
        If ``q`` is nan or ``df`` is not positive.
    """
    q, df = _probability(q, "q"), _positive(df, "df", allow_inf=True)
    if q <= 0.0:
        return -math.inf
    if q >= 1.0:
        return math.inf
    if q == 0.5:
        return 0.0
    # p = P(T > |t|) and c = P(0 < T < |t|) = 1/2 - p: each exact, or (c for q < 1/4, when it is >= 1/4) to rounding
    if q > 0.5:
        sign, p, c = 1.0, 1.0 - q, q - 0.5
    else:
        sign, p, c = -1.0, q, 0.5 - q
    if df >= _FISHER_DF:
        w = _norm_isf(p, c)
        if df == math.inf:
            return sign * w
        if w <= _FISHER_Z * math.sqrt(df):
            return sign * _t_fisher(w, df)
    if df == 1.0:  # Cauchy
        return sign * (math.tan(math.pi * c) if c <= 0.25 else 1.0 / math.tan(math.pi * p))
    if df == 2.0:  # F(t) = 1/2 + t / (2 sqrt(2 + t²))
        return sign * _SQRT2 * c / math.sqrt(p * (1.0 - p))
    upper = p < 0.25  # solve on the smaller of the tail and the central part
    u = _solve_log(_t_step, (df, _t_log_scale(df), upper), _t_start(p, df), upper,
                   math.log(p if upper else c), 1e-6)
    return sign * (math.exp(u) if u < 709.0 else math.inf)  # only df < 1 and p < 1e-300 get that far
