"""Diagnostics of a fit: topology consistency, conditioning, residual correlation, the bootstrap check."""

from __future__ import annotations

import numpy as np

from frfid.engine.connections import Connection, Patterns
from frfid.engine.fit import MAX_BOOTSTRAP, FitResult, LineStats, Model, bootstrap, bootstrap_limit, usable_memory
from frfid.engine.hac import covariance_method
from frfid.engine.result import ConnectionResult
from frfid.engine.wholeband import Fitted
from frfid.errors import InputError


def diagnose(f: Fitted) -> dict:
    """The ``diagnostics`` dict of a run after its fit (:func:`summarize` and what the stages chose)."""
    p, sc = f.problem, f.scan
    diag = summarize(p.check, f.used, sc.cond, sc.nonlin, sc.tpow, sc.upow, sc.uvar, f.s_bar, f.s_frf, f.fit,
                     f.dof_t, f.tq, len(p.dofs), f.lines.weighting)
    diag["check_dofs"] = [d.name for d in p.check_dofs]
    diag["screening_noise_scale"] = f.screened.screen_scale
    diag["linearity_threshold"] = {c.name: float(t) for c, t in zip(p.connections, f.screened.thresholds,
                                                                    strict=True)}
    diag["covariance_method"] = covariance_method(f.options.covariance, f.fit.lags)
    return diag


def summarize(patterns: Patterns, used: np.ndarray, cond: np.ndarray, nonlin: np.ndarray, tpow: np.ndarray,
              upow: np.ndarray, uvar: np.ndarray, s_bar: float, s_frf: float, fit: FitResult, dof_t: float,
              tq: float, m: int, weighting: str) -> dict:
    """The ``diagnostics`` dict of a result (JSON-ready values).

    Parameters
    ----------
    patterns
        Patterns over the check DOF set (its untouched entries test the assumed topology).
    used
        Lines used in the fit.
    cond, nonlin, tpow, upow, uvar
        Per-line condition number, unit-scale ``E‖H⁻¹δH‖²``, and the touched power, untouched power and
        untouched unit-scale noise variance over the check set.
    s_bar
        Noise scale of the fit.
    s_frf
        Noise scale seen in the FRFs themselves (second differences; 0 when unavailable). The untouched entries
        are judged against it, not against the fit's scale, which a wrong topology inflates.
    fit
        The final fit.
    dof_t, tq
        Degrees of freedom and quantile of the Student-t intervals.
    m
        Size of the estimation DOF set.
    weighting
        How the weights were formed.

    Returns
    -------
    dict
        ``untouched`` (``rms_ratio``: median over lines of RMS |Zc| on untouched over touched entries;
        ``chi2``: their power over the noise predicted for them, ≈ 1 when the topology is right; it errs low
        where the FRFs curve sharply between lines), condition
        numbers, ``residual_autocorrelation`` (lag 1), ``variance_inflation`` ((1+ρ)/(1−ρ)), ``reduced_chi2``,
        the real/imaginary noise scales, ``t_dof``, ``t_quantile``, robust-step counts, ``weighting`` and
        ``bootstrap`` (None unless run).
    """
    f = fit
    n_unt = int(patterns.untouched.sum())
    T = patterns.B.shape[0]
    untouched = None
    if n_unt:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.sqrt((upow[used] / n_unt) / (tpow[used] / T))
        ratio = ratio[np.isfinite(ratio)]
        denom = (s_frf if s_frf > 0 else s_bar) ** 2 * uvar[used].sum()
        untouched = {"entries": n_unt, "rms_ratio": float(np.median(ratio)) if ratio.size else None,
                     "chi2": float(upow[used].sum() / denom) if denom > 0 else None}
    return {
        "dof_count": m,
        "touched_entries": T,
        "untouched": untouched,
        "condition_max": float(cond[used].max()),
        "condition_median": float(np.median(cond[used])),
        "nonlinearity_max": float(np.sqrt(s_bar**2 * nonlin[used].max())),
        "residual_autocorrelation": float(f.rho),
        "variance_inflation": float(f.inflation),
        "reduced_chi2": float(s_bar**2),
        "noise_scale_real": float(f.s_re),
        "noise_scale_imag": float(f.s_im),
        "t_dof": float(dof_t),
        "t_quantile": tq,
        "robust_iterations": int(f.iterations),
        "downweighted_lines": int(((f.h > 0) & (f.h < 1)).sum()),
        "weighting": weighting,
        "bootstrap": None,
    }


def bootstrap_summary(ls: LineStats, fit: FitResult, mdl: Model, ok: np.ndarray, replicates: int, seed: int,
                      confidence: float, conns: list[Connection], results: list[ConnectionResult]) -> dict:
    """Block bootstrap over the used lines: per connection and parameter its std, percentile interval and the
    ratio of its std to the analytic standard error (≈ 1 when the interval is right)."""
    f = fit
    th_re, th_im, L = bootstrap(ls, f.h, mdl, ok, replicates, seed, f.rho)
    lo_q, hi_q = 0.5 - confidence / 2.0, 0.5 + confidence / 2.0
    out: dict = {"replicates": replicates, "block_length": L, "seed": seed, "connections": {}}
    for e, c in enumerate(conns):
        draws: dict[str, np.ndarray] = {}
        for a, name in enumerate(mdl.re_names):
            draws[name] = th_re[:, a, e]
        if mdl.name == "hysteretic":
            draws["loss_factor"] = th_im[:, 0, e] / th_re[:, 0, e]
        else:
            draws["damping"] = th_im[:, 0, e]
        entry = {}
        for name, x in draws.items():
            se = float(np.std(x, ddof=1)) if x.size > 1 else 0.0
            ana = results[e].parameters[name].std_error
            entry[name] = {"std": se, "ci": [float(np.quantile(x, lo_q)), float(np.quantile(x, hi_q))],
                           "std_ratio": se / ana if ana > 0 else None}
        out["connections"][c.name] = entry
    return out


BOOTSTRAP_RATIO_MAX = 1.5
"""The bootstrap's standard error above this multiple of the analytic one: the interval may be too narrow (with
100–200 replicates the ratio's own sampling scatter is ~5–7 %; a block bootstrap over a few hundred lines adds
~10–20 %)."""
BOOTSTRAP_RATIO_MIN = 0.5
"""… below this fraction: the interval may be needlessly wide (conservative, so a wider margin)."""
BOOTSTRAP_MIN_REPLICATES = 30
"""Fewer replicates give too noisy a standard deviation to judge the analytic one."""


def bootstrap_warnings(boot: dict | None) -> list[str]:
    """Warnings where the bootstrap's standard deviation and the analytic standard error disagree."""
    if not boot or boot["replicates"] < BOOTSTRAP_MIN_REPLICATES:
        return []
    out = []
    for name, params in boot["connections"].items():
        for p, b in params.items():
            r = b.get("std_ratio")
            if r is not None and not (BOOTSTRAP_RATIO_MIN <= r <= BOOTSTRAP_RATIO_MAX):
                out.append(f"{name}: the bootstrap's standard error of {p} is {r:.2g}× the analytic one: the "
                           "interval may be " + ("too narrow" if r > 1 else "too wide")
                           + " (see diagnostics.bootstrap)")
    return out


def check_bootstrap(replicates: int, n_lines: int, n_conn: int, n_basis: int) -> None:
    """Refuse a bootstrap larger than :func:`~frfid.engine.fit.bootstrap_limit` allows, before any work."""
    if replicates <= 0:
        return
    memory = usable_memory()
    limit, per = bootstrap_limit(n_lines, n_conn, n_basis, memory)
    if replicates > limit:
        why = (f"more than {MAX_BOOTSTRAP} change nothing in the report" if limit == MAX_BOOTSTRAP else
               f"each needs {per / 1024:.0f} kB for {n_lines} lines and {n_conn} connection(s), and "
               f"{memory / 2**30:.1f} GB of memory is available")
        raise InputError(f"bootstrap of {replicates} replicates: at most {limit} for this problem ({why}; "
                         "2000 are usual)")


def run_bootstrap(f: Fitted, results: list[ConnectionResult], diag: dict) -> list[str]:
    """The block bootstrap the options ask for, into ``diag["bootstrap"]``; its warnings."""
    if f.options.bootstrap <= 0:
        return []
    diag["bootstrap"] = bootstrap_summary(f.stats, f.fit, f.model, f.ok, f.options.bootstrap, f.options.seed,
                                          f.options.confidence, f.problem.connections, results)
    return bootstrap_warnings(diag["bootstrap"])
