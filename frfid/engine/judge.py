"""Stage 9: can the intervals be trusted? The set-up checks per connection and the fit-level warnings, each
written by the check that knows why (:mod:`frfid.engine.setup_checks` holds the statistics and thresholds).

Order matters for the report: per connection, systematic misfit, band consistency, a missing connection beside
it, a wrong quantity, the magnitude-only bias, then the diagnosis; run-wide, missing connections, a wrong
quantity, the model's misfit, non-circular noise, correlated residuals, few usable lines.

Then, where the data allow, a bound on the systematic error behind each bounded reason
(:func:`systematic_bounds`: decisions widen the interval by it, :func:`frfid.checks.decision_interval`), and the
one cause that explains what the checks found (:func:`diagnose`: states swapped, a scale factor between them, a
diagonal joint missing its coupling, a joint's rotations not measured), reported first with the warnings it
explains folded under it.
"""

from __future__ import annotations

import math

import numpy as np

from frfid.engine.noisefloor import CIRCULARITY_MIN
from frfid.engine.result import ConnectionResult, Diagnosis, units_of
from frfid.engine.setup_checks import (
    SWAP_Z,
    Blocks,
    ScaleTest,
    Suspect,
    band_consistency,
    band_reasons,
    block_estimates,
    connection_misfit,
    misfit_reasons,
    quantity_reasons,
    scale_factor,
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


def judge(f: Fitted, results: list[ConnectionResult], diag: dict) -> tuple[list[str], Diagnosis | None]:
    """Mark the connections whose intervals cannot be trusted (``ConnectionResult.add_reason``), bound the
    systematic error where the data allow (:func:`systematic_bounds`), add the checks' statistics to ``diag``;
    return the run-wide warnings and the one cause that explains them, when the checks find one
    (:func:`diagnose`)."""
    blocks = block_estimates(f.stats, f.model, f.fit)
    warnings, suspects = setup_checks(f, results, diag, blocks)
    for why in quantity_reasons([f.problem.connected, *f.problem.frees]):  # wrong for every connection
        warnings.append(why)
        for cr in results:
            cr.add_reason(why)
    warnings += fit_warnings(f, results)
    diagnosis = diagnose(f, results, diag, suspects)
    if diagnosis is not None:
        for cr in results:  # no bound stands for it: every interval rests on the wrong data or model
            cr.add_reason(f"{diagnosis.headline} (see the diagnosis)")
    systematic_bounds(results, blocks, f.s_bar**2)
    return warnings, diagnosis


SYMPTOMS = ("a connection seems missing or misplaced", "the model misses a connection beside it",
            "the model does not describe the data", "systematic misfit", "adjacent lines' residuals are strongly",
            "depends on frequency", "not determined: on every line", "determine the connections only poorly",
            "first-order noise propagation is doubtful", "stiffness estimate is not positive",
            "is consistent with 0", "is weakly determined", "the FRF noise is far from circular",
            "the FRF noise is magnitude-only", "non-circular (magnitude-only) FRF noise",
            "of the lines in the band were usable",
            "entries between the joint's DOFs that the diagonal model leaves out")
"""Markers of the messages a cause that breaks the whole fit explains (folded under its diagnosis)."""


def diagnose(f: Fitted, results: list[ConnectionResult], diag: dict, suspects: list[Suspect]) -> Diagnosis | None:
    """The one cause that explains what the checks found, most specific first: the states swapped, one scale
    factor between them, a diagonal joint missing its coupling, a joint's rotations not measured. Its statistics
    go to ``diag["diagnosis_tests"]`` whether or not it is found."""
    tests: dict = {}
    diag["diagnosis_tests"] = tests
    par = [{k: (v.value, v.std_error) for k, v in cr.parameters.items()} for cr in results]
    two = f.problem.identity.two_states
    if two and swapped(par):
        neg = [f"{cr.name} k = {cr.parameters['stiffness'].value:.3g} {units_of(cr.connection)['stiffness']}"
               for cr in results if cr.parameters["stiffness"].value < -SWAP_Z * cr.parameters["stiffness"].std_error]
        return Diagnosis("states_swapped", "the connected and free states look swapped: every stiffness and "
                         f"damping the data determine is negative ({', '.join(neg)})",
                         "give the connected state (with the connections) first and the free state after it; "
                         "--force identifies them as given", {"negative": neg}, True, SYMPTOMS)
    st = scale_stage(f)
    tests["scale_factor"] = st.to_dict() if st is not None else None
    if st is not None and st.diagnosed:
        what = f" = {st.named}" if st.named else " (no common unit factor: a wrong sensitivity or gain?)"
        return Diagnosis("scale_factor", f"one factor between the states explains the data: the connected state's "
                         f"FRFs are {st.factor:.4g}×{what} what the free state and the connections imply",
                         "check both files' units and calibration (the file that holds numbers in another unit "
                         "than its label says); relabel or convert it, or --force to accept the result",
                         st.to_dict(), bool(st.named), SYMPTOMS)
    joint = coupling_suspects(results, suspects)
    if joint is not None:
        return Diagnosis("coupling_missing", f"the joint {joint} couples its directions: the entries its diagonal "
                         "model leaves out hold "
                         + ", ".join(f"Zc({x.dofs[0].name},{x.dofs[1].name}) = {x.value.real:.3g} {x.unit}"
                                     for x in suspects),
                         "fit the coupling terms with --joint-matrix full", {"joint": joint}, False,
                         ("a connection seems missing or misplaced", "the model misses a connection beside it",
                          "entries between the joint's DOFs that the diagonal model leaves out"))
    if rotations_unmeasured(f.problem.check_dofs, results, suspects):
        nodes = sorted({d.node for cr in results for d in cr.connection.dofs})
        return Diagnosis("rotations_unmeasured", f"the joint's rotations are not measured: only translations are "
                         f"(at nodes {', '.join(map(str, nodes))}), and {len(suspects)} entries of Zc away from the "
                         "connection are far above their noise, as a joint that also carries moments makes them",
                         "measure the rotations at the joint's nodes (or derive them from several translations "
                         "around each, a virtual point) and identify the joint over them (--joint NODE:NODE)",
                         {"suspects": len(suspects)}, False, SYMPTOMS)
    return None


def scale_stage(f: Fitted) -> ScaleTest | None:
    """:func:`frfid.engine.setup_checks.scale_factor` on the candidate lines with their weights before the
    screening's entry drops (a scale error makes the screening drop what it would explain)."""
    if f.scan.zc is None or not f.problem.identity.two_states:
        return None
    ls = f.screened.stats_display  # the weights before the entry drops: ``lines.stats(lines.w[ok])``
    return scale_factor(ls, f.lines.rows("zc"), f.cand.astype(float), f.problem.patterns.B, f.model, f.s_frf)


def coupling_suspects(results: list[ConnectionResult], suspects: list[Suspect]) -> str | None:
    """The diagonal joint whose DOFs hold every suspect entry (between different directions), or None."""
    if not suspects:
        return None
    joints: dict[str, set] = {}
    coupled = {cr.connection.joint for cr in results if cr.connection.kind.endswith("coupling")}
    for cr in results:
        if cr.connection.joint and cr.connection.joint not in coupled:
            joints.setdefault(cr.connection.joint, set()).update(cr.connection.dofs)
    for name, dofs in joints.items():
        dirs = {d.direction for d in dofs}
        if len(dirs) > 1 and all(set(x.dofs) <= dofs and x.dofs[0].direction != x.dofs[1].direction
                                 for x in suspects):
            return name
    return None


def rotations_unmeasured(dofs: list, results: list[ConnectionResult], suspects: list[Suspect]) -> bool:
    """Translations only, a connection between nodes, and suspect entries away from it: a joint that carries
    moments couples the translations around it through its rotations (docs/joints.md)."""
    if len(suspects) < 2 or any(d.kind == "rotation" for d in dofs):
        return False
    between = [cr for cr in results if cr.connection.kind in ("pair", "joint_coupling")]
    if not between:
        return False
    at = {d for cr in between for d in cr.connection.dofs}
    return any(not set(x.dofs) <= at for x in suspects) and not springs_explain(suspects)


SPRING_MATCH = 1.5
"""Entries of one missing spring agree within this factor (``Zc_cc ≈ Zc_dd ≈ −Zc_cd``)."""


def springs_explain(suspects: list[Suspect]) -> bool:
    """True when the suspect entries form the pattern of missing springs: every off-diagonal ``(c, d)`` with
    both diagonals ``(c, c)``, ``(d, d)`` among them, of the opposite sign and a similar size (a spring between
    ``c`` and ``d``), the other diagonals alone (springs to ground). Entries a joint carrying moments spreads over
    the translations around it do not form it."""
    diag = {x.dofs[0]: x.value.real for x in suspects if x.dofs[0] == x.dofs[1]}
    for x in suspects:
        c, d = x.dofs
        if c == d:
            continue
        v = -x.value.real
        for end in (c, d):
            k = diag.get(end)
            if k is None or v == 0 or not (1 / SPRING_MATCH <= k / v <= SPRING_MATCH):
                return False
    return True


def systematic_bounds(results: list[ConnectionResult], blocks: Blocks | None, eps2: float) -> None:
    """Per parameter whose interval a bounded reason marks unreliable, a bound on the systematic error behind it
    (``ConnectionResult.systematic``, SI), from the data:

    - ``spread`` (a systematic misfit: correlated or oversized residuals, blocks that disagree): the largest
      distance of the estimates from the four contiguous blocks of the band (:func:`block_estimates`) from the
      whole-band estimate. A smooth error that changes over frequency moves the block estimates apart; the
      whole-band estimate is their weighted mean, so its own systematic error is within their spread as long as
      the error is not the same on every line (that one no fit sees: declare it, docs/checks.md).
    - ``bias`` (non-circular noise): its second-order bound ``ε²·|θ|``.

    The components add (a bound, not a standard uncertainty); a reason whose kind has no component (too few
    lines for blocks) is not covered and leaves the interval unreliable.
    """
    for e, cr in enumerate(results):
        for name, est in cr.parameters.items():
            reasons = cr.parameter_reasons.get(name, [])
            kinds = {cr.bounded[r] for r in reasons if r in cr.bounded}
            if not kinds or not np.isfinite(est.std_error):
                continue
            comp: dict[str, float] = {}
            if "spread" in kinds and blocks is not None:
                spread = blocks.spread(name, e, est.value)
                if spread is not None:
                    comp["block_spread"] = spread
            if "bias" in kinds:
                comp["bias"] = eps2 * abs(est.value)
            have = {"spread": "block_spread" in comp, "bias": "bias" in comp}
            covers = [r for r in reasons if r in cr.bounded and have[cr.bounded[r]]]
            if covers:
                cr.systematic[name] = {"bound": float(sum(comp.values())), "components": comp, "covers": covers}


def setup_checks(f: Fitted, results: list[ConnectionResult], diag: dict,
                 blocks: Blocks | None = None) -> tuple[list[str], list[Suspect]]:
    """Per-connection reliability (systematic misfit, missing connections beside it); the warnings and the
    untouched entries found far above their noise."""
    p, sc, ls, fit, mdl = f.problem, f.scan, f.stats, f.fit, f.model
    s_frf, s_bar = f.s_frf, f.s_bar
    warnings: list[str] = []
    misfit = connection_misfit(ls, p.patterns.B, mdl, fit, f.ok, s_frf)
    diag["connection_misfit"] = {cr.name: {"residual_autocorrelation": m.rho, "noise_ratio": m.ratio,
                                           "lines": m.lines} for cr, m in zip(results, misfit, strict=True)}
    bands = band_consistency(blocks, len(results))
    for cr, b in zip(results, bands, strict=True):
        diag["connection_misfit"][cr.name]["band_consistency"] = {k: {"chi2": c, "limit": lim}
                                                                 for k, (c, lim) in b.items()}
    exact = s_bar < EXACT_SCALE  # round-off residuals: nothing systematic to see
    for cr, m, b in zip(results, misfit, bands, strict=True):
        if not exact and all(np.isfinite(v.std_error) for v in cr.parameters.values()):
            for why in misfit_reasons(m):
                cr.add_reason(why, bound="spread")
            for why, which in band_reasons(b, mdl.name == "hysteretic"):
                cr.add_reason(why, which, bound="spread")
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
    return warnings, suspects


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
                          f"{_up(eps2)} to carry it in a total interval)", hit, bound="bias")


def _up(x: float) -> str:
    """``x`` rounded up to two significant digits, as text."""
    if x <= 0:
        return "0"
    e = math.floor(math.log10(x)) - 1
    return f"{math.ceil(x / 10**e) * 10**e:.2g}"
