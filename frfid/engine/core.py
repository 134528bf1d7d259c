"""The identification: inputs checked and aligned, one chunked pass over the lines, then the fit."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from frfid.engine.bands import fit_bands, make_bands, trend_check
from frfid.engine.budget import check_terms, combine, state_sensitivities
from frfid.engine.connections import Connection, Patterns, build_patterns
from frfid.engine.diagnostics import bootstrap_summary, bootstrap_warnings, summarize
from frfid.engine.discover import discover
from frfid.engine.fit import MODELS, FitResult, LineStats, Model, per_line_estimates, robust_fit
from frfid.engine.fractional import FRACTIONAL, fit_fractional
from frfid.engine.hac import MAX_LAG, empirical_covariance
from frfid.engine.inputs import State, align, check_options, dof_sets, names
from frfid.engine.noise import entry_variances, loo_smooth, symmetrisation_factor
from frfid.engine.noisefloor import CIRCULARITY_MIN, floor_chunk, floor_coefficients
from frfid.engine.quantiles import t_ppf
from frfid.engine.result import REASONS, ConnectionResult, Estimate, PerLine, Result
from frfid.engine.screen import (
    ENTRY_NONLINEARITY_MAX,
    MIN_LINES,
    SMOOTH_HALF_WIDTH,
    apply_thresholds,
    drop_nonlinear_entries,
    frf_noise_scale2,
    sensitive_lines,
)
from frfid.engine.setup_checks import (
    band_consistency,
    band_reasons,
    connection_misfit,
    misfit_reasons,
    quantity_reasons,
    swapped,
    untouched_entries,
)
from frfid.engine.stiffness import LineQuantities, line_quantities
from frfid.errors import InputError
from frfid.frf import FRFData

CHUNK_LINES = 4096
"""Most lines processed at once."""
CHUNK_BYTES = 4e6
"""Target size of one complex ``(lines, m, m)`` array in a chunk (fewer lines for large DOF sets, and at most a
sixteenth of the lines)."""
DEFAULT_AVERAGES = 10
"""Number of averages assumed for the coherence noise model when neither the files nor the caller say."""
EXACT_SCALE = 1e-7
"""A fit whose noise scale is below this (relative model: 1e-7 of |H|) fits round-off: its residuals carry no
sign of systematic error."""
WEIGHTING = "smoothed"
"""``"smoothed"``: weights from the neighbours' propagated variances (docs/method.md, "Weights and noise
propagation"; the default, chosen by Monte Carlo). ``"naive"``: from the line's own noisy data — biased and
over-confident, kept for the test that shows it."""


def identify(connected: FRFData, free: FRFData | Sequence[FRFData], connections: Sequence[Connection] | None = None,
             *, model: str = "kd", band: tuple[float, float] | None = None,
             exclude: Sequence[tuple[float, float]] = (), confidence: float = 0.95, averages: int | None = None,
             noise: str = "auto", robust: bool = True, bootstrap: int = 0, seed: int = 0,
             common_lines: bool = False, progress: Callable[[int, int], None] | None = None,
             extra_dofs: bool = False, uncertainty: Mapping[str, float] | None = None,
             bands: tuple[str, Sequence[float]] | None = None, identity: Identity | None = None,
             covariance: str = "empirical") -> Result:
    """Identify connection stiffness and damping from FRFs measured with and without the connections.

    Uses ``Zc(ω) = H_conn⁻¹ − H_free⁻¹ = Σ_e c_e(ω) B_e`` (docs/method.md, "The identity"), fitted jointly over
    lines and entries by weighted least squares with first-order propagated noise.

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
    model
        ``"kd"``: k + jωd; ``"kdm"``: k − ω²m + jωd; ``"hysteretic"``: k(1 + jη); ``"fractional"``: the
        fractional Zener model (:mod:`frfid.engine.fractional`), fitted on the per-band fit of ``bands``
        (third-octaves when not given).
    band
        ``(fmin, fmax)`` Hz: use only these lines.
    exclude
        Bands ``(lo, hi)`` Hz to leave out (hum, known bad regions).
    confidence
        Level of the confidence intervals.
    averages
        Number of averages behind the FRFs (coherence noise model); overrides the files.
    noise
        ``"auto"`` (coherence when both states carry it, else ``"floor"``), ``"coherence"``, ``"floor"``
        (relative noise plus an additive floor per entry, both estimated from the FRFs' line-to-line roughness:
        how H1 estimates behave; engine/noisefloor.py) or ``"relative"`` (noise proportional to |H|).
    robust
        Huber-reweighted fit and rejection of outlier lines.
    bootstrap
        Number of block-bootstrap replicates over lines (0: none), reported in ``diagnostics``.
    seed
        Seed of the bootstrap.
    common_lines
        Use only the lines both states share; otherwise their grids must match.
    progress
        Called as ``progress(lines_done, lines_total)`` during the pass over the data.
    uncertainty
        Declared relative standard uncertainties (type B) to combine with the statistical one into a total
        interval per parameter (:data:`frfid.engine.budget.TERMS`: ``calibration`` shared by both states,
        ``calibration_connected``, ``calibration_free``, ``type_b``), e.g. ``{"calibration": 0.01}``.
    extra_dofs
        Also form the matrices for the estimate over every other DOF complete in both states (Ren & Beards'
        over-determination). Off by default: with this estimator the extra DOFs raised the scatter 1.5–3×
        in Monte Carlo (tests/engine_cases.py). The topology check of untouched entries uses them either way.
    bands
        ``(kind, edges)`` from :func:`frfid.engine.bands.parse_bands`: also estimate every connection per band
        (``Result.bands``, :func:`frfid.engine.bands.fit_bands`).
    identity
        Which identity turns the FRFs into connection dynamic stiffness (the DOF sets, the entries used, the
        per-line quantities); default :data:`STANDARD`, ``Zc = H_conn⁻¹ − H_free⁻¹``. The in-situ estimator
        (:mod:`frfid.engine.insitu`) supplies its own.

    Returns
    -------
    Result
        Parameters in SI units (N/m, N s/m, kg, loss factor), per-line estimates and diagnostics.

    Raises
    ------
    InputError
        Unusable inputs: a connection DOF not measured, no common DOF, grids that differ, a band without lines,
        every line singular, bad options.

    Notes
    -----
    - Both states are symmetrised (reciprocity) and inverted in batches; only the pattern-touched entries of
      ``Zc``, their first-order noise (co)variances (through both inverses) and a few per-line summaries are kept.
    - A line's weight comes from the propagated variances of its neighbouring lines, never its own: weights from
      the noisy line itself correlate with its noise (biased, over-confident: 61 % coverage for 95 % in
      tests/test_engine_coverage.py). The covariance is the sandwich ``s² N⁻¹ M N⁻¹`` with ``M`` from each
      line's own propagated covariance, so misjudged weights cost efficiency, not honesty; ``s²`` is estimated
      separately for the real and imaginary parts; adjacent-line correlation widens it by ``(1+ρ)/(1−ρ)``.
    - Entries where first-order propagation fails (a state's inverse too noisy: stiff connections near the
      noise floor, nearly singular matrices) are dropped, with a threshold that tightens while it moves the
      estimate. A connection left without usable lines is reported as not determined (infinite standard error,
      no interval) rather than with a confident wrong number.
    - Lines: user band and exclusions, singular matrices, sensitive lines (near FRF zeros or uninformative),
      and outliers from a Huber-reweighted fit are left out and counted.
    """
    check_options(model, noise, confidence, bootstrap, band, exclude)
    fractional = model == FRACTIONAL
    keep_bands = bands is not None
    if fractional:  # fitted on the per-band fit (a constant complex stiffness per band) of a hysteretic run
        model = "hysteretic"
        bands = bands if bands is not None else ("third-octave", ())
    frees = [free] if isinstance(free, FRFData) else list(free)
    if not frees:
        raise InputError("no free-state data given")
    if connections is None and len(frees) > 1:  # substructures: find the connections, never ground them all
        kw = {"band": band, "exclude": exclude, "confidence": confidence, "averages": averages,
              "noise": noise, "robust": robust, "bootstrap": bootstrap, "seed": seed, "common_lines": common_lines,
              "progress": progress, "extra_dofs": extra_dofs, "uncertainty": uncertainty,
              "bands": bands if keep_bands else None, "model": FRACTIONAL if fractional else model}
        found, msgs = discover(connected, frees, lambda cs: identify(connected, frees, cs, **kw))
        found.warnings[:0] = msgs
        return found
    notices = [n for ds in (connected, *frees) for n in ds.notices]
    warnings: list[str] = []
    conn, fr, align_notices = align(connected, frees, common_lines)
    notices += align_notices
    free_dofs = set(fr.dofs)
    common = [d for d in conn.dofs if d in free_dofs]
    if not common:
        raise InputError(f"no DOF is measured in both states (connected: {names(conn.dofs)}; free {fr.source}: "
                         f"{names(fr.dofs)})", connected.source)
    conns = [Connection.ground(d) for d in common] if connections is None else list(connections)
    if not conns:
        raise InputError("no connection to identify")
    seen: dict[tuple[str, frozenset], str] = {}
    for c in conns:  # the same pattern twice (11Z+:21Z+ and 21Z+:11Z+ are one spring) cannot be told apart
        key = (c.kind, frozenset(c.dofs))
        if key in seen:
            same = "" if seen[key] == c.name else f" (as {seen[key]} and as {c.name}: the same connection)"
            raise InputError(f"connection {c.name} is listed twice{same}")
        seen[key] = c.name
    identity = identity or STANDARD
    conn_dofs, check_dofs = identity.dof_sets(*dof_sets(conn, fr, conns))
    dofs = check_dofs if extra_dofs else conn_dofs
    patterns = identity.patterns(conns, dofs)
    check = identity.patterns(conns, check_dofs)

    # noise model
    coh_ok = conn.has_coherence(check_dofs) and fr.has_coherence(check_dofs)
    if noise == "coherence" and not coh_ok:
        which = [s.source for s in (conn, fr) if not s.has_coherence(check_dofs)]
        raise InputError(f"noise model 'coherence' needs coherence for every FRF used; {', '.join(which)} "
                         "has none for some of them")
    noise_model = "coherence" if (noise == "coherence" or (noise == "auto" and coh_ok)) else \
        ("relative" if noise == "relative" else "floor")
    floor_coefs, circularity = (floor_coefficients({"connected": conn, "free": fr}, check_dofs)
                                if noise_model == "floor" else (None, 1.0))
    if noise_model == "floor" and floor_coefs is None:
        noise_model = "relative"
        notices.append("the FRFs change shape between neighbouring lines on many lines (line spacing coarse for "
                       "their resonances): their noise floor cannot be estimated, relative noise assumed")
    navg = {"connected": 1.0, "free": 1.0}
    if noise_model == "coherence":
        for key, st in (("connected", conn), ("free", fr)):
            n_ = averages if averages is not None else st.averages()
            if n_ is None:
                n_ = DEFAULT_AVERAGES
                warnings.append(f"number of averages of {st.source} unknown: {DEFAULT_AVERAGES} assumed for the "
                                "coherence noise model (only the reported noise scale depends on it)")
            navg[key] = float(n_)

    # one chunked pass over the lines
    freq = connected.frequency[conn.index[0]]
    n = freq.size
    m = len(dofs)
    terms = check_terms(uncertainty)
    per_state = bool({"calibration_connected", "calibration_free"} & set(terms))
    sc = _scan(conn, fr, check_dofs, patterns, check, len(dofs), noise_model == "coherence", navg, progress,
               floor_coefs, keep_conn=per_state, lines=identity.lines)
    notices += sc.notices
    z, var, cov, singular = sc.z, sc.var, sc.cov, sc.singular

    # line selection
    reason = np.full(n, "", dtype=object)
    if band is not None:
        lo, hi = float(band[0]), float(band[1])
        reason[(freq < lo) | (freq > hi)] = "band"
        if (reason == "").sum() == 0:
            raise InputError(f"band {lo:g}–{hi:g} Hz leaves no frequency line (the data cover "
                             f"{freq[0]:g}–{freq[-1]:g} Hz)", connected.source)
    for lo, hi in exclude:
        reason[(reason == "") & (freq >= float(lo)) & (freq <= float(hi))] = "exclude"
    if (reason == "").sum() == 0:
        raise InputError("the band and exclude options leave no frequency line", connected.source)
    reason[(reason == "") & singular] = "singular"
    if (reason == "").sum() == 0:
        raise InputError(f"the FRF matrix over {names(dofs)} is singular or not finite on every line used "
                         f"(with {fr.source})", connected.source)

    mdl = MODELS[model]
    if bootstrap > 0:
        _check_bootstrap(bootstrap, int((reason == "").sum()), len(conns), max(len(mdl.re_names), len(mdl.im_names)))

    # weights from neighbouring lines' propagated variances, the line itself left out
    ok = np.nonzero(~singular)[0]
    vs = np.zeros_like(var)
    vs[ok] = loo_smooth(var[ok], SMOOTH_HALF_WIDTH) if WEIGHTING == "smoothed" else var[ok]
    pos = vs[ok][vs[ok] > 0]
    floor = (pos.min() if pos.size else 1.0) * 1e-6
    w = np.zeros_like(var)
    w[ok] = 1.0 / np.maximum(vs[ok], floor)
    omega = 2.0 * np.pi * freq
    lines = Lines(omega, ok, sc, w, vs, patterns)
    mdl = MODELS[model]
    cand = reason[ok] == ""

    scr = screened_fit(lines, mdl, cand, robust, warnings)
    fit, stats_all, stats_display = scr.fit, scr.stats, scr.stats_display
    if covariance == "empirical":
        fit = empirical_covariance(stats_all, patterns.B, mdl, fit, ok)
    elif covariance != "model":
        raise ValueError(f"unknown covariance {covariance!r} (model or empirical)")
    w_ok, undetermined, thresholds, sens, active = scr.w, scr.undetermined, scr.thresholds, scr.sens, scr.active
    s2_frf, screen_scale = scr.s2_frf, scr.screen_scale
    if active.sum() < MIN_LINES:
        raise InputError(f"only {int(active.sum())} usable line(s) left after excluding sensitive lines: too few "
                         "for an estimate", connected.source)
    sub = reason[ok]
    sub[sens] = "sensitive"
    sub[fit.outlier & active] = "outlier"
    reason[ok] = sub
    used = np.zeros(n, bool)
    used[ok] = fit.h > 0
    n_used = int(used.sum())
    if n_used < MIN_LINES:
        raise InputError(f"only {n_used} usable line(s): too few for an estimate", connected.source)

    # parameters and intervals
    E = len(conns)
    n_par = (len(mdl.re_names) + len(mdl.im_names)) * E
    dof_t = max(fit.n_eff - n_par, 1.0)
    tq = float(t_ppf(0.5 + confidence / 2.0, dof_t))
    results = _parameters(conns, mdl, fit, tq, confidence)
    if undetermined.any():  # a value from all their entries on the lines used, marked as biased
        ent = (np.abs(patterns.B[:, undetermined]) > 0).any(axis=1)
        w_u = np.where(ent, w[ok], w_ok)
        st_u = LineStats.build(omega[ok], z[ok], w_u, var[ok], cov[ok], patterns.B, patterns.cov_pairs,
                               patterns.groups)
        raw = _parameters(conns, mdl, robust_fit(st_u, patterns.B, mdl, fit.h > 0, ok, robust=False), tq)
    for e in np.nonzero(undetermined)[0]:
        cr = results[e]
        cr.parameters = {k: Estimate(v.value, np.inf, (-np.inf, np.inf)) for k, v in raw[e].parameters.items()}
        cr.warnings = [f"not determined: on every line the FRFs at {names(cr.connection.dofs)} are too noisy for "
                       f"their inverse (relative error of the inverse > {ENTRY_NONLINEARITY_MAX:g}); the value "
                       "shown is biased and has no interval"]
    if not fit.well_posed:
        warnings.append(f"the {model} model's parameters are not all determined by these lines (normal matrix "
                        "singular): widen the band or use a simpler model")

    # per-line estimates
    c_line, sd_re, sd_im = per_line_estimates(stats_display, fit.s_re, fit.s_im)
    per = _per_line(freq, ok, c_line, sd_re, sd_im, stats_all, fit.h, used, reason, E)

    # diagnostics
    s_bar = float(np.sqrt(0.5 * (fit.s_re**2 + fit.s_im**2)))
    weighting = (f"propagated variances of the {2 * SMOOTH_HALF_WIDTH} neighbouring lines (the line itself left out)"
                 if WEIGHTING == "smoothed" else "the line's own propagated variances")
    s_frf = float(np.sqrt(s2_frf))
    diag = summarize(check, used, sc.cond, sc.nonlin, sc.tpow, sc.upow, sc.uvar, s_bar, s_frf, fit, dof_t, tq, m,
                     weighting)
    diag["check_dofs"] = [d.name for d in check_dofs]
    diag["screening_noise_scale"] = screen_scale
    diag["linearity_threshold"] = {c.name: float(t) for c, t in zip(conns, thresholds, strict=True)}
    diag["covariance_method"] = _covariance_method(covariance, fit.lags)
    _setup_checks(results, diag, warnings, stats_all, patterns, check, check_dofs, mdl, fit, ok, used, sc, s_frf,
                  s_bar)
    for why in quantity_reasons([connected, *frees]):  # a wrong quantity is wrong for every connection
        warnings.append(why)
        for cr in results:
            cr.add_reason(why)
    if s_frf > 0 and s_bar > 3.0 * s_frf:
        warnings.append(f"the fit's residuals are {s_bar / s_frf:.3g}× the noise seen in the FRFs themselves: the "
                        "model does not describe the data (a connection missing or misplaced, or another model "
                        "needed); the intervals are widened by it but may not be honest")
    lo_s, hi_s = sorted((fit.s_re, fit.s_im))
    non_circular = noise_model != "coherence" and s_bar**2 > 1e-4
    if non_circular and lo_s < 0.3 * hi_s:  # bias ≥ 0.01 %
        warnings.append(f"the FRF noise is far from circular (one of the real and imaginary residual scales is "
                        f"{100 * lo_s / hi_s:.0f} % of the other; magnitude-only errors?): its second-order bias, "
                        f"of relative order ε² ≈ {s_bar**2:.2g}, is not in the intervals")
        _flag_bias(results, s_bar**2, terms.get("type_b", 0.0))
    elif non_circular and circularity < CIRCULARITY_MIN:
        warnings.append(f"the FRF noise is magnitude-only (its line-to-line scatter out of phase with the FRF is "
                        f"{100 * circularity:.0f} % of the in-phase part; circular noise gives ≈ 100 %): the "
                        f"inverse's second-order bias, of relative order ε² ≈ {s_bar**2:.2g}, is not in the "
                        "intervals")
        _flag_bias(results, s_bar**2, terms.get("type_b", 0.0))
    if fit.rho > 0.5:
        warnings.append(f"adjacent lines' residuals are strongly correlated (ρ = {fit.rho:.2f}): the model may "
                        "not fit (intervals are widened accordingly)")
    if n_used < 0.5 * int(np.isin(reason, ("band", "exclude"), invert=True).sum()):
        warnings.append(f"only {n_used} of the lines in the band were usable")
    if bootstrap > 0:
        diag["bootstrap"] = bootstrap_summary(stats_all, fit, mdl, ok, bootstrap, seed, confidence, conns, results)
        warnings += bootstrap_warnings(diag["bootstrap"])
    if terms:
        sens = state_sensitivities(stats_all, patterns.B, mdl, fit, sc.zc[ok]) if per_state else None
        combine(results, terms, dof_t, confidence, sens)
        diag["uncertainty_budget"] = dict(terms)
    # does one constant describe the data? (band values of the same fit against the constant)
    trend, trend_warnings = trend_check(stats_all, fit.h, mdl, freq[ok], patterns.B, [c.name for c in conns], ok)
    diag["frequency_trend"] = trend
    warnings.extend(trend_warnings)
    band_set = None
    if bands is not None:
        band_list = make_bands(bands[0], bands[1], freq[ok][cand])
        if not band_list:
            raise InputError(f"no band of --bands holds a frequency line of the data used "
                             f"({freq[ok][cand].min():g}–{freq[ok][cand].max():g} Hz)", connected.source)
        band_set, band_warnings = fit_bands(lines, cand, band_list, bands[0], [c.name for c in conns], confidence,
                                            robust, freq, thresholds, covariance)
        warnings.extend(f"bands: {w}" for w in band_warnings)
    counts = {r: int((reason == r).sum()) for r in REASONS}
    result = Result(connections=results, per_line=per,
                    lines={"total": n, "used": n_used, "excluded": counts},
                    model=model, confidence=float(confidence), noise_model=noise_model, noise_scale=s_bar,
                    n_eff=float(fit.n_eff), dofs=tuple(dofs), diagnostics=diag, warnings=warnings,
                    notices=notices, bands=band_set, covariance=_covariance(conns, mdl, fit))
    if fractional:
        result = fit_fractional(result, confidence)
        if not keep_bands:
            result.bands = None
    return result


@dataclass
class Lines:
    """What the pass over the lines leaves for the fits: per-line quantities, weights and the patterns.

    Estimators beside the whole-band fit (:mod:`frfid.engine.bands`, :mod:`frfid.engine.fractional`) start
    from this, so that they see the same data, weights and screening.
    """

    omega: np.ndarray
    """rad/s, every line of the grid."""
    ok: np.ndarray
    """Indices of the non-singular lines (the rows of every per-line array of the fits)."""
    scan: _Scan
    w: np.ndarray
    """Weights ``1 / ṽ`` from the neighbours' variances, ``(n, T)``."""
    vs: np.ndarray
    """The smoothed variances, ``(n, T)``."""
    patterns: Patterns

    def stats(self, w_ok: np.ndarray) -> LineStats:
        """Reduced per-line quantities over the non-singular lines with weights ``w_ok``."""
        ok, sc, p = self.ok, self.scan, self.patterns
        return LineStats.build(self.omega[ok], sc.z[ok], w_ok, sc.var[ok], sc.cov[ok], p.B, p.cov_pairs, p.groups)


@dataclass
class Screened:
    """A fit with its screening (:func:`screened_fit`); per-line arrays over ``Lines.ok``."""

    fit0: FitResult
    fit: FitResult
    stats: LineStats
    """With the weights of entries where linearisation fails set to 0."""
    stats_display: LineStats
    """With every entry (for per-line estimates)."""
    w: np.ndarray
    undetermined: np.ndarray
    thresholds: np.ndarray
    sens: np.ndarray
    active: np.ndarray
    s2_frf: float
    screen_scale: dict[str, float]


def screened_fit(lines: Lines, mdl: Model, cand: np.ndarray, robust: bool, warnings: list[str],
                 thresholds: np.ndarray | None = None) -> Screened:
    """The fit of model ``mdl`` on candidate lines ``cand`` (over ``lines.ok``), with the screening.

    First robust fit; then entries and lines where linearisation fails; then the final robust fit. Warnings of
    the screening are appended to ``warnings``. ``thresholds`` (per connection): apply the linearity thresholds
    another fit of the same lines chose instead of choosing them again (:func:`screen.apply_thresholds`).
    """
    ok, sc, B = lines.ok, lines.scan, lines.patterns.B
    stats_all = lines.stats(lines.w[ok])
    fit0 = robust_fit(stats_all, B, mdl, cand, ok, robust=robust)
    # the noise yardstick for linearity: median-based, and never below what the FRFs themselves show (where
    # propagation fails wholesale, the residuals understate the noise)
    s2_fit = fit0.robust_s2
    s2_frf = frf_noise_scale2(sc.curv[ok][cand], sc.curv_k)
    s2 = max(s2_fit, s2_frf)
    screen_scale = {"fit_median": float(np.sqrt(s2_fit)), "frf_second_difference": float(np.sqrt(s2_frf))}

    def fit_with(w_: np.ndarray) -> FitResult:
        return robust_fit(lines.stats(w_), B, mdl, cand & (w_.sum(axis=1) > 0), ok, robust=robust)

    if thresholds is None:
        w_ok, undetermined, thresholds = drop_nonlinear_entries(lines.w[ok], sc.entry_nl[ok], s2, cand,
                                                                lines.patterns, fit_with)
    else:
        w_ok, undetermined = apply_thresholds(lines.w[ok], sc.entry_nl[ok], s2, cand, lines.patterns, thresholds)
    stats_display = stats_all  # per-line estimates use every entry
    stats = lines.stats(w_ok)
    sens = cand & sensitive_lines(stats, mdl, fit0, s2, sc.var[ok], lines.vs[ok], cand, warnings)
    active = cand & ~sens
    fit = robust_fit(stats, B, mdl, active, ok, robust=robust)
    return Screened(fit0, fit, stats, stats_display, w_ok, undetermined, thresholds, sens, active, s2_frf,
                    screen_scale)


def _setup_checks(results: list[ConnectionResult], diag: dict, warnings: list[str], ls: LineStats,
                  patterns: Patterns, check: Patterns, check_dofs: list, mdl: Model, fit: FitResult,
                  ok: np.ndarray, used: np.ndarray, sc: _Scan, s_frf: float, s_bar: float) -> None:
    """Per-connection reliability (systematic misfit, missing connections beside it, swapped states)."""
    misfit = connection_misfit(ls, patterns.B, mdl, fit, ok, s_frf)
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
    per_entry, suspects = untouched_entries(sc.uz, sc.uv, check.untouched, check_dofs, used,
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


class Identity:
    """The standard identity ``Zc = H_conn⁻¹ − H_free⁻¹`` over the connections' DOFs (docs/method.md §2).

    A subclass changes which DOFs and entries are used and how the per-line quantities are formed, and keeps
    everything else of :func:`identify` (weights, screening, the fit, intervals, diagnostics).
    """

    def dof_sets(self, conn_dofs: list, check_dofs: list) -> tuple[list, list]:
        """The estimation and check DOF sets, from the connection DOFs and every complete DOF."""
        return conn_dofs, check_dofs

    def patterns(self, conns: Sequence[Connection], dofs: Sequence) -> Patterns:
        """The connections' patterns over a DOF set (the entries used and the untouched ones checked)."""
        return build_patterns(conns, dofs)

    def lines(self, Hc: np.ndarray, Hf: np.ndarray, Uc: np.ndarray, Uf: np.ndarray, patterns: Patterns,
              check: Patterns, est: np.ndarray) -> LineQuantities:
        """Per-line quantities of one chunk (:func:`frfid.engine.stiffness.line_quantities`)."""
        return line_quantities(Hc, Hf, Uc, Uf, patterns, check, est)


STANDARD = Identity()


def _covariance_method(requested: str, lags: int) -> dict[str, object]:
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


def _covariance(conns: list[Connection], mdl: Model, fit: FitResult) -> dict:
    """Covariance of every linear parameter (SI), for reports of multi-DOF joints.

    Parameters are named ``CONNECTION.PARAMETER`` in the order real parts (stiffness, mass) then imaginary
    parts (damping, or ``h = kη`` for the hysteretic model), connection by connection within each.
    """
    names = [f"{c.name}.{p}" for p in mdl.re_names for c in conns]
    names += [f"{c.name}.{'h' if mdl.name == 'hysteretic' else p}" for p in mdl.im_names for c in conns]
    top = np.hstack([fit.cov_re, fit.cov_x])
    bottom = np.hstack([fit.cov_x.T, fit.cov_im])
    return {"parameters": names, "matrix": np.vstack([top, bottom])}


@dataclass
class _Scan:
    """What the pass over the lines keeps: per line, only what the fit and the diagnostics need."""

    z: np.ndarray
    var: np.ndarray
    cov: np.ndarray
    singular: np.ndarray
    cond: np.ndarray
    nonlin: np.ndarray
    entry_nl: np.ndarray
    curv: np.ndarray
    curv_k: int
    tpow: np.ndarray
    upow: np.ndarray
    uvar: np.ndarray
    uz: np.ndarray
    uv: np.ndarray
    zc: np.ndarray | None
    notices: list[str]


def _scan(conn: State, fr: State, check_dofs: list, patterns: Patterns, check: Patterns, m: int, use_coh: bool,
          navg: dict[str, float], progress: Callable[[int, int], None] | None,
          floor_coefs: dict[str, tuple[np.ndarray, np.ndarray, float]] | None = None,
          keep_conn: bool = False, lines: Callable[..., LineQuantities] = line_quantities) -> _Scan:
    """Load, convert, invert and propagate chunk by chunk (no loop over single lines)."""
    n = conn.index[0].size
    mc = len(check_dofs)
    est = np.arange(m)  # the estimation DOFs lead the check set
    alpha_c = symmetrisation_factor(conn.direct_mask(check_dofs))
    alpha_f = symmetrisation_factor(fr.direct_mask(check_dofs))
    # a chunk's temporaries (~a dozen complex (lines, m, m) arrays) stay a fraction of the input arrays
    chunk = int(max(64, min(CHUNK_LINES, CHUNK_BYTES // (16 * mc * mc), n // 16)))
    T, P = patterns.B.shape[0], len(patterns.cov_pairs)
    nu = int(check.untouched.sum())
    out = _Scan(np.zeros((n, T), complex), np.zeros((n, T)), np.zeros((n, P), complex), np.zeros(n, bool),
                np.zeros(n), np.zeros(n), np.zeros((n, T)), np.full(n, np.nan), 0, np.zeros(n), np.zeros(n),
                np.zeros(n), np.zeros((n, nu), np.complex64), np.zeros((n, nu), np.float32),  # a test statistic only
                np.zeros((n, T), complex) if keep_conn else None, [])
    for start in range(0, n, chunk):
        sl = slice(start, min(n, start + chunk))
        if floor_coefs is not None:  # relative + additive floor + leakage, per entry (engine/noisefloor.py)
            Hc, Uc, nc = floor_chunk(conn, sl, check_dofs, alpha_c, *floor_coefs["connected"])
            Hf, Uf, nf = floor_chunk(fr, sl, check_dofs, alpha_f, *floor_coefs["free"])
        else:
            Hc, cc, nc = conn.load(sl, check_dofs, use_coh)
            Hf, cf, nf = fr.load(sl, check_dofs, use_coh)
            Uc = entry_variances(Hc, alpha_c, cc, navg["connected"])
            Uf = entry_variances(Hf, alpha_f, cf, navg["free"])
        if start == 0:
            out.notices += nc + nf
        q = lines(_sym(Hc), _sym(Hf), Uc, Uf, patterns, check, est)
        out.z[sl], out.var[sl], out.cov[sl], out.singular[sl], out.cond[sl] = q.z, q.var, q.cov, q.singular, q.cond
        out.nonlin[sl], out.entry_nl[sl], out.curv[sl] = q.nonlinearity, q.entry_nonlinearity, q.curvature
        out.curv_k = max(out.curv_k, q.curvature_entries)  # 0 from a chunk too short for second differences
        out.tpow[sl], out.upow[sl], out.uvar[sl] = q.touched_power, q.untouched_power, q.untouched_var
        out.uz[sl], out.uv[sl] = q.untouched_z, q.untouched_entry_var
        if out.zc is not None:
            out.zc[sl] = q.z_conn
        if progress is not None:
            progress(sl.stop, n)
    return out


def _sym(H: np.ndarray) -> np.ndarray:
    return 0.5 * (H + np.swapaxes(H, 1, 2))


def _parameters(conns: list[Connection], mdl: Model, fit: FitResult, tq: float,
                confidence: float | None = None) -> list[ConnectionResult]:
    f = fit
    E = len(conns)
    n_re = len(mdl.re_names) * E
    tq_re, tq_im = np.full(n_re, tq), np.full(f.cov_im.shape[0], tq)
    if confidence is not None and f.dof_re is not None and f.dof_im is not None:
        p = 0.5 + confidence / 2.0
        dof_re, dof_im = np.maximum(f.dof_re, 1.0), np.maximum(f.dof_im, 1.0)
        tq_re = np.array([float(t_ppf(p, v)) for v in dof_re])
        tq_im = np.array([float(t_ppf(p, v)) for v in dof_im])
    else:
        dof_re = dof_im = None
    out = []
    for e, c in enumerate(conns):
        params: dict[str, Estimate] = {}
        warn: list[str] = []
        und_re = f.undetermined_re[:, e] if f.undetermined_re is not None else np.zeros(len(mdl.re_names), bool)
        und_im = bool(f.undetermined_im[0, e]) if f.undetermined_im is not None else False
        for a, name in enumerate(mdl.re_names):
            i = a * E + e
            params[name] = _est(f.theta_re[a, e], np.inf if und_re[a] else f.cov_re[i, i], tq_re[i],
                                None if dof_re is None else dof_re[i])
        if mdl.name == "hysteretic":
            k, h = f.theta_re[0, e], f.theta_im[0, e]
            vk, vh, ckh = f.cov_re[e, e], f.cov_im[e, e], f.cov_x[e, e]
            eta = h / k if k != 0 else 0.0
            var_eta = (vh - 2 * eta * ckh + eta**2 * vk) / k**2 if k != 0 else np.inf
            params["loss_factor"] = _est(eta, np.inf if (und_im or und_re[0]) else var_eta, max(tq_re[e], tq_im[e]),
                                         None if dof_im is None else min(dof_re[e], dof_im[e]))
        else:
            params["damping"] = _est(f.theta_im[0, e], np.inf if und_im else f.cov_im[e, e], tq_im[e],
                                     None if dof_im is None else dof_im[e])
        lost = [n for n, v in params.items() if not np.isfinite(v.std_error)]
        if lost:
            warn.append(f"{', '.join(lost)} not determined by these lines (the {mdl.name} model's parameters "
                        "cannot be told apart here): no interval; widen the band or use a simpler model")
        k = params["stiffness"]
        if k.value <= 0:
            warn.append("stiffness estimate is not positive")
        for name, est in params.items():
            if est.value != 0 and np.isfinite(est.std_error) and est.ci[1] - est.value > 0.5 * abs(est.value):
                if est.ci[0] <= 0.0 <= est.ci[1]:
                    warn.append(f"{name} is consistent with 0: its interval contains 0 (weakly determined)")
                else:
                    warn.append(f"{name} is weakly determined: its interval is wider than ±50% of the estimate")
        out.append(ConnectionResult(c, params, warn))
    return out


BIAS_SHARE_MAX = 0.5
"""A magnitude-only bias bound larger than this share of a parameter's standard error marks its interval
unreliable (a bias of half a standard error lowers a 95 % interval's coverage to about 92 %)."""


def _flag_bias(results: list[ConnectionResult], eps2: float, type_b: float = 0.0) -> None:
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


def _est(value: float, variance: float, tq: float, dof: float | None = None) -> Estimate:
    se = float(np.sqrt(variance)) if np.isfinite(variance) and variance > 0 else (0.0 if variance == 0 else np.inf)
    v = float(value)
    half = float(tq) * se
    return Estimate(v, se, (v - half, v + half), None if dof is None else float(dof))


def _per_line(freq: np.ndarray, ok: np.ndarray, c: np.ndarray, sd_re: np.ndarray, sd_im: np.ndarray,
              ls: LineStats, h: np.ndarray, used: np.ndarray, reason: np.ndarray, E: int) -> PerLine:
    n = freq.size
    w = 2.0 * np.pi * freq[ok][:, None]
    k, d, ks, ds, wt = (np.zeros((n, E)) for _ in range(5))
    k[ok], d[ok], ks[ok], ds[ok] = c.real, c.imag / w, sd_re, sd_im / w
    info = h[:, None] * ls.diag_F
    tot = info.sum(axis=0)
    wt[ok] = info / np.where(tot > 0, tot, 1.0)
    return PerLine(freq.copy(), k, d, ks, ds, wt, used, np.array([str(r) for r in reason]))


def _check_bootstrap(replicates: int, n_lines: int, n_conn: int, n_basis: int) -> None:
    """Refuse a bootstrap larger than :func:`~frfid.engine.fit.bootstrap_limit` allows, before any work."""
    from frfid.engine.fit import MAX_BOOTSTRAP, available_memory, bootstrap_limit

    memory = available_memory()
    limit, per = bootstrap_limit(n_lines, n_conn, n_basis, memory)
    if replicates > limit:
        why = (f"more than {MAX_BOOTSTRAP} change nothing in the report" if limit == MAX_BOOTSTRAP else
               f"each needs {per / 1024:.0f} kB for {n_lines} lines and {n_conn} connection(s), and "
               f"{memory / 2**30:.1f} GB of memory is available")
        raise InputError(f"bootstrap of {replicates} replicates: at most {limit} for this problem ({why}; "
                         "2000 are usual)")
