"""The fractional-derivative Zener model of a connection, fitted by nonlinear weighted least squares.

``k(ω) = (k0 + k∞ (iωτ)^α) / (1 + (iωτ)^α)``: static stiffness ``k0``, high-frequency stiffness ``k∞``,
relaxation time ``τ`` and fractional order ``α`` (Bagley & Torvik; Pritz). Four parameters describe a rubber
mount's rising stiffness and its broad loss-factor peak over decades of frequency.

The fit starts from the per-band fit (:mod:`frfid.engine.bands`): its lines, weights, screening, robust factors
and per-line estimates ``ĉ_n`` with their information ``F_n = Bᵀ W_n B``. It minimises

    S(θ) = Σ_n h_n [ (Re ĉ_n − Re c_n(θ))ᵀ F_n (…) / s_re² + (Im ĉ_n − Im c_n(θ))ᵀ F_n (…) / s_im² ]

— the whole-band criterion with the model in place of the linear one (``ĉ_n`` and ``F_n`` are sufficient for it).
The covariance is the sandwich ``A⁻¹ Cov(∇S/2) A⁻¹`` with the Gauss–Newton ``A = Σ h (J_rᵀ F J_r / s_re² +
J_iᵀ F J_i / s_im²)`` and the gradient's covariance from each line's own propagated covariance ``Q_n`` — the same
construction as the linear fit's ``s² N⁻¹ M N⁻¹``, which it reduces to for a linear model — widened by the
adjacent-line correlation of the residuals. The noise scales are this fit's own (a model that does not describe
the data widens its intervals and is flagged).

Bounds: ``k0 > 0``, ``k∞ > 0``, ``τ > 0`` (fitted as ``log τ``), ``0 < α ≤ 1``. ``k∞ > k0`` (a stiffening
material) is not imposed: data of a softening connection give ``k∞ < k0`` rather than a fit stuck on a bound.
``scipy.optimize`` is imported only here, when the model is used.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from frfid.engine.fit import LineStats, ar1_inflation, lag1, per_line_estimates, residual_chi2
from frfid.engine.law import Law
from frfid.engine.options import FRACTIONAL
from frfid.engine.quantiles import t_ppf
from frfid.engine.result import ConnectionResult, Estimate
from frfid.errors import InputError

__all__ = ["FRACTIONAL", "PARAMETERS", "curve", "fit_fractional", "zener"]

if TYPE_CHECKING:
    from frfid.engine.bands import BandSet
    from frfid.engine.result import Result

PARAMETERS = ("k0", "k_inf", "tau", "alpha")
"""Parameter names (units N/m, N/m, s, 1)."""
ALPHA_MIN = 1e-3
"""Smallest fractional order the fit may reach (α → 0 makes ``k`` constant and ``τ`` undetermined)."""
CONSTANT_FIT_WARNINGS = ("depends on frequency; see --bands or --model fractional", "the fit's residuals are",
                         "adjacent lines' residuals are strongly correlated", "the FRF noise is far from circular")
"""Warnings of the whole-band constant fit that describe its own misfit (dropped from the fractional result)."""
RESIDUAL_POWER_MAX = 1.25
"""The fit is flagged when its residual power exceeds the per-band fit's by this factor (with the exact law the
ratio is ≈ 1 or below: the band fit's residuals also carry the variation within each band) …"""
TAU_DECADES_OUT = 1e4
"""τ is kept within this factor beyond the data's band (``1/ω``): further out the model is a constant or a
Kelvin–Voigt law in the band, τ is not determined, and ``(iωτ)^α`` underflows (a parameter on its bound)."""
MISFIT_RHO = 0.3
"""… or when its residuals' adjacent-line correlation exceeds the band fit's by this much (a smooth misfit)."""


def zener(omega: np.ndarray, k0: float, k_inf: float, tau: float, alpha: float) -> np.ndarray:
    """``k(ω)`` of the fractional Zener model, complex N/m (ω in rad/s)."""
    x = (1j * np.asarray(omega, dtype=float) * tau) ** alpha
    return (k0 + k_inf * x) / (1.0 + x)


def _model(omega: np.ndarray, x: np.ndarray, E: int) -> np.ndarray:
    """``(n, E)`` model values for the internal parameter vector ``[k0, k∞, log τ, α] × E``."""
    p = x.reshape(E, 4)
    return np.column_stack([zener(omega, p[e, 0], p[e, 1], math.exp(p[e, 2]), p[e, 3]) for e in range(E)])


def _jacobian(omega: np.ndarray, x: np.ndarray, E: int) -> np.ndarray:
    """``∂c/∂x``, complex ``(n, E, 4E)``, analytic."""
    n = omega.size
    J = np.zeros((n, E, 4 * E), dtype=complex)
    p = x.reshape(E, 4)
    for e in range(E):
        k0, ki, lt, a = p[e]
        u = 1j * omega * math.exp(lt)
        xa = u**a
        den = 1.0 + xa
        dk_dx = (ki - k0) / den**2  # ∂k/∂(x^α)
        J[:, e, 4 * e] = 1.0 / den
        J[:, e, 4 * e + 1] = xa / den
        J[:, e, 4 * e + 2] = dk_dx * a * xa  # ∂x^α/∂log τ = α x^α
        J[:, e, 4 * e + 3] = dk_dx * xa * np.log(u)  # ∂x^α/∂α = x^α log(iωτ)
    return J


def _starts(omega: np.ndarray, chat: np.ndarray, wt: np.ndarray, bands: BandSet, name: str) -> list[np.ndarray]:
    """Starting values for one connection: for a grid of ``(α, τ)``, ``k0`` and ``k∞`` by linear least squares
    (the model is linear in them); the best few of the grid."""
    ok = [b for b in bands.estimates[name] if b.status in ("ok", "weakly_determined")]
    f_lo = min((b.band.lo for b in ok), default=float(omega.min() / 2 / np.pi))
    f_hi = max((b.band.hi for b in ok), default=float(omega.max() / 2 / np.pi))
    taus = np.logspace(math.log10(1.0 / (2 * np.pi * f_hi)) - 1.5, math.log10(1.0 / (2 * np.pi * f_lo)) + 1.5, 15)
    scored = []
    for a in (0.15, 0.3, 0.45, 0.6, 0.75, 0.9, 1.0):
        for tau in taus:
            xa = (1j * omega * tau) ** a
            G = np.column_stack([1.0 / (1.0 + xa), xa / (1.0 + xa)])  # complex (n, 2)
            Ar = np.concatenate([G.real * np.sqrt(wt)[:, None], G.imag * np.sqrt(wt)[:, None]])
            br = np.concatenate([chat.real * np.sqrt(wt), chat.imag * np.sqrt(wt)])
            sol, *_ = np.linalg.lstsq(Ar, br, rcond=None)
            if not (sol[0] > 0 and sol[1] > 0):
                continue
            cost = float(np.sum((Ar @ sol - br) ** 2))
            scored.append((cost, np.array([sol[0], sol[1], math.log(tau), a])))
    scored.sort(key=lambda t: t[0])
    return [s for _, s in scored[:3]] or [np.array([max(abs(chat.real.min()), 1.0), abs(chat.real.max()) + 1.0,
                                                    math.log(1.0 / (2 * np.pi * math.sqrt(f_lo * f_hi))), 0.5])]


def fit_fractional(result: Result, confidence: float) -> Result:
    """Replace a result's connection parameters by those of the fractional Zener model fitted on its band fit.

    Parameters
    ----------
    result
        A result with per-band estimates (``result.bands``) from the hysteretic whole-band run.
    confidence
        Interval level.

    Returns
    -------
    The result with ``model = "fractional"``, parameters ``k0``, ``k_inf`` (N/m), ``tau`` (s), ``alpha`` per
    connection, and the fit's diagnostics in ``diagnostics["fractional"]``.
    """
    bs = result.bands
    data = _Data.of(bs)
    best = _optimise(data, bs)
    x = best.x
    E, ls = data.E, data.ls
    c = _model(ls.omega, x, E)
    # the fit's own noise scales and the adjacent-line correlation of its residuals
    chi_re, chi_im, expected = residual_chi2(ls, bs._B, c)
    hh = np.where(data.use, data.h_all, 0.0)
    n_par = 4 * E
    den = float(np.sum(hh * expected)) - n_par / 2.0
    s2re = float(np.sum(hh * chi_re)) / den if den > 0 else math.inf
    s2im = float(np.sum(hh * chi_im)) / den if den > 0 else math.inf
    rho, inflation = _residual_correlation(data, c, hh, s2re, s2im)
    n_eff = int(data.use.sum()) / inflation
    cov = _sandwich(data, x, s2re, s2im, inflation)
    dof = max(n_eff - n_par, 1.0)
    tq = float(t_ppf(0.5 + confidence / 2.0, dof))
    log_tau = _log_tau_bounds(data.omega)
    conns = [_connection(cr, x[4 * e:4 * e + 4], np.diagonal(cov)[4 * e:4 * e + 4], tq, log_tau)
             for e, cr in enumerate(result.connections)]
    s_re, s_im = bs.noise_scale
    ratio = 0.5 * (s2re / s_re**2 + s2im / s_im**2) if s_re > 0 and s_im > 0 else 1.0
    infl_b = int(np.sum(data.h_all > 0)) / bs.n_eff if bs.n_eff > 0 else 1.0
    rho_b = (infl_b - 1.0) / (infl_b + 1.0)
    warnings = list(result.warnings)
    misfit = bool(ratio > RESIDUAL_POWER_MAX or rho > rho_b + MISFIT_RHO)
    if misfit:
        why = (f"the fractional model does not describe the data: its residuals are {math.sqrt(ratio):.3g}× those "
               f"of the per-band fit, adjacent-line correlation {rho:.2f} against {rho_b:.2f} (look at the band "
               "values; the intervals are widened by it but may not be honest)")
        warnings.append(why)
        for cr in conns:
            cr.add_reason(why)
    # the constant (hysteretic) whole-band fit's verdicts on its own misfit do not concern this model
    warnings = [w for w in warnings if not any(t in w for t in CONSTANT_FIT_WARNINGS)]
    om = data.omega
    diag = {**result.diagnostics,
            "fractional": {"noise_scale": [math.sqrt(s2re), math.sqrt(s2im)], "residual_ratio_to_bands": ratio,
                           "misfit": misfit,
                           "rho": rho, "n_eff": n_eff, "dof": dof, "lines": int(data.use.sum()),
                           "frequency_range_hz": [float(om.min() / (2 * np.pi)), float(om.max() / (2 * np.pi))],
                           "optimizer": {"cost": float(best.cost), "nfev": int(best.nfev), "status": int(best.status)},
                           "parameters": "k0, k_inf (N/m), log tau (tau in s), alpha; per connection",
                           "covariance": {name: cov[4 * e:4 * e + 4, 4 * e:4 * e + 4].tolist()
                                          for e, name in enumerate(data.names)},
                           "correlation": _corr(cov).tolist()}}
    law = Law("fractional", lambda w: _model(w, x, E), lambda w: _jacobian(w, x, E), cov,
              math.sqrt(0.5 * (s2re + s2im)) if math.isfinite(s2re + s2im) else 0.0)
    return replace(result, connections=conns, model="fractional", warnings=warnings, diagnostics=diag,
                   n_eff=float(n_eff), law=law)


@dataclass
class _Data:
    """The band fit's per-line estimates and information on the lines where every connection is determined."""

    ls: LineStats
    h_all: np.ndarray
    line_index: np.ndarray
    names: list[str]
    chat: np.ndarray
    """Per-line estimates ``ĉ_n``, complex ``(n, E)`` N/m (every line of the band fit)."""
    use: np.ndarray
    """Lines used: robust factor > 0 and every connection informed."""
    Fg: dict
    Qg: dict
    chol: dict
    """Per group of connections, ``F_n``, ``Q_n`` and the Cholesky factor of ``F_n`` on the lines used."""

    @property
    def E(self) -> int:
        return len(self.names)

    @property
    def omega(self) -> np.ndarray:
        return self.ls.omega[self.use]

    @classmethod
    def of(cls, bs: BandSet) -> _Data:
        ls, h_all = bs._stats, bs._h
        names = list(bs._names)
        E = len(names)
        chat, _, _ = per_line_estimates(ls, 1.0, 1.0)
        # lines where every connection has information (F positive definite within each group)
        use = (h_all > 0) & (ls.diag_F > 0).all(axis=1)
        if int(use.sum()) < max(4 * E + 4, 10):
            raise InputError(f"the fractional model needs lines where every connection is determined; only "
                             f"{int(use.sum())} such line(s)")
        Fg = {g: ls.group_block(ls.F, g)[use] for g in ls.groups}
        Qg = {g: ls.group_block(ls.Q, g)[use] for g in ls.groups}
        try:
            chol = {g: np.linalg.cholesky(F) for g, F in Fg.items()}
        except np.linalg.LinAlgError:
            raise InputError("the fractional model: the lines' information matrices are not positive "
                             "definite") from None
        return cls(ls, h_all, bs._line_index, names, chat, use, Fg, Qg, chol)


def _optimise(data: _Data, bs: BandSet) -> Any:
    """The bounded Gauss–Newton (trust-region) fit of ``[k0, k∞, log τ, α] × E`` from the best grid starts."""
    from scipy.optimize import least_squares

    E, om, cz, h = data.E, data.omega, data.chat[data.use], data.h_all[data.use]
    s_re, s_im = bs.noise_scale
    sr, si = (s_re if s_re > 0 else 1.0), (s_im if s_im > 0 else 1.0)

    def resid(x: np.ndarray) -> np.ndarray:
        d = cz - _model(om, x, E)
        out = []
        for g, L in data.chol.items():
            dg = d[:, list(g)]
            out.append((np.sqrt(h)[:, None] * np.einsum("nji,nj->ni", L, dg.real)).ravel() / sr)
            out.append((np.sqrt(h)[:, None] * np.einsum("nji,nj->ni", L, dg.imag)).ravel() / si)
        return np.concatenate(out)

    def jac(x: np.ndarray) -> np.ndarray:
        J = _jacobian(om, x, E)
        out = []
        for g, L in data.chol.items():
            Jg = J[:, list(g), :]
            for part, s in ((Jg.real, sr), (Jg.imag, si)):
                out.append((-np.sqrt(h)[:, None, None] * np.einsum("nji,njp->nip", L, part)).reshape(-1, 4 * E) / s)
        return np.concatenate(out)

    x0 = [_starts(om, cz[:, e], h * data.ls.diag_F[data.use][:, e], bs, name) for e, name in enumerate(data.names)]
    lt_lo, lt_hi = _log_tau_bounds(om)
    lo = np.tile([0.0, 0.0, lt_lo, ALPHA_MIN], E)
    hi = np.tile([np.inf, np.inf, lt_hi, 1.0], E)
    best = None
    for trial in range(3):
        x_start = np.concatenate([x0[e][min(trial, len(x0[e]) - 1)] for e in range(E)])
        x_start = np.clip(x_start, lo + 1e-12, hi)
        scale = np.tile([1.0, 1.0, 1.0, 0.1], E) * np.where(np.isfinite(x_start), np.abs(x_start) + 1e-3, 1.0)
        sol = least_squares(resid, x_start, jac=jac, bounds=(lo, hi), x_scale=scale, method="trf",
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=400)
        if best is None or sol.cost < best.cost:
            best = sol
    return best


def _residual_correlation(data: _Data, c: np.ndarray, hh: np.ndarray, s2re: float,
                          s2im: float) -> tuple[float, float]:
    """Lag-1 correlation of the fit's residuals (whitened by each line's information) and its AR(1) inflation."""
    ls, use = data.ls, data.use
    d = data.chat - c
    u_parts = []
    for g in ls.groups:
        L = np.linalg.cholesky(ls.group_block(ls.F, g)[use])
        dg = d[use][:, list(g)]
        sq = np.sqrt(hh[use])[:, None]
        u_parts += [sq * np.einsum("nji,nj->ni", L, dg.real) / math.sqrt(max(s2re, 1e-300)),
                    sq * np.einsum("nji,nj->ni", L, dg.imag) / math.sqrt(max(s2im, 1e-300))]
    return ar1_inflation(lag1(np.concatenate(u_parts, axis=1), data.line_index[use]))


def _sandwich(data: _Data, x: np.ndarray, s2re: float, s2im: float, inflation: float) -> np.ndarray:
    """``inflation · A⁻¹ Cov(∇S/2) A⁻¹`` with the Gauss–Newton ``A`` and the gradient's covariance from each
    line's own propagated covariance ``Q_n`` (the nonlinear counterpart of ``s² N⁻¹ M N⁻¹``)."""
    E = data.E
    n_par = 4 * E
    h = data.h_all[data.use]
    J = _jacobian(data.omega, x, E)
    A = np.zeros((n_par, n_par))
    U = np.zeros((n_par, n_par))
    for g in data.ls.groups:
        gi = list(g)
        Jr, Ji = J[:, gi, :].real, J[:, gi, :].imag  # (n, k, P)
        F, Q = data.Fg[g], data.Qg[g]
        A += np.einsum("n,nap,nab,nbq->pq", h, Jr, F, Jr) / s2re + np.einsum("n,nap,nab,nbq->pq", h, Ji, F, Ji) / s2im
        h2 = h * h
        U += (np.einsum("n,nap,nab,nbq->pq", h2, Jr, Q.real / 2, Jr) / s2re
              + np.einsum("n,nap,nab,nbq->pq", h2, Ji, Q.real / 2, Ji) / s2im)
        X = np.einsum("n,nap,nab,nbq->pq", h2, Jr, -Q.imag / 2, Ji) / math.sqrt(s2re * s2im)
        U += X + X.T
    try:
        Ainv = np.linalg.inv(A)
        return inflation * Ainv @ U @ Ainv
    except np.linalg.LinAlgError:
        return np.full((n_par, n_par), np.inf)


def _log_tau_bounds(omega: np.ndarray) -> tuple[float, float]:
    """The fit's bounds on ``log τ`` (:data:`TAU_DECADES_OUT` beyond the band of ``omega``, rad/s)."""
    return math.log(1.0 / (TAU_DECADES_OUT * float(omega.max()))), math.log(TAU_DECADES_OUT / float(omega.min()))


def _connection(cr: ConnectionResult, p: np.ndarray, v: np.ndarray, tq: float,
                log_tau: tuple[float, float] = (-math.inf, math.inf)) -> ConnectionResult:
    """One connection's fractional parameters (``p = [k0, k∞, log τ, α]``, ``v`` their variances; ``log_tau``
    the fit's bounds on ``log τ``)."""
    k0, ki, lt, a = p
    params = {"k0": Estimate.of(k0, v[0], tq), "k_inf": Estimate.of(ki, v[1], tq),
              "tau": _log_est(math.exp(lt), v[2], tq), "alpha": Estimate.of(a, v[3], tq)}
    warn = []
    for key, est in params.items():
        if not math.isfinite(est.std_error) or est.std_error * tq > 0.5 * abs(est.value):
            warn.append(f"{key} is weakly determined: its interval is wider than ±50% of the estimate")
    out = ConnectionResult(cr.connection, params, warn)
    on_tau = not log_tau[0] + 1e-6 < lt < log_tau[1] - 1e-6
    if a >= 1.0 - 1e-9 or a <= ALPHA_MIN * 1.001 or k0 <= 1e-9 * abs(ki) or ki <= 1e-9 * abs(k0) or on_tau:
        out.add_reason("a parameter of the fractional model sits on its bound (its interval assumes it does not): "
                       "the data may fit another model better (--bands shows the band values)")
    return out


def _log_est(value: float, var_log: float, tq: float) -> Estimate:
    """An estimate fitted on the log scale: interval ``value · exp(±t·se_log)`` (positive), std error by the
    delta method."""
    if not (math.isfinite(var_log) and var_log >= 0):
        return Estimate(float(value), math.inf, (0.0, math.inf))
    sl = math.sqrt(var_log)
    if tq * sl > 700.0:  # beyond exp's range: the interval says nothing
        return Estimate(float(value), math.inf, (0.0, math.inf))
    return Estimate(float(value), float(value) * sl, (value * math.exp(-tq * sl), value * math.exp(tq * sl)))


def _corr(cov: np.ndarray) -> np.ndarray:
    d = np.sqrt(np.clip(np.diagonal(cov), 0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = cov / np.outer(d, d)
    return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)


def curve(params: Sequence[float], omega: np.ndarray, cov: np.ndarray | None = None,
          tq: float = 1.96) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """``k(ω)`` of fitted parameters ``(k0, k∞, τ, α)`` and first-order standard errors of ``Re k`` and ``η``.

    ``cov`` is the covariance of ``(k0, k∞, log τ, α)`` (as fitted); returns ``k``, ``se(Re k)``, ``se(η)``.
    """
    k0, ki, tau, a = params
    k = zener(omega, k0, ki, tau, a)
    if cov is None:
        return k, None, None
    J = _jacobian(omega, np.array([k0, ki, math.log(tau), a]), 1)[:, 0, :]  # (n, 4)
    Jr = J.real
    eta = k.imag / k.real
    Jeta = (J.imag - eta[:, None] * J.real) / k.real[:, None]
    se_k = np.sqrt(np.clip(np.einsum("np,pq,nq->n", Jr, cov, Jr), 0, None))
    se_eta = np.sqrt(np.clip(np.einsum("np,pq,nq->n", Jeta, cov, Jeta), 0, None))
    return k, se_k, se_eta
