"""Which entries and lines the fit may use: where first-order noise propagation holds, and where lines inform."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from frfid.engine.connections import Patterns
from frfid.engine.fit import FitResult, LineStats, Model
from frfid.engine.noise import loo_smooth
from frfid.engine.quantiles import gamma_median

SMOOTH_HALF_WIDTH = 2
"""Neighbours on each side whose values stand in for a line's own (the line itself left out)."""
THRESHOLD_LADDER = (0.3, 0.2, 0.13, 0.09, 0.06)
"""Thresholds tried on the square root of the second-order ratio (times the noise scale), loosest first: entries
above are dropped. The inverse of a noisy FRF is biased towards 0 where its noise is not small (by
``exp(−1/x²)`` for a scalar with relative error ``x``); below 0.3 Monte Carlo finds the first-order variance
within ~10 % and no bias above 0.01 of a line's noise. scripts/tune_screening.py: at half these values the paper's
tube on 1e6 lbf/in (Fig. 7) is not determined in 30 of 30 runs and a 1e8 N/m spring's scatter grows 1.39×; at
twice them no case there moved beyond its noise (tests/test_screening_constants.py)."""
ENTRY_NONLINEARITY_MAX = THRESHOLD_LADDER[0]
LADDER_MIN_LINES = 20
"""A stricter threshold is only tried while every connection concerned keeps this many lines."""
HAUSMAN_Z = 2.5
"""A stricter threshold is taken when the estimates differ by more than this many standard deviations (≈ the
two-sided 1 % point of a normal). scripts/tune_screening.py: no case there moves at half or twice this value: a
safety net for stiff connections the ladder's first step does not clean."""
PEAK_RATIO = 25.0
"""Lines whose own propagated variance exceeds the smoothed one by this factor are 'sensitive' (near FRF zeros).
scripts/tune_screening.py: at half of it Fig. 7's stiff spring is biased by 0.44–0.65 sd (0.04–0.07 at the value,
tests/test_screening_constants.py); at twice it no case there moved."""
REL_ERROR_MAX = 10.0
"""Lines whose per-line estimate's standard error exceeds this multiple of every connection's |c| are 'sensitive'.
scripts/tune_screening.py: no case there moves at half or twice this value (a safety net: such lines carry
almost no weight anyway)."""
MIN_LINES = 3
"""Fewest lines an estimate is made from."""


def frf_noise_scale2(curv: np.ndarray, k: int) -> float:
    """Noise scale² from the FRFs' second differences (median over lines; 0 when unavailable)."""
    c = curv[np.isfinite(curv)]
    if c.size < MIN_LINES or k == 0:
        return 0.0
    return float(np.median(c) / (gamma_median(k) / k))


def drop_nonlinear_entries(w: np.ndarray, entry_nl: np.ndarray, s2: float, cand: np.ndarray, patterns: Patterns,
                           fit_with: Callable[[np.ndarray], FitResult]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zero the weight of entries whose state inverses are too noisy for first-order propagation.

    Entry by entry, so that a noise-buried stiff DOF costs only the connections acting there, and on the
    neighbouring lines' values (the line itself left out), like the weights. The threshold starts at
    ``THRESHOLD_LADDER[0]`` and steps down, group of connections by group, while the estimate from the
    stricter set differs significantly from the looser one (a Hausman test: the difference of nested estimates
    has variance ``se_strict² − se_loose²``). Nonlinearity leaves a bias of a small fraction of a line's noise;
    over many thousand lines such a bias shows, and the test sees it.

    A connection left with fewer than ``MIN_LINES`` informative lines is undetermined: its entries stay out of
    the joint fit (so its garbage does not set the noise scale or the robust weights of the others).

    Parameters
    ----------
    w
        Weights ``(n, T)``.
    entry_nl
        Unit-scale second-order ratios ``(n, T)`` (:func:`frfid.engine.stiffness.second_order_ratio`).
    s2
        Noise scale² to apply to them.
    cand
        Candidate lines.
    patterns
        The connections' patterns.
    fit_with
        Fits with given weights.

    Returns
    -------
    w, undetermined, threshold
        New weights ``(n, T)``; ``(E,)`` bool; the threshold used for each connection ``(E,)``.
    """
    nu = np.sqrt(s2 * loo_smooth(entry_nl, SMOOTH_HALF_WIDTH))
    B = patterns.B
    E = B.shape[1]
    member = np.abs(B) > 0  # (T, E)
    group_of_conn = np.empty(E, dtype=np.intp)
    for g, conns in enumerate(patterns.groups):
        group_of_conn[list(conns)] = g
    group_of_entry = group_of_conn[np.argmax(member, axis=1)]
    n_groups = len(patterns.groups)
    ladder = np.array(THRESHOLD_LADDER)

    def weights(level: np.ndarray) -> np.ndarray:
        return np.where(nu > ladder[level[group_of_entry]], 0.0, w)

    def lines_per_conn(w_: np.ndarray) -> np.ndarray:
        return ((w_[cand] @ member) > 0).sum(axis=0)

    level = np.zeros(n_groups, dtype=np.intp)
    undetermined = lines_per_conn(weights(level)) < MIN_LINES
    dead = (member[:, undetermined]).any(axis=1)
    final = np.array([bool(undetermined[list(c)].any()) for c in patterns.groups])
    fit_cur: FitResult | None = None
    while not final.all():
        trial = np.where(final, level, np.minimum(level + 1, len(ladder) - 1))
        final |= trial == level  # at the bottom of the ladder
        w_try = np.where(dead, 0.0, weights(trial))
        enough = lines_per_conn(w_try) >= LADDER_MIN_LINES  # else the test has no power: stay
        for g, conns in enumerate(patterns.groups):
            if not final[g] and not enough[list(conns)].all():
                final[g] = True  # too few lines further down: stay
                trial[g] = level[g]
        w_try = np.where(dead, 0.0, weights(trial))
        w_now = np.where(dead, 0.0, weights(level))
        changed = (w_try != w_now).any(axis=0)  # (T,): entries the stricter threshold removes somewhere
        del w_try  # (n, T) weights: not held through the fits below
        for g in range(n_groups):
            if not final[g] and not changed[group_of_entry == g].any():
                final[g] = True  # nothing to drop further down: the estimate cannot move
        if final.all():
            break
        if fit_cur is None:
            fit_cur = fit_with(w_now)
        del w_now
        fit_try = fit_with(np.where(dead, 0.0, weights(np.where(final, level, trial))))
        zmax = _hausman(fit_cur, fit_try, E)
        for g, conns in enumerate(patterns.groups):
            if final[g]:
                continue
            if max(zmax[e] for e in conns) > HAUSMAN_Z:
                level[g] = trial[g]
            else:
                final[g] = True
        fit_cur = fit_try  # the groups still moving are independent of those that stopped
    w_new = np.where(dead, 0.0, weights(level))
    return w_new, undetermined, ladder[level[group_of_conn]]


def apply_thresholds(w: np.ndarray, entry_nl: np.ndarray, s2: float, cand: np.ndarray, patterns: Patterns,
                     thresholds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Zero the weight of entries above given per-connection thresholds (those :func:`drop_nonlinear_entries`
    chose for another fit of the same data), without its ladder of fits.

    Returns
    -------
    w, undetermined
        New weights ``(n, T)``; ``(E,)`` bool: connections left with fewer than ``MIN_LINES`` lines.
    """
    nu = np.sqrt(s2 * loo_smooth(entry_nl, SMOOTH_HALF_WIDTH))
    member = np.abs(patterns.B) > 0
    thr = np.asarray(thresholds, dtype=float)[np.argmax(member, axis=1)]  # (T,)
    w_new = np.where(nu > thr, 0.0, w)
    undetermined = ((w_new[cand] @ member) > 0).sum(axis=0) < MIN_LINES
    dead = member[:, undetermined].any(axis=1)
    return np.where(dead, 0.0, w_new), undetermined


def _hausman(loose: FitResult, strict: FitResult, E: int) -> np.ndarray:
    """Per connection, the largest ``|θ_loose − θ_strict| / sqrt(se_strict² − se_loose²)`` over its parameters.

    Both standard errors on the loose fit's noise scale (the same data; the strict fit's own scale rests on fewer
    lines).
    """
    out = np.zeros(E)
    for th_l, th_s, c_l, c_s, r in ((loose.theta_re, strict.theta_re, loose.cov_re, strict.cov_re,
                                     _ratio(loose.s_re, strict.s_re)),
                                    (loose.theta_im, strict.theta_im, loose.cov_im, strict.cov_im,
                                     _ratio(loose.s_im, strict.s_im))):
        d = (th_l - th_s).reshape(-1)
        vl, vs = np.diagonal(c_l), np.diagonal(c_s) * r
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.abs(d) / np.sqrt(np.maximum(vs - vl, 0.1 * vs))
        z = np.nan_to_num(z, nan=0.0, posinf=0.0).reshape(th_l.shape)
        out = np.maximum(out, z.max(axis=0))
    return out


def _ratio(a: float, b: float) -> float:
    return (a / b) ** 2 if b > 0 else 1.0


def sensitive_lines(ls: LineStats, mdl: Model, fit0: FitResult, s2: float, var: np.ndarray, vs: np.ndarray,
               cand: np.ndarray, warnings: list[str]) -> np.ndarray:
    """Lines without usable entries, near FRF zeros, or carrying no information."""
    with np.errstate(divide="ignore", invalid="ignore"):
        peak = np.any((var > PEAK_RATIO * vs) & (ls.w > 0), axis=1)
    out = peak | (ls.w.sum(axis=1) == 0)
    # per-line standard error (from the smoothed weights) relative to the fitted connection dynamic stiffness
    phi, psi = mdl.re_basis(ls.omega), mdl.im_basis(ls.omega)
    c = phi @ fit0.theta_re + 1j * (psi @ fit0.theta_im)
    with np.errstate(divide="ignore", invalid="ignore"):
        se = np.sqrt(s2 / ls.diag_F)  # a lower bound when connections share entries
        uninformative = np.all(~(se <= REL_ERROR_MAX * np.abs(c)), axis=1)
    if (cand & ~out & ~uninformative).sum() >= max(MIN_LINES, 0.1 * cand.sum()):
        out |= uninformative
    elif (cand & uninformative).any():
        warnings.append("most lines determine the connections only poorly (per-line error > "
                        f"{REL_ERROR_MAX:g}× the estimate): they were kept, and the interval is wide")
    if (cand & ~out).sum() < MIN_LINES:  # keep the least sensitive lines rather than none
        out = np.zeros_like(out)
        warnings.append("first-order noise propagation is doubtful on most lines: none excluded as sensitive")
    return out
