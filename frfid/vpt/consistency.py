"""Consistency indicators of a virtual-point transformation, and the diagnosis of a channel that does not fit.

Definitions (per virtual point and side, per frequency line; ``Y`` the measured FRFs of the side's channels —
rows: its sensor channels and every impact measured with all of them; or, for the impact side, its impacts
and every sensor channel measured with all of them — ``F = R T`` the projection on the interface modes,
``E = Y − F Y`` the part the rigid modes do not explain, ``W`` the channel weights):

- **overall consistency** ``ρ(ω) = 1 − Σ w |E|² / Σ w |Y|²``: the fraction of the measured response power the
  rigid interface modes explain (1: perfectly rigid and consistent; scale-free, in [0, 1] for an orthogonal
  projection);
- **channel residual** ``ε_n(ω) = Σ_c |E_nc|² / Σ_c |Y_nc|²``: the fraction of channel ``n``'s own response the
  modes leave unexplained (its *channel consistency* is ``1 − ε_n``);
- **condition numbers** of the transformations (``R`` scaled by the characteristic length,
  :mod:`frfid.vpt.modes`) and ``cond(H_vp)(ω)`` of each virtual point's own block, rotations scaled the same way;
- with the measured noise known, **χ²** per channel: ``Σ_c |E_nc|² / Σ_c E|E_nc|²`` with
  ``E|E_nc|² = Σ_m |(I − F)_nm|² V_mc`` — about 1 when the residual is noise, far above 1 when it is systematic
  (non-rigid interface motion or a geometry error).

**Diagnosis.** A wrong position, a reversed or rotated sensor or a mislabelled direction makes one channel (or the
three channels of one sensor) disagree with the others. Each alternative explanation is *fitted*, refitting the
rigid modes with it: the channel's sign flipped (no free parameter); its direction and gain free (3 parameters:
a rotated, mislabelled or mis-scaled channel); two channels of one sensor swapped (none); its sensor's position
free (3 parameters, shared by the channels at that node); its sensor turned by a free rotation (3 parameters).
The alternative that lowers the side's residual power most — the simplest one when several do about as well
(within :data:`TIE_FACTOR`, or leaving less than ``EXACT_SHARE`` of the residual) — is named, with what it found
(the sign, the direction and angle, the offset in mm, the rotation), when it removes at least
:data:`EXPLAIN_FRACTION` of the residual and the residual is material (:data:`MATERIAL`). Then the correction is
applied and the search repeated (:data:`MAX_FINDINGS`).

Notes
-----
The thresholds are fractions of the residual itself, not levels tuned to one test. Measurement noise is spread
over all channels: refitting with 3 more parameters removes about ``3 / N`` of its power (``N`` the real
numbers fitted, thousands), never 90 %. Non-rigid interface motion is shared by all channels: moving one
channel removes a fraction of the order of ``1 / n`` of it. Only an error concentrated in one channel or one
sensor is removed almost entirely by the right alternative (measured on the simulated bench: a reversed
channel or a sensor 10 mm off, > 99.9 % on exact data). :data:`MATERIAL` (a relative residual power of 1e-4,
a 1 % RMS error) keeps the diagnosis quiet where nothing that matters is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from frfid.vpt.modes import VP_DIRECTIONS, weighted_inverse

EXPLAIN_FRACTION = 0.9
"""An alternative is named when it removes at least this fraction of the side's residual power."""
TIE_FACTOR = 2.0
"""Alternatives whose residual is within this factor of the best count as equally good (the simplest wins)."""
MATERIAL = 1e-4
"""Mean relative residual power (over lines) below which no channel is named (1 % RMS of the response)."""
OUTLIER_FACTOR = 10.0
"""A channel whose median residual exceeds this multiple of the others' median is named as inconsistent even
when no single alternative explains it."""
MAX_FINDINGS = 3
"""Most channels named per virtual point and side."""
DIAGNOSIS_LINES = 400
"""Lines (evenly spread) the diagnosis refits on."""
ITERATIONS = 100
"""Alternating least-squares passes for the direction and position alternatives."""
SMOOTH_LAGS = (4, 5, 6, 7, 8)
"""Lags (lines) over which the rigid-mode residual's correlation measures its systematic share
(:func:`systematic_share`): beyond the reach of the analysis windows' spectral kernels (Hann: 3 lines; the
5-term flat-tops: 5 lines), so that measurement noise, even windowed, is uncorrelated there, while a residual
from a geometry error or an elastic interface — a fixed mix of the interface's smooth motion — is not."""
SYSTEMATIC_Z = 5.0
"""A side's residual is systematic (not noise) when its correlation over :data:`SMOOTH_LAGS` is this many
standard errors above 0 (one-sided p ≈ 3e-7 for noise: quiet on correct set-ups over thousands of lines) …"""
SYSTEMATIC_BIAS = 0.5
"""… and large enough to matter: a systematic error of share ``φ`` of the residual, present on every one of ``N``
lines while the noise averages down, biases an estimate by about ``√(φ N)`` of its standard error; beyond this
(a bias of half a standard error lowers a 95 % interval's coverage to about 92 %) the interface is not rigid
for the purpose."""
AXIS_MATCH_DEG = 5.0
"""A fitted direction within this angle of another axis of the sensor (or a global axis) is named as that axis."""


@dataclass
class Finding:
    """A channel that does not fit, and what explains it.

    Attributes
    ----------
    channel
        The channel (DOF name; for a position, the sensor's channels).
    problem
        ``"reversed"``, ``"direction"``, ``"position"`` or ``"inconsistent"``.
    detail
        One sentence for the user.
    before, after
        The side's mean relative residual power before and after the correction.
    value
        What was fitted: the direction vector (and gain), or the position offset in m.
    """

    vp: int
    kind: str
    channel: str
    problem: str
    detail: str
    before: float
    after: float
    value: list[float] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"vp": self.vp, "kind": self.kind, "channel": self.channel, "problem": self.problem,
                "detail": self.detail, "residual_before": self.before, "residual_after": self.after,
                "value": self.value}


@dataclass
class SideConsistency:
    """Indicators of one virtual point's sensor or impact side (see the module docstring)."""

    vp: int
    kind: str
    channels: list[str]
    overall: np.ndarray
    residual: np.ndarray
    condition: float
    directions: tuple[str, ...]
    chi2: np.ndarray | None = None
    findings: list[Finding] = field(default_factory=list)
    systematic: float = 0.0
    """Share of the rigid-mode residual's power that is systematic (smooth over lines), :func:`systematic_share`."""
    systematic_z: float = 0.0
    """That share in standard errors of its value for pure noise."""

    @property
    def bias_share(self) -> float:
        """The bias the systematic residual would cause, in standard errors of an estimate from all the lines:
        ``√(φ N)`` (:data:`SYSTEMATIC_BIAS`)."""
        return float(np.sqrt(max(self.systematic, 0.0) * np.count_nonzero(np.isfinite(self.overall))))

    @property
    def rigid(self) -> bool:
        """False when the residual the rigid modes leave is systematic beyond doubt (:data:`SYSTEMATIC_Z`) and
        large enough to bias estimates (:data:`SYSTEMATIC_BIAS`): geometry errors or interface flexibility,
        which bias the virtual-point FRFs and averaging does not remove."""
        return not (self.systematic_z > SYSTEMATIC_Z and self.bias_share > SYSTEMATIC_BIAS)

    def to_dict(self) -> dict[str, Any]:
        med = np.nanmedian(self.residual, axis=0) if self.residual.size else np.zeros(0)
        out: dict[str, Any] = {
            "vp": self.vp, "kind": self.kind, "directions": list(self.directions), "condition": _f(self.condition),
            "overall_median": _f(np.nanmedian(self.overall)), "overall_min": _f(np.nanmin(self.overall)),
            "channels": {c: {"residual_median": _f(m), "consistency_median": _f(1.0 - m)}
                         for c, m in zip(self.channels, med, strict=True)},
            "findings": [f.to_dict() for f in self.findings],
            "systematic_residual": {"share": _f(self.systematic), "z": _f(self.systematic_z),
                                    "bias_in_standard_errors": _f(self.bias_share), "limit_z": SYSTEMATIC_Z,
                                    "limit_bias": SYSTEMATIC_BIAS, "rigid": self.rigid}}
        if self.chi2 is not None:
            chi = np.nanmedian(self.chi2, axis=0)
            for c, x in zip(self.channels, chi, strict=True):
                out["channels"][c]["chi2_median"] = _f(x)
        return out


def _f(x: Any) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


@dataclass
class Consistency:
    """All indicators of a transformation: per side, ``cond(H_vp)`` per virtual point and line, and findings."""

    frequency: np.ndarray
    sensors: dict[int, SideConsistency]
    impacts: dict[int, SideConsistency]
    cond_vp: dict[int, np.ndarray]
    length: dict[int, float]

    @property
    def findings(self) -> list[Finding]:
        return [f for side in (*self.sensors.values(), *self.impacts.values()) for f in side.findings]

    def to_dict(self) -> dict[str, Any]:
        return {"sensors": {str(k): v.to_dict() for k, v in self.sensors.items()},
                "impacts": {str(k): v.to_dict() for k, v in self.impacts.items()},
                "cond_vp": {str(k): {"median": _f(np.nanmedian(c)), "max": _f(np.nanmax(c)),
                                     "scaling_length_m": self.length[k]} for k, c in self.cond_vp.items()},
                "findings": [f.to_dict() for f in self.findings]}


# ---------------------------------------------------------------------- indicators
def side_data(H: np.ndarray, side: Any, other_index: int) -> tuple[np.ndarray, np.ndarray]:
    """``Y`` ``(n_lines, n, c)`` of a side (its channels first) and the indices of the other-axis channels used
    (those measured with all of the side's channels)."""
    if side.kind == "sensor":
        sub = H[0][side.index, :]
        cols = np.flatnonzero(~np.isnan(sub).any(axis=0))
        ix = np.ix_(side.index, cols)
        return H[:, ix[0], ix[1]], cols
    sub = H[0][:, side.index]
    rows = np.flatnonzero(~np.isnan(sub).any(axis=1))
    ix = np.ix_(rows, side.index)
    return np.swapaxes(H[:, ix[0], ix[1]], 1, 2), rows


def indicators(Y: np.ndarray, R: np.ndarray, w: np.ndarray, V: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, tuple[float, float]]:
    """Overall consistency ``(n_lines,)``, channel residuals ``(n_lines, n)``, χ² ``(n_lines, n)`` (None
    without ``V``) and the residual's systematic share with its z (:func:`systematic_share`) of ``Y``
    ``(n_lines, n, c)`` against the modes ``R`` ``(n, k)`` with weights ``w``."""
    T = weighted_inverse(R, w)
    P = np.eye(R.shape[0]) - R @ T
    E = np.matmul(P, Y)
    e2, y2 = E.real**2 + E.imag**2, Y.real**2 + Y.imag**2
    with np.errstate(divide="ignore", invalid="ignore"):
        overall = 1.0 - np.einsum("n,lnc->l", w, e2) / np.einsum("n,lnc->l", w, y2)
        resid = e2.sum(axis=2) / y2.sum(axis=2)
        chi2 = None
        if V is not None:
            chi2 = e2.sum(axis=2) / np.matmul(P**2, V).sum(axis=2)
        # each component normalised by its own residual level over its neighbouring lines, not by the noise model:
        # a model off in shape (a floor it lacks) would weight a few components heavily and make z over-dispersed
        scale = np.sqrt(_local_mean(e2, LOCAL_LINES))
    dof = max(2 * (R.shape[0] - np.linalg.matrix_rank(R)) * Y.shape[2], 1)
    return overall, resid, chi2, systematic_share(E, scale, dof)


LOCAL_LINES = 8
"""Each residual component is normalised by its own mean power over this many lines on either side (a smooth
level: it keeps a smooth residual smooth and gives noise unit variance, whatever the noise model says)."""


def _local_mean(x: np.ndarray, half: int) -> np.ndarray:
    """Mean of ``x`` over lines ``n − half … n + half`` (fewer at the ends), along axis 0."""
    c = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(np.nan_to_num(x), axis=0)])
    n = x.shape[0]
    lo = np.clip(np.arange(n) - half, 0, n)
    hi = np.clip(np.arange(n) + half + 1, 0, n)
    return (c[hi] - c[lo]) / (hi - lo).reshape(-1, *([1] * (x.ndim - 1)))


def systematic_share(E: np.ndarray, scale: np.ndarray, dof_per_line: int) -> tuple[float, float]:
    """The share of a residual ``E`` ``(n_lines, n, c)`` that is smooth over lines, and its z.

    Each component is normalised by ``scale`` (its own smoothed residual level, :data:`LOCAL_LINES`); the
    correlation of the real and imaginary parts between lines :data:`SMOOTH_LAGS` apart, pooled over components
    and averaged over the lags, estimates the systematic share ``φ`` of the residual power (noise: 0; a residual
    that changes slowly with frequency: ≈ 1, since for ``E = s + e`` with smooth ``s`` and white ``e`` the
    correlation is ``|s|² / (|s|² + |e|²)``). Its standard error for pure noise is
    ``1 / √(Σ_lags pairs · dof_per_line)`` (``dof_per_line`` independent real components per line: the residual
    of ``n`` channels fitted by ``k`` modes has ``n − k`` per other-axis channel).

    Returns
    -------
    share, z
        ``φ`` (0 when there are too few lines) and ``φ`` over its standard error.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        U = np.ascontiguousarray(E / scale, dtype=np.complex128)
    u = U.view(np.float64).reshape(len(U), -1)  # real and imaginary parts side by side, no copy
    u[~np.isfinite(u)] = 0.0
    power = np.einsum("ij,ij->i", u, u)  # per line
    rhos, pairs = [], 0
    for k in SMOOTH_LAGS:
        if len(u) <= k + 2:
            break
        den = 0.5 * float(power[:-k].sum() + power[k:].sum())
        if den > 0:
            rhos.append(float(np.einsum("ij,ij->", u[:-k], u[k:])) / den)
            pairs += len(u) - k
    if not rhos:
        return 0.0, 0.0
    share = float(np.mean(rhos))
    return share, share * float(np.sqrt(pairs * dof_per_line))  # the lags' estimates are nearly independent


def scaled_cond(block: np.ndarray, directions: tuple[str, ...], length: float) -> np.ndarray:
    """``cond`` per line of a square VP block, rotations and moments scaled by ``length`` (see module doc), from
    the eigenvalues of ``BᴴB`` (σ²): accurate to about ``cond² × 1e-16`` relative, ample for a diagnostic up to
    cond ~ 1e6; beyond that it is reported as very large (inf when ``BᴴB`` is numerically singular)."""
    d = np.array([length if x.startswith("R") else 1.0 for x in directions])
    B = block * d[None, :, None] * d[None, None, :]
    out = np.full(B.shape[0], np.nan)
    ok = np.isfinite(B).all(axis=(1, 2))
    if ok.any():
        Bk = B[ok]
        lam = np.linalg.eigvalsh(np.matmul(np.conj(np.swapaxes(Bk, 1, 2)), Bk))  # σ² (faster than a batched SVD)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[ok] = np.sqrt(lam[:, -1] / np.maximum(lam[:, 0], 0.0))
    return out


__all__ = ["VP_DIRECTIONS", "Consistency", "Finding", "SideConsistency", "indicators", "side_data"]
