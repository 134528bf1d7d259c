"""Stage 9: can the intervals be trusted? The set-up checks per connection and the fit-level warnings, each
written by the check that knows why (:mod:`frfid.engine.setup_checks` holds the statistics and thresholds).

Order matters for the report: per connection, systematic misfit, band consistency, a missing connection beside
it, swapped states, a wrong quantity, then the magnitude-only bias; run-wide, missing connections, swapped
states, a wrong quantity, the model's misfit, non-circular noise, correlated residuals, few usable lines.
"""

from __future__ import annotations

import math

import numpy as np

from frfid.engine.noisefloor import CIRCULARITY_MIN
from frfid.engine.result import ConnectionResult
from frfid.engine.setup_checks import (
    band_consistency,
    band_reasons,
    connection_misfit,
    misfit_reasons,
    quantity_reasons,
    swapped,
    untouched_entries,
)
from frfid.engine.wholeband import Fitted

EXACT_SCALE = 1e-7
"""A fit whose noise scale is below this (relative model: 1e-7 of |H|) fits round-off: its residuals carry no
sign of systematic error."""
MISFIT_WARNING_RATIO = 3.0
"""The run-wide warning that the model does not describe the data: the fit's residuals above this multiple of
the noise the FRFs themselves show (a connection is marked unreliable only at
:data:`frfid.engine.setup_checks.MISFIT_RATIO`)."""
RHO_WARNING = 0.5
"""Adjacent lines' residuals correlated beyond this: the run-wide warning that the model may not fit."""
BIAS_SHARE_MAX = 0.5
"""A magnitude-only bias bound larger than this share of a parameter's standard error marks its interval
unreliable (a bias of half a standard error lowers a 95 % interval's coverage to about 92 %)."""
NON_CIRCULAR_S2 = 1e-4
"""Noise scale² above which the second-order bias of non-circular noise (relative order ε²) matters (≥ 0.01 %)."""
PART_RATIO_MIN = 0.3
"""Real and imaginary residual scales further apart than this ratio: the noise is far from circular."""
USED_SHARE_MIN = 0.5
"""Fewer than this share of the lines in the band usable: said in a warning."""


def judge(f: Fitted, results: list[ConnectionResult], diag: dict) -> list[str]:
    """Mark the connections whose intervals cannot be trusted (``ConnectionResult.add_reason``), add the checks'
    statistics to ``diag``, and return the run-wide warnings."""
    warnings = setup_checks(f, results, diag)
    for why in quantity_reasons([f.problem.connected, *f.problem.frees]):  # wrong for every connection
        warnings.append(why)
        for cr in results:
            cr.add_reason(why)
    return warnings + fit_warnings(f, results)


def setup_checks(f: Fitted, results: list[ConnectionResult], diag: dict) -> list[str]:
    """Per-connection reliability (systematic misfit, missing connections beside it, swapped states)."""
    p, sc, ls, fit, mdl = f.problem, f.scan, f.stats, f.fit, f.model
    s_frf, s_bar = f.s_frf, f.s_bar
    warnings: list[str] = []
    misfit = connection_misfit(ls, p.patterns.B, mdl, fit, f.ok, s_frf)
    diag["connection_misfit"] = {cr.name: {"residual_autocorrelation": m.rho, "noise_ratio": m.ratio,
                                           "lines": m.lines} for cr, m in zip(results, misfit, strict=True)}
    bands = band_consistency(ls, mdl, fit)
    for cr, b in zip(results, bands, strict=True):
        diag["connection_misfit"][cr.name]["band_consistency"] = {k: {"chi2": c, "limit": lim}
                                                                 for k, (c, lim) in b.items()}
    exact = s_bar < EXACT_SCALE  # round-off residuals: nothing systematic to see
    for cr, m, b in zip(results, misfit, bands, strict=True):
        if not exact and all(np.isfinite(v.std_error) for v in cr.parameters.values()):
            for why in misfit_reasons(m):
                cr.add_reason(why)
            for why, which in band_reasons(b, mdl.name == "hysteretic"):
                cr.add_reason(why, which)
    per_entry, suspects = untouched_entries(sc.uz, sc.uv, p.check.untouched, p.check_dofs, f.used,
                                            s_frf if s_frf > 0 else s_bar, fit.inflation)
    if diag["untouched"] is not None:
        diag["untouched"]["per_entry"] = per_entry
        diag["untouched"]["suspects"] = [x.to_dict() for x in suspects]
    for x in suspects:
        warnings.append(f"a connection seems missing or misplaced: {x.message}")
        for cr in results:
            if set(cr.connection.dofs) & set(x.dofs):
                cr.add_reason(f"the model misses a connection beside it: {x.message}")
    par = [{k: (v.value, v.std_error) for k, v in cr.parameters.items()} for cr in results]
    if swapped(par):
        msg = ("every stiffness and damping is negative: connected and free swapped? (the first file must be "
               "the connected state)")
        warnings.append(msg)
        for cr in results:
            cr.add_reason(msg)
    return warnings


def fit_warnings(f: Fitted, results: list[ConnectionResult]) -> list[str]:
    """Run-wide warnings from the fit's residuals: the model's misfit, non-circular noise (and the
    per-parameter bias marks it calls for), correlated residuals, few usable lines."""
    fit, s_bar, s_frf = f.fit, f.s_bar, f.s_frf
    warnings = []
    if s_frf > 0 and s_bar > MISFIT_WARNING_RATIO * s_frf:
        warnings.append(f"the fit's residuals are {s_bar / s_frf:.3g}× the noise seen in the FRFs themselves: the "
                        "model does not describe the data (a connection missing or misplaced, or another model "
                        "needed); the intervals are widened by it but may not be honest")
    lo_s, hi_s = sorted((fit.s_re, fit.s_im))
    non_circular = not f.noise.absolute and s_bar**2 > NON_CIRCULAR_S2
    if non_circular and lo_s < PART_RATIO_MIN * hi_s:  # bias ≥ 0.01 %
        warnings.append(f"the FRF noise is far from circular (one of the real and imaginary residual scales is "
                        f"{100 * lo_s / hi_s:.0f} % of the other; magnitude-only errors?): its second-order bias, "
                        f"of relative order ε² ≈ {s_bar**2:.2g}, is not in the intervals")
        flag_bias(results, s_bar**2, f.options.type_b)
    elif non_circular and f.noise.circularity < CIRCULARITY_MIN:
        warnings.append(f"the FRF noise is magnitude-only (its line-to-line scatter out of phase with the FRF is "
                        f"{100 * f.noise.circularity:.0f} % of the in-phase part; circular noise gives ≈ 100 %): "
                        f"the inverse's second-order bias, of relative order ε² ≈ {s_bar**2:.2g}, is not in the "
                        "intervals")
        flag_bias(results, s_bar**2, f.options.type_b)
    if fit.rho > RHO_WARNING:
        warnings.append(f"adjacent lines' residuals are strongly correlated (ρ = {fit.rho:.2f}): the model may "
                        "not fit (intervals are widened accordingly)")
    in_band = int(np.isin(f.reason, ("band", "exclude"), invert=True).sum())
    if f.n_used < USED_SHARE_MIN * in_band:
        warnings.append(f"only {f.n_used} of the lines in the band were usable")
    return warnings


def flag_bias(results: list[ConnectionResult], eps2: float, type_b: float = 0.0) -> None:
    """Per connection: mark the parameters whose second-order bias bound ``ε²·|θ|`` (non-circular noise, not in the
    intervals) reaches :data:`BIAS_SHARE_MAX` of their standard error — unless a declared type-B term of at least
    ``ε²`` (relative) already accounts for it in the total interval."""
    if type_b >= eps2:
        return
    for cr in results:
        hit = [n for n, est in cr.parameters.items()
               if np.isfinite(est.std_error) and eps2 * abs(est.value) > BIAS_SHARE_MAX * est.std_error]
        if hit:
            worst = max(eps2 * abs(cr.parameters[n].value) / cr.parameters[n].std_error for n in hit)
            cr.add_reason(f"non-circular (magnitude-only) FRF noise: its bias, up to ε² ≈ {eps2:.2g} of the value, "
                          f"reaches {worst:.2g} standard errors of {', '.join(hit)} (declare it with --type-b "
                          f"{_up(eps2)} to carry it in a total interval)", hit)


def _up(x: float) -> str:
    """``x`` rounded up to two significant digits, as text."""
    if x <= 0:
        return "0"
    e = math.floor(math.log10(x)) - 1
    return f"{math.ceil(x / 10**e) * 10**e:.2g}"
