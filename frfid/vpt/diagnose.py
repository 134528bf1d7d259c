"""Naming a channel that does not fit the rigid interface modes, by fitting the alternatives that would explain it.

See :mod:`frfid.vpt.consistency` for the rule and its grounding. The alternatives, per channel or per sensor
(the channels sharing a node):

=============  ======================================================  ===================
alternative    model                                                   free parameters
=============  ======================================================  ===================
reversed       the channel's direction is ``−e``                        0
swapped        two channels of one sensor exchange their directions     0
direction      the channel reads along a free vector ``d`` (gain too)   3 per channel
position       the sensor sits at ``r + Δ``                             3 per sensor
orientation    the sensor is turned: its axes are ``Q e`` (``Q`` a      3 per sensor
               rotation)
=============  ======================================================  ===================

Each is fitted jointly with the rigid modes (the free parameters and ``q`` alternately, by linear least squares,
:data:`~frfid.vpt.consistency.ITERATIONS` passes), on at most
:data:`~frfid.vpt.consistency.DIAGNOSIS_LINES` lines, each line normalised by its measured power so that every line
counts alike (the residual is then scale-free: its mean over lines is the mean relative residual power).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np

from frfid.vpt.consistency import (
    AXIS_MATCH_DEG,
    DIAGNOSIS_LINES,
    EXPLAIN_FRACTION,
    ITERATIONS,
    MATERIAL,
    MAX_FINDINGS,
    OUTLIER_FACTOR,
    TIE_FACTOR,
    Finding,
)
from frfid.vpt.modes import mode_rows, rotation, weighted_inverse

_PARAMS = {"reversed": 0, "swapped": 0, "direction": 3, "position": 3, "orientation": 3}
EXACT_SHARE = 1e-6
"""Alternatives leaving less than this share of the residual count as exact (and so as equally good: the simplest
wins), whatever the best one's round-off."""


@dataclass
class _Model:
    """The side's channels as currently believed: positions (relative to the point) and direction vectors."""

    pos: np.ndarray
    dirs: np.ndarray
    keep: np.ndarray
    w: np.ndarray
    Y: np.ndarray
    g: np.ndarray

    def fit(self, pos: np.ndarray | None = None, dirs: np.ndarray | None = None
            ) -> tuple[float, np.ndarray, np.ndarray]:
        """Residual (mean relative power over lines), full ``q`` ``(l, 6, c)`` and the residual ``E``."""
        p = self.pos if pos is None else pos
        d = self.dirs if dirs is None else dirs
        R = mode_rows(p, d)[:, self.keep]
        T = weighted_inverse(R, self.w)
        qk = np.matmul(T, self.Y)
        E = self.Y - np.matmul(R, qk)
        q = np.zeros((self.Y.shape[0], 6, self.Y.shape[2]), dtype=complex)
        q[:, self.keep] = qk
        S = float(np.sum(self.g * np.sum(np.abs(E) ** 2, axis=(1, 2))) / self.g.size)
        return S, q, E


def _point_motion(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``u + θ × r`` per line and column, ``(l, c, 3)``."""
    u = np.swapaxes(q[:, :3], 1, 2)
    th = np.swapaxes(q[:, 3:], 1, 2)
    return u + np.cross(th, r)


def _real_lstsq(B: np.ndarray, y: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Real ``x`` minimising ``Σ_l g_l Σ |y − B x|²`` for complex ``B`` ``(l, m, p)``, ``y`` ``(l, m)``."""
    A = np.einsum("l,lmp,lmq->pq", g, np.conj(B), B).real
    b = np.einsum("l,lmp,lm->p", g, np.conj(B), y).real
    return np.linalg.lstsq(A, b, rcond=1e-10)[0]


def _fit_directions(m: _Model, chans: list[int]) -> tuple[float, np.ndarray]:
    """Alternate: ``q`` from the rigid fit, then each channel's free direction vector."""
    dirs = m.dirs.copy()
    S = np.inf
    for _ in range(ITERATIONS):
        S_new, q, _ = m.fit(dirs=dirs)
        for i in chans:
            v = _point_motion(q, m.pos[i])
            dirs[i] = _real_lstsq(v, m.Y[:, i, :], m.g)
        if abs(S - S_new) <= 1e-6 * S_new:
            break
        S = S_new
    return m.fit(dirs=dirs)[0], dirs


def _fit_position(m: _Model, chans: list[int]) -> tuple[float, np.ndarray]:
    """Alternate: ``q`` from the rigid fit, then the sensor's offset ``Δ`` shared by ``chans``."""
    pos = m.pos.copy()
    delta = np.zeros(3)
    S = np.inf
    for _ in range(ITERATIONS):
        S_new, q, _ = m.fit(pos=pos)
        th = np.swapaxes(q[:, 3:], 1, 2)
        Bs, ys = [], []
        for i in chans:
            e = m.dirs[i]
            base = _point_motion(q, m.pos[i]) @ e
            Bs.append(np.cross(e, th))  # Δ·(e × θ)
            ys.append(m.Y[:, i, :] - base)
        delta = _real_lstsq(np.concatenate(Bs, axis=1), np.concatenate(ys, axis=1), m.g)
        pos[chans] = m.pos[chans] + delta
        if abs(S - S_new) <= 1e-6 * S_new:
            break
        S = S_new
    return m.fit(pos=pos)[0], delta


def _rotation(v: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``v`` (rad)."""
    t = float(np.linalg.norm(v))
    return np.eye(3) if t == 0 else rotation(v / t, np.degrees(t))


def _fit_rotation(m: _Model, chans: list[int]) -> tuple[float, np.ndarray]:
    """Alternate: ``q`` from the rigid fit, then a rotation ``Q`` of the sensor's stated axes (linearised about
    the current ``Q``: ``d_s ← d_s + δ × d_s``); returns the residual and the rotation vector of ``Q`` (rad)."""
    dirs = m.dirs.copy()
    Q = np.eye(3)
    S = np.inf
    for _ in range(ITERATIONS):
        S_new, q, _ = m.fit(dirs=dirs)
        Bs, ys = [], []
        for i in chans:
            v = _point_motion(q, m.pos[i])
            Bs.append(np.cross(dirs[i], v))  # δ · (d × v) = (δ × d) · v
            ys.append(m.Y[:, i, :] - v @ dirs[i])
        delta = _real_lstsq(np.concatenate(Bs, axis=1), np.concatenate(ys, axis=1), m.g)
        Q = _rotation(delta) @ Q
        dirs[chans] = m.dirs[chans] @ Q.T
        if abs(S - S_new) <= 1e-6 * S_new:
            break
        S = S_new
    angle = np.arccos(np.clip((np.trace(Q) - 1) / 2, -1.0, 1.0))
    axis = np.array([Q[2, 1] - Q[1, 2], Q[0, 2] - Q[2, 0], Q[1, 0] - Q[0, 1]])
    n = np.linalg.norm(axis)
    return m.fit(dirs=dirs)[0], (axis / n * angle if n > 0 else np.zeros(3))


def _candidates(m: _Model, names: list[str], nodes: list[int]) -> list[tuple[float, str, list[int], Any]]:
    """Every alternative's residual: ``(S, problem, channels, fitted value)``."""
    out: list[tuple[float, str, list[int], Any]] = []
    n = len(names)
    for i in range(n):
        d = m.dirs.copy()
        d[i] = -d[i]
        out.append((m.fit(dirs=d)[0], "reversed", [i], d[i]))
        S, dirs = _fit_directions(m, [i])
        out.append((S, "direction", [i], dirs[i]))
    by_node: dict[int, list[int]] = {}
    for i, node in enumerate(nodes):
        by_node.setdefault(node, []).append(i)
    for members in by_node.values():
        S, delta = _fit_position(m, members)
        out.append((S, "position", members, delta))
        if len(members) >= 2:
            for a, b in combinations(members, 2):
                d = m.dirs.copy()
                d[[a, b]] = d[[b, a]]
                out.append((m.fit(dirs=d)[0], "swapped", [a, b], None))
            S, rotvec = _fit_rotation(m, members)
            out.append((S, "orientation", members, rotvec))
    return out


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def _describe_direction(d: np.ndarray, i: int, m: _Model, names: list[str], nodes: list[int]) -> str:
    gain = float(np.linalg.norm(d))
    ang = _angle(d, m.dirs[i])
    if ang < AXIS_MATCH_DEG:
        return (f"reads {gain:.3g} × what a channel along its stated direction would: a sensitivity "
                "(calibration or unit) error")
    axes = [(f"the direction of {names[j]}", m.dirs[j]) for j in range(len(names))
            if nodes[j] == nodes[i] and j != i]
    axes += [(f"global {ax}", np.eye(3)[k]) for k, ax in enumerate("XYZ")]
    for label, v in axes:
        for sign, s in ((1.0, ""), (-1.0, "minus ")):
            if _angle(d, sign * v) < AXIS_MATCH_DEG:
                return (f"reads along {s}{label}, not its stated direction (off by {ang:.1f}°): a mislabelled or "
                        "swapped direction")
    return f"is rotated {ang:.1f}° from its stated direction (fitted direction {_vec(d / gain)}, gain {gain:.3g})"


def _vec(v: np.ndarray, scale: float = 1.0, unit: str = "") -> str:
    return "(" + ", ".join(f"{x * scale:.3g}" for x in v) + ")" + (f" {unit}" if unit else "")


def _finding(vp: int, kind: str, problem: str, chans: list[int], value: Any, m: _Model, names: list[str],
             nodes: list[int], before: float, after: float) -> Finding:
    label = ", ".join(names[i] for i in chans)
    tail = f" (rigid-fit residual {before:.3g} → {after:.3g} of the response power)"
    val: list[float] = []
    if problem == "reversed":
        text = f"{kind} {label} is reversed: its sign is flipped"
    elif problem == "swapped":
        text = f"{kind} channels {label} are swapped: each reads the other's direction"
    elif problem == "direction":
        text = f"{kind} {label} {_describe_direction(value, chans[0], m, names, nodes)}"
        val = [float(x) for x in value]
    elif problem == "position":
        what = f"sensor at node {nodes[chans[0]]} ({label})" if kind == "sensor" else f"impact point {nodes[chans[0]]}"
        dist = float(np.linalg.norm(value)) * 1e3
        least = " at least" if len(chans) < 3 else ""
        text = f"{what} is{least} {dist:.3g} mm from its stated position (offset {_vec(value, 1e3, 'mm')})"
        val = [float(x) for x in value]
    else:
        ang = float(np.degrees(np.linalg.norm(value)))
        axis = value / np.linalg.norm(value) if ang > 0 else np.zeros(3)
        text = (f"sensor at node {nodes[chans[0]]} ({label}) is turned {ang:.3g}° about {_vec(axis)} from its "
                "stated axes")
        val = [float(x) for x in value]
    return Finding(vp, kind, label, problem, text + tail, before, after, val)


def _apply(m: _Model, problem: str, chans: list[int], value: Any) -> None:
    if problem == "reversed":
        m.dirs[chans[0]] = value
    elif problem == "swapped":
        a, b = chans
        m.dirs[[a, b]] = m.dirs[[b, a]]
    elif problem == "direction":
        m.dirs[chans[0]] = value
    elif problem == "position":
        m.pos[chans] = m.pos[chans] + value
    else:
        m.dirs[chans] = m.dirs[chans] @ _rotation(value).T


def _lines(Y: np.ndarray) -> np.ndarray:
    p = np.sum(np.abs(Y) ** 2, axis=(1, 2))
    ok = np.flatnonzero(np.isfinite(p) & (p > 0))
    if ok.size > DIAGNOSIS_LINES:
        ok = ok[np.unique(np.linspace(0, ok.size - 1, DIAGNOSIS_LINES).round().astype(int))]
    return ok


def diagnose(side: Any, Y: np.ndarray, resid: np.ndarray,
             progress: Callable[[str], None] | None = None) -> list[Finding]:
    """Findings for one side of a virtual point (:class:`~frfid.vpt.transformation.SideTransform`), from its ``Y``
    ``(n_lines, n, c)`` and channel residuals ``(n_lines, n)``."""
    sel = _lines(Y)
    n = Y.shape[1]
    if sel.size == 0 or n <= int(side.rank.keep.sum()):
        return []  # no redundancy: every channel is needed, none can be checked
    Ys = Y[sel]
    g = 1.0 / np.sum(np.abs(Ys) ** 2, axis=(1, 2))
    pos = np.array([c.position - side.vp.position for c in side.channels])
    dirs = np.array([c.direction for c in side.channels])
    m = _Model(pos, dirs, side.rank.keep, side.weights, Ys, g)
    names = [c.name for c in side.channels]
    nodes = [c.dof.node for c in side.channels]
    found: list[Finding] = []
    S0 = m.fit()[0]
    for _ in range(MAX_FINDINGS):
        if S0 < MATERIAL:
            break
        cands = _candidates(m, names, nodes)
        best = min(c[0] for c in cands)
        if best > (1.0 - EXPLAIN_FRACTION) * S0:
            break
        good = [c for c in cands if c[0] <= max(TIE_FACTOR * best, EXACT_SHARE * S0)]
        S, problem, chans, value = min(good, key=lambda c: (_PARAMS[c[1]] * len(c[2]), c[0]))
        found.append(_finding(side.vp.node, side.kind, problem, chans, value, m, names, nodes, S0, S))
        _apply(m, problem, chans, value)
        S0 = S
    if not found and S0 >= MATERIAL:
        med = np.nanmedian(resid, axis=0)
        for i in range(n):
            others = np.delete(med, i)
            if others.size and med[i] > OUTLIER_FACTOR * max(float(np.median(others)), 1e-300):
                found.append(Finding(side.vp.node, side.kind, names[i], "inconsistent",
                                     f"{side.kind} {names[i]} fits the rigid interface modes far worse than the "
                                     f"others (median residual {med[i]:.3g} against {np.median(others):.3g}); no "
                                     "single cause (sign, direction, position) explains it", S0, S0))
    return found
