"""The identification: inputs checked and aligned, one chunked pass over the lines, then the fit."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from frfid.dof import DOF
from frfid.engine.connections import Connection, Patterns, build_patterns
from frfid.engine.fit import MODELS, FitResult, LineStats, Model, bootstrap, per_line_estimates, robust_fit
from frfid.engine.noise import entry_variances, loo_smooth, symmetrisation_factor
from frfid.engine.result import REASONS, ConnectionResult, Estimate, PerLine, Result
from frfid.engine.stiffness import line_quantities
from frfid.errors import InputError
from frfid.frf import FRFData, block_diagonal, check_same_grid, common_lines

CHUNK_LINES = 4096
"""Most lines processed at once."""
CHUNK_BYTES = 32e6
"""Target size of one complex ``(lines, m, m)`` array in a chunk (fewer lines for large DOF sets)."""
DEFAULT_AVERAGES = 10
"""Number of averages assumed for the coherence noise model when neither the files nor the caller say."""
SMOOTH_HALF_WIDTH = 2
"""Neighbours on each side whose propagated variances set a line's weight (the line itself left out)."""
WEIGHTING = "smoothed"
"""``"smoothed"``: weights from the neighbours' propagated variances (METHOD.md §4; the default, chosen by Monte
Carlo). ``"naive"``: from the line's own noisy data — biased and over-confident, kept for the test that shows it."""
ENTRY_NONLINEARITY_MAX = 0.3
"""Entries whose state inverse has a larger first-order relative error are dropped (the inverse of a noisy FRF is
biased towards 0 where its noise is not small: by ``exp(−1/x²)`` for a scalar with relative error ``x``)."""
PEAK_RATIO = 25.0
"""Lines whose own propagated variance exceeds the smoothed one by this factor are 'sensitive' (near FRF zeros)."""
REL_ERROR_MAX = 10.0
"""Lines whose per-line estimate's standard error exceeds this multiple of every connection's |c| are 'sensitive'."""
MIN_LINES = 3


@dataclass
class _State:
    """One measured state, aligned to the common lines."""

    datasets: list[FRFData]
    index: list[np.ndarray]  # line indices into each dataset, aligned
    source: str

    def __post_init__(self) -> None:
        self._measured = [ds.measured for ds in self.datasets]  # one scan of each dataset
        self._home = {d: k for k, ds in enumerate(self.datasets) for d in ds.dofs}

    @property
    def dofs(self) -> list[DOF]:
        return list(self._home)

    def load(self, sel: slice | np.ndarray, dofs: Sequence[DOF],
             coherence: bool) -> tuple[np.ndarray, np.ndarray | None, list[str]]:
        """Receptance (and coherence) matrices over ``dofs`` for some of the aligned lines."""
        parts = [ds.select_lines(ix[sel]).to_receptance() for ds, ix in zip(self.datasets, self.index, strict=True)]
        data = block_diagonal(parts) if len(parts) > 1 else parts[0]
        H, notices = data.matrix(dofs)
        coh = data.matrix(dofs, coherence=True)[0] if coherence else None
        return H, coh, notices

    def direct(self, a: DOF, b: DOF) -> bool:
        """Response ``a`` / reference ``b`` was measured (within one dataset)."""
        k = self._home.get(a)
        if k is None or self._home.get(b) != k:
            return False
        ds = self.datasets[k]
        try:
            i, j = ds.responses.index(a), ds.references.index(b)
        except ValueError:
            return False
        return bool(self._measured[k][i, j])

    def either(self, a: DOF, b: DOF) -> bool:
        """Entry ``(a, b)`` is known: measured either way, or 0 between separately measured substructures."""
        ka, kb = self._home.get(a), self._home.get(b)
        if ka is None or kb is None:
            return False
        return ka != kb or self.direct(a, b) or self.direct(b, a)

    def direct_mask(self, dofs: Sequence[DOF]) -> np.ndarray:
        """``(m, m)``: measured directly, or 0 between substructures (True), or filled by reciprocity (False)."""
        return np.array([[self._home[a] != self._home[b] or self.direct(a, b) for b in dofs] for a in dofs])

    def has_coherence(self, dofs: Sequence[DOF]) -> bool:
        """Every dataset carries coherence for every directly measured pair over ``dofs``."""
        for k, ds in enumerate(self.datasets):
            if ds.coherence is None:
                return False
            rows = {d: i for i, d in enumerate(ds.responses)}
            cols = {d: j for j, d in enumerate(ds.references)}
            for a in dofs:
                for b in dofs:
                    i, j = rows.get(a), cols.get(b)
                    if i is not None and j is not None and self._measured[k][i, j] and \
                            np.isnan(ds.coherence[:, i, j]).all():
                        return False
        return True

    def averages(self) -> int | None:
        vals = [ds.averages for ds in self.datasets if ds.averages]
        return min(vals) if vals else None


def _align(connected: FRFData, frees: list[FRFData], use_common: bool) -> tuple[_State, _State, list[str]]:
    """Line indices of the lines the states share (all lines when the grids match)."""
    notices: list[str] = []
    idx_c = np.arange(connected.n_lines)
    idx_f = [np.arange(f.n_lines) for f in frees]
    if not use_common:
        for f in frees:
            check_same_grid(connected, f)
        for f in frees[1:]:
            check_same_grid(f, frees[0])
    else:
        keep = np.ones(connected.n_lines, dtype=bool)
        maps = []
        for f in frees:
            ia, ib = common_lines(connected, f)
            m = np.full(connected.n_lines, -1)
            m[ia] = ib
            keep &= m >= 0
            maps.append(m)
        idx_c = np.nonzero(keep)[0]
        idx_f = [m[idx_c] for m in maps]
        if idx_c.size == 0:
            raise InputError("no frequency line is shared with " + ", ".join(f.source for f in frees) +
                             f" ({connected.describe_grid()} here)", connected.source)
        if idx_c.size < connected.n_lines or any(f.n_lines != idx_c.size for f in frees):
            notices.append(f"using the {idx_c.size} frequency lines common to both states (connected has "
                           f"{connected.n_lines}, free {', '.join(str(f.n_lines) for f in frees)})")
    f0 = connected.frequency[idx_c]
    pos = f0 > 0.0
    if not pos.all():
        notices.append(f"dropped {int((~pos).sum())} line(s) at 0 Hz: never used (a free structure's receptance is "
                       "unbounded there)")
        idx_c = idx_c[pos]
        idx_f = [ix[pos] for ix in idx_f]
        if idx_c.size == 0:
            raise InputError("no line left after dropping 0 Hz", connected.source)
    conn = _State([connected], [idx_c], connected.source)
    free = _State(frees, idx_f, " + ".join(f.source for f in frees))
    return conn, free, notices


def _dof_sets(conn: _State, free: _State, connections: list[Connection]) -> tuple[list[DOF], list[DOF]]:
    """The connection DOFs, and those followed by every other DOF whose matrix is complete in both states."""
    dofs: list[DOF] = []
    for c in connections:
        for d in c.dofs:
            if d not in conn.dofs:
                raise InputError(f"connection {c.name}: DOF {d.name} is not measured in the connected state",
                                 conn.source)
            if d not in free.dofs:
                raise InputError(f"connection {c.name}: DOF {d.name} is not measured in the free state", free.source)
            if d not in dofs:
                dofs.append(d)
    for state in (conn, free):  # complete over the connection DOFs? (the reader's message names the pairs)
        state.load(np.arange(1), dofs, coherence=False)
    free_set = set(free.dofs)
    full = list(dofs)
    for d in conn.dofs:
        if d in full or d not in free_set:
            continue
        if all(s.either(d, x) for s in (conn, free) for x in [*full, d]):
            full.append(d)
    return dofs, full


def _check_options(model: str, noise: str, confidence: float, bootstrap_n: int,
                   band: tuple[float, float] | None, exclude: Sequence[tuple[float, float]]) -> None:
    if model not in MODELS:
        raise InputError(f"unknown model {model!r} (expected one of {', '.join(MODELS)})")
    if noise not in ("auto", "coherence", "relative"):
        raise InputError(f"unknown noise model {noise!r} (expected auto, coherence or relative)")
    if not 0.0 < confidence < 1.0:
        raise InputError(f"confidence must lie between 0 and 1, got {confidence:g}")
    if bootstrap_n < 0:
        raise InputError(f"bootstrap must be 0 (off) or a number of replicates, got {bootstrap_n}")
    for name, b in [("band", band)] * (band is not None) + [("exclude band", e) for e in exclude]:
        lo, hi = (float(v) for v in b)  # type: ignore[union-attr]
        if not (np.isfinite(lo) and np.isfinite(hi)) or lo >= hi:
            raise InputError(f"{name} {lo:g}–{hi:g} Hz is empty: give a lower and a higher frequency")


def identify(connected: FRFData, free: FRFData | Sequence[FRFData], connections: Sequence[Connection] | None = None,
             *, model: str = "kd", band: tuple[float, float] | None = None,
             exclude: Sequence[tuple[float, float]] = (), confidence: float = 0.95, averages: int | None = None,
             noise: str = "auto", robust: bool = True, bootstrap: int = 0, seed: int = 0,
             common_lines: bool = False, progress: Callable[[int, int], None] | None = None,
             extra_dofs: bool = False) -> Result:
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
    _check_options(model, noise, confidence, bootstrap, band, exclude)
    frees = [free] if isinstance(free, FRFData) else list(free)
    if not frees:
        raise InputError("no free-state data given")
    notices = [n for ds in (connected, *frees) for n in ds.notices]
    warnings: list[str] = []
    conn, fr, align_notices = _align(connected, frees, common_lines)
    notices += align_notices
    free_dofs = set(fr.dofs)
    common = [d for d in conn.dofs if d in free_dofs]
    if not common:
        raise InputError(f"no DOF is measured in both states (connected: {_names(conn.dofs)}; free {fr.source}: "
                         f"{_names(fr.dofs)})", connected.source)
    conns = [Connection.ground(d) for d in common] if connections is None else list(connections)
    if not conns:
        raise InputError("no connection to identify")
    if len({c.name for c in conns}) != len(conns):
        raise InputError("a connection is listed twice")
    conn_dofs, check_dofs = _dof_sets(conn, fr, conns)
    dofs = check_dofs if extra_dofs else conn_dofs
    est = np.arange(len(dofs))
    patterns = build_patterns(conns, dofs)
    check = build_patterns(conns, check_dofs)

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
    mc = len(check_dofs)
    alpha_c = symmetrisation_factor(conn.direct_mask(check_dofs))
    alpha_f = symmetrisation_factor(fr.direct_mask(check_dofs))
    chunk = int(max(64, min(CHUNK_LINES, CHUNK_BYTES // (16 * mc * mc))))
    T, P = patterns.B.shape[0], len(patterns.cov_pairs)
    z = np.zeros((n, T), complex)
    var = np.zeros((n, T))
    cov = np.zeros((n, P), complex)
    singular = np.zeros(n, bool)
    cond = np.zeros(n)
    nonlin = np.zeros(n)
    entry_nl = np.zeros((n, T))
    curv = np.full(n, np.nan)
    curv_k = 0
    tpow, upow, uvar = np.zeros(n), np.zeros(n), np.zeros(n)
    use_coh = noise_model == "coherence"
    for start in range(0, n, chunk):
        sl = slice(start, min(n, start + chunk))
        Hc, cc, nc = conn.load(sl, check_dofs, use_coh)
        Hf, cf, nf = fr.load(sl, check_dofs, use_coh)
        if start == 0:
            notices += nc + nf
        Uc = entry_variances(Hc, alpha_c, cc, navg["connected"])
        Uf = entry_variances(Hf, alpha_f, cf, navg["free"])
        q = line_quantities(_sym(Hc), _sym(Hf), Uc, Uf, patterns, check, est)
        z[sl], var[sl], cov[sl], singular[sl], cond[sl] = q.z, q.var, q.cov, q.singular, q.cond
        nonlin[sl], entry_nl[sl], curv[sl], curv_k = q.nonlinearity, q.entry_nonlinearity, q.curvature, \
            q.curvature_entries
        tpow[sl], upow[sl], uvar[sl] = q.touched_power, q.untouched_power, q.untouched_var
        if progress is not None:
            progress(sl.stop, n)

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
        raise InputError(f"the FRF matrix over {_names(dofs)} is singular or not finite on every line used "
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
    s2_frf = _frf_noise_scale2(curv[ok][cand], curv_k)
    s2 = max(s2_fit, s2_frf)
    w_ok, undetermined = _drop_nonlinear_entries(w[ok], entry_nl[ok], s2, cand, patterns.B)
    stats_all = LineStats.build(omega[ok], z[ok], w_ok, var[ok], cov[ok], patterns.B, patterns.cov_pairs,
                                patterns.groups)
    sens = cand & _sensitive(stats_all, mdl, fit0, s2, var[ok], vs[ok], cand, warnings)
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
    tq = float(stats.t.ppf(0.5 + confidence / 2.0, dof_t))
    results = _parameters(conns, mdl, fit, tq)
    for e in np.nonzero(undetermined)[0]:
        cr = results[e]
        cr.parameters = {k: Estimate(v.value, np.inf, (-np.inf, np.inf)) for k, v in cr.parameters.items()}
        cr.warnings = [f"not determined: on every line the FRFs at {_names(cr.connection.dofs)} are too noisy for "
                       f"their inverse (relative error of the inverse > {ENTRY_NONLINEARITY_MAX:g}); the value "
                       "shown is biased and has no interval"]
    if not fit.well_posed:
        warnings.append(f"the {model} model's parameters are not all determined by these lines (normal matrix "
                        "singular): widen the band or use a simpler model")

    # per-line estimates
    c_line, sd_re, sd_im = per_line_estimates(stats_all, fit.s_re, fit.s_im)
    per = _per_line(freq, ok, c_line, sd_re, sd_im, stats_all, fit.h, used, reason, E)

    # diagnostics
    s_bar = float(np.sqrt(0.5 * (fit.s_re**2 + fit.s_im**2)))
    diag = _diagnostics(check, used, cond, nonlin, tpow, upow, uvar, s_bar, fit, dof_t, tq, m)
    diag["check_dofs"] = [d.name for d in check_dofs]
    if diag["untouched"] and diag["untouched"]["chi2"] > 4.0:
        warnings.append(f"entries no connection acts on are larger than the noise explains (χ² = "
                        f"{diag['untouched']['chi2']:.3g}): a connection may be missing or misplaced")
    if fit.rho > 0.5:
        warnings.append(f"adjacent lines' residuals are strongly correlated (ρ = {fit.rho:.2f}): the model may "
                        "not fit (intervals are widened accordingly)")
    if n_used < 0.5 * int(np.isin(reason, ("band", "exclude"), invert=True).sum()):
        warnings.append(f"only {n_used} of the lines in the band were usable")
    if bootstrap > 0:
        diag["bootstrap"] = _bootstrap_diag(stats_all, fit, mdl, ok, bootstrap, seed, confidence, conns, results)
    counts = {r: int((reason == r).sum()) for r in REASONS}
    return Result(connections=results, per_line=per,
                  lines={"total": n, "used": n_used, "excluded": counts},
                  model=model, confidence=float(confidence), noise_model=noise_model, noise_scale=s_bar,
                  n_eff=float(fit.n_eff), dofs=tuple(dofs), diagnostics=diag, warnings=warnings,
                  notices=notices)


def _names(dofs: Sequence[DOF]) -> str:
    return ", ".join(d.name for d in dofs) if dofs else "none"


def _sym(H: np.ndarray) -> np.ndarray:
    return 0.5 * (H + np.swapaxes(H, 1, 2))


def _frf_noise_scale2(curv: np.ndarray, k: int) -> float:
    """Noise scale² from the FRFs' second differences (median over lines; 0 when unavailable)."""
    c = curv[np.isfinite(curv)]
    if c.size < MIN_LINES or k == 0:
        return 0.0
    return float(np.median(c) / (stats.gamma.median(k) / k))


def _drop_nonlinear_entries(w: np.ndarray, entry_nl: np.ndarray, s2: float, cand: np.ndarray,
                            B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Zero the weight of entries whose state inverses are too noisy for first-order propagation.

    The decision uses the neighbouring lines' values (the line itself left out), like the weights. A
    connection left with fewer than ``MIN_LINES`` informative lines keeps all its entries and is reported as
    undetermined.

    Returns
    -------
    w, undetermined
        New weights ``(n, T)``; ``(E,)`` bool.
    """
    smooth = loo_smooth(entry_nl, SMOOTH_HALF_WIDTH) if entry_nl.shape[0] > 1 else entry_nl
    bad = np.sqrt(s2 * smooth) > ENTRY_NONLINEARITY_MAX
    w_new = np.where(bad, 0.0, w)
    info = (w_new[cand] @ (B != 0)) > 0  # lines × connections: some entry left
    undetermined = info.sum(axis=0) < MIN_LINES
    if undetermined.any():
        keep = (np.abs(B[:, undetermined]) > 0).any(axis=1)
        w_new[:, keep] = w[:, keep]
    return w_new, undetermined


def _sensitive(ls: LineStats, mdl: Model, fit0: FitResult, s2: float, var: np.ndarray, vs: np.ndarray,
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


def _diagnostics(patterns: Patterns, used: np.ndarray, cond: np.ndarray, nonlin: np.ndarray, tpow: np.ndarray,
                 upow: np.ndarray, uvar: np.ndarray, s_bar: float, fit: FitResult, dof_t: float, tq: float,
                 m: int) -> dict:
    f = fit
    n_unt = int(patterns.untouched.sum())
    T = patterns.B.shape[0]
    untouched = None
    if n_unt:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.sqrt((upow[used] / n_unt) / (tpow[used] / T))
        ratio = ratio[np.isfinite(ratio)]
        denom = s_bar**2 * uvar[used].sum()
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
        "weighting": f"propagated variances of the {2 * SMOOTH_HALF_WIDTH} neighbouring lines (line itself left out)",
        "bootstrap": None,
    }


def _bootstrap_diag(ls: LineStats, fit: FitResult, mdl: Model, ok: np.ndarray, replicates: int, seed: int,
                    confidence: float, conns: list[Connection], results: list[ConnectionResult]) -> dict:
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
