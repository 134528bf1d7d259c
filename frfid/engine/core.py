"""The identification: inputs checked and aligned, one chunked pass over the lines, then the fit."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from frfid.engine.connections import Connection, Patterns, build_patterns
from frfid.engine.diagnostics import bootstrap_summary, summarize
from frfid.engine.fit import MODELS, FitResult, LineStats, Model, per_line_estimates, robust_fit
from frfid.engine.inputs import State, align, check_options, dof_sets, names
from frfid.engine.noise import entry_variances, loo_smooth, symmetrisation_factor
from frfid.engine.quantiles import t_ppf
from frfid.engine.result import REASONS, ConnectionResult, Estimate, PerLine, Result
from frfid.engine.screen import (
    ENTRY_NONLINEARITY_MAX,
    MIN_LINES,
    SMOOTH_HALF_WIDTH,
    drop_nonlinear_entries,
    frf_noise_scale2,
    sensitive_lines,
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
WEIGHTING = "smoothed"
"""``"smoothed"``: weights from the neighbours' propagated variances (METHOD.md §4; the default, chosen by Monte
Carlo). ``"naive"``: from the line's own noisy data — biased and over-confident, kept for the test that shows it."""


def identify(connected: FRFData, free: FRFData | Sequence[FRFData], connections: Sequence[Connection] | None = None,
             *, model: str = "kd", band: tuple[float, float] | None = None,
             exclude: Sequence[tuple[float, float]] = (), confidence: float = 0.95, averages: int | None = None,
             noise: str = "auto", robust: bool = True, bootstrap: int = 0, seed: int = 0,
             common_lines: bool = False, progress: Callable[[int, int], None] | None = None,
             extra_dofs: bool = False, identity: Identity | None = None) -> Result:
    """Identify connection stiffness and damping from FRFs measured with and without the connections.

    Uses ``Zc(ω) = H_conn⁻¹ − H_free⁻¹ = Σ_e c_e(ω) B_e`` (METHOD.md), fitted jointly over lines and entries by
    weighted least squares with first-order propagated noise.

    Parameters
    ----------
    connected
        FRFs of the structure with its connections (any quantity; converted to receptance, m/N).
    free
        FRFs without the connections: one dataset, or one per separately measured substructure (joined
        block-diagonally).
    connections
        Connections to identify; default one connection to ground at every DOF both states share.
    model
        ``"kd"``: k + jωd; ``"kdm"``: k − ω²m + jωd; ``"hysteretic"``: k(1 + jη).
    band
        ``(fmin, fmax)`` Hz: use only these lines.
    exclude
        Bands ``(lo, hi)`` Hz to leave out (hum, known bad regions).
    confidence
        Level of the confidence intervals.
    averages
        Number of averages behind the FRFs (coherence noise model); overrides the files.
    noise
        ``"auto"`` (coherence when both states carry it, else relative), ``"coherence"`` or ``"relative"``.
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
    extra_dofs
        Also form the matrices for the estimate over every other DOF complete in both states (Ren & Beards'
        over-determination). Off by default: with this estimator the extra DOFs raised the scatter 1.5–3×
        in Monte Carlo (tests/engine_cases.py). The topology check of untouched entries uses them either way.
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
    frees = [free] if isinstance(free, FRFData) else list(free)
    if not frees:
        raise InputError("no free-state data given")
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
    if len({c.name for c in conns}) != len(conns):
        raise InputError("a connection is listed twice")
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
    noise_model = "coherence" if (noise == "coherence" or (noise == "auto" and coh_ok)) else "relative"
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
    sc = _scan(conn, fr, check_dofs, patterns, check, len(dofs), noise_model == "coherence", navg, progress,
               identity.lines)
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

    # weights from neighbouring lines' propagated variances, the line itself left out
    ok = np.nonzero(~singular)[0]
    vs = np.zeros_like(var)
    vs[ok] = loo_smooth(var[ok], SMOOTH_HALF_WIDTH) if WEIGHTING == "smoothed" else var[ok]
    pos = vs[ok][vs[ok] > 0]
    floor = (pos.min() if pos.size else 1.0) * 1e-6
    w = np.zeros_like(var)
    w[ok] = 1.0 / np.maximum(vs[ok], floor)
    omega = 2.0 * np.pi * freq
    stats_all = LineStats.build(omega[ok], z[ok], w[ok], var[ok], cov[ok], patterns.B, patterns.cov_pairs,
                                patterns.groups)
    mdl = MODELS[model]
    cand = reason[ok] == ""

    # first robust fit; then entries and lines where linearisation fails; then the final robust fit
    fit0 = robust_fit(stats_all, patterns.B, mdl, cand, ok, robust=robust)
    # the noise yardstick for linearity: median-based, and never below what the FRFs themselves show (where
    # propagation fails wholesale, the residuals understate the noise)
    s2_fit = fit0.robust_s2
    s2_frf = frf_noise_scale2(sc.curv[ok][cand], sc.curv_k)
    s2 = max(s2_fit, s2_frf)
    screen_scale = {"fit_median": float(np.sqrt(s2_fit)), "frf_second_difference": float(np.sqrt(s2_frf))}

    def fit_with(w_: np.ndarray) -> FitResult:
        st = LineStats.build(omega[ok], z[ok], w_, var[ok], cov[ok], patterns.B, patterns.cov_pairs, patterns.groups)
        return robust_fit(st, patterns.B, mdl, cand & (w_.sum(axis=1) > 0), ok, robust=robust)

    w_ok, undetermined, thresholds = drop_nonlinear_entries(w[ok], sc.entry_nl[ok], s2, cand, patterns, fit_with)
    stats_display = stats_all  # per-line estimates use every entry
    stats_all = LineStats.build(omega[ok], z[ok], w_ok, var[ok], cov[ok], patterns.B, patterns.cov_pairs,
                                patterns.groups)
    sens = cand & sensitive_lines(stats_all, mdl, fit0, s2, var[ok], vs[ok], cand, warnings)
    active = cand & ~sens
    if active.sum() < MIN_LINES:
        raise InputError(f"only {int(active.sum())} usable line(s) left after excluding sensitive lines: too few "
                         "for an estimate", connected.source)
    fit = robust_fit(stats_all, patterns.B, mdl, active, ok, robust=robust)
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
    results = _parameters(conns, mdl, fit, tq)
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
    if diag["untouched"] and (diag["untouched"]["chi2"] or 0.0) > 4.0:
        warnings.append(f"entries no connection acts on are larger than the noise explains (χ² = "
                        f"{diag['untouched']['chi2']:.3g}): a connection may be missing or misplaced")
    if s_frf > 0 and s_bar > 3.0 * s_frf:
        warnings.append(f"the fit's residuals are {s_bar / s_frf:.3g}× the noise seen in the FRFs themselves: the "
                        "model does not describe the data (a connection missing or misplaced, or another model "
                        "needed); the intervals are widened by it but may not be honest")
    lo_s, hi_s = sorted((fit.s_re, fit.s_im))
    if noise_model == "relative" and s_bar**2 > 1e-4 and lo_s < 0.3 * hi_s:  # bias ≥ 0.01 %
        warnings.append(f"the FRF noise is far from circular (one of the real and imaginary residual scales is "
                        f"{100 * lo_s / hi_s:.0f} % of the other; magnitude-only errors?): its second-order bias, "
                        f"of relative order ε² ≈ {s_bar**2:.2g}, is not in the intervals")
    if fit.rho > 0.5:
        warnings.append(f"adjacent lines' residuals are strongly correlated (ρ = {fit.rho:.2f}): the model may "
                        "not fit (intervals are widened accordingly)")
    if n_used < 0.5 * int(np.isin(reason, ("band", "exclude"), invert=True).sum()):
        warnings.append(f"only {n_used} of the lines in the band were usable")
    if bootstrap > 0:
        diag["bootstrap"] = bootstrap_summary(stats_all, fit, mdl, ok, bootstrap, seed, confidence, conns, results)
    counts = {r: int((reason == r).sum()) for r in REASONS}
    return Result(connections=results, per_line=per,
                  lines={"total": n, "used": n_used, "excluded": counts},
                  model=model, confidence=float(confidence), noise_model=noise_model, noise_scale=s_bar,
                  n_eff=float(fit.n_eff), dofs=tuple(dofs), diagnostics=diag, warnings=warnings,
                  notices=notices, covariance=_covariance(conns, mdl, fit))


class Identity:
    """The standard identity ``Zc = H_conn⁻¹ − H_free⁻¹`` over the connections' DOFs (METHOD: docs/method.md).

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
    notices: list[str]


def _scan(conn: State, fr: State, check_dofs: list, patterns: Patterns, check: Patterns, m: int, use_coh: bool,
          navg: dict[str, float], progress: Callable[[int, int], None] | None,
          lines: Callable[..., LineQuantities] = line_quantities) -> _Scan:
    """Load, convert, invert and propagate chunk by chunk (no loop over single lines)."""
    n = conn.index[0].size
    mc = len(check_dofs)
    est = np.arange(m)  # the estimation DOFs lead the check set
    alpha_c = symmetrisation_factor(conn.direct_mask(check_dofs))
    alpha_f = symmetrisation_factor(fr.direct_mask(check_dofs))
    # a chunk's temporaries (~a dozen complex (lines, m, m) arrays) stay a fraction of the input arrays
    chunk = int(max(64, min(CHUNK_LINES, CHUNK_BYTES // (16 * mc * mc), n // 16)))
    T, P = patterns.B.shape[0], len(patterns.cov_pairs)
    out = _Scan(np.zeros((n, T), complex), np.zeros((n, T)), np.zeros((n, P), complex), np.zeros(n, bool),
                np.zeros(n), np.zeros(n), np.zeros((n, T)), np.full(n, np.nan), 0, np.zeros(n), np.zeros(n),
                np.zeros(n), [])
    for start in range(0, n, chunk):
        sl = slice(start, min(n, start + chunk))
        Hc, cc, nc = conn.load(sl, check_dofs, use_coh)
        Hf, cf, nf = fr.load(sl, check_dofs, use_coh)
        if start == 0:
            out.notices += nc + nf
        Uc = entry_variances(Hc, alpha_c, cc, navg["connected"])
        Uf = entry_variances(Hf, alpha_f, cf, navg["free"])
        q = lines(_sym(Hc), _sym(Hf), Uc, Uf, patterns, check, est)
        out.z[sl], out.var[sl], out.cov[sl], out.singular[sl], out.cond[sl] = q.z, q.var, q.cov, q.singular, q.cond
        out.nonlin[sl], out.entry_nl[sl], out.curv[sl] = q.nonlinearity, q.entry_nonlinearity, q.curvature
        out.curv_k = max(out.curv_k, q.curvature_entries)  # 0 from a chunk too short for second differences
        out.tpow[sl], out.upow[sl], out.uvar[sl] = q.touched_power, q.untouched_power, q.untouched_var
        if progress is not None:
            progress(sl.stop, n)
    return out


def _sym(H: np.ndarray) -> np.ndarray:
    return 0.5 * (H + np.swapaxes(H, 1, 2))


def _parameters(conns: list[Connection], mdl: Model, fit: FitResult, tq: float) -> list[ConnectionResult]:
    f = fit
    E = len(conns)
    out = []
    for e, c in enumerate(conns):
        params: dict[str, Estimate] = {}
        warn: list[str] = []
        for a, name in enumerate(mdl.re_names):
            i = a * E + e
            params[name] = _est(f.theta_re[a, e], f.cov_re[i, i], tq)
        if mdl.name == "hysteretic":
            k, h = f.theta_re[0, e], f.theta_im[0, e]
            vk, vh, ckh = f.cov_re[e, e], f.cov_im[e, e], f.cov_x[e, e]
            eta = h / k if k != 0 else 0.0
            var_eta = (vh - 2 * eta * ckh + eta**2 * vk) / k**2 if k != 0 else np.inf
            params["loss_factor"] = _est(eta, var_eta, tq)
        else:
            params["damping"] = _est(f.theta_im[0, e], f.cov_im[e, e], tq)
        k = params["stiffness"]
        if k.value <= 0:
            warn.append("stiffness estimate is not positive")
        for name, est in params.items():
            if est.value != 0 and est.std_error * tq > 0.5 * abs(est.value):
                warn.append(f"{name} is weakly determined: its interval is wider than ±50% of the estimate")
        out.append(ConnectionResult(c, params, warn))
    return out


def _est(value: float, variance: float, tq: float) -> Estimate:
    se = float(np.sqrt(variance)) if np.isfinite(variance) and variance > 0 else (0.0 if variance == 0 else np.inf)
    v = float(value)
    half = tq * se
    return Estimate(v, se, (v - half, v + half))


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


