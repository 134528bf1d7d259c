"""The identification: a short sequence of named stages, each in its own module.

``Zc(ω) = H_conn⁻¹ − H_free⁻¹ = Σ_e c_e(ω) B_e`` (docs/method.md, "The identity") is fitted jointly over lines and
entries by weighted least squares with first-order propagated noise. The stages, in order:

==========================  =====================================================================================
:mod:`~frfid.engine.prepare`  the states aligned on common lines, the connections, the DOF sets and patterns
:mod:`~.noisemodel`           coherence, floor or relative noise, as the files and options allow
:mod:`~.scan`                 one chunked pass over the lines: convert, invert, propagate
:mod:`~.select`               the user's band and exclusions, singular lines
:mod:`~.lines`                weights from the neighbouring lines' propagated variances
:mod:`~.wholeband`            the screened robust fit and its covariance (:class:`~.wholeband.Fitted`)
:mod:`~.parameters`           each connection's parameters and intervals
:mod:`~.perline`              per-line estimates
:mod:`~.diagnostics`          the diagnostics summary; the bootstrap (an extension)
:mod:`~.judge`                set-up checks and the fit's misfit and bias warnings
:mod:`~.frfcheck`             the connected FRFs predicted from the free state and the fit, against the measured
:mod:`~.budget`               estimated and declared type-B terms combined with the statistical one
:mod:`~.bands`                the frequency-trend check and per-band estimates (extensions)
:mod:`~.fractional`           the fractional Zener model on the band fit (an extension)
==========================  =====================================================================================

Notes
-----
- Both states are symmetrised (reciprocity) and inverted in batches; only the pattern-touched entries of ``Zc``,
  their first-order noise (co)variances (through both inverses) and a few per-line summaries are kept.
- A line's weight comes from the propagated variances of its neighbouring lines, never its own: weights from the
  noisy line itself correlate with its noise (biased, over-confident: 61 % coverage for 95 % in
  tests/test_engine_coverage.py). The covariance is the sandwich ``s² N⁻¹ M N⁻¹`` with ``M`` from each line's own
  propagated covariance, so misjudged weights cost efficiency, not honesty; by default its middle is taken from
  the fit's residuals (HC2 + HAC, :mod:`frfid.engine.hac`), else ``s²`` is estimated separately for the real and
  imaginary parts and adjacent-line correlation widens it by ``(1+ρ)/(1−ρ)``.
- Entries where first-order propagation fails (a state's inverse too noisy: stiff connections near the noise
  floor, nearly singular matrices) are dropped, with a threshold that tightens while it moves the estimate. A
  connection left without usable lines is reported as not determined (infinite standard error, no interval)
  rather than with a confident wrong number.
- Lines: user band and exclusions, singular matrices, sensitive lines (near FRF zeros or uninformative), and
  outliers from a Huber-reweighted fit are left out and counted.
- A new stage is a function in its own module taking :class:`~frfid.engine.wholeband.Fitted` (or an earlier
  stage's output) and returning what it adds, its warnings included; :func:`identify` only calls the stages.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from frfid.engine.bands import estimate_bands, trend_stage
from frfid.engine.budget import apply_budget
from frfid.engine.connections import Connection
from frfid.engine.diagnostics import check_bootstrap, diagnose, run_bootstrap
from frfid.engine.discover import discover
from frfid.engine.fit import MODELS
from frfid.engine.fractional import fit_fractional
from frfid.engine.frfcheck import frf_check
from frfid.engine.h1bias import estimate_h1_bias, h1_terms, unknown_bias_warnings
from frfid.engine.identity import STANDARD, Identity
from frfid.engine.judge import judge
from frfid.engine.law import band_law
from frfid.engine.leakage import plan_leakage, screen_leakage
from frfid.engine.leakfit import bias_dominated, exponential_map, leakage_terms
from frfid.engine.lines import weigh
from frfid.engine.noisemodel import choose_noise
from frfid.engine.options import FRACTIONAL, Options
from frfid.engine.parameters import estimate_parameters, parameter_covariance
from frfid.engine.perline import per_line
from frfid.engine.prepare import prepare, refuse_one_state
from frfid.engine.result import REASONS, Result
from frfid.engine.scan import scan
from frfid.engine.select import select_lines
from frfid.engine.wholeband import fit_whole_band
from frfid.errors import InputError
from frfid.frf import FRFData


def identify(connected: FRFData, free: FRFData | Sequence[FRFData], connections: Sequence[Connection] | None = None,
             options: Options | None = None, *, progress: Callable[[int, int], None] | None = None,
             identity: Identity | None = None, **overrides: Any) -> Result:
    """Identify connection stiffness and damping from FRFs measured with and without the connections.

    Parameters
    ----------
    connected
        FRFs of the structure with its connections (any quantity; converted to receptance, m/N).
    free
        FRFs without the connections: one dataset, or one per separately measured substructure (joined
        block-diagonally).
    connections
        Connections to identify; default one connection to ground at every DOF both states share, or, with
        several free datasets (substructures), the connections the data show (:mod:`frfid.engine.discover`).
    options, **overrides
        How to run (:class:`frfid.engine.options.Options`: model, band, noise model, confidence, bands, …);
        keywords override its fields by name, e.g. ``identify(c, f, model="kdm", band=(5, 500))``.
    progress
        Called as ``progress(lines_done, lines_total)`` during the pass over the data.
    identity
        Which identity turns the FRFs into connection dynamic stiffness (:mod:`frfid.engine.identity`); the
        in-situ estimator (:mod:`frfid.engine.insitu`) supplies its own.

    Returns
    -------
    Result
        Parameters in SI units (N/m, N s/m, kg, loss factor), per-line estimates and diagnostics.

    Raises
    ------
    InputError
        Unusable inputs: a connection DOF not measured, no common DOF, grids that differ, a band without lines,
        every line singular, bad options.
    """
    opts = Options.build(options, **overrides)
    opts.check()
    opts = Options.build(opts, bands=opts.band_spec())  # a band file read once
    frees = [free] if isinstance(free, FRFData) else list(free)
    if not frees:
        raise InputError("no free-state data given")
    if connections is None:  # the default connections: every DOF in one state only is named, never dropped
        refuse_one_state(connected, frees)
    if connections is None and len(frees) > 1:  # substructures: find the connections, never ground them all
        found, msgs = discover(connected, frees, lambda cs: identify(connected, frees, cs, opts, progress=progress))
        found.warnings[:0] = msgs
        return found
    run = opts.for_fit()
    problem = prepare(connected, frees, connections, run, identity or STANDARD)
    problem, h1 = estimate_h1_bias(problem, run)
    problem, leak = plan_leakage(problem, run)
    noise = choose_noise(problem, run)
    sc = scan(problem, noise, progress, keep_conn=True, leak=leak)  # H_c⁻¹ for the budget and the scale check
    reason = screen_leakage(select_lines(problem, sc.singular, run), sc.leak_ratio)
    mdl = MODELS[run.model]
    if run.bootstrap > 0:
        check_bootstrap(run.bootstrap, int((reason == "").sum()), len(problem.connections),
                        max(len(mdl.re_names), len(mdl.im_names)))
    f = fit_whole_band(problem, noise, sc, weigh(problem.omega, sc, problem.patterns), reason, run)
    f_out, exp_warnings = exponential_map(f, leak)  # the parameters of s = iω (an exponential window's shift undone)
    results, param_warnings = estimate_parameters(f_out)
    diag = diagnose(f)
    judged, diagnosis = judge(f, results, diag)
    warnings = [*noise.warnings, *f.warnings, *exp_warnings, *param_warnings, *judged, *run_bootstrap(f, results, diag)]
    diag["h1_bias"], diag["leakage"] = h1.diagnostics(), leak.diagnostics()
    if leak.carry:
        diag["leakage"]["lines_bias_above_noise"] = bias_dominated(f)
    apply_budget(f_out, results, diag, [*h1_terms(f, h1), *leakage_terms(f)])
    frf, frf_warnings = frf_check(f) if opts.model != FRACTIONAL else (None, [])  # fractional: its own law, below
    diag["frf_check"] = frf.diagnostics() if frf is not None else None
    warnings += frf_warnings
    warnings += trend_stage(f, diag)
    band_set, band_warnings = estimate_bands(f, run.band_spec(), leak.correlation_lags)
    band_frf = band_law(band_set, [c.name for c in problem.connections]) if band_set and opts.bands else None
    if band_frf is not None:  # what the user reads of a frequency-dependent connection: its band values
        frf_b, frf_b_warnings = frf_check(f, band_frf, "bands: the per-band values (joined between band centres)")
        diag["frf_check_bands"] = frf_b.diagnostics()
        band_warnings += frf_b_warnings
    result = Result(connections=results, per_line=per_line(f),
                    lines={"total": f.reason.size, "used": f.n_used,
                           "excluded": {r: int((f.reason == r).sum()) for r in REASONS}},
                    model=run.model, confidence=float(run.confidence), noise_model=noise.name,
                    noise_scale=f.s_bar, n_eff=float(f.fit.n_eff), dofs=tuple(problem.dofs), diagnostics=diag,
                    warnings=warnings + band_warnings,
                    notices=[*problem.notices, *h1.notices, *leak.notices, *noise.notices, *sc.notices],
                    bands=band_set, covariance=parameter_covariance(problem.connections, mdl, f_out.fit),
                    ignored_dofs=dict(problem.ignored), diagnosis=diagnosis, frf_check=frf)
    if opts.model == FRACTIONAL:
        result = fit_fractional(result, run.confidence)
        frf, law_warnings = frf_check(f, result.law)  # the law reported, not the constant fit it started from
        result.warnings += law_warnings
        result.diagnostics["frf_check"], result.frf_check = frf.diagnostics(), frf
        if result.diagnostics["fractional"]["misfit"]:  # the band values stand in for it (stiffness table)
            result.notices.append("the fractional model does not describe the data: the per-band values are "
                                  "reported beside it, and a stiffness table is made from them")
        elif opts.bands is None:
            result.bands = None
    result.warnings += unknown_bias_warnings(h1, result.connections, problem, band_set)  # the model's own values
    result.fold()
    return result
