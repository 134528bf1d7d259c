"""Per-band estimates of a connection's complex stiffness (ISO 10846 style), and the frequency-trend check.

A band estimate is the whole-band estimator with a piecewise-constant model: in band ``b`` each connection's
dynamic stiffness is one complex constant ``c_b = k_b + i h_b`` (``k`` the storage stiffness ``Re k``, ``h = Im k``,
loss factor ``η = h / k``). All bands are fitted jointly, with the same weights, the same screening (entries where
linearisation fails, sensitive lines, the robust step) and one noise calibration — the noise scale and the
adjacent-line correlation are estimated once over the residuals of every band (pooled) and applied to each band,
so that a band with few lines still gets an interval with the pooled degrees of freedom. Those residuals are taken
about a quadratic in log ω within each band (:func:`within_band_noise`), not about the band's constant: the change
of ``c(ω)`` across a band is what the band value averages, not noise. The bands' parameters are disjoint, so each
band's value is exactly the weighted least-squares value over its own lines.

The *true band value* a band estimate targets is the same linear estimator applied to the exact ``c(ω)``:
``c_b = (Σ_n h_n F_n)⁻¹ Σ_n h_n F_n c(ω_n)`` over the band's used lines, with ``F_n = Bᵀ W_n B`` the line's
information and ``h_n`` its robust factor (:meth:`BandSet.true_values`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from frfid.engine.bandspec import R10, Band, band_index, edge_bands, make_bands, parse_bands, standard_bands
from frfid.engine.fit import (
    FitResult,
    LineStats,
    Model,
    ar1_inflation,
    fit_part,
    fitted_share,
    lag1,
    model_c,
    noise_scale2,
    normalised,
    residual_chi2,
    residuals,
)
from frfid.engine.hac import empirical_covariance
from frfid.engine.lines import Lines
from frfid.engine.quantiles import chi2_isf, t_ppf
from frfid.engine.result import Estimate, _num
from frfid.engine.screen import MIN_LINES
from frfid.engine.screened import screened_fit
from frfid.engine.wholeband import Fitted
from frfid.errors import InputError

__all__ = ["R10", "Band", "BandEstimate", "BandSet", "band_index", "band_parameters", "edge_bands", "estimate_bands",
           "fit_bands", "make_bands", "parse_bands", "piecewise_model", "standard_bands", "trend_check",
           "trend_stage"]

MIN_BAND_LINES = 5
"""Fewest usable lines a band estimate is made from (ISO 10846 asks for at least five narrow-band lines)."""
MISFIT_PVALUE = 1e-3
"""A band whose residuals exceed the pooled noise with a tail probability below this …"""
MISFIT_SCALE = 2.0
"""… and whose residual scale exceeds the pooled noise scale by more than this factor (4× in power) is flagged as
a misfit: a band value is an average, and a smooth change within the band (a viscous damper's Im k = ωd doubles
across an octave) is what it averages, not a misfit."""
TREND_PVALUE = 1e-3
"""The frequency-trend warning needs band values this unlikely under a constant parameter (χ² test)."""
TREND_MIN_SPREAD = 0.02
"""… and a band value that differs from the constant by at least this fraction beyond its own 95 % interval (a
practical, not only statistical, difference: exact data differ in round-off only)."""


# ---------------------------------------------------------------------------------------------------- models
def piecewise_model(bands_of: Callable[[np.ndarray], np.ndarray], nb: int, im_power: int = 0,
                    global_re: Callable[[np.ndarray], np.ndarray] | None = None) -> Model:
    """A model with one complex constant per band: ``Re c = k_b``, ``Im c = ω^p h_b`` (``p = im_power``).

    ``global_re`` adds real basis columns shared by every band (e.g. ``−ω²`` for a mass).
    """

    def one_hot(w: np.ndarray) -> np.ndarray:
        idx = bands_of(w)
        out = np.zeros((w.size, nb))
        live = idx >= 0
        out[np.nonzero(live)[0], idx[live]] = 1.0
        return out

    def re(w: np.ndarray) -> np.ndarray:
        return one_hot(w) if global_re is None else np.column_stack([one_hot(w), global_re(w)])

    def im(w: np.ndarray) -> np.ndarray:
        return one_hot(w) * (w[:, None] ** im_power)

    n_extra = 0 if global_re is None else 1
    return Model("bands", tuple(f"k[{b}]" for b in range(nb + n_extra)), tuple(f"h[{b}]" for b in range(nb)),
                 re, im)


# ---------------------------------------------------------------------------------------------------- results
@dataclass
class BandEstimate:
    """One band's estimate for one connection (SI).

    Attributes
    ----------
    band
        The band.
    lines_total, lines_used
        Lines of the grid in the band; lines the estimate rests on.
    status
        ``"ok"``, ``"weakly_determined"`` (estimated on thin evidence: most lines left out, a variance resting on
        the pooled noise scale, or a wide interval; the reason says which), ``"too_few_lines"``,
        ``"not_determined"`` or ``"misfit"``.
    reason
        Why the status is not ``"ok"`` (empty otherwise).
    parameters
        ``stiffness`` (Re k, N/m), ``loss_factor`` (η = Im k / Re k), ``magnitude`` (|k|, N/m), ``level``
        (L_k = 20 log10(|k| / 1 N/m), dB), ``damping`` (equivalent viscous Im k / ω at the exact centre,
        N s/m), ``imag`` (Im k, N/m); empty when the band is not estimated.
    partial
        The data cover only part of the band.
    """

    band: Band
    lines_total: int
    lines_used: int
    status: str
    reason: str
    parameters: dict[str, Estimate] = field(default_factory=dict)
    partial: bool = False

    def to_dict(self) -> dict[str, Any]:
        b = self.band
        return _num({"f_lo": b.lo, "f_hi": b.hi, "f_centre": b.centre, "f_nominal": b.nominal,
                     "lines_total": self.lines_total, "lines_used": self.lines_used, "partial": self.partial,
                     "status": self.status, "reason": self.reason,
                     "parameters": {k: v.to_dict() for k, v in self.parameters.items()}})


BAND_UNITS = {"stiffness": "N/m", "imag": "N/m", "magnitude": "N/m", "damping": "N s/m", "loss_factor": "1",
              "level": "dB re 1 N/m"}


@dataclass
class BandSet:
    """Per-band estimates of every connection, and what the intervals rest on.

    Attributes
    ----------
    kind
        ``"third-octave"``, ``"octave"`` or ``"edges"``.
    bands
        The bands, low to high.
    estimates
        ``{connection name: [BandEstimate per band]}``.
    noise_scale
        Pooled noise scale (real and imaginary parts) over every band's residuals about a quadratic in log ω
        within the band (:func:`within_band_noise`).
    n_eff, dof
        Effective number of lines behind the pooled scale (lines over the adjacent-line inflation of those
        residuals), and the intervals' degrees of freedom (``n_eff`` less the quadratics' coefficients).
    """

    kind: str
    bands: list[Band]
    estimates: dict[str, list[BandEstimate]]
    noise_scale: tuple[float, float]
    n_eff: float
    dof: float
    confidence: float
    _stats: LineStats | None = field(default=None, repr=False)
    _h: np.ndarray | None = field(default=None, repr=False)
    _index: np.ndarray | None = field(default=None, repr=False)
    _names: tuple[str, ...] = ()
    _line_index: np.ndarray | None = field(default=None, repr=False)
    _B: np.ndarray | None = field(default=None, repr=False)

    def true_values(self, laws: Sequence[Callable[[np.ndarray], np.ndarray]]) -> np.ndarray:
        """What each band estimate targets for exact connection stiffness laws ``k_e(ω)`` (complex N/m).

        Returns
        -------
        ``(n_bands, E)`` complex: the fit's weighted average of ``k_e(ω)`` over the band's used lines
        (NaN for bands without used lines).
        """
        ls, h, idx = self._stats, self._h, self._index
        if ls is None or h is None or idx is None:
            raise ValueError("no fit state kept")
        c = np.column_stack([np.asarray(law(ls.omega), dtype=complex) for law in laws])  # (n, E)
        E = c.shape[1]
        out = np.full((len(self.bands), E), np.nan, dtype=complex)
        for g in ls.groups:
            gi = list(g)
            Fg = ls.group_block(ls.F, g)  # (n, k, k)
            for b in range(len(self.bands)):
                sel = (idx == b) & (h > 0)
                if not sel.any():
                    continue
                N = np.einsum("n,nij->ij", h[sel], Fg[sel])
                r = np.einsum("n,nij,nj->i", h[sel], Fg[sel], c[sel][:, gi])
                try:
                    out[b, gi] = np.linalg.solve(N, r)
                except np.linalg.LinAlgError:
                    pass
        return out

    def to_dict(self) -> dict[str, Any]:
        return _num({"kind": self.kind, "noise_scale": list(self.noise_scale), "n_eff": self.n_eff,
                     "dof": self.dof, "confidence": self.confidence, "units": dict(BAND_UNITS),
                     "connections": {k: [b.to_dict() for b in v] for k, v in self.estimates.items()}})


def band_parameters(k: float, h: float, vk: float, vh: float, ckh: float, omega_c: float,
                    tq: float) -> dict[str, Estimate]:
    """Derived band parameters from ``Re k``, ``Im k`` and their (co)variances (SI): first-order (delta-method)
    intervals, except for ``|k|`` and ``L_k``, whose interval comes from ``log |k|`` (``|k| · e^{±t r}``,
    ``r`` the relative standard error): it stays positive however wide, and ``L_k``'s is its image in dB."""
    mag = math.hypot(k, h)
    out = {"stiffness": Estimate.of(k, vk, tq), "imag": Estimate.of(h, vh, tq)}
    if k != 0:
        eta = h / k
        out["loss_factor"] = Estimate.of(eta, (vh - 2 * eta * ckh + eta**2 * vk) / k**2, tq)
    else:
        out["loss_factor"] = Estimate.of(math.nan, math.inf, tq)
    if mag > 0:
        vm = (k * k * vk + 2 * k * h * ckh + h * h * vh) / mag**2
        m = Estimate.of(mag, vm, tq)
        c = 20.0 / math.log(10.0)
        level = Estimate.of(20.0 * math.log10(mag), c * c * vm / mag**2, tq)
        if math.isfinite(m.std_error):
            r = tq * m.std_error / mag
            m = Estimate(mag, m.std_error, (mag * math.exp(-r), mag * math.exp(r)), m.dof)
        out["magnitude"], out["level"] = m, level
    else:
        out["magnitude"] = Estimate.of(0.0, math.inf, tq)
        out["level"] = Estimate.of(-math.inf, math.inf, tq)
    out["damping"] = Estimate.of(h / omega_c, vh / omega_c**2, tq)
    return out


def undetermined_reason(params: dict[str, Estimate]) -> str:
    """Why a band's estimate says nothing (empty when it does): its Re k interval half-width beyond the band's
    |k| — the interval then runs from about 0 to twice the value, or past it."""
    k, mag = params["stiffness"], params["magnitude"]
    half = (k.ci[1] - k.ci[0]) / 2
    if math.isfinite(half) and half > mag.value:
        return (f"the Re k interval (±{half:.3g} N/m) exceeds the band's |k| ({mag.value:.3g} N/m): the lines in "
                "this band do not determine the connection")
    return ""


# ---------------------------------------------------------------------------------------------------- the fit
def fit_bands(lines: Lines, cand: np.ndarray, bands: list[Band], kind: str, names: Sequence[str],
              confidence: float, robust: bool, freq: np.ndarray,
              thresholds: np.ndarray | None = None, covariance: str = "empirical",
              min_lags: int = 0) -> tuple[BandSet, list[str]]:
    """Per-band estimates of every connection (see the module notes).

    Parameters
    ----------
    lines
        The pass over the lines (:class:`frfid.engine.lines.Lines`).
    cand
        Candidate lines over ``lines.ok`` (the user's band and exclusions applied).
    bands
        The bands.
    kind
        Their kind, for the report.
    names
        Connection names, in the fit's order.
    confidence
        Interval level.
    robust
        Robust step as in the whole-band fit.
    freq
        Hz, every line of the grid.
    thresholds
        Per connection, the linearity thresholds the whole-band fit chose (applied with this fit's own noise
        scale); None: choose them here.
    covariance
        ``"empirical"``: each band's variance from its own residual level about the within-band polynomials
        (the lag-0 sum of its scores, made unbiased under the noise model) times the inflation that the lag
        correlations pooled over every band give the band's weights (:mod:`frfid.engine.hac`, its notes: a
        band's own sum over lags collapsed on short bands); ``"model"``: the pooled noise scale and AR(1)
        inflation.
    min_lags
        The lags over which the analysis window correlates neighbouring lines (:func:`frfid.windows.
        correlation_lags`): the pooled lag correlations are taken over at least these, of either sign. Chosen
        from the residuals alone, one lag or none missed the negative second-lag correlation of Hann frames
        (after the smoothing is undone).

    Returns
    -------
    bands, warnings
    """
    ok = lines.ok
    nb = len(bands)
    idx_all = band_index(freq, bands)
    idx = idx_all[ok]
    edges_w = np.array([2 * np.pi * b.lo for b in bands] + [2 * np.pi * bands[-1].hi])

    def bands_of(w: np.ndarray) -> np.ndarray:
        if w.shape == lines.omega[ok].shape and np.array_equal(w, lines.omega[ok]):
            return idx
        j = np.searchsorted(edges_w, w, side="right") - 1
        j[w == edges_w[-1]] = nb - 1
        return np.where((j >= 0) & (j < nb), j, -1)

    mdl = piecewise_model(bands_of, nb)
    in_band = cand & (idx >= 0)
    total = np.bincount(idx_all[idx_all >= 0], minlength=nb)
    warnings: list[str] = []
    E = len(names)
    # a band the lines considered reach only in part (the data's or the user's band ends inside it)
    f_c = freq[ok][cand]
    step = float(np.median(np.diff(f_c))) if f_c.size > 1 else 0.0
    partial = [bool(b.lo < f_c.min() - step or b.hi > f_c.max() + step) for b in bands]
    if in_band.sum() < MIN_LINES:
        est = {n: [BandEstimate(b, int(total[i]), 0, "too_few_lines", "no usable line in the band",
                                partial=partial[i]) for i, b in enumerate(bands)] for n in names}
        return BandSet(kind, bands, est, (math.nan, math.nan), 0.0, 0.0, confidence, _names=tuple(names)), warnings
    scr = screened_fit(lines, mdl, in_band, robust, warnings, thresholds)
    fit, ls = scr.fit, scr.stats
    # the noise from residuals about a smooth curve within each band, not about the band's constant
    wb = within_band_noise(ls, lines.patterns.B, fit.h, idx, ok, edges_w)
    fit = _rescaled(fit, wb)
    pooled = fit  # the pooled noise scale's covariance: for bands too short for their own
    if covariance == "empirical" and wb.resid is not None:
        fit = empirical_covariance(ls, lines.patterns.B, mdl, fit, ok, wb.resid, wb.basis, wb.ninv, min_lags,
                                   idx)
    used_line = fit.h > 0
    has_info = ls.diag_F > 0  # (n, E)
    n_used = np.zeros((nb, E), dtype=int)
    for e in range(E):
        sel = used_line & has_info[:, e] & (idx >= 0)
        n_used[:, e] = np.bincount(idx[sel], minlength=nb)
    n_par = 2 * wb.n_par  # the noise scale's degrees of freedom: the polynomials' coefficients removed
    dof = max(fit.n_eff - n_par, 1.0)
    bf = _BandFit(fit, pooled, wb, scr.undetermined, idx, used_line, np.sum(ls.w * ls.var, axis=1) / 2.0,
                  float(t_ppf(0.5 + confidence / 2.0, dof)), confidence, E)
    cand_count = np.bincount(idx[in_band], minlength=nb)
    estimates = {name: [bf.row(b, band, e, int(n_used[b, e]), int(total[b]), partial[b], int(cand_count[b]))
                        for b, band in enumerate(bands)] for e, name in enumerate(names)}
    bs = BandSet(kind, bands, estimates, (fit.s_re, fit.s_im), float(fit.n_eff), float(dof), confidence,
                 ls, fit.h.copy(), idx, tuple(names), ok, lines.patterns.B)
    return bs, warnings


@dataclass
class _BandFit:
    """The band fit's pieces one band's estimate is read from (:meth:`row`)."""

    fit: FitResult
    """With each band's own (residual-based) covariance where asked for."""
    pooled: FitResult
    """With the pooled noise scale's covariance (for bands too short for their own)."""
    wb: WithinBand
    undetermined: np.ndarray
    idx: np.ndarray
    used_line: np.ndarray
    expected: np.ndarray
    """Per line, the unit-scale expectation of its residual power."""
    tq: float
    confidence: float
    n_conn: int

    def row(self, b: int, band: Band, e: int, nu_b: int, total: int, partial: bool,
            candidates: int | None = None) -> BandEstimate:
        """Band ``b``'s estimate of connection ``e`` (``nu_b`` its usable lines, ``total`` the grid's,
        ``candidates`` those the user's band and exclusions left)."""
        if nu_b < MIN_BAND_LINES:
            return BandEstimate(band, total, nu_b, "too_few_lines",
                                f"{nu_b} usable line(s), fewer than {MIN_BAND_LINES}: not estimated", partial=partial)
        fit, i = self.fit, b * self.n_conn + e
        # the band's own variance: its effective lines less the polynomial's coefficients
        nu_own = (min(fit.dof_re[i], fit.dof_im[i]) - float(self.wb.n_coef[b, e])
                  if fit.dof_re is not None and fit.dof_im is not None else 0.0)
        own = nu_own >= OWN_VARIANCE_DOF
        src = fit if own else self.pooled
        tq_b = float(t_ppf(0.5 + self.confidence / 2.0, nu_own)) if own else self.tq
        params = band_parameters(float(fit.theta_re[b, e]), float(fit.theta_im[b, e]), float(src.cov_re[i, i]),
                                 float(src.cov_im[i, i]), float(src.cov_x[i, i]), 2 * np.pi * band.centre, tq_b)
        status, reason = "ok", ""
        if self.undetermined[e] or not np.isfinite(params["stiffness"].std_error) \
                or (params["stiffness"].std_error == 0 and fit.s_re > 0):
            status, reason = "not_determined", "the lines in this band do not determine the connection"
        elif why := undetermined_reason(params):
            status, reason = "not_determined", why
        else:
            ratio, nu = self.misfit(b, e, nu_b)
            if ratio > MISFIT_SCALE**2 and ratio > chi2_isf(MISFIT_PVALUE, nu) / nu:
                status = "misfit"
                reason = (f"residuals {math.sqrt(ratio):.3g}× the pooled noise: one constant does not describe "
                          "this band (a resonance of the connection, or a sharp change with frequency); the "
                          "interval may not be honest")
        if status == "ok":
            status, reason = self.thin(params, tq_b, own, nu_own, nu_b, candidates)
        return BandEstimate(band, total, nu_b, status, reason, params, partial)

    @staticmethod
    def thin(params: dict[str, Estimate], tq: float, own: bool, nu_own: float, nu_b: int,
             candidates: int | None) -> tuple[str, str]:
        """``("weakly_determined", why)`` when the band's evidence is thin — most of its lines left out as sensitive
        (resonances of the structure: the lines that remain need not represent it), its variance resting on the
        noise scale pooled over all bands (too few effective lines of its own), or an interval wider than ±50 %
        of the stiffness —, else ``("ok", "")``."""
        why = []
        if candidates and nu_b < THIN_SHARE * candidates:
            why.append(f"{candidates - nu_b} of its {candidates} lines left out (sensitive, leakage, outliers): the "
                       "remaining lines may not represent the band")
        if not own:
            why.append(f"its own lines give its variance only {max(nu_own, 0.0):.3g} effective degrees of freedom: "
                       "the interval rests on the noise scale pooled over all bands")
        if params["stiffness"].std_error * tq > 0.5 * abs(params["stiffness"].value):
            why.append("the stiffness interval is wider than ±50 % of the estimate")
        return ("weakly_determined", "weakly determined: " + "; ".join(why)) if why else ("ok", "")

    def misfit(self, b: int, e: int, nu_b: int) -> tuple[float, float]:
        """Band ``b``'s residual power about its smooth curve over the pooled noise's expectation (the
        polynomial's share removed), and that ratio's degrees of freedom."""
        fit, n_coef = self.fit, float(self.wb.n_coef[b, e])
        sel = (self.idx == b) & self.used_line
        parts = (fit.s_re > 0) + (fit.s_im > 0)
        ex = float(np.sum(fit.h[sel] * self.expected[sel])) * parts
        kept = max(1.0 - n_coef / nu_b, 1.0 / nu_b)  # the polynomial's share removed
        ratio = float(np.sum(fit.h[sel] * self.wb.q[sel])) / (ex * kept) if ex > 0 else 0.0
        nu = max((nu_b / max(fit.inflation, 1.0) - n_coef) * parts, 1.0)
        return ratio, nu


THIN_SHARE = 0.5
"""A band whose usable lines are fewer than this share of its candidate lines is weakly determined."""
OWN_VARIANCE_DOF = 8.0
"""A band whose own residual-based variance rests on at least this many effective lines gets it (and Student's
t on them); shorter bands keep the variance from the noise scale pooled over all bands."""

TREND_DEGREE = 2
"""Degree of the polynomial in log ω fitted within each band for the noise scale (fewer where a band has few
lines: a band with ``m`` used lines gets degree ``min(TREND_DEGREE, (m − 1) // 3)``)."""


@dataclass
class WithinBand:
    """Residuals about a low-order polynomial in log ω within each band (:func:`within_band_noise`)."""

    s_re: float
    s_im: float
    """Noise scales of the real and imaginary parts (unit-scale model → data)."""
    rho: float
    """Lag-1 correlation of adjacent lines' residuals, corrected for the fitted coefficients, in [0, 0.98]."""
    n_par: int
    """Polynomial coefficients per part (all bands and connections): the noise scale's lost degrees of freedom."""
    q: np.ndarray
    """Per line, normalised residual power ``χ_re/s_re² + χ_im/s_im²`` (expectation ≈ ``parts · expected``)."""
    n_coef: np.ndarray
    """Coefficients per band and connection (degree + 1; 0 for a band without used lines)."""
    resid: np.ndarray | None = None
    """The residuals about the polynomials, complex ``(n, T)``."""
    basis: np.ndarray | None = None
    """The polynomials' basis ``(n, n_coef)`` (for the residuals' leverage)."""
    ninv: tuple[np.ndarray, np.ndarray] | None = None
    """Inverse normal matrices of the polynomials' fit (real and imaginary part), with the band fit's ``h``."""

    @property
    def inflation(self) -> float:
        return ar1_inflation(self.rho)[1]


def within_band_noise(ls: LineStats, B: np.ndarray, h: np.ndarray, idx: np.ndarray, line_index: np.ndarray,
                      edges_w: np.ndarray) -> WithinBand:
    """Noise scales and adjacent-line correlation from the residuals about a low-order polynomial in log ω
    within each band, with the band fit's lines and robust factors ``h``.

    The band value is the fit's weighted average of ``c(ω)`` over the band (a linear estimator: its covariance
    is ``s² N⁻¹ M N⁻¹`` whatever ``c(ω)`` does inside the band), but residuals about that constant also hold the
    change of ``c`` across the band: pooled over the bands, that change enters the noise scale (by ~13 % in s²
    on a Zener mount at 2 % noise) and, being smooth, the adjacent-line correlation — both widen every band's
    interval. Residuals about a polynomial of degree :data:`TREND_DEGREE` in ``log ω`` per band (lower in bands
    with few lines) hold the noise and, to second order, nothing of a smooth ``c(ω)``. The polynomial's
    coefficients bias the residuals' lag-1 correlation by about ``−p / (N − p)`` (``p`` coefficients, ``N``
    residual components; a smooth regressor's leverage is nearly the same on adjacent lines), which is added back.

    Parameters
    ----------
    ls
        The band fit's per-line statistics.
    B
        Pattern matrix ``(T, E)``.
    h
        Robust factors of the band fit (0: line not used), ``(n,)``.
    idx
        Band of each line (``-1``: none), ``(n,)``.
    line_index
        Position of each line in the full grid.
    edges_w
        Band edges, rad/s, ``(nb + 1,)``.
    """
    nb = edges_w.size - 1
    E = ls.n_conn
    used = (h > 0) & (idx >= 0)
    counts = np.bincount(idx[used], minlength=nb)
    deg = np.minimum(TREND_DEGREE, np.maximum(counts - 1, 0) // 3)
    centre = np.sqrt(edges_w[:-1] * edges_w[1:])
    half = np.log(edges_w[1:] / edges_w[:-1]) / 2.0
    j = np.maximum(idx, 0)
    x = np.where(idx >= 0, np.log(ls.omega / centre[j]) / half[j], 0.0)
    cols = [np.where(idx == b, x**d, 0.0) for d in range(TREND_DEGREE + 1) for b in range(nb)
            if counts[b] > 0 and deg[b] >= d]
    n_coef = np.where(counts > 0, deg + 1, 0)[:, None].repeat(E, axis=1)
    if not cols:
        return WithinBand(0.0, 0.0, 0.0, 0, np.zeros(ls.omega.size), n_coef)
    basis = np.column_stack(cols)
    fr, fi = fit_part(ls, h, basis, "re"), fit_part(ls, h, basis, "im")
    c = model_c(basis, basis, fr.theta, fi.theta)
    chi_re, chi_im, expected = residual_chi2(ls, B, c)
    s2 = [noise_scale2(chi_re, expected, h, fitted_share(fr)), noise_scale2(chi_im, expected, h, fitted_share(fi))]
    q = np.zeros_like(chi_re)
    for chi, v in zip((chi_re, chi_im), s2, strict=True):
        if v > 0:
            q += chi / v
    n_par = int(np.sum(np.diagonal(fr.Ninv) > 0))
    live = h > 0
    resid = residuals(ls, B, c)
    u = normalised(resid[live], ls.w[live] * h[live, None], math.sqrt(s2[0]), math.sqrt(s2[1]))
    rho = 0.0
    if u.shape[1]:
        n_comp = int(np.count_nonzero(u[:-1][np.diff(line_index[live]) == 1]))
        p_tot = n_par * ((s2[0] > 0) + (s2[1] > 0))
        rho = float(lag1(u, line_index[live])) + p_tot / max(n_comp - p_tot, 1)
    return WithinBand(math.sqrt(s2[0]), math.sqrt(s2[1]), ar1_inflation(rho)[0], n_par, q, n_coef,
                      resid, basis, (fr.Ninv, fi.Ninv))


def _rescaled(fit: FitResult, wb: WithinBand) -> FitResult:
    """``fit`` with its covariances, noise scales, correlation and effective line count for the within-band
    noise ``wb``."""
    gr = wb.s_re / fit.s_re if fit.s_re > 0 else 1.0
    gi = wb.s_im / fit.s_im if fit.s_im > 0 else 1.0
    infl = wb.inflation / fit.inflation if fit.inflation > 0 else 1.0
    n_used = fit.n_eff * fit.inflation
    return replace(fit, s_re=fit.s_re * gr, s_im=fit.s_im * gi, cov_re=fit.cov_re * gr**2 * infl,
                   cov_im=fit.cov_im * gi**2 * infl, cov_x=fit.cov_x * gr * gi * infl, rho=wb.rho,
                   inflation=wb.inflation, n_eff=n_used / wb.inflation)


# ---------------------------------------------------------------------------------------------------- trend
def trend_check(ls: LineStats, h: np.ndarray, model: Model, freq_ok: np.ndarray, B: np.ndarray,
                names: Sequence[str], line_index: np.ndarray,
                systematic: Sequence[np.ndarray] = ()) -> tuple[dict[str, Any], list[str]]:
    """Do third-octave band values of a constant model's parameters agree with the one constant?

    The whole-band fit's lines and weights (robust factors ``h``) are kept; each third-octave band gets its own
    stiffness (and its own damping, or ``h``, in the model's form: ``Im c = ω d_b`` for ``kd``/``kdm``, ``h_b``
    for ``hysteretic``; a ``kdm`` mass stays global). With the noise scale from these band fits' residuals
    (pooled) and the adjacent-line correlation of these residuals (not of the constant fit's, which a trend
    correlates), ``χ² = Σ_b (θ_b − θ̄)² / var_b`` over bands with ≥ :data:`MIN_BAND_LINES` lines is tested against
    ``χ²_{B−1}`` (θ̄ the inverse-variance mean). A warning needs both ``p < TREND_PVALUE`` and a band value
    that differs from θ̄ by at least :data:`TREND_MIN_SPREAD` (relative) beyond its 95 % interval.
    ``systematic``: changes of the touched entries (complex ``(n, T)``, one standard uncertainty each) of
    estimated systematic terms (a window's smoothing carried, :mod:`frfid.engine.leakage`); each band value's
    variance holds the square of its change (a smooth bias moves the bands apart without any noise).

    Returns
    -------
    diagnostics, warnings
        ``{connection: {"stiffness": {"chi2", "dof", "chi2_limit", "spread"}, ...}}`` (``chi2_limit``: the
        χ² quantile at ``1 − TREND_PVALUE``) and the warnings to give.
    """
    used = h > 0
    if used.sum() < 2 * MIN_BAND_LINES:
        return {}, []
    bands = standard_bands("third-octave", float(freq_ok[used].min()), float(freq_ok[used].max()))
    idx = band_index(freq_ok, bands)
    idx[~used] = -1
    counts = np.bincount(idx[idx >= 0], minlength=len(bands))
    keep = np.nonzero(counts >= MIN_BAND_LINES)[0]
    if keep.size < 2:
        return {}, []
    remap = np.full(len(bands), -1, dtype=np.intp)
    remap[keep] = np.arange(keep.size)
    bidx = np.where(idx >= 0, remap[np.maximum(idx, 0)], -1)
    hh = np.where(bidx >= 0, h, 0.0)
    nb = keep.size
    lookup = bidx

    def bands_of(w: np.ndarray) -> np.ndarray:
        return lookup

    im_power = 0 if model.name == "hysteretic" else 1
    global_re = (lambda w: -(w**2)) if model.name == "kdm" else None
    mdl = piecewise_model(bands_of, nb, im_power, global_re)
    phi, psi = mdl.re_basis(ls.omega), mdl.im_basis(ls.omega)
    fr, fi = fit_part(ls, hh, phi, "re"), fit_part(ls, hh, psi, "im")
    # the band values' unit-scale variances, once per part (only the diagonal is used), and the parameters' share
    # of the residual power; then only the estimates are kept, not the parts' (nb E)² matrices (four of 8 MB at 24
    # DOFs: held through the residuals and the systematic terms' fits, they were the peak of bench/run.py's
    # scaling case)
    var_unit = [np.einsum("ij,jk,ik->i", part.Ninv, part.M, part.Ninv) for part in (fr, fi)]
    shares = [fitted_share(part) for part in (fr, fi)]
    thetas = (fr.theta, fi.theta)
    del fr, fi
    c = model_c(phi, psi, *thetas)
    chi_re, chi_im, expected = residual_chi2(ls, B, c)
    E = len(names)
    scales = [noise_scale2(chi_re, expected, hh, shares[0]), noise_scale2(chi_im, expected, hh, shares[1])]
    live = hh > 0
    r = residuals(ls, B, c)[live]
    del c  # (n, E) model values, then (lines, T) residuals and (lines, 2T) normalised ones: each freed once used
    u = normalised(r, ls.w[live] * hh[live, None], math.sqrt(scales[0]), math.sqrt(scales[1]))
    del r
    _, inflation = ar1_inflation(lag1(u, line_index[live]) if u.shape[1] else 0.0)
    del u
    diag: dict[str, Any] = {}
    warnings: list[str] = []
    labels = {"stiffness": "stiffness", "other": "loss stiffness (Im k)" if model.name == "hysteretic" else "damping"}
    var_all = [s2 * inflation * v for s2, v in zip(scales, var_unit, strict=True)]
    for dz in systematic:  # each band value's change by the systematic term, squared
        wz = ls.w * dz
        alt = replace(ls, z=dz, y=wz.real @ B + 1j * (wz.imag @ B))
        del wz
        var_all[0] = var_all[0] + fit_part(alt, hh, phi, "re", with_m=False).theta.reshape(-1) ** 2
        var_all[1] = var_all[1] + fit_part(alt, hh, psi, "im", with_m=False).theta.reshape(-1) ** 2
    for e, name in enumerate(names):
        row: dict[str, Any] = {}
        for key, theta_p, var_p in (("stiffness", thetas[0], var_all[0]), ("other", thetas[1], var_all[1])):
            idx_e = np.arange(nb) * E + e
            theta = theta_p[:nb, e]
            var = var_p[idx_e]
            good = np.isfinite(var) & (var > 0)
            if good.sum() < 2:
                continue
            t, v = theta[good], var[good]
            mean = float(np.sum(t / v) / np.sum(1 / v))
            chi2 = float(np.sum((t - mean) ** 2 / v))
            nu = int(good.sum()) - 1
            limit = float(chi2_isf(TREND_PVALUE, nu))
            # how far the band values lie from the constant beyond their own intervals (relative)
            tq = float(t_ppf(0.975, max(float(np.sum(used)) / inflation - 2.0 * nb, 1.0)))
            beyond = np.maximum(np.abs(t - mean) - tq * np.sqrt(v), 0.0)
            spread = float(np.max(beyond) / abs(mean)) if mean != 0 else math.inf
            row["stiffness" if key == "stiffness" else ("loss_stiffness" if im_power == 0 else "damping")] = {
                "chi2": chi2, "dof": nu, "chi2_limit": limit, "spread": spread}
            if chi2 > limit and spread >= TREND_MIN_SPREAD:
                known = np.abs(t) > tq * np.sqrt(v)  # band values their interval does not reach 0 from
                quoted = t[known] if known.any() else t
                lo, hi = float(np.min(quoted)), float(np.max(quoted))
                what = labels[key]
                if key == "stiffness":
                    detail = f"third-octave band values {lo:.4g}–{hi:.4g} N/m"
                else:
                    detail = "third-octave band values differ beyond their intervals"
                warnings.append(f"{name}: {what} depends on frequency; see --bands or --model fractional ({detail}, "
                                f"χ² = {chi2:.3g} on {nu} dof against one constant)")
        diag[name] = row
    return diag, warnings


def trend_stage(f: Fitted, diag: dict) -> list[str]:
    """Does one constant describe the data? The band values of the whole-band fit against its constant
    (:func:`trend_check`), into ``diag["frequency_trend"]``; its warnings."""
    trend, warnings = trend_check(f.stats, f.fit.h, f.model, f.problem.frequency[f.ok], f.problem.patterns.B,
                                  [c.name for c in f.problem.connections], f.ok,
                                  () if f.scan.zbias is None else (f.lines.rows("zbias"),))
    diag["frequency_trend"] = trend
    return warnings


def estimate_bands(f: Fitted, spec: tuple[str, Sequence[float]] | None,
                   min_lags: int = 0) -> tuple[BandSet | None, list[str]]:
    """The per-band estimates ``spec`` asks for (None: none), with the whole-band fit's screening thresholds;
    their warnings prefixed ``bands:``.

    Raises
    ------
    InputError
        No band of ``spec`` holds a line of the data used.
    """
    if spec is None:
        return None, []
    freq, ok, cand = f.problem.frequency, f.ok, f.cand
    band_list = make_bands(spec[0], spec[1], freq[ok][cand])
    if not band_list:
        raise InputError(f"no band of --bands holds a frequency line of the data used "
                         f"({freq[ok][cand].min():g}–{freq[ok][cand].max():g} Hz)", f.problem.source)
    band_set, warnings = fit_bands(f.lines, cand, band_list, spec[0], [c.name for c in f.problem.connections],
                                   f.options.confidence, f.options.robust, freq, f.screened.thresholds,
                                   f.options.covariance, min_lags)
    if spec[0] == "edges":  # bands the user named that hold no line: said, never dropped without a word
        kept = {(b.lo, b.hi) for b in band_list}
        empty = [f"{b.lo:g}–{b.hi:g} Hz" for b in edge_bands(spec[1]) if (b.lo, b.hi) not in kept]
        if empty:
            warnings.insert(0, f"{len(empty)} band(s) of --bands hold no frequency line of the data used, so have "
                               f"no estimate: {', '.join(empty)}")
    return band_set, [f"bands: {w}" for w in warnings]
