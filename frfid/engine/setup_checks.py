"""Checks of the set-up and of the fit that decide whether a connection's interval can be trusted.

Each check looks for one mistake a test engineer makes, or one way the data break the model, and states it per
connection: a connection with a reason here has ``interval_reliable = False`` and fails every gate
(:mod:`frfid.checks`). The thresholds are set so that a correct set-up stays quiet (false-alarm rates measured
over 100+ noisy realisations in ``tests/test_setup_checks.py``), while each mistake is far beyond them.

- **Systematic misfit** (:func:`connection_misfit`): per connection, the lag-1 autocorrelation of its entries'
  normalised residuals, and their size against the noise the FRFs themselves show. Smooth FRF errors (window
  leakage, H1 bias, calibration-like distortions, the wrong parameter model, a mislabelled quantity) leave
  residuals that follow each other from line to line (ρ → 1) or that exceed the noise many times; the interval
  from the scatter then says nothing about the accuracy.
- **Untouched entries** (:func:`untouched_entries`): an entry of ``Zc`` no connection acts on should be noise.
  Tested entry by entry against its own propagated variance, by the median over lines of the normalised power
  (lines near FRF zeros, where the variance is huge, cannot drown it), and named with the connection it
  suggests.
- **States swapped** (:func:`swapped`): every stiffness and damping significantly negative.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfid.dof import DOF
from frfid.engine.fit import FitResult, LineStats, Model, fit_part, lag1, model_c, normalised, residuals
from frfid.engine.quantiles import chi2_isf
from frfid.frf import FRFData, receptance_factor

RHO_SYSTEMATIC = 0.8
"""Lag-1 residual autocorrelation of a connection's entries above which its interval is unreliable. Noise alone
gives |ρ| ≲ 0.1 on a few hundred lines; Hann-windowed spectra correlate neighbouring lines' noise by up to 2/3
(which the interval's effective number of lines accounts for); smooth systematic errors give ρ ≈ 0.9–1."""
MISFIT_RATIO = 5.0
"""A connection whose residual scale exceeds the FRFs' own noise scale (second differences) this many times
is not described by the model. Above the report-level warning's 3×: noise correlated between neighbouring lines
(H1 from Hann-windowed frames: lag-1 ≈ +0.4) makes second differences understate the noise by ~1.5×, and a
failed gate must not rest on that; a mislabelled quantity gives 25–30×."""
MIN_LINES_FOR_RHO = 20
"""Fewest adjacent used lines for the autocorrelation test."""
UNTOUCHED_MEDIAN_MAX = 10.0
"""An untouched entry whose median normalised power over the used lines exceeds this (≈ 1 when it is noise)
is a missing or misplaced connection (power ratio: ≈ 3× the noise in amplitude on a typical line)."""
UNTOUCHED_Z = 5.0
"""… and whose weighted mean over the lines is this many standard errors from 0."""
BAND_BLOCKS = 4
"""The used lines are split into this many contiguous blocks for the band-consistency test."""
BAND_PVALUE = 1e-4
"""Estimates from the blocks disagree when their homogeneity χ² has a tail probability below this (per
parameter; with a handful of parameters the false-alarm rate of a run stays well below 5 %)."""
BAND_MIN_LINES = 10
"""Fewest used lines per block for the test."""
SWAP_Z = 3.0
"""Every stiffness and damping this many standard errors below 0: the states look swapped."""


@dataclass(frozen=True)
class Misfit:
    """Per-connection residual statistics: ``rho`` lag-1 autocorrelation, ``ratio`` residual scale over the FRF
    noise scale (None when unavailable), ``lines`` the used lines behind them."""

    rho: float
    ratio: float | None
    lines: int


def connection_misfit(ls: LineStats, B: np.ndarray, mdl: Model, fit: FitResult, line_index: np.ndarray,
                      s_frf: float) -> list[Misfit]:
    """Residual autocorrelation and size, per connection, over the entries it acts on.

    Parameters
    ----------
    ls
        The final fit's line statistics.
    B
        Pattern matrix ``(T, E)``.
    mdl
        Parameter model.
    fit
        The final fit.
    line_index
        Grid position of each line of ``ls``.
    s_frf
        Noise scale seen in the FRFs (second differences; 0 when unavailable).
    """
    phi, psi = mdl.re_basis(ls.omega), mdl.im_basis(ls.omega)
    used = fit.h > 0
    r = residuals(ls, B, model_c(phi, psi, fit.theta_re, fit.theta_im))[used]
    w = ls.w[used] * fit.h[used, None]
    var = ls.var[used]
    out = []
    for e in range(B.shape[1]):
        ent = np.abs(B[:, e]) > 0
        we = w[:, ent]
        live = (we > 0).any(axis=1)
        if live.sum() < 3:
            out.append(Misfit(0.0, None, int(live.sum())))
            continue
        u = normalised(r[live][:, ent], we[live], fit.s_re, fit.s_im)
        idx = line_index[used][live]
        rho = lag1(u, idx) if u.shape[1] and live.sum() >= MIN_LINES_FOR_RHO else 0.0
        num = float(np.sum(we[live] * np.abs(r[live][:, ent]) ** 2))
        den = float(np.sum(we[live] * var[live][:, ent]))
        ratio = math.sqrt(num / den) / s_frf if den > 0 and s_frf > 0 else None
        out.append(Misfit(float(rho), ratio, int(live.sum())))
    return out


def band_consistency(ls: LineStats, mdl: Model, fit: FitResult,
                     blocks: int = BAND_BLOCKS) -> list[dict[str, tuple[float, float]]]:
    """Do the parameters estimated from different parts of the band agree within their standard errors?

    The used lines are split into ``blocks`` contiguous blocks of equal count; each block is fitted with the
    same weights and noise scale, and per parameter the homogeneity statistic
    ``χ² = Σ_b (θ_b − θ̄)² / v_b`` (``θ̄`` the inverse-variance mean, ``v_b`` the block's sandwich variance,
    widened for correlated lines like the full fit's) is compared with ``χ²`` on ``blocks − 1`` degrees of
    freedom. A constant parameter plus noise passes; smooth errors that differ over frequency (leakage near
    resonances, H1 bias where the force is weak, a distortion of one state, the wrong model or quantity, a
    frequency-dependent joint) make the blocks disagree although the full fit's residuals look like noise.

    Returns
    -------
    Per connection ``{parameter: (chi2, limit)}`` (``limit`` the χ² point of tail probability
    :data:`BAND_PVALUE`) for the real-part parameters and the imaginary one
    (``damping``, or ``h`` for the hysteretic model); empty when there are too few lines.
    """
    E = ls.n_conn
    used = np.nonzero(fit.h > 0)[0]
    out: list[dict[str, tuple[float, float]]] = [{} for _ in range(E)]
    if used.size < blocks * BAND_MIN_LINES or blocks < 2:
        return out
    phi, psi = mdl.re_basis(ls.omega), mdl.im_basis(ls.omega)
    edges = np.linspace(0, used.size, blocks + 1).astype(int)
    parts = [(phi, fit.s_re**2, list(mdl.re_names), "re"), (psi, fit.s_im**2, [mdl.im_names[0]], "im")]
    for basis, s2, names_, part in parts:
        if s2 <= 0:
            continue
        th, var = [], []
        for b in range(blocks):
            h = np.zeros_like(fit.h)
            sel = used[edges[b]:edges[b + 1]]
            h[sel] = fit.h[sel]
            pf = fit_part(ls, h, basis, part)
            cov = s2 * fit.inflation * (pf.Ninv @ pf.M @ pf.Ninv)
            th.append(pf.theta.reshape(-1))
            v = np.diagonal(cov).copy()
            v[pf.undetermined.reshape(-1)] = np.inf
            var.append(v)
        T, V = np.array(th), np.array(var)
        with np.errstate(divide="ignore", invalid="ignore"):
            iv = np.where(np.isfinite(V) & (V > 0), 1.0 / V, 0.0)
            live = (iv > 0).sum(axis=0)
            mean = np.sum(T * iv, axis=0) / np.where(iv.sum(axis=0) > 0, iv.sum(axis=0), 1.0)
            chi2 = np.sum((T - mean) ** 2 * iv, axis=0)
        for a, name in enumerate(names_):
            for e in range(E):
                i = a * E + e
                if live[i] >= 2:
                    dof = int(live[i]) - 1
                    out[e][name] = (float(chi2[i]), float(chi2_isf(BAND_PVALUE, dof)))
    return out


def band_reasons(stats: dict[str, tuple[float, float]], hysteretic: bool = False) -> list[tuple[str, list[str]]]:
    """``(reason, parameters)`` for each parameter whose estimates from different parts of the band disagree."""
    out = []
    for k, (c, lim) in stats.items():
        if c > lim:
            name = "loss_factor" if (hysteretic and k == "h") else k
            out.append((f"systematic misfit of {name}: its estimates from different parts of the band disagree "
                        f"beyond their standard errors (χ² = {c:.3g} > {lim:.3g}); its interval understates the "
                        "error (smooth FRF errors, or it varies with frequency)", [name]))
    return out


def misfit_reasons(m: Misfit) -> list[str]:
    """Reasons (possibly none) why a connection's interval is unreliable, from its :class:`Misfit`."""
    out = []
    if m.rho > RHO_SYSTEMATIC:
        out.append(f"systematic misfit: adjacent lines' residuals are correlated (ρ = {m.rho:.2f}); smooth errors "
                   "in the FRFs or the model dominate the scatter, so the interval understates the error")
    if m.ratio is not None and m.ratio > MISFIT_RATIO:
        out.append(f"the model does not describe the data: residuals are {m.ratio:.3g}× the noise seen in the "
                   "FRFs (wrong model, quantity or topology?)")
    return out


@dataclass(frozen=True)
class Suspect:
    """An untouched entry of ``Zc`` far above its noise."""

    dofs: tuple[DOF, DOF]
    value: complex
    """Weighted mean of the entry over the used lines, N/m."""
    median_ratio: float
    z: float

    @property
    def hint(self) -> str:
        a, b = self.dofs
        if a == b:
            return f"a connection from {a.name} to ground? try --ground {a.name}"
        return f"a connection between {a.name} and {b.name}? try --pair {a.name}:{b.name}"

    @property
    def message(self) -> str:
        a, b = self.dofs
        return (f"Zc({a.name},{b.name}) is {self.value.real:.2e} N/m, far above its noise ({self.median_ratio:.3g}× "
                f"the predicted noise power on a typical line): {self.hint}")

    def to_dict(self) -> dict:
        return {"dofs": [d.name for d in self.dofs], "stiffness": float(self.value.real),
                "damping_term": float(self.value.imag), "median_power_ratio": float(self.median_ratio),
                "z": float(self.z), "hint": self.hint}


def untouched_entries(uz: np.ndarray, uv: np.ndarray, untouched: np.ndarray, dofs: Sequence[DOF],
                      used: np.ndarray, s: float, inflation: float = 1.0) -> tuple[list[dict], list[Suspect]]:
    """Entry-by-entry test of the entries no connection acts on.

    Parameters
    ----------
    uz, uv
        Untouched entries (N/m, complex) and their unit-scale predicted variances, ``(n, U)``.
    untouched
        ``(m, m)`` upper-triangle mask over ``dofs`` whose ``np.nonzero`` order is the column order of ``uz``.
    dofs
        The check DOF set.
    used
        ``(n,)`` lines used in the fit.
    s
        Noise scale the variances are multiplied by (the FRFs' own, not the fit's: a wrong topology inflates
        the fit's).
    inflation
        Variance inflation for correlated lines (widens the mean's standard error).

    Returns
    -------
    per_entry, suspects
        One JSON-ready row per entry (``dofs``, ``median_power_ratio``, ``z``), and the entries that fail.
    """
    rows, cols = np.nonzero(untouched)
    rows_out: list[dict] = []
    suspects: list[Suspect] = []
    if s <= 0 or not len(rows):
        return rows_out, suspects
    U = len(rows)
    med, zs, live = np.full(U, np.nan), np.zeros(U), np.zeros(U, dtype=bool)
    mean = np.zeros(U, dtype=complex)
    step = 16  # entries at a time: a few (lines, 16) temporaries, never (lines, all entries) in float64
    for lo in range(0, U, step):
        sl = slice(lo, min(U, lo + step))
        v, z = uv[used, sl].astype(float), uz[used, sl].astype(complex)
        ok = (v > 0) & np.isfinite(v)
        vv = np.where(ok, v, 1.0)
        q = np.where(ok, np.abs(z) ** 2 / (s**2 * vv), np.nan)
        iv = np.where(ok, 1.0 / vv, 0.0)
        lv = ok.sum(axis=0) >= 3
        live[sl] = lv
        m = np.full(lv.size, np.nan)
        if lv.any():
            m[lv] = np.nanmedian(q[:, lv], axis=0) / math.log(2.0)  # |δz|²/E|δz|² ~ Exp(1): median ln 2
        med[sl] = m
        siv = iv.sum(axis=0)
        mean[sl] = np.sum(np.where(ok, z, 0.0) * iv, axis=0) / np.where(siv > 0, siv, 1.0)
        with np.errstate(divide="ignore"):
            se = s * np.sqrt(inflation / np.where(siv > 0, siv, np.inf))
            zs[sl] = np.where(se > 0, np.abs(mean[sl]) / np.where(se > 0, se, 1.0), np.inf)
    for u in np.nonzero(live)[0]:
        i, j = rows[u], cols[u]
        rows_out.append({"dofs": [dofs[i].name, dofs[j].name], "median_power_ratio": float(med[u]),
                         "z": float(zs[u])})
        if med[u] > UNTOUCHED_MEDIAN_MAX and zs[u] > UNTOUCHED_Z:
            suspects.append(Suspect((dofs[i], dofs[j]), complex(mean[u]), float(med[u]), float(zs[u])))
    suspects.sort(key=lambda x: -x.median_ratio)
    return rows_out, suspects


def swapped(params: Sequence[dict[str, tuple[float, float]]]) -> bool:
    """True when every connection's stiffness and damping (or loss factor's ``h``) is significantly negative.

    Parameters
    ----------
    params
        Per connection ``{name: (value, std_error)}`` of its stiffness and damping-like parameters.
    """
    if not params:
        return False
    for p in params:
        vals = [p[k] for k in ("stiffness", "damping") if k in p]
        if not vals:
            return False
        for v, se in vals:
            if not (math.isfinite(se) and v < -SWAP_Z * se and v < 0):
                return False
    return True


PHASE_SHARE = 0.8
"""A line counts for the driving-point phase test when its imaginary part is at least this share of its
magnitude (after conversion to receptance): the response there is mostly out of phase with the force."""
PHASE_WRONG_MAX = 0.1
"""A state whose driving points have more than this share of lines on the minority side of the phase test
holds another quantity than its label says. Measured: correctly labelled data 0 (simulated, sample files) to
0.05 (H1 from a shaker test with 30 % response noise); mobility read as receptance or accelerance, or the
reverse, 0.21–0.25 on the same data."""
PHASE_MIN_LINES = 20
"""Fewest lines of a driving point for the phase test."""
PHASE_SIGN_PVALUE = 0.05
"""A state's phase sign counts only when its split of mostly-imaginary lines has a two-sided probability below
this for a fair coin (6 of 6 lines on one side: 0.03)."""


@dataclass(frozen=True)
class DrivingPhase:
    """The phase test of one state's driving points (:func:`driving_point_phase`)."""

    source: str
    dof: str
    """The driving point with the largest minority share."""
    wrong: float
    """Share of its lines whose receptance is mostly imaginary with the minority sign."""
    sign: int
    """Sign of Im H on the majority side over all driving points (−1 for e^{iωt}, +1 for a conjugated file;
    0: no driving point, too few lines, or no clear majority)."""


def driving_point_phase(data: FRFData) -> DrivingPhase:
    """Whether a state's driving-point FRFs have the phase of a passive structure's receptance.

    A driving-point receptance ``H_ii`` of a passive structure has ``Im H_ii ≤ 0`` at every frequency (with the
    ``e^{iωt}`` convention; a conjugated file has ``≥ 0``). Mobility read as receptance (or accelerance) is
    ``iω H``, whose imaginary part is ``ω Re H``: it changes sign at every resonance and antiresonance. Noise
    can put a line on the wrong side only where it is comparable to the FRF (deep antiresonances). Counted: the
    lines whose receptance is mostly imaginary (:data:`PHASE_SHARE`) on each side.

    Parameters
    ----------
    data
        One state; its quantity as labelled (SI values).
    """
    conv = receptance_factor(data.quantity, data.frequency)
    worst, worst_dof, pos_all, neg_all = 0.0, "", 0, 0
    for i, r in enumerate(data.responses):
        if r not in data.references:
            continue
        with np.errstate(invalid="ignore", over="ignore"):  # a 0 Hz line of a mobility or accelerance file
            x = data.values[:, i, data.references.index(r)] * conv
        x = x[np.isfinite(x) & (np.abs(x) > 0)]
        if x.size < PHASE_MIN_LINES:
            continue
        share = x.imag / np.abs(x)
        pos, neg = int(np.sum(share > PHASE_SHARE)), int(np.sum(share < -PHASE_SHARE))
        pos_all, neg_all = pos_all + pos, neg_all + neg
        wrong = min(pos, neg) / x.size
        if wrong >= worst:
            worst, worst_dof = wrong, r.name
    # the majority's sign only when it is clear: the minority no larger than a wrong label leaves, and a split that
    # lopsided unlikely by chance (a lightly damped or noisy state has few mostly-imaginary lines, and noise can tip
    # a near-even count: virtual-point FRFs of free-free substructures gave splits like 9 : 8)
    total, minority = pos_all + neg_all, min(pos_all, neg_all)
    lopsided = min(1.0, 2.0 * _fair_coin_tail(minority, total))
    clear = minority <= PHASE_WRONG_MAX * total and lopsided < PHASE_SIGN_PVALUE
    sign = (1 if pos_all > neg_all else -1) if clear else 0
    return DrivingPhase(data.source, worst_dof, worst, sign)


def quantity_reasons(states: Sequence[FRFData]) -> list[str]:
    """Reasons a result cannot be trusted because a state's FRFs do not have the phase their quantity implies,
    or the states disagree in the sign of that phase (:func:`driving_point_phase`)."""
    tests = [driving_point_phase(s) for s in states]
    out = []
    for s, t in zip(states, tests, strict=True):
        if t.wrong > PHASE_WRONG_MAX:
            out.append(f"{t.source}: the driving point {t.dof} is not the {s.quantity} of a passive structure (its "
                       f"phase flips between lag and lead on {100 * t.wrong:.0f} % of the lines): the file may "
                       f"hold another quantity than its label says (mobility read as receptance or accelerance, "
                       f"or the reverse); check the file's data type or set --quantity")
    signs = {t.sign for t in tests if t.sign != 0 and t.wrong <= PHASE_WRONG_MAX}
    if len(signs) > 1:
        lead = [t.source for t in tests if t.sign == 1]
        out.append(f"the states disagree in the sign of their driving points' phase ({', '.join(lead)} leads, the "
                   "others lag): one file is conjugated (another time convention) or holds another quantity than "
                   "its label says (receptance read as accelerance or the reverse)")
    return out


def _fair_coin_tail(k: int, n: int) -> float:
    """``P(X ≤ k)`` for ``X ~ Binomial(n, 1/2)`` (1 for ``n = 0``), summed in logs (no overflow at any ``n``)."""
    if n <= 0:
        return 1.0
    logs = [math.lgamma(n + 1) - math.lgamma(j + 1) - math.lgamma(n - j + 1) - n * math.log(2.0)
            for j in range(k + 1)]
    top = max(logs)
    return min(1.0, math.exp(top) * sum(math.exp(x - top) for x in logs))
