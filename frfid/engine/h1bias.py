"""Stage 1b: the H1 estimator's bias from noise on the force channel — estimated, or declared, and corrected.

An analyser's ``H1 = S_xf / S_ff`` divides by the *measured* force's autospectrum, ``S_ff = S_FF + S_nn`` (``n``
the force sensor's noise). Its expectation is ``H / (1 + ε)``, ``ε = S_nn / S_FF``: low by the force
noise-to-signal ratio at every line, in both states alike, so that every stiffness and damping comes out high by
about ``ε`` — a bias no scatter shows (−30 dB of force noise: +0.1 %, the whole interval of a stiff connection).

**The estimate.** The ordinary coherence of one response over one force channel is

    γ² = 1 / ((1 + ε)(1 + μ)),     μ = S_mm / (|G|² S_FF)  (response-channel noise m)

so ``1 − γ² ≈ ε + μ``: where the response is large (driving points near resonance) the response term vanishes
and ``1 − γ²`` is the input-noise ratio itself. With white sensor noise and a force spectrum that varies slowly,
``μ = c / |G|²`` with ``c`` constant over a band of lines, ``G`` in the quantity the sensor measured. Per force
channel (reference column), entry and band of lines (octaves, at least :data:`MIN_BAND_LINES` lines), frfid fits

    1 − γ̂²_n − λ_n = ε + c / |G_n|²

by iteratively reweighted least squares over the lines where the predicted coherence is high (``1/γ² − 1 <``
:data:`Q_MAX`; the reciprocal form is exactly linear in ``1/|G|²``, ``1 − γ²`` is not and tilts the fit), one
``ε`` shared by the column's entries and one ``c`` per entry, each line's variance ``(2/ν) E[1/γ̂² − 1]²`` (the
estimate from ``N`` frames scatters as ``χ²_ν/ν`` with ``ν = N − 1``: measured 0.27 relative at N = 29) and large
residuals down-weighted. ``λ_n`` is the coherence the window's leakage costs (``Σ p_j |G_{n+j}|² /
|Σ p_j G_{n+j}|² − 1``, ``p`` its power kernel, :mod:`frfid.windows`), subtracted and charged with 30 % of
itself: at the peaks of lightly damped resonances it, not the force noise, lowers the coherence, and lines where
it exceeds half of the predicted value are not used. The intercept's standard error says how well the band
determines ``ε``: where the response noise exceeds the force noise on every line it is large (an extrapolation),
and the estimate then counts for little. Measured on shaker simulations (grounded bar, 3 seeds × 6 noise
levels, 89–98 bands per level): (estimate − truth)/se has mean −0.2 … 0.03 and standard deviation 1.1–1.2.
Over the bands, ``ε(f) = ε_ref (f/f_ref)^β`` is fitted (a power law: white force and white sensor noise give a
constant, a pink force one growing as ``f``), weighted by the bands' standard errors, with a prior on ``β``.

**The correction** multiplies every FRF of that reference column by ``1 + ε(f)`` (``ε`` clipped at 0); the
correction's standard uncertainty enters the budget as an estimated type-B term of its state
(:mod:`frfid.engine.budget`), like a calibration of that state alone. Declared (``force_noise``): that ratio is
corrected on every column and taken as known.

**Assumptions, and when it cannot be used**: one force channel per reference column (a SIMO test: the
coherence is the ordinary one; with several simultaneous references it is a multiple coherence and this does not
apply), sensor noise white over a band, frames independent (``N`` from the file or ``averages``; 10 assumed
otherwise), and a force spectrum without deep notches (a shaker's force drop-out at the structure's resonances
concentrates ``ε`` where the fit cannot follow it). Without coherence, repeated runs give the same quantity from
their scatter when the number of averages is known (``1/γ² − 1 = N E|G_r − G|²/|G|²``, ``2(R − 1)`` degrees of
freedom per value); without either nothing is estimated: declare the ratio.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from frfid.engine.options import Options
from frfid.engine.prepare import Problem
from frfid.engine.systematic import Systematic
from frfid.engine.wholeband import Fitted
from frfid.windows import COSINE_SUMS, power_kernel

Q_MAX = 0.05
"""Lines whose *predicted* ``1 − γ²`` exceeds this are not used (there ``1 − γ² ≈ ε + μ`` no longer holds to a
few %). Selecting on the measured value instead truncates the scatter of the noisier lines from above and tilts
the fit: a spurious intercept of 0.013 on a free bar at 10 % response noise, whose true ratio was 1e-4."""
CANDIDATE_MAX = 0.5
"""Lines with a measured ``1 − γ̂²`` above this are never candidates (the coherence says nothing of ``ε``)."""
LEAK_SHARE = 0.5
"""Lines whose leakage coherence loss exceeds this share of the predicted ``1 − γ²`` are not used."""
LEAK_UNCERTAINTY = 0.3
"""Relative uncertainty charged on the subtracted leakage coherence loss (the periodic model of a window's
leakage against continuous random excitation: 0.70–1.29 of the measured loss, 10–90 %, on shaker simulations)."""
MIN_BAND_LINES = 32
"""Fewest lines a band of the fit holds (octave bands with fewer are merged with their neighbour)."""
MIN_LINES = 8
"""Fewest candidate lines an entry brings to a band's fit."""
SLOPE_PRIOR = 1.0
"""Standard deviation of the prior on the power law's slope ``d log ε / d log f`` about 0: white (0) and pink
(1) force spectra a standard deviation apart; the data decide where they can, the prior where they cannot (one
informative band)."""
SLOPE_RANGE = 4.0
"""Slopes tried: ±4."""
HUBER = 2.5
"""Lines whose standardised residual exceeds this are down-weighted (Huber)."""
DEFAULT_AVERAGES = 10


TYPICAL_FORCE_NOISE = 1e-3
"""A force-noise ratio of −30 dB (``S_nn/S_FF``): a typical impedance head or force sensor on a shaker. Where the
ratio cannot be known, a parameter whose relative standard error is below it is named in a warning: its interval
is narrower than the H1 bias such a ratio gives."""
CORRECTING = ("coherence", "repeats", "declared", "borrowed")
"""Methods of :class:`ColumnBias` that correct the FRFs (the others leave them as measured)."""


@dataclass
class ColumnBias:
    """The force-noise ratio of one reference column of one dataset.

    Attributes
    ----------
    reference
        The reference DOF's name.
    method
        ``"coherence"`` (estimated from the coherence and corrected), ``"repeats"`` (from the scatter of repeated
        runs, without coherence), ``"declared"``, ``"borrowed"`` (the coherence or repeats could not resolve it —
        the responses' own noise exceeds the force noise's share on every line — and the other state's estimate
        for the same reference DOF is used, its own size added to its uncertainty), ``"unresolved"`` (could not
        be resolved and nothing to borrow: nothing corrected) or ``"none"`` (no coherence or repeats: nothing
        corrected).
    ratio
        ``ε`` at :attr:`f_ref` (power ratio ``S_nn/S_ff``).
    slope
        ``d log ε / d log f`` (0: constant).
    f_ref
        Hz.
    u
        Standard uncertainty of the correction (absolute, in the ratio), at ``f_ref``.
    cov
        Covariance of ``(ε_ref, β)``.
    bands
        Each band's estimate: ``[(f_lo, f_hi, ε, se)]``.
    bound
        For ``"unresolved"``: the most ``ε`` the coherence (or the repeats) allows — the lower quartile of
        ``1/γ² − 1`` over the column's lines (all of them: where the force noise is large no line is a candidate
        for the fit), which is ``ε`` plus the responses' own noise and the leakage's loss (never below ``ε`` but
        for the estimate's scatter); 0 where nothing bounds it.
    """

    reference: str
    method: str
    ratio: float = 0.0
    slope: float = 0.0
    f_ref: float = 1.0
    u: float = 0.0
    cov: np.ndarray | None = None
    bands: list[tuple[float, float, float, float]] = field(default_factory=list)
    bound: float = 0.0

    def at(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The correction ``ε(f)`` (never below 0) and its standard uncertainty at lines ``f`` (Hz)."""
        f = np.asarray(f, dtype=float)
        if self.method not in CORRECTING:
            return np.zeros_like(f), np.zeros_like(f)
        x = np.log(f / self.f_ref)
        g = np.exp(self.slope * x)
        eps = self.ratio * g
        if self.cov is None:
            return eps, np.zeros_like(f)
        d0, d1 = g, self.ratio * x * g  # ∂ε/∂ε_ref, ∂ε/∂β
        var = d0**2 * self.cov[0, 0] + 2 * d0 * d1 * self.cov[0, 1] + d1**2 * self.cov[1, 1]
        if self.method == "borrowed":  # the other state's force level may differ: its ratio's own size added
            var = var + eps**2
        return eps, np.sqrt(np.maximum(var, 0.0))

    def to_dict(self) -> dict[str, Any]:
        return {"reference": self.reference, "method": self.method, "ratio": self.ratio,
                "ratio_db": 10 * math.log10(self.ratio) if self.ratio > 0 else None, "slope": self.slope,
                "f_ref_hz": self.f_ref, "std_uncertainty": self.u,
                "bands": [{"f_lo": a, "f_hi": b, "ratio": e, "std_error": s} for a, b, e, s in self.bands]}


@dataclass
class H1Bias:
    """What the stage found and did: per state, per dataset, per reference column."""

    columns: dict[str, list[list[ColumnBias]]]
    """``{"connected" | "free": [per dataset: [per reference]]}``."""
    u_columns: dict[str, dict[str, np.ndarray]]
    """Per state, per reference DOF name, the correction's relative standard uncertainty on every aligned line."""
    u_lines: dict[str, np.ndarray]
    """Per state, on every aligned line, the rms over its reference columns of the correction's relative
    standard uncertainty: the profile of the estimated type-B term ``h1_bias_connected`` / ``h1_bias_free``."""
    notices: list[str] = field(default_factory=list)

    @property
    def u_state(self) -> dict[str, float]:
        """Per state, the rms of :attr:`u_lines` over the lines."""
        return {k: float(np.sqrt(np.mean(v**2))) if v.size else 0.0 for k, v in self.u_lines.items()}

    @property
    def uncertain(self) -> bool:
        """Any correction carries an uncertainty (the budget then needs the connected state's inverse)."""
        return any(bool(np.any(v > 0)) for v in self.u_lines.values())

    def dof_profiles(self, key: str, dofs: list) -> list[np.ndarray | None]:
        """Per DOF of ``dofs``, the uncertainty profile of the reference column at that DOF (a DOF measured only as
        a response, its entries filled by reciprocity from other columns: the rms of the state's columns)."""
        cols = self.u_columns[key]
        return [cols.get(d.name, self.u_lines[key] if cols else None) for d in dofs]

    @property
    def corrected(self) -> bool:
        return any(c.method in CORRECTING and c.ratio > 0
                   for cols in self.columns.values() for ds in cols for c in ds)

    def diagnostics(self) -> dict[str, Any]:
        """``diagnostics.h1_bias`` of the result."""
        methods = sorted({c.method for v in self.columns.values() for ds in v for c in ds})
        out: dict[str, Any] = {"corrected": self.corrected, "methods": methods}
        if methods != ["none"]:
            out["states"] = {k: [[c.to_dict() for c in ds] for ds in v] for k, v in self.columns.items()}
            out["std_uncertainty_rms"] = self.u_state
        return out


def unknown_bias_warnings(h1: H1Bias, results: list, problem: Problem, bands: Any = None) -> list[str]:
    """A warning naming the values whose interval is narrower than the H1 bias they may carry, when nothing
    corrects it (no coherence that resolves it, no repeated runs with their number of averages, nothing declared).

    Parameters
    ----------
    h1
        The stage's findings.
    results
        The connections' results (:class:`frfid.engine.result.ConnectionResult`).
    problem
        The run's states (whether they hold repeated runs, and their averages).
    bands
        The per-band estimates (:class:`frfid.engine.bands.BandSet`), or None: their stiffness and damping are
        looked at too (a band value can be tight where the whole-band one is not).

    Notes
    -----
    The bias the warning holds against each standard error is :data:`TYPICAL_FORCE_NOISE`, or, where the
    coherence could not resolve the ratio, the most it allows (:attr:`ColumnBias.bound`) when that is larger: on
    model-matched data with 5 % noise on the force channel and 20 averages (ratio 0.05) no line was within
    :data:`Q_MAX`, nothing was corrected, and per-band values 5 % high with intervals of ±1–2 % passed without a
    word (coverage 0–0.9).
    """
    columns = [c for v in h1.columns.values() for ds in v for c in ds]
    methods = {c.method for c in columns}
    if not methods <= {"none", "unresolved"}:
        return []
    bound = max([TYPICAL_FORCE_NOISE, *(c.bound for c in columns if c.method == "unresolved")])
    tight = [f"{cr.name} {p}" for cr in results for p, e in cr.parameters.items()
             if p in SCALED and _tight(e, bound)]
    if bands is not None:
        for name, per_band in bands.estimates.items():
            few = [f"{be.band.nominal:g} Hz" for be in per_band if be.status in ("ok", "weakly_determined")
                   and any(_tight(be.parameters.get(p), bound) for p in ("stiffness", "imag"))]
            if few:
                tight.append(f"{name} in {len(few)} band{'s' if len(few) > 1 else ''} ({', '.join(few[:3])}"
                             f"{', …' if len(few) > 3 else ''})")
    if not tight:
        return []
    datasets = [*problem.conn.datasets, *problem.fr.datasets]
    if "unresolved" in methods:
        why = ("the coherence cannot resolve the force noise in either state (no line's coherence is high enough "
               "to tell it from the responses' own noise)")
        if bound > TYPICAL_FORCE_NOISE:
            why += f"; it allows a force-noise ratio up to {100 * bound:.2g} %"
    elif any(ds.records is not None for ds in datasets):
        why = "repeated runs without the number of averages behind each (--averages N would let them estimate it)"
    else:
        why = "neither coherence, repeated runs nor a declared force-noise ratio"
    size = "0.1 % at −30 dB" if bound <= TYPICAL_FORCE_NOISE else f"up to {100 * bound:.2g} % here"
    return [f"{why}: the H1 estimator's bias from noise on the force channel (every stiffness and damping high by "
            f"that noise-to-signal ratio, {size}) is not corrected and not in the intervals; it would exceed "
            f"the standard error of {', '.join(tight)}. Declare it (--force-noise RATIO; 0 when the FRFs are not H1 "
            "estimates)"]


SCALED = ("stiffness", "damping", "mass", "k0", "k_inf")
"""Parameters an H1 bias scales (a scale of the connection's dynamic stiffness; the fractional model's τ and α are
not changed by it)."""


def _tight(e: Any, bound: float) -> bool:
    """An estimate whose relative standard error is below ``bound``."""
    return (e is not None and math.isfinite(e.std_error) and e.value != 0
            and e.std_error < bound * abs(e.value))


def h1_terms(f: Fitted, h1: H1Bias) -> list[Systematic]:
    """The corrections' uncertainties as estimated type-B terms of the budget, one per state and force channel
    (independent estimates, so they add in quadrature within ``h1_bias_connected`` / ``h1_bias_free``).

    Scaling reference column ``r`` of a state's (symmetrised) FRF matrix by ``1 + u_r`` changes its inverse by
    ``−(D Z + Z D)/2`` (``D`` the diagonal with ``u_r`` at ``r``): a touched entry ``(k, l)`` of ``Zc`` by
    ``∓ (δ_kr + δ_lr) u_r Z_kl / 2``, ``Z`` that state's inverse (``−`` connected, ``+`` free).
    """
    if not h1.uncertain or f.scan.zc is None:
        return []
    ok, dofs = f.ok, f.problem.dofs
    tk, tl = f.problem.patterns.touched[:, 0], f.problem.patterns.touched[:, 1]
    z_conn = f.lines.rows("zc")
    out = []
    for key, sign, Z in (("connected", -1.0, z_conn), ("free", 1.0, z_conn - f.lines.rows("z"))):
        for a, u in enumerate(h1.dof_profiles(key, dofs)):
            if u is None or not np.any(u[ok] > 0):
                continue
            share = 0.5 * ((tk == a).astype(float) + (tl == a))
            if share.any():
                out.append(Systematic(f"h1_bias_{key}", sign * u[ok, None] * share[None, :] * Z))
    return out


def estimate_h1_bias(problem: Problem, options: Options) -> tuple[Problem, H1Bias]:
    """The force-noise ratio of every reference column of both states, and the problem with its FRFs corrected
    (each state's ``gains``); see the module notes."""
    declared = options.force_noise
    cols: dict[str, list[list[ColumnBias]]] = {}
    gains: dict[str, list[np.ndarray | None]] = {}
    u_lines: dict[str, np.ndarray] = {}
    u_columns: dict[str, dict[str, np.ndarray]] = {}
    notices: list[str] = []
    found: dict[str, list[list[ColumnBias]]] = {}
    for key, state in (("connected", problem.conn), ("free", problem.fr)):
        found[key] = []
        for ds, idx in zip(state.datasets, state.index, strict=True):
            f = ds.frequency[idx]
            if declared is not None:
                est = [ColumnBias(r.name, "declared", float(declared), 0.0, float(np.sqrt(f[0] * f[-1])))
                       for r in ds.references]
            elif ds.coherence is not None:
                nu = float((options.averages or ds.averages or DEFAULT_AVERAGES) - 1)
                q = _from_coherence(ds.coherence[idx])
                est = [_column(ds, idx, j, q[:, :, j], max(nu, 1.0), _band_mask(f, options), "coherence")
                       for j in range(len(ds.references))]
            elif ds.records is not None and (options.averages or ds.averages):
                q = _from_repeats(ds, idx, int(options.averages or ds.averages))
                nu = 2.0 * (ds.n_records - 1)
                est = [_column(ds, idx, j, q[:, :, j], nu, _band_mask(f, options), "repeats")
                       for j in range(len(ds.references))]
            else:
                est = [ColumnBias(r.name, "none") for r in ds.references]
            found[key].append(est)
    notices += _borrow(found)
    for key, state in (("connected", problem.conn), ("free", problem.fr)):
        per_ds, g_ds, u2 = [], [], []
        u_columns[key] = {}
        for ds, idx, est in zip(state.datasets, state.index, found[key], strict=True):
            f = ds.frequency[idx]
            gain = np.ones((ds.n_lines, len(ds.references)))
            for j, c in enumerate(est):
                eps, u = c.at(f)
                gain[idx, j] = 1.0 + eps
                u2.append(u**2 / (1.0 + eps) ** 2)
                if np.any(u > 0):
                    u_columns[key][c.reference] = u / (1.0 + eps)
            per_ds.append(est)
            g_ds.append(gain if np.any(gain != 1.0) else None)
        cols[key], gains[key] = per_ds, g_ds
        u_lines[key] = np.sqrt(np.mean(u2, axis=0)) if u2 else np.zeros(state.index[0].size)
    out = H1Bias(cols, u_columns, u_lines, notices)
    if not any(g is not None for v in gains.values() for g in v):
        return problem, out
    conn = replace(problem.conn, gains=gains["connected"])
    fr = replace(problem.fr, gains=gains["free"])
    return replace(problem, conn=conn, fr=fr), out


def _borrow(found: dict[str, list[list[ColumnBias]]]) -> list[str]:
    """Columns whose ratio the state's own coherence (or repeats) could not resolve take the other state's
    estimate for the same reference DOF, in place (method ``"borrowed"``); the notices saying so.

    Notes
    -----
    The force noise is the force channel's (sensor, conditioning, the analyser's input), the same in both states
    of one test; the force spectrum it is compared with is not quite (a stiffer structure draws more force from
    the same drive). Correcting one state and not the other leaves the whole ratio in the result: the free
    state's correction without the connected one's makes ``Zc`` off by ``ε H_c⁻¹`` — measured on the paper's
    stiff spring with 1 % coherence noise (ε = 0.002 resolved in the free state only): k biased by +0.20 of its
    standard deviation over 40 runs, against −0.04 with both states corrected. The borrowed ratio is therefore
    used, with its own size added to its uncertainty for the difference in force level.
    """
    notices = []
    for key, other in (("connected", "free"), ("free", "connected")):
        donors = {c.reference: c for ds in found[other] for c in ds if c.method in ("coherence", "repeats")}
        for ds in found[key]:
            for j, c in enumerate(ds):
                d = donors.get(c.reference)
                if c.method != "unresolved" or d is None:
                    continue
                ds[j] = replace(d, method="borrowed", bands=[], u=math.hypot(d.u, d.ratio))
                ratio = f"{10 * math.log10(d.ratio):.0f} dB" if d.ratio > 0 else "0"
                notices.append(f"H1 force-noise ratio at {c.reference}: the {key} state's coherence cannot resolve "
                               f"it (its responses' noise exceeds the force noise's share on every line); the {other} "
                               f"state's estimate ({ratio}) corrects it, with its own size as uncertainty")
    return notices


def _band_mask(f: np.ndarray, options: Options) -> np.ndarray:
    """The lines of the user's band, outside the exclusions."""
    keep = np.ones(f.shape, bool)
    if options.band is not None:
        keep &= (f >= options.band[0]) & (f <= options.band[1])
    for lo, hi in options.exclude:
        keep &= ~((f >= lo) & (f <= hi))
    return keep


def leakage_coherence_loss(G: np.ndarray, window: str | None) -> np.ndarray:
    """``Σ p_j |G_{n+j}|² / |Σ p_j G_{n+j}|² − 1`` per line and column of ``G`` ``(n, k)`` (0 for a rectangular or
    exponential window; the Hann kernel when the window is unknown)."""
    name = window if window in COSINE_SUMS else ("hann" if window is None else "rect")
    p = power_kernel(name)
    if p.size == 1:
        return np.zeros(G.shape)
    J = p.size // 2
    Gp = np.pad(G, ((J, J), (0, 0)), mode="edge")
    n = G.shape[0]
    S = sum(p[j] * np.abs(Gp[j:j + n]) ** 2 for j in range(p.size))
    M = sum(p[j] * Gp[j:j + n] for j in range(p.size))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.nan_to_num(np.maximum(S / np.abs(M) ** 2 - 1.0, 0.0), nan=np.inf, posinf=np.inf)


def _from_coherence(coh: np.ndarray) -> np.ndarray:
    """``1/γ² − 1`` (``= ε + μ + εμ``: linear in ``1/|G|²``, unlike ``1 − γ²``)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return (1.0 - coh) / coh


def _from_repeats(ds, idx: np.ndarray, n_avg: int) -> np.ndarray:
    """The same from the scatter of repeated runs: an H1 estimate from ``N`` frames has the relative variance
    ``(1 − γ²) / (γ² N)``, so ``1/γ² − 1 = N E|G_r − G|² / |G|²`` with the runs' sample variance (``2(R − 1)``
    degrees of freedom)."""
    recs = ds.records[:, idx]
    R = recs.shape[0]
    var = np.sum(np.abs(recs - recs.mean(axis=0)) ** 2, axis=0) / (R - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return n_avg * var / np.abs(ds.values[idx]) ** 2


def _column(ds, idx: np.ndarray, j: int, q_all: np.ndarray, nu: float, keep_lines: np.ndarray,
            method: str) -> ColumnBias:
    """The estimate for reference column ``j`` of dataset ``ds`` on its aligned lines ``idx`` from ``1/γ² − 1``
    of its entries, ``q_all`` ``(n, n_resp)`` (ν degrees of freedom per value)."""
    name = ds.references[j].name
    live = np.isfinite(q_all).all(axis=0) & ~np.isnan(ds.values[idx[:1], :, j]).any(axis=0)
    f = ds.frequency[idx]
    if not live.any():
        return ColumnBias(name, "unresolved")
    G = ds.values[idx][:, live, j]
    q = q_all[:, live]
    with np.errstate(divide="ignore", invalid="ignore"):
        v = 1.0 / np.abs(G) ** 2
    lam = leakage_coherence_loss(G, ds.window)
    fin = np.isfinite(v)
    v = v / np.median(v[fin]) if fin.any() else v
    use = keep_lines[:, None] & fin & np.isfinite(lam) & np.isfinite(q) & (q > 0) & (q < CANDIDATE_MAX)
    every = keep_lines[:, None] & np.isfinite(q) & (q > 0)  # every line, the noisiest too: a bound, not a fit
    bound = float(np.quantile(q[every], 0.25)) if every.any() else 0.0
    obs = []
    for s in _bands(f):
        cols = [i for i in range(q.shape[1]) if use[s, i].sum() >= MIN_LINES]
        if not cols:
            continue
        e, se, _, _ = _joint_fit(q[s][:, cols], v[s][:, cols], lam[s][:, cols], use[s][:, cols], nu)
        if np.isfinite(se) and se > 0:
            obs.append((float(f[s][0]), float(f[s][-1]), e, se))
    if not obs:
        return ColumnBias(name, "unresolved", bound=bound)
    return replace(_power_law(name, obs), method=method)


def _bands(f: np.ndarray) -> list[np.ndarray]:
    """Index arrays of octave bands over the lines, merged up to :data:`MIN_BAND_LINES` lines each."""
    octave = np.floor(np.log2(f / f[0])).astype(int)
    out: list[list[int]] = []
    for b in np.unique(octave):
        ix = list(np.nonzero(octave == b)[0])
        if out and len(out[-1]) < MIN_BAND_LINES:
            out[-1] += ix
        else:
            out.append(ix)
    if len(out) > 1 and len(out[-1]) < MIN_BAND_LINES:
        out[-2] += out.pop()
    return [np.array(b, dtype=np.intp) for b in out]


def _joint_fit(q: np.ndarray, v: np.ndarray, lam: np.ndarray, use: np.ndarray, nu: float,
               iters: int = 30) -> tuple[float, float, np.ndarray, np.ndarray]:
    """``1 − γ̂² − λ = ε + c_i v`` over the candidate lines ``use`` of every entry ``i`` whose predicted
    ``1 − γ²`` is below :data:`Q_MAX` and not mostly leakage (one ``ε``, one ``c`` per entry), by iteratively
    reweighted least squares: ``(ε, se, c, lines used)``."""
    k = q.shape[1]
    y = np.where(use, q - lam, 0.0)
    vv = np.where(use, v, 0.0)
    lam = np.where(use, lam, 0.0)
    start = use & (q < Q_MAX) & (lam < LEAK_SHARE * q)
    if not start.any():
        return math.nan, math.inf, np.zeros(k), start
    e = max(float(np.quantile(y[start], 0.02)), 1e-12)
    c = np.array([max(float(np.median(y[start[:, i], i]) / np.median(vv[start[:, i], i])), 0.0)
                  if start[:, i].any() else 0.0 for i in range(k)])
    A = np.eye(k + 1)
    w = use.astype(float)
    active = start
    for _ in range(iters):
        mu = np.maximum(e + c * vv, 1e-12) + lam
        active = use & (mu < Q_MAX) & (lam < LEAK_SHARE * mu)
        w = np.where(active, 1.0 / (mu**2 * 2.0 / nu + (LEAK_UNCERTAINTY * lam) ** 2), 0.0)
        r = (y - e - c * vv) * np.sqrt(w)
        w = w * np.where(np.abs(r) > HUBER, HUBER / np.maximum(np.abs(r), 1e-300), 1.0)
        A = np.zeros((k + 1, k + 1))  # [ε, c_1 … c_k]
        A[0, 0] = w.sum()
        A[0, 1:] = A[1:, 0] = (w * vv).sum(axis=0)
        A[1:, 1:] = np.diag((w * vv * vv).sum(axis=0)) + np.diag((w.sum(axis=0) == 0).astype(float))
        b = np.concatenate([[(w * y).sum()], (w * vv * y).sum(axis=0)])
        try:
            sol = np.linalg.solve(A, b)
        except np.linalg.LinAlgError:
            return math.nan, math.inf, c, active
        done = abs(sol[0] - e) <= 1e-6 * max(abs(e), 1e-12)
        e, c = float(sol[0]), np.maximum(sol[1:], 0.0)
        if done:
            break
    try:
        cov = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return math.nan, math.inf, c, active
    r = (y - e - c * vv) * np.sqrt(w)
    s2 = max(float(np.sum(r**2)) / max(int(active.sum()) - k - 1, 1), 1.0)
    return e, math.sqrt(max(cov[0, 0], 0.0) * s2), c, active


def _power_law(name: str, obs: list[tuple[float, float, float, float]]) -> ColumnBias:
    """``ε(f) = ε_ref (f / f_ref)^β`` fitted to the bands' values by weighted least squares, ``β`` on a grid with
    a prior of standard deviation :data:`SLOPE_PRIOR` about 0 (white: the slope is what the data add), the
    standard errors scaled by the bands' disagreement (Birge ratio) when it exceeds 1. A band whose value lies more
    than two standard errors below 0 (``ε`` cannot) is something else (the FRFs' own curvature shared between
    entries) and is left out."""
    kept = [o for o in obs if o[2] + 2.0 * o[3] >= 0.0]
    obs = kept or obs
    fc = np.array([math.sqrt(a * b) for a, b, _, _ in obs])
    e = np.array([x for _, _, x, _ in obs])
    s = np.array([x for _, _, _, x in obs])
    w = 1.0 / s**2
    f_ref = float(np.exp(np.sum(w * np.log(fc)) / np.sum(w)))
    x = np.log(fc / f_ref)
    betas = np.linspace(-SLOPE_RANGE, SLOPE_RANGE, 161)
    basis = np.exp(betas[:, None] * x[None, :])  # (grid, bands)
    b0 = (basis * w * e).sum(axis=1) / (basis**2 * w).sum(axis=1)
    chi2 = (w * (e - b0[:, None] * basis) ** 2).sum(axis=1) + (betas / SLOPE_PRIOR) ** 2
    k = int(np.argmin(chi2))
    beta, ratio = float(betas[k]), float(b0[k])
    # covariance of (ε_ref, β): the Gauss–Newton information with the prior on β
    J = np.column_stack([basis[k], ratio * x * basis[k]])
    info = (J.T * w) @ J + np.diag([0.0, 1.0 / SLOPE_PRIOR**2])
    cov = np.linalg.inv(info)
    dof = e.size - 1
    if dof > 0:
        cov *= max(float(chi2[k] - (beta / SLOPE_PRIOR) ** 2) / dof, 1.0)
    return ColumnBias(name, "coherence", max(ratio, 0.0), beta, f_ref, math.sqrt(cov[0, 0]), cov,
                      [tuple(map(float, o)) for o in obs])
