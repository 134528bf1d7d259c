"""Interface deformation modes of a virtual point and the least-squares transformations built on them.

A virtual point's six rigid DOFs are ``q = (u, θ)``: translation ``u`` (m) and small rotation ``θ`` (rad) of the
interface, about the virtual point. A sensor channel at ``r`` (relative to the point) measuring along the unit
vector ``e`` reads ``eᵀ(u + θ × r) = eᵀu + (r × e)ᵀθ``; an impact of size ``F`` at ``r`` along ``e`` loads the
point with the force ``F e`` and the moment ``F (r × e)``. So both sides share one row per channel,
``R_k = [e_kᵀ, (r_k × e_k)ᵀ]``, and stacking them gives the interface-mode matrices ``R_u`` (sensors) and ``R_f``
(impacts) with ``u_channels ≈ R_u q`` and ``m_vp = R_fᵀ f_impacts``.

With channel weights ``W`` (diagonal), ``T = (Rᵀ W R)⁻¹ Rᵀ W`` is the weighted least-squares inverse (``T R = I``).

Notes
-----
Conditioning and rank are judged on ``R`` with its rotation columns divided by a characteristic length ``L``
(the RMS distance of the channels from the point), i.e. with the unknowns ``u`` and ``L θ``, which are in the same
unit: the condition number is then independent of the unit of length and of the interface's size (a
pure scaling of the geometry leaves it unchanged).

A direction is *determinable* when its basis vector lies in the row space of the weighted ``R``: the null space
(singular values below :data:`RANK_RTOL` × the largest) has no component along it. Keeping only the
determinable directions leaves a full-rank ``R`` (a null vector of the reduced matrix would be a null vector of
``R`` supported on determinable directions only, which by definition has none). :data:`RANK_RTOL` is 1e-6:
positions in geometry files carry 6–8 significant digits, so exactly collinear sensors (or impacts through one
line) appear collinear to about that precision; a set-up that is merely poorly spread (condition > 100) is
not refused but reported.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

VP_DIRECTIONS: tuple[str, ...] = ("X", "Y", "Z", "RX", "RY", "RZ")
RANK_RTOL = 1e-6
"""Singular values below this fraction of the largest (scaled ``R``) count as zero."""
NULL_TOL = 1e-6
"""A direction with a null-space component above this is not determinable."""
POOR_CONDITION = 100.0
"""Scaled condition number of ``R`` above which a notice warns that the channels amplify noise strongly."""


def skew(r: np.ndarray) -> np.ndarray:
    """``[r]×``: ``skew(r) @ v == r × v``."""
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rotation(axis: Sequence[float], degrees: float) -> np.ndarray:
    """Rotation matrix about ``axis`` by ``degrees`` (Rodrigues)."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    t = np.radians(degrees)
    return np.cos(t) * np.eye(3) + np.sin(t) * skew(a) + (1 - np.cos(t)) * np.outer(a, a)


def mode_rows(positions: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """``R``: one row ``[eᵀ, (r × e)ᵀ]`` per channel, shape ``(n, 6)``.

    Parameters
    ----------
    positions
        Channel positions relative to the virtual point, m, ``(n, 3)``.
    directions
        Unit directions in global axes, ``(n, 3)``.
    """
    r = np.asarray(positions, float).reshape(-1, 3)
    e = np.asarray(directions, float).reshape(-1, 3)
    return np.concatenate([e, np.cross(r, e)], axis=1)


def char_length(positions: np.ndarray) -> float:
    """RMS distance of the channels from the point (m); 1 when all sit on it."""
    r = np.asarray(positions, float).reshape(-1, 3)
    L = float(np.sqrt(np.mean(np.sum(r**2, axis=1)))) if r.size else 0.0
    return L if L > 0 else 1.0


@dataclass(frozen=True)
class RankInfo:
    """What a set of channels determines.

    Attributes
    ----------
    keep
        Boolean ``(6,)``: determinable directions (:data:`VP_DIRECTIONS` order).
    singular
        Singular values of the weighted, scaled ``R`` (largest first).
    condition
        Their ratio, largest over smallest kept (of the reduced matrix); inf when nothing is determined.
    length
        The characteristic length ``L`` used for scaling, m.
    """

    keep: np.ndarray
    singular: np.ndarray
    condition: float
    length: float

    @property
    def directions(self) -> tuple[str, ...]:
        return tuple(d for d, k in zip(VP_DIRECTIONS, self.keep, strict=True) if k)

    @property
    def missing(self) -> tuple[str, ...]:
        return tuple(d for d, k in zip(VP_DIRECTIONS, self.keep, strict=True) if not k)


def scaled(R: np.ndarray, length: float) -> np.ndarray:
    """``R`` with its rotation columns divided by ``length`` (unknowns ``u`` and ``L θ``, in one unit)."""
    return R / np.array([1.0, 1.0, 1.0, length, length, length])


def rank_info(R: np.ndarray, weights: np.ndarray, length: float) -> RankInfo:
    """Which directions the channels ``R`` (with ``weights``) determine, and how well."""
    A = np.sqrt(np.asarray(weights, float))[:, None] * scaled(R, length)
    if A.shape[0] == 0:
        return RankInfo(np.zeros(6, bool), np.zeros(0), np.inf, length)
    _, s, vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(s > RANK_RTOL * s[0])) if s.size and s[0] > 0 else 0
    null = vt[rank:]  # (6 − rank, 6)
    keep = np.linalg.norm(null, axis=0) < NULL_TOL if null.size else np.ones(6, bool)
    if keep.any():
        sk = np.linalg.svd(A[:, keep], compute_uv=False)
        cond = float(sk[0] / sk[-1]) if sk[-1] > 0 else np.inf
    else:
        cond = np.inf
    return RankInfo(keep, s, cond, length)


def weighted_inverse(R: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``T = (Rᵀ W R)⁻¹ Rᵀ W`` for diagonal ``W = diag(weights)``, shape ``(k, n)``; ``R`` of full column rank."""
    w = np.asarray(weights, float)
    RtW = R.T * w[None, :]
    return np.linalg.solve(RtW @ R, RtW)


def collinear(positions: np.ndarray, tol: float = 1e-6) -> np.ndarray | None:
    """The common line's unit direction when every point lies on one line (or all coincide: zeros), else None."""
    r = np.asarray(positions, float).reshape(-1, 3)
    if r.shape[0] < 2:
        return np.zeros(3)
    c = r - r.mean(axis=0)
    _, s, vt = np.linalg.svd(c, full_matrices=False)
    scale = max(float(np.abs(r).max()), 1e-12)
    if s[0] <= tol * scale:
        return np.zeros(3)
    if s.size < 2 or s[1] <= tol * scale:
        return vt[0]
    return None


def axis_name(v: np.ndarray) -> str:
    """``"X"`` for a line along a global axis, else the unit vector rounded."""
    v = np.asarray(v, float)
    k = int(np.argmax(np.abs(v)))
    if abs(abs(v[k]) - 1.0) < 1e-6:
        return "XYZ"[k]
    return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"


def why_missing(info: RankInfo, positions: np.ndarray, directions: np.ndarray, kind: str,
                names: Sequence[str]) -> str:
    """A sentence on why ``info.missing`` are not determined by these channels."""
    n = len(names)
    miss = ", ".join(info.missing)
    plural = "sensor channels" if kind == "sensor" else "impacts"
    if n < 6:
        return f"only {n} {plural} ({', '.join(names)}): at least 6 are needed for 6 DOFs; {miss} not determined"
    line = collinear(positions)
    if line is not None and not line.any():
        return f"every {kind} is at one point: the rotations are not determined ({miss} missing)"
    if line is not None:
        return (f"the {plural} are collinear (on a line along {axis_name(line)}): the rotation about that line "
                f"is not determined ({miss} missing)")
    if np.linalg.matrix_rank(np.asarray(directions), tol=1e-6) < 3:
        return f"every {kind} direction lies in one plane: {miss} not determined"
    return f"the {plural}' positions and directions do not determine {miss}"
