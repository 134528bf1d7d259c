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

**Per-band values** (``blocks``: :func:`frfid.engine.bands.fit_bands`) do not sum their own lags. A band's
scores are residuals about a quadratic fitted within the band, which includes the band's constant, so they sum
to zero: the sum over all lags is 0, and the sum over ``|k| ≤ L`` is biased low by about ``p (2L + 1) / n``
(``p = 3`` coefficients, ``n`` the band's effective lines, 10–20 where a few lines near resonances carry the
band) — a small difference of large numbers where the lag correlations are negative (Hann frames, the smoothing
undone). On the Zener mount through the shaker simulator (grounded, with coherence, 60 runs, seed 4, Re k;
``tests/systematic_cases.py 60 band-status``) the bands left ``ok`` covered 86.5 % of 534 (per band 67–94 %),
with errors up to 32 standard errors and a band's variance at times 1/600 of the noise model's. Dividing that
sum by its expectation under the noise model (the lag terms included) raised it to 91.8 % but kept errors of 20
standard errors: unbiased, still far too noisy; a floor at the pooled noise scale's variance over-covered
(98.5 %, 100 % in half the bands). A band's meat is therefore its lag-0 sum (positive, as noisy as its effective
number of lines), made unbiased by ``κ`` (``E[Σ g²]`` under the noise model over its truth; HC2 alone is exact
only where the weights are the inverse variances and no leverage reaches the cap), times the inflation
``1 + 2 Σ_k ρ_k Σ_t a_t a_{t+k} / Σ_t a_t²`` of the band's score weights ``a_t`` with the lag correlations
``ρ_k`` pooled over every line (corrected by ``+p/(N − p)`` for the quadratics' coefficients): 97.2 % of 610 (per
band 93–100 %), errors at most 3.1 standard errors. The pooled correlation is not each band's: at 500–1000 Hz the
lag-1 correlation of the band's scores (40 runs pooled, its quadratic's share not removed) is −0.16 … −0.38
where the pooled one is +0.12, so those bands' intervals are about twice their scatter (coverage 100 %) —
conservative, not dishonest. A per-band correlation from the band's normalised residuals did not change that
(its lines are weighted equally, the estimate's are not); one in the estimate's weights is as noisy as the lag
sum it replaces.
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
KAPPA_MIN = 0.05
"""Guard: the smallest ``κ`` a band's lag-0 sum is divided by (:func:`projection_bias`; a share of the noise the
within-band fit leaves in the residuals, ≈ 1 on the bands measured)."""
INFLATION_MIN = 0.1
"""Guard: the smallest lag inflation :func:`lag_inflation` returns (estimated correlations need not form a valid
correlation function)."""
LEVERAGE_CAP = 0.9
"""Leverages are capped here before the HC2 correction (a line that alone determines a parameter)."""


def _lag_pairs(idx: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``a, b`` in the sorted grid indices ``idx`` with ``idx[b] = idx[a] + k``."""
    pos = np.searchsorted(idx, idx + k)
    pos = np.minimum(pos, idx.size - 1)
    a = np.nonzero(idx[pos] == idx + k)[0]
    return a, pos[a]


def _take_rows(u: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``u[rows]`` for sorted unique ``rows``: a view when they are a contiguous run (every used line has its
    neighbours, the usual case), so that the lag sums hold no copies of ``u`` beside their products."""
    if rows.size and rows[-1] - rows[0] + 1 == rows.size:
        return u[rows[0]:rows[-1] + 1]
    return u[rows]


def _lag_rho(u: np.ndarray, idx: np.ndarray, k: int) -> tuple[float, np.ndarray] | None:
    """The correlation of normalised residuals ``u`` ``k`` grid lines apart (over the pairs both present) and the
    first member of each pair; None for fewer than 3 pairs."""
    a, b = _lag_pairs(idx, k)
    if a.size < 3:
        return None
    x, y = _take_rows(u, a), _take_rows(u, b)
    den = 0.5 * float(np.sum(x**2) + np.sum(y**2))
    return (float(np.sum(x * y)) / den if den > 0 else 0.0), x


def residual_lags(u: np.ndarray, idx: np.ndarray, max_lag: int = MAX_LAG) -> int:
    """Number of leading lags over which normalised residuals ``u`` (lines × components) are positively
    correlated beyond one standard error of a sample autocorrelation (Bartlett's, ``√((1 + 2 Σ_{j<k} ρ_j²)/N)``:
    a lag too many costs a little noise, one too few biases the variance low); ``idx`` are the lines' positions
    in the grid (sorted)."""
    n_lags = 0
    acc = 1.0
    for k in range(1, max_lag + 1):
        lag = _lag_rho(u, idx, k)
        if lag is None:
            break
        rho, x = lag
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


def lag_correlations(u: np.ndarray, idx: np.ndarray, lags: int, n_coef: int) -> np.ndarray:
    """Correlations ``ρ_1 … ρ_L`` of normalised residuals ``u`` (lines × components) ``k`` grid lines apart,
    pooled over every line, each corrected for the ``n_coef`` coefficients of the fit that left them
    (``+p / (N − p)``, ``N`` the residual components: a smooth regressor's leverage is nearly the same on
    neighbouring lines)."""
    rho = np.zeros(lags)
    for k in range(1, lags + 1):
        lag = _lag_rho(u, idx, k)
        if lag is None:
            break
        rho[k - 1] = lag[0] + n_coef / max(int(np.count_nonzero(lag[1])) - n_coef, 1)
    return rho


def _score_sd(ls: LineStats, h: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """The noise model's standard deviation of each line's score, ``h_t |φ_t,a| √(Q_t,ee / 2)``, ``(n, nb·E)``."""
    V = _dense_pairs(ls.Q.real / 2.0, ls.pairs, ls.n_conn)
    sd = np.sqrt(np.maximum(np.diagonal(V, axis1=1, axis2=2), 0.0))  # (n, E)
    return (h[:, None, None] * np.abs(basis)[:, :, None] * sd[:, None, :]).reshape(h.size, -1)


def lag_inflation(a: np.ndarray, idx: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Per parameter, the variance of its score sum over that with independent lines:
    ``1 + 2 Σ_k ρ_k Σ_t a_t a_{t+k} / Σ_t a_t²`` (``a`` the scores' standard deviations ``(n, P)``, ``idx`` the
    lines' grid positions, ``ρ`` the lag correlations); at least :data:`INFLATION_MIN`."""
    s0 = np.sum(a**2, axis=0)
    acc = s0.copy()
    for k, r in enumerate(rho, start=1):
        i, j = _lag_pairs(idx, k)
        acc += 2.0 * r * np.sum(a[i] * a[j], axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(s0 > 0, acc / s0, 1.0)
    return np.maximum(lam, INFLATION_MIN)


def _dense_pairs(X: np.ndarray, pairs: np.ndarray, E: int) -> np.ndarray:
    """Pair-indexed per-line values ``(n, G)`` as dense ``(n, E, E)`` matrices (zero outside the pairs)."""
    out = np.zeros((X.shape[0], E, E))
    out[:, pairs[:, 0], pairs[:, 1]] = X
    return out


def projection_bias(ls: LineStats, h: np.ndarray, basis: np.ndarray, resid_basis: np.ndarray,
                    resid_ninv: np.ndarray, lev: np.ndarray, used: np.ndarray, blocks: np.ndarray) -> np.ndarray:
    """Per parameter of one part, the expectation of its lag-0 score sum ``Σ_t g_t²`` over the sum's true value,
    ``κ``, under the noise model (independent lines, ``Cov(Bᵀ W ε_t) = Q_t / 2``).

    The scores are taken from the residuals about a fit (``resid_basis``; per band a quadratic in log ω) that
    removes part of the noise. With that fit's residual-maker ``A = H (I − F X N⁻¹ Xᵀ H)`` in score space
    (``X_t = x_t ⊗ I``, ``F_t = Bᵀ W_t B``, ``H`` the line factors) and ``D`` the scores' factors (the basis and
    HC2's ``1/√(1 − ℓ)``), ``E[Σ g²] = tr(D A V Aᵀ D)`` against ``Σ_t φ_t² h_t² V_t``; dividing the sum by ``κ``
    makes it unbiased under the model, whatever the weights. HC2 alone does so only where one line's leverage
    describes the loss (a fit whose regressors are spread evenly over the lines).

    Parameters
    ----------
    ls, h
        The fit's per-line statistics and line factors.
    basis
        The parameters' basis ``(n, nb)``.
    resid_basis, resid_ninv
        Basis ``(n, nc)`` and inverse normal matrix ``(nc·E, nc·E)`` of the fit that left the residuals.
    lev
        The HC2 leverages ``(n, E)`` the scores were divided by.
    used
        Lines the scores are taken from.
    blocks
        Per line a block label: lines of different blocks share no column of ``basis`` or ``resid_basis``
        (per-band models: the band), so each block is computed on its own.

    Returns
    -------
    ``(nb·E,)`` (parameter index ``a·E + e``); 1 where not computed.

    Notes
    -----
    Computed from per-line ``E × E`` blocks: ``diag(A V Aᵀ)_t = h_t² V_t − 2 h_t sym(V_t W_t U_tᵀ) +
    U_t G U_tᵀ`` with ``U_t = h_t F_t X_t``, ``W_t = h_t X_t N⁻¹``, ``G = Σ_t W_tᵀ V_t W_t`` — ``O(n E² p E)``
    per band, no ``n × n`` matrix.
    """
    E = ls.n_conn
    nb = basis.shape[1]
    kappa = np.ones(nb * E)
    F = _dense_pairs(ls.F, ls.pairs, E)
    V = _dense_pairs(ls.Q.real / 2.0, ls.pairs, E)
    eye = np.eye(E)
    for blk in np.unique(blocks[used]):
        sel = np.nonzero(used & (blocks == blk))[0]
        pc = np.nonzero(np.any(basis[sel] != 0, axis=0))[0]
        rc = np.nonzero(np.any(resid_basis[sel] != 0, axis=0))[0]
        n = sel.size
        if n < 2 or pc.size == 0:
            continue
        ri = (rc[:, None] * E + np.arange(E)[None, :]).reshape(-1)
        X = np.einsum("ta,ef->teaf", resid_basis[np.ix_(sel, rc)], eye).reshape(n, E, rc.size * E)
        hs, Vs = h[sel], V[sel]
        U = hs[:, None, None] * (F[sel] @ X)  # (n, E, pE)
        W = hs[:, None, None] * (X @ resid_ninv[np.ix_(ri, ri)])
        G = np.einsum("tei,tef,tfj->ij", W, Vs, W)
        VWU = np.einsum("tef,tfi,tgi->teg", Vs, W, U)
        v = np.diagonal(Vs, axis1=1, axis2=2)  # (n, E)
        diag = (hs[:, None] ** 2 * v - 2.0 * hs[:, None] * np.diagonal(VWU, axis1=1, axis2=2)
                + np.einsum("tei,ij,tej->te", U, G, U))  # (n, E): diag(A V Aᵀ) per line
        d2 = 1.0 / (1.0 - np.clip(lev[sel], 0.0, LEVERAGE_CAP))  # (n, E)
        for a in pc:
            b2 = basis[sel, a][:, None] ** 2
            true = np.sum(b2 * hs[:, None] ** 2 * v, axis=0)
            mean = np.sum(b2 * d2 * diag, axis=0)
            with np.errstate(divide="ignore", invalid="ignore"):
                kappa[a * E:(a + 1) * E] = np.where(true > 0, mean / true, 1.0)
    return kappa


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
                         min_lags: int = 0, blocks: np.ndarray | None = None) -> FitResult:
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
    blocks
        With ``resid_basis``: per line a block label (the band) such that lines of different blocks share no
        column of the model's or the residuals' basis. Each parameter's meat is then its own lag-0 sum, divided
        by that sum's expectation over its truth under the noise model (``κ``, :func:`projection_bias`), times
        the lag inflation of its scores under the lag correlations pooled over every line
        (:func:`lag_correlations`, :func:`lag_inflation`) — not its own sum over lags (see the module notes).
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
    per_block = blocks is not None and resid_basis is not None
    meat_lags = 0 if per_block else lags
    if per_block:
        n_res = resid_basis.shape[1] * ls.n_conn * ((fit.s_re > 0) + (fit.s_im > 0))
        rho = lag_correlations(u, idx, lags, n_res)
    del u  # (lines, 2T) normalised residuals: not held through the two parts' scores
    out: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
    for k_part, (part, basis, res) in enumerate((("re", phi, r.real), ("im", psi, r.imag))):
        pf = fit_part(ls, h, basis, part)
        if resid_basis is None:
            lev = _leverage(ls, h, basis, pf.Ninv)
        else:
            ninv = resid_ninv[k_part] if resid_ninv is not None else fit_part(ls, h, resid_basis, part).Ninv
            lev = _leverage(ls, h, resid_basis, ninv)
        g = _scores(ls, B, h, basis, res, lev)
        if per_block:
            kappa = projection_bias(ls, h, basis, resid_basis, ninv, lev, used, blocks)
            lam = lag_inflation(_score_sd(ls, h, basis)[used], idx, rho)
            g = g * np.sqrt(lam / np.maximum(kappa, KAPPA_MIN))[None, :]
        g = g[used]
        M = _meat(g, g, idx, meat_lags)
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
            lag_ratio = lam if per_block else np.where(d0 > 0, np.diagonal(M) / d0, 1.0)
        dof = _dof(contrib) / np.maximum(lag_ratio, 1.0)
        out[part] = (cov, dof, g, pf.Ninv)
    cov_re, dof_re, g_re, ninv_re = out["re"]
    cov_im, dof_im, g_im, ninv_im = out["im"]
    cov_x = ninv_re @ _meat(g_re, g_im, idx, meat_lags) @ ninv_im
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
