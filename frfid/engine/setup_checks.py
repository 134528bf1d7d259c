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
from dataclasses import dataclass, replace

import numpy as np

from frfid.dof import DOF
from frfid.dofunits import SI_PARAMETER_UNITS, entry_kind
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


@dataclass(frozen=True)
class Blocks:
    """The estimates of each parameter from contiguous blocks of the used lines (:func:`block_estimates`):
    per parameter name (the model's real-part names, then ``damping`` or ``h``) ``(blocks, E)`` values and
    variances (``inf`` where a block does not determine it)."""

    values: dict[str, np.ndarray]
    variances: dict[str, np.ndarray]

    def spread(self, name: str, e: int, value: float) -> float | None:
        """The largest distance of a determined block estimate of ``name`` (connection ``e``) from ``value``
        (None: fewer than two blocks determine it)."""
        if name not in self.values:
            return None
        t, v = self.values[name][:, e], self.variances[name][:, e]
        live = np.isfinite(v) & (v > 0) & np.isfinite(t)
        if live.sum() < 2:
            return None
        return float(np.max(np.abs(t[live] - value)))


def block_estimates(ls: LineStats, mdl: Model, fit: FitResult, blocks: int = BAND_BLOCKS) -> Blocks | None:
    """Each parameter estimated from ``blocks`` contiguous blocks of equal count of the used lines, with the
    final fit's weights and noise scale (the block's sandwich variance, widened for correlated lines like the
    full fit's). None when there are too few used lines (:data:`BAND_MIN_LINES` per block)."""
    used = np.nonzero(fit.h > 0)[0]
    if used.size < blocks * BAND_MIN_LINES or blocks < 2:
        return None
    phi, psi = mdl.re_basis(ls.omega), mdl.im_basis(ls.omega)
    edges = np.linspace(0, used.size, blocks + 1).astype(int)
    E = ls.n_conn
    values: dict[str, np.ndarray] = {}
    variances: dict[str, np.ndarray] = {}
    for basis, s2, names_, part in ((phi, fit.s_re**2, list(mdl.re_names), "re"),
                                    (psi, fit.s_im**2, [mdl.im_names[0]], "im")):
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
        for a, name in enumerate(names_):
            values[name] = T[:, a * E:(a + 1) * E]
            variances[name] = V[:, a * E:(a + 1) * E]
    if "h" in values and "stiffness" in values:  # the loss factor η = h / k of each block (first order)
        k, h = values["stiffness"], values["h"]
        with np.errstate(divide="ignore", invalid="ignore"):
            eta = np.where(k != 0, h / k, np.nan)
            veta = np.where(k != 0, (variances["h"] + eta**2 * variances["stiffness"]) / k**2, np.inf)
        values["loss_factor"], variances["loss_factor"] = eta, np.where(np.isfinite(veta), veta, np.inf)
    return Blocks(values, variances)


def band_consistency(blocks: Blocks | None, n_conn: int) -> list[dict[str, tuple[float, float]]]:
    """Do the parameters estimated from different parts of the band agree within their standard errors?

    The used lines are split into contiguous blocks of equal count (:func:`block_estimates`); per parameter the
    homogeneity statistic ``χ² = Σ_b (θ_b − θ̄)² / v_b`` (``θ̄`` the inverse-variance mean, ``v_b`` the block's
    sandwich variance) is compared with ``χ²`` on ``blocks − 1`` degrees of freedom. A constant parameter plus
    noise passes; smooth errors that differ over frequency (leakage near resonances, H1 bias where the force is
    weak, a distortion of one state, the wrong model or quantity, a frequency-dependent joint) make the blocks
    disagree although the full fit's residuals look like noise.

    Returns
    -------
    Per connection ``{parameter: (chi2, limit)}`` (``limit`` the χ² point of tail probability
    :data:`BAND_PVALUE`) for the real-part parameters and the imaginary one
    (``damping``, or ``h`` for the hysteretic model); empty when there are too few lines.
    """
    out: list[dict[str, tuple[float, float]]] = [{} for _ in range(n_conn)]
    if blocks is None:
        return out
    for name, T in blocks.values.items():
        if name == "loss_factor":
            continue
        V = blocks.variances[name]
        with np.errstate(divide="ignore", invalid="ignore"):
            iv = np.where(np.isfinite(V) & (V > 0), 1.0 / V, 0.0)
            live = (iv > 0).sum(axis=0)
            mean = np.sum(T * iv, axis=0) / np.where(iv.sum(axis=0) > 0, iv.sum(axis=0), 1.0)
            chi2 = np.sum((T - mean) ** 2 * iv, axis=0)
        for e in range(n_conn):
            if live[e] >= 2:
                out[e][name] = (float(chi2[e]), float(chi2_isf(BAND_PVALUE, int(live[e]) - 1)))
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
    def unit(self) -> str:
        """SI unit of the entry: N/m, N·m/rad or N/rad (its DOFs' kinds)."""
        return SI_PARAMETER_UNITS[entry_kind(*self.dofs)]["stiffness"]

    @property
    def hint(self) -> str:
        a, b = self.dofs
        if a == b:
            return f"a connection from {a.name} to ground? try --ground {a.name}"
        return f"a connection between {a.name} and {b.name}? try --pair {a.name}:{b.name}"

    @property
    def message(self) -> str:
        a, b = self.dofs
        return (f"Zc({a.name},{b.name}) is {self.value.real:.2e} {self.unit}, far above its noise "
                f"({self.median_ratio:.3g}× "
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
    """True when the connections' stiffness is significantly negative somewhere and no stiffness or damping is
    significantly positive anywhere (:data:`SWAP_Z` standard errors): the states look swapped.

    Connections the data do not determine (a DOF grounded by default where nothing is connected: k ≈ 0) carry
    no evidence either way; swapping makes every determined one negative.

    Parameters
    ----------
    params
        Per connection ``{name: (value, std_error)}`` of its stiffness and damping-like parameters.
    """
    negative = False
    for p in params:
        for key in ("stiffness", "damping"):
            if key not in p:
                continue
            v, se = p[key]
            if not math.isfinite(se):
                continue
            if v > SWAP_Z * se:
                return False
            negative |= key == "stiffness" and v < -SWAP_Z * se
    return negative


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
COMMON_FACTORS: tuple[tuple[float, str], ...] = (
    (9.80665, "g against m/s²"), (1000.0, "mm against m, or kN against N"), (25.4, "mm against in"),
    (39.3700787, "in against m"), (4.4482216, "lbf against N"), (386.0886, "in/s² against g"),
    (175.126835, "lbf/in against N/m"), (100.0, "cm against m"), (10.0, "cm against mm"), (2.54, "cm against in"),
    (12.0, "in against ft"), (3.2808399, "ft against m"), (1e6, "µm against m"), (-1.0, "a flipped sign"),
)
"""Unit factors a relative scale between the states is compared with (and their inverses): a file labelled in
one unit that holds numbers in another."""
SCALE_MATCH = 0.02
"""A factor within this relative distance of a common unit factor is named as that factor."""
SCALE_EXPLAINED = 0.9
"""A scale factor between the states is diagnosed when it removes at least this share of the residual power …"""
SCALE_MIN_CHANGE = 0.05
"""… differs from 1 by at least this much (relative) …"""
SCALE_Z = 10.0
"""… and is this many standard errors from 1 (residual-based, uncorrelated lines: the threshold is set high). A
correct set-up's residuals are noise, of which one more regressor removes little: measured over 100 runs each of
two grounded springs (relative noise, 200 lines) and three (coherence noise, 400 lines), at most 2.1 % of the
power and 4.5 standard errors; a 9.81× factor removes 99.998 % at z ≈ 10⁴. The yardstick of the FRFs' own noise
is not used (on coarse grids it errs high by up to 3×)."""


@dataclass(frozen=True)
class ScaleTest:
    """Does one real factor between the states explain the misfit? (:func:`scale_factor`)

    Attributes
    ----------
    factor
        ``α``: the connected state's FRFs are ``α`` times what the free state and the connections imply
        (``α·H_c⁻¹ − H_f⁻¹`` is the connections' dynamic stiffness).
    z
        ``|1 − α|`` over its standard error.
    explained
        Share of the fit's residual power the factor removes.
    ratio_before, ratio_after
        Residual scale over the FRFs' own noise, without and with the factor (None when the noise is unknown).
    named
        The common unit factor it matches (:data:`COMMON_FACTORS`), e.g. ``"1/9.80665 (g against m/s²)"``, or "".
    """

    factor: float
    z: float
    explained: float
    ratio_before: float | None
    ratio_after: float | None
    named: str

    @property
    def diagnosed(self) -> bool:
        return bool(self.explained >= SCALE_EXPLAINED and self.z >= SCALE_Z
                    and abs(self.factor - 1.0) >= SCALE_MIN_CHANGE * max(1.0, abs(self.factor)))

    def to_dict(self) -> dict:
        return {"factor": self.factor, "z": self.z, "explained": self.explained, "ratio_before": self.ratio_before,
                "ratio_after": self.ratio_after, "named": self.named, "diagnosed": self.diagnosed}


def name_factor(alpha: float) -> str:
    """``alpha`` as a common unit factor (``"1/9.80665 (g against m/s²)"``), or "" when it is none."""
    for f, what in COMMON_FACTORS:
        for value, text in ((f, f"{f:g}"), (1.0 / f, f"1/{f:g}")):
            if value > 0 and alpha > 0 and abs(math.log(alpha / value)) < SCALE_MATCH:
                return f"{text} ({what})"
            if value < 0 and alpha < 0 and abs(math.log(alpha / value)) < SCALE_MATCH:
                return f"−1 ({what})"
    return ""


def scale_factor(ls: LineStats, z_conn: np.ndarray, h: np.ndarray, B: np.ndarray, mdl: Model,
                 s_noise: float) -> ScaleTest | None:
    """The real factor ``α`` between the states that best explains the data, and how much it explains.

    With the connected state's FRFs ``α`` times too large or small (a file in g labelled m/s², in mm labelled m,
    a wrong sensitivity), the identity gives ``Zc = H_c⁻¹ − H_f⁻¹ = K + (1 − α) H_c⁻¹``: the connections'
    stiffness plus a share of the connected state's own dynamic stiffness, which no connection model describes.
    The fit is repeated with ``β H_c⁻¹`` as one more regressor, shared by every entry and line (``β = 1 − α``,
    real): by the projection theorem ``β̂ = ⟨r_A, r_z⟩ / ⟨r_A, r_A⟩`` with ``r_z`` the fit's residuals and ``r_A``
    those of the same fit to ``H_c⁻¹``, under the fit's weights and robust factors.

    Parameters
    ----------
    ls
        Line statistics of the lines to use (weights before the screening's entry drops).
    z_conn
        Touched entries of ``H_c⁻¹`` on the same lines, complex ``(n, T)``.
    h
        Line factors (0: line not used), ``(n,)``.
    B
        Pattern matrix ``(T, E)``.
    mdl
        Parameter model.
    s_noise
        The FRFs' own noise scale (0: unknown).
    """
    if not (h > 0).any() or not np.isfinite(z_conn).all():
        return None
    phi, psi = mdl.re_basis(ls.omega), mdl.im_basis(ls.omega)

    def fitted(stats: LineStats) -> np.ndarray:
        fr, fi = fit_part(stats, h, phi, "re", with_m=False), fit_part(stats, h, psi, "im", with_m=False)
        return model_c(phi, psi, fr.theta, fi.theta)

    rz = residuals(ls, B, fitted(ls))
    # the same fit to H_c⁻¹; each complex (n, T) intermediate freed once used (this stage was the engine's peak)
    wa = ls.w * z_conn
    y_alt = wa.real @ B + 1j * (wa.imag @ B)
    del wa
    c_alt = fitted(replace(ls, z=z_conn, y=y_alt))
    del y_alt
    ra = residuals(replace(ls, z=z_conn), B, c_alt)
    del c_alt
    wh = ls.w * h[:, None]
    s_zz = float(np.sum(wh * np.abs(rz) ** 2))
    s_aa = float(np.sum(wh * np.abs(ra) ** 2))
    s_az = float(np.sum(wh * (ra.conj() * rz).real))
    if not (s_aa > 0 and s_zz > 0):
        return None
    beta = s_az / s_aa
    rss1 = max(s_zz - s_az**2 / s_aa, 0.0)
    n = int(np.count_nonzero(wh)) * 2
    p = (len(mdl.re_names) + len(mdl.im_names)) * B.shape[1] + 1
    se = math.sqrt(rss1 / max(n - p, 1) / s_aa)
    expected = float(np.sum(wh * ls.var)) * s_noise**2
    before = math.sqrt(s_zz / expected) if expected > 0 else None
    after = math.sqrt(rss1 / expected) if expected > 0 else None
    alpha = 1.0 - beta
    z = abs(beta) / se if se > 0 else math.inf
    return ScaleTest(alpha, z, 1.0 - rss1 / s_zz, before, after, name_factor(alpha))
