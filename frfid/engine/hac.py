"""Residual-based ("empirical") covariance of the whole-band fit: heteroskedasticity- and
autocorrelation-consistent (HC + HAC, Newey–West style), per parameter.

This is the default (``covariance="empirical"``). The model-based covariance (:func:`frfid.engine.fit.robust_fit`,
``covariance="model"``) is the sandwich ``s² N⁻¹ M N⁻¹`` with ``M`` from the noise model's per-line variances,
one noise scale ``s²`` shared by every connection, and one variance inflation ``(1+ρ)/(1−ρ)`` for correlated
neighbouring lines. On H1 estimates from a windowed random test that is right on
average but not per connection: a Hann window correlates neighbouring lines' errors (ρ₁ ≈ 0.4) but hardly lines
two apart (ρ₂ ≈ 0.03), so the AR(1) inflation is too large where a connection's information comes from smooth
stretches of lines; where its sensitivity rotates in phase from line to line (near a resonance) the real parts
of neighbouring errors barely correlate at all; and a noise model whose shape is off by tens of percent at the
lines that inform one connection is corrected for all connections together.

Here the middle of the sandwich is taken from the fit's own residuals instead,

    M = Σ_t g_t g_tᵀ + Σ_{k=1..L} Σ_t (g_t g_{t+k}ᵀ + g_{t+k} g_tᵀ),     g_t = h_t (φ_t ⊗ Bᵀ W_t r_t) / √(1 − ℓ_t)

(``r_t`` the residuals of line ``t``, ``ℓ_t`` its leverage — residuals are smaller than the errors by that
much, most where a few lines carry a connection —, ``L`` the lags over which the residuals are correlated,
chosen from their autocorrelation). Residuals correlated over more than :data:`MAX_LAG` lines are a smooth
misfit, not noise; then the model-based covariance is kept. Each parameter's interval uses Student's t with
the degrees of freedom of its own variance estimate (the effective number of lines that carry it, divided by
its lag inflation), so a parameter carried by a few lines gets the wider quantile its noisier variance calls
for.

Notes
-----
The lag kernel is flat (every lag up to ``L`` at full weight) and the sum is made positive semi-definite by
clipping negative eigenvalues. A Bartlett (Newey–West) kernel, positive semi-definite by construction, was measured
against it on the shaker simulator (scripts/kernel_study.py, 100 runs of four cells, 20 parameters, seed 123):
mean coverage of the 95 % intervals 0.947 with the flat kernel and 0.921 / 0.932 / 0.930 / 0.931 with Bartlett
bandwidths ``L``, ``2L + 1``, ``4L + 3`` and Newey–West's ``4 (n/100)^(2/9)``; predicted over observed scatter
1.00 against 0.92–0.96. Bartlett weights lag ``k`` by ``1 − k/(B+1)``, so the lag-1 correlation of
Hann-windowed H1 (ρ₁ ≈ 0.4) is under-counted unless ``B`` is large, and a large ``B`` adds the noise of many
empty lags. The clipping acted in 0 of 4,000 covariances there (it is a guard for short or pathological data).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from frfid.engine.fit import (
    SPARSE_PER_LINE,
    FitResult,
    LineStats,
    Model,
    fit_part,
    model_c,
    normalised,
    residuals,
    sparse_structure,
)

MAX_LAG = 10
"""Longest lag (lines) summed. Residuals still correlated at this lag are a smooth misfit, not noise: the
model-based covariance (AR(1) inflation, which extrapolates the correlation) is kept for them."""
LEVERAGE_CAP = 0.9
"""Leverages are capped here before the HC2 correction (a line that alone determines a parameter)."""


def _lag_pairs(idx: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``a, b`` in the sorted grid indices ``idx`` with ``idx[b] = idx[a] + k``."""
    pos = np.searchsorted(idx, idx + k)
    pos = np.minimum(pos, idx.size - 1)
    a = np.nonzero(idx[pos] == idx + k)[0]
    return a, pos[a]


def residual_lags(u: np.ndarray, idx: np.ndarray, max_lag: int = MAX_LAG) -> int:
    """Number of leading lags over which normalised residuals ``u`` (lines × components) are positively
    correlated beyond one standard error of a sample autocorrelation (Bartlett's, ``√((1 + 2 Σ_{j<k} ρ_j²)/N)``:
    a lag too many costs a little noise, one too few biases the variance low); ``idx`` are the lines' positions
    in the grid (sorted)."""
    n_lags = 0
    acc = 1.0
    for k in range(1, max_lag + 1):
        a, b = _lag_pairs(idx, k)
        if a.size < 3:
            break
        x, y = u[a], u[b]
        den = 0.5 * float(np.sum(x**2) + np.sum(y**2))
        rho = float(np.sum(x * y)) / den if den > 0 else 0.0
        if rho <= np.sqrt(acc / x.size):
            break
        acc += 2.0 * rho**2
        n_lags = k
    return n_lags


def _leverage(ls: LineStats, h: np.ndarray, basis: np.ndarray, Ninv: np.ndarray) -> np.ndarray:
    """Per line and connection, the line's leverage on that connection's parameters: the sum over them of the
    diagonal of ``N_t N⁻¹`` (``N_t`` the line's share of the normal matrix), ``(n, E)``.

    Per connection, not the trace over every parameter: the residuals a fit leaves are smaller than the errors by
    the line's leverage *in each parameter's direction*, and a line that informs twenty connections a little each
    has a small leverage on every one of them, not twenty times it (HC2 with the trace over-corrected a full 6×6
    joint's intervals about twofold on 90 lines)."""
    E, nb = ls.n_conn, basis.shape[1]
    Nr = Ninv.reshape(nb, E, nb, E)
    P = Nr[:, ls.pairs[:, 1], :, ls.pairs[:, 0]]  # (G, nb, nb): N⁻¹[(b, f), (a, e)] for each pair (e, f)
    sparse = sparse_structure(basis) if nb > SPARSE_PER_LINE else None
    if sparse is not None:
        # a few basis functions per line (per-band models): only each line's own k × k block of N⁻¹
        ix, val = sparse
        coef = h[:, None, None] * val[:, :, None] * val[:, None, :]  # (n, k, k)
        Pt = P[:, ix[:, None, :], ix[:, :, None]]  # (G, n, k, k): [g, t, i, j] = P[g, ix[t, j], ix[t, i]]
        X = np.einsum("tij,tg,gtij->tg", coef, ls.F, Pt)
    else:
        coef = h[:, None, None] * basis[:, :, None] * basis[:, None, :]  # (n, nb, nb)
        X = np.einsum("tab,tg,gba->tg", coef, ls.F, P)
    out = np.zeros((h.size, E))
    np.add.at(out.T, ls.pairs[:, 0], X.T)  # each pair's term to its first connection's leverage
    return out


def _scores(ls: LineStats, B: np.ndarray, h: np.ndarray, basis: np.ndarray, resid: np.ndarray,
            lev: np.ndarray) -> np.ndarray:
    """Per-line scores ``g_t`` of one part, ``(n, nb·E)`` (parameter index ``a·E + e``), HC2-corrected by each
    connection's leverage ``lev`` ``(n, E)``."""
    y = (ls.w * resid) @ B  # (n, E)
    y = y / np.sqrt(1.0 - np.clip(lev, 0.0, LEVERAGE_CAP))
    return (h[:, None, None] * basis[:, :, None] * y[:, None, :]).reshape(h.size, -1)


def _meat(ga: np.ndarray, gb: np.ndarray, idx: np.ndarray, lags: int) -> np.ndarray:
    """``Σ_t g_a,t g_b,tᵀ`` plus both directions of every lag up to ``lags``."""
    M = ga.T @ gb
    for k in range(1, lags + 1):
        a, b = _lag_pairs(idx, k)
        M += ga[a].T @ gb[b] + ga[b].T @ gb[a]
    return M


def _dof(contrib: np.ndarray) -> np.ndarray:
    """Effective number of lines behind each parameter's variance: ``(Σ_t c_t)² / Σ_t c_t²`` over the lines'
    model contributions ``c_t`` (``(n, P)``)."""
    s1, s2 = contrib.sum(axis=0), np.sum(contrib**2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(s2 > 0, s1**2 / s2, 1.0)


def empirical_covariance(ls: LineStats, B: np.ndarray, model: Model, fit: FitResult,
                         line_index: np.ndarray, resid: np.ndarray | None = None,
                         resid_basis: np.ndarray | None = None,
                         resid_ninv: tuple[np.ndarray, np.ndarray] | None = None,
                         min_lags: int = 0) -> FitResult:
    """``fit`` with its covariance replaced by the residual-based HC + HAC sandwich, and per-parameter degrees
    of freedom (``dof_re``, ``dof_im``) for the intervals.

    Parameters
    ----------
    ls
        The fit's per-line statistics (over the non-singular lines).
    B
        Pattern matrix ``(T, E)``.
    model
        Parameter model.
    fit
        The robust fit (its line factors ``h`` and parameters are kept).
    line_index
        Each row's position in the full grid.
    resid, resid_basis
        Residuals to take the scores from instead of the fit's own, complex ``(n, T)``, and the basis (real and
        imaginary part alike) of the fit that left them, for their leverage: per-band fits pass residuals about a
        smooth curve within each band, which hold the noise and not the change of ``c(ω)`` across the band.
    resid_ninv
        That fit's inverse normal matrices (real, imaginary part) with the same line factors, if already known.
    min_lags
        Sum at least this many lags, whatever their sign: the correlation length the analysis window gives the
        FRF errors (:func:`frfid.windows.correlation_lags`), known a priori — per-band values, each over a few
        tens of lines, cannot choose it from their residuals.
    """
    h = fit.h
    used = h > 0
    if used.sum() < 3:
        return fit
    phi, psi = model.re_basis(ls.omega), model.im_basis(ls.omega)
    r = residuals(ls, B, model_c(phi, psi, fit.theta_re, fit.theta_im)) if resid is None else resid
    idx = line_index[used]
    # lags: from the residuals normalised by the model (as the model-based fit's ρ)
    u = normalised(r[used], ls.w[used] * h[used, None], fit.s_re, fit.s_im)
    lags = residual_lags(u, idx) if u.shape[1] else 0
    if lags >= MAX_LAG:
        # residuals still correlated ten lines apart: a smooth misfit, not noise. A truncated sum would understate
        # it; the model-based covariance's AR(1) inflation extrapolates the correlation and is kept (the setup
        # checks mark such a connection unreliable).
        return replace(fit, lags=lags)
    lags = max(lags, min(int(min_lags), MAX_LAG - 1))
    out: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
    for k_part, (part, basis, res) in enumerate((("re", phi, r.real), ("im", psi, r.imag))):
        pf = fit_part(ls, h, basis, part)
        if resid_basis is None:
            lev = _leverage(ls, h, basis, pf.Ninv)
        else:
            ninv = resid_ninv[k_part] if resid_ninv is not None else fit_part(ls, h, resid_basis, part).Ninv
            lev = _leverage(ls, h, resid_basis, ninv)
        g = _scores(ls, B, h, basis, res, lev)[used]
        M = _meat(g, g, idx, lags)
        cov = pf.Ninv @ M @ pf.Ninv
        # model contributions per line (for the degrees of freedom): diag(N⁻¹ (h² φφᵀ ⊗ Q_t/2) N⁻¹)
        E, nb = ls.n_conn, basis.shape[1]
        Q = ls.Q.real[used] / 2.0
        contrib = np.zeros((int(used.sum()), nb * E))
        hb = h[used, None] * basis[used]  # (t, nb)
        for p in range(nb * E):
            s_t = hb @ pf.Ninv[p].reshape(nb, E)  # (t, E): the line's weight on each connection's equations
            contrib[:, p] = _quad(s_t, Q, ls.pairs)
        d0 = np.diagonal(g.T @ g)
        with np.errstate(divide="ignore", invalid="ignore"):
            lag_ratio = np.where(d0 > 0, np.diagonal(M) / d0, 1.0)
        dof = _dof(contrib) / np.maximum(lag_ratio, 1.0)
        out[part] = (cov, dof, g, pf.Ninv)
    cov_re, dof_re, g_re, ninv_re = out["re"]
    cov_im, dof_im, g_im, ninv_im = out["im"]
    cov_x = ninv_re @ _meat(g_re, g_im, idx, lags) @ ninv_im
    und_re = np.diagonal(cov_re) <= 0
    und_im = np.diagonal(cov_im) <= 0
    cov_re = _psd(cov_re)
    cov_im = _psd(cov_im)
    return replace(fit, cov_re=cov_re, cov_im=cov_im, cov_x=cov_x, dof_re=np.where(und_re, 1.0, dof_re),
                   dof_im=np.where(und_im, 1.0, dof_im), lags=lags)


def _quad(s: np.ndarray, Q: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """``Σ_{(e,f) ∈ pairs} s_e Q_ef s_f`` per line."""
    return np.sum(s[:, pairs[:, 0]] * Q * s[:, pairs[:, 1]], axis=1)


def _psd(C: np.ndarray) -> np.ndarray:
    """Nearest positive semi-definite symmetric matrix (negative eigenvalues of a truncated HAC sum set to 0)."""
    C = 0.5 * (C + C.T)
    if C.size == 0:
        return C
    lam, V = np.linalg.eigh(C)
    if lam.min() >= 0:
        return C
    return (V * np.maximum(lam, 0.0)) @ V.T


def covariance_method(requested: str, lags: int) -> dict[str, object]:
    """Which covariance the intervals rest on, and why (``diagnostics.covariance_method``)."""
    if requested == "model":
        return {"requested": "model", "used": "model", "lags": None, "reason": "requested"}
    if lags < 0:
        return {"requested": requested, "used": "model", "lags": None,
                "reason": "too few lines for a residual-based covariance"}
    if lags >= MAX_LAG:
        return {"requested": requested, "used": "model", "lags": lags,
                "reason": f"residuals correlated over {MAX_LAG}+ lines: a smooth misfit, not noise"}
    return {"requested": requested, "used": "empirical", "lags": lags,
            "reason": f"HC2 + HAC, residual correlation summed over {lags} lag(s)"}
