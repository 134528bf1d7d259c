"""The virtual-point transformation: measured channel FRFs to the 6 DOFs of each virtual point.

Per line, ``H_vp = T_u H T_fᵀ`` (:mod:`frfid.vpt.modes`), block by block: the sensors of virtual point ``a`` and
the impacts of virtual point ``b`` give the ``(a, b)`` block. The measured matrix may be rectangular (responses
≠ references) and over-determined; the output is an :class:`~frfid.frf.FRFData` over ``DOF(vp, "X")`` …
``DOF(vp, "RZ")`` that every other part of frfid reads like any file.

Example
-------
>>> from frfid.vpt import transform
>>> vp = transform(measured, geometry)          # geometry: frfid.vpt.read_geometry("bench.csv")
>>> vp.data.responses                           # (100X+, 100Y+, …, 100RZ+, 200X+, …)
>>> vp.consistency.to_dict()["sensors"]["100"]["overall_median"]

Notes
-----
**Quantity.** The transformation is real and frequency-independent, so it commutes with the factors ``jω`` and
``−ω²`` between receptance, mobility and accelerance: the output keeps the input's quantity (no 0 Hz line is
lost) and each VP entry is in SI per kind — m or rad per N or N·m, over s or s² for mobility and accelerance
(:mod:`frfid.dofunits`), with rotations in radians and moments in N·m.

**Unmeasured entries (NaN).** A block ``(a, b)`` with every channel pair measured is transformed as it is. A
block with none measured is NaN (not measured: e.g. the sensors of one substructure and the impacts of another
in one file). A block measured in part drops, for that block only, the sensor channels with an unmeasured pair
if the remaining channels still determine the same directions, else the impacts with one; if neither does,
the transformation is refused naming the pairs. A notice says what was dropped.

**Coherence** does not survive a linear combination of channels; the output carries none (a notice says so)
and instead carries the propagated ``variance`` when the input's noise is known (:mod:`frfid.vpt.noise`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from frfid.dof import DOF
from frfid.errors import InputError
from frfid.frf import FRFData
from frfid.units import make_units
from frfid.vpt.geometry import Channel, Geometry, VirtualPoint, assign
from frfid.vpt.modes import (
    POOR_CONDITION,
    VP_DIRECTIONS,
    RankInfo,
    char_length,
    mode_rows,
    rank_info,
    weighted_inverse,
    why_missing,
)

_SI_RESPONSE = {"receptance": "m", "mobility": "m/s", "accelerance": "m/s^2"}


@dataclass
class SideTransform:
    """One virtual point's sensor (or impact) side.

    Attributes
    ----------
    vp
        The virtual point.
    kind
        ``"sensor"`` or ``"impact"``.
    index
        Positions of its channels among the FRF file's responses (sensors) or references (impacts).
    channels
        Their geometry.
    R_full
        ``(n, 6)`` interface-mode rows (positions relative to the point).
    weights
        ``(n,)`` channel weights (1 unless given).
    rank
        What the channels determine (:class:`~frfid.vpt.modes.RankInfo`).
    reason
        Why directions are missing ("" when all six are determined).
    """

    vp: VirtualPoint
    kind: str
    index: np.ndarray
    channels: list[Channel]
    R_full: np.ndarray
    weights: np.ndarray
    rank: RankInfo
    reason: str = ""

    @property
    def directions(self) -> tuple[str, ...]:
        return self.rank.directions

    @property
    def dofs(self) -> tuple[DOF, ...]:
        return tuple(DOF(self.vp.node, d) for d in self.directions)

    @property
    def R(self) -> np.ndarray:
        """``(n, k)``: the rows restricted to the determinable directions."""
        return self.R_full[:, self.rank.keep]

    @property
    def T(self) -> np.ndarray:
        """``(k, n)``: ``(Rᵀ W R)⁻¹ Rᵀ W``."""
        return weighted_inverse(self.R, self.weights)

    def subset_T(self, rows: np.ndarray) -> np.ndarray | None:
        """``T`` from the channels ``rows`` (boolean) alone, or None when they do not determine the same
        directions."""
        R, w = self.R_full[rows], self.weights[rows]
        info = rank_info(R, w, self.rank.length)
        if not np.array_equal(info.keep & self.rank.keep, self.rank.keep):
            return None
        return weighted_inverse(R[:, self.rank.keep], w)


@dataclass
class VPTResult:
    """The outcome of :func:`transform`: the VP FRFs, the transformations and what was noticed.

    ``consistency`` is filled by :func:`transform` (``consistency=True``) from :mod:`frfid.vpt.consistency`.
    """

    data: FRFData
    measured: FRFData
    sensors: list[SideTransform]
    impacts: list[SideTransform]
    notices: list[str] = field(default_factory=list)
    consistency: Any = None

    def summary(self) -> dict[str, Any]:
        """The transformations' directions, channels and condition numbers."""
        def side(s: SideTransform) -> dict[str, Any]:
            return {"vp": s.vp.node, "channels": [c.name for c in s.channels], "directions": list(s.directions),
                    "missing": list(s.rank.missing), "reason": s.reason or None,
                    "condition": s.rank.condition if np.isfinite(s.rank.condition) else None,
                    "length_m": s.rank.length}
        return {"sensors": [side(s) for s in self.sensors], "impacts": [side(s) for s in self.impacts],
                "notices": list(self.notices)}


def _weights(channels: Sequence[Channel], given: Mapping[str, float] | None, kind: str,
             source: str | None) -> np.ndarray:
    w = np.ones(len(channels))
    if not given:
        return w
    names = {c.name: i for i, c in enumerate(channels)}
    for name, value in given.items():
        if name not in names:
            raise InputError(f"{kind} weight given for {name}, which is not a {kind} channel of the file", source)
        if not np.isfinite(value) or value < 0:
            raise InputError(f"{kind} weight of {name} is {value}: weights must be finite and ≥ 0", source)
        w[names[name]] = float(value)
    return w


def _sides(data: FRFData, geometry: Geometry, vps: Sequence[VirtualPoint], kind: str,
           weights: Mapping[str, float] | None, require_all: bool, notices: list[str]) -> list[SideTransform]:
    dofs = data.responses if kind == "sensor" else data.references
    channels = geometry.channels_of(dofs, kind, data.source)
    w_all = _weights(channels, weights, kind, data.source)
    groups, unassigned = assign(channels, vps, data.source)
    if unassigned:
        notices.append(f"{len(unassigned)} {kind} channel(s) belong to no virtual point and are left out: "
                       + ", ".join(channels[i].name for i in unassigned[:12]))
    out = []
    for vp in vps:
        idx = np.asarray(groups[vp.node], dtype=np.intp)
        if idx.size == 0:
            continue
        chans = [channels[i] for i in idx]
        pos = np.array([c.position - vp.position for c in chans])
        dirs = np.array([c.direction for c in chans])
        R = mode_rows(pos, dirs)
        info = rank_info(R, w_all[idx], char_length(pos))
        reason = ""
        if info.missing:
            reason = why_missing(info, pos, dirs, kind, [c.name for c in chans])
            if require_all or not info.keep.any():
                raise InputError(f"virtual point {vp.node}: {reason}", geometry.source)
            notices.append(f"virtual point {vp.node}: {reason}; keeping {', '.join(info.directions)}")
        elif info.condition > POOR_CONDITION:
            notices.append(f"virtual point {vp.node}: the {kind} channels determine its 6 DOFs poorly (condition "
                           f"{info.condition:.3g} at L = {info.length * 1e3:.3g} mm): noise is amplified that much")
        out.append(SideTransform(vp, kind, idx, chans, R, w_all[idx], info, reason))
    return out


def _block_T(H0: np.ndarray, sa: SideTransform, sb: SideTransform, source: str,
             notices: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Rows, columns (within the sides) and ``T_u``, ``T_f`` of block ``(a, b)``; None when not measured."""
    meas = ~np.isnan(H0[np.ix_(sa.index, sb.index)])
    rows, cols = np.ones(sa.index.size, bool), np.ones(sb.index.size, bool)
    if meas.all():
        return rows, cols, sa.T, sb.T
    if not meas.any():
        return None
    good_r, good_c = meas.all(axis=1), meas.all(axis=0)
    Ta = sa.subset_T(good_r)
    if Ta is not None:
        notices.append(f"block {sa.vp.node}/{sb.vp.node}: sensor channel(s) "
                       f"{', '.join(c.name for c, g in zip(sa.channels, good_r, strict=True) if not g)} not measured "
                       "with every impact: left out of this block")
        return good_r, cols, Ta, sb.T
    Tb = sb.subset_T(good_c)
    if Tb is not None:
        notices.append(f"block {sa.vp.node}/{sb.vp.node}: impact(s) "
                       f"{', '.join(c.name for c, g in zip(sb.channels, good_c, strict=True) if not g)} not measured "
                       "with every sensor channel: left out of this block")
        return rows, good_c, sa.T, Tb
    i, j = np.argwhere(~meas)[0]
    raise InputError(f"virtual points {sa.vp.node}/{sb.vp.node}: pair {sa.channels[i].name}/{sb.channels[j].name} "
                     "(and others) not measured, and neither the sensors nor the impacts measured completely "
                     "determine the virtual point's DOFs", source)


def _sandwich(Ta: np.ndarray, X: np.ndarray, Tb: np.ndarray) -> np.ndarray:
    """``Ta @ X[l] @ Tbᵀ`` for every line ``l`` at once (batched ``matmul``: 17 ms for a 6 × 9 by 9 × 9 by 9 × 6
    product over 6,400 lines, 5–7× faster than reshaped GEMM or ``tensordot`` here)."""
    return np.matmul(np.matmul(Ta, X), Tb.T)


def apply(H: np.ndarray, sensors: Sequence[SideTransform], impacts: Sequence[SideTransform],
          variance: np.ndarray | None, source: str, notices: list[str]
          ) -> tuple[np.ndarray, np.ndarray | None]:
    """``T_u H T_fᵀ`` block by block, batched over lines; the propagated variance when ``variance`` is given
    (independent entries: ``Var = (T_u∘T_u) V (T_f∘T_f)ᵀ``, NaN where an input variance is NaN)."""
    nr = sum(len(s.directions) for s in sensors)
    nc = sum(len(s.directions) for s in impacts)
    out = np.full((H.shape[0], nr, nc), np.nan, dtype=complex)
    var = None if variance is None else np.full(out.shape, np.nan)
    r0 = 0
    for sa in sensors:
        ka = len(sa.directions)
        c0 = 0
        for sb in impacts:
            kb = len(sb.directions)
            got = _block_T(H[0], sa, sb, source, notices)
            if got is not None:
                rows, cols, Ta, Tb = got
                ix = np.ix_(sa.index[rows], sb.index[cols])
                out[:, r0:r0 + ka, c0:c0 + kb] = _sandwich(Ta, H[:, ix[0], ix[1]], Tb)
                if var is not None:
                    var[:, r0:r0 + ka, c0:c0 + kb] = _sandwich(Ta**2, variance[:, ix[0], ix[1]], Tb**2)
            c0 += kb
        r0 += ka
    return out, var


def transform(data: FRFData, geometry: Geometry, virtual_points: Sequence[VirtualPoint] | None = None, *,
              require_all: bool = False, sensor_weights: Mapping[str, float] | None = None,
              impact_weights: Mapping[str, float] | None = None, variance: np.ndarray | None = None,
              consistency: bool = True) -> VPTResult:
    """Transform measured channel FRFs to the DOFs of virtual points.

    Parameters
    ----------
    data
        Measured FRFs: responses are sensor channels, references impacts (rectangular allowed), any quantity.
    geometry
        Positions and directions of the channels and the virtual points (:mod:`frfid.vpt.geometry`).
    virtual_points
        The virtual points; default those of ``geometry``.
    require_all
        Refuse (naming the reason) when a virtual point's channels cannot determine all 6 DOFs; otherwise the
        determinable directions are kept and a notice names the missing ones and why.
    sensor_weights, impact_weights
        Channel weights by DOF name (``{"101X+": 0.5}``); 1 for the others, 0 leaves a channel out of the fit
        (it is still checked by the consistency indicators).
    variance
        Noise variance of each measured entry, same shape as ``data.values`` (SI squared; default
        ``data.variance``); propagated into the output's ``variance``.
    consistency
        Also compute the consistency indicators (:func:`frfid.vpt.evaluate.evaluate`).

    Returns
    -------
    VPTResult

    Raises
    ------
    InputError
        Channels without geometry, no virtual point, a virtual point whose channels determine nothing (or not
        all six with ``require_all``), unmeasured pairs that cannot be worked around.
    """
    vps = list(virtual_points if virtual_points is not None else geometry.virtual_points)
    if not vps:
        raise InputError("no virtual point defined (give them in the geometry or as VP options)", geometry.source)
    if len({vp.node for vp in vps}) != len(vps):
        raise InputError("two virtual points share a node number", geometry.source)
    notices: list[str] = []
    sensors = _sides(data, geometry, vps, "sensor", sensor_weights, require_all, notices)
    impacts = _sides(data, geometry, vps, "impact", impact_weights, require_all, notices)
    if not sensors or not impacts:
        raise InputError(f"no virtual point has {'sensor channels' if not sensors else 'impacts'} assigned",
                         geometry.source)
    taken = {d.node for d in data.dofs}
    clash = sorted({vp.node for vp in vps} & taken)
    if clash:
        notices.append(f"virtual point node(s) {', '.join(map(str, clash))} also number measured channels: the "
                       "output's DOFs are the virtual point's")
    var_in = variance if variance is not None else data.variance
    if var_in is not None and np.shape(var_in) != data.values.shape:
        raise InputError(f"variance has shape {np.shape(var_in)}, FRFs {data.values.shape}", data.source)
    values, var = apply(data.values, sensors, impacts, None if var_in is None else np.asarray(var_in, float),
                        data.source, notices)
    if data.coherence is not None:
        notices.append("coherence is not carried to the virtual-point FRFs (it does not survive a combination of "
                       "channels); their noise is in the propagated variance" if var is not None else
                       "coherence is not carried to the virtual-point FRFs (it does not survive a combination of "
                       "channels)")
    units = make_units(_SI_RESPONSE[data.quantity], "N", data.quantity)
    out = FRFData(data.frequency, values, tuple(d for s in sensors for d in s.dofs),
                  tuple(d for s in impacts for d in s.dofs), data.quantity, units, None,
                  f"{data.source} (virtual points)", "vpt", [*data.notices, *notices], data.averages,
                  variance=var, window=data.window, window_tau=data.window_tau)  # T·G·Tᵀ: the same window's smoothing
    result = VPTResult(out, data, sensors, impacts, notices)
    if consistency:
        from frfid.vpt.evaluate import evaluate

        result.consistency = evaluate(result, None if var_in is None else np.asarray(var_in, float))
    return result


def transform_states(states: Sequence[FRFData], geometry: Geometry, **kw: Any) -> list[VPTResult]:
    """:func:`transform` of several states (assembled, free A, free B) with one geometry; each state keeps only
    the virtual points its channels reach."""
    vps = list(kw.pop("virtual_points", None) or geometry.virtual_points)
    out = []
    for st in states:
        used: set[int] = set()
        for kind, dofs in (("sensor", st.responses), ("impact", st.references)):
            groups, _ = assign(geometry.channels_of(dofs, kind, st.source), vps, st.source)
            used |= {node for node, members in groups.items() if members}
        out.append(transform(st, geometry, [vp for vp in vps if vp.node in used] or vps, **kw))
    return out


def with_variance(data: FRFData, variance: np.ndarray | None) -> FRFData:
    """A copy of ``data`` carrying ``variance`` (checked by :class:`FRFData`)."""
    return replace(data, variance=variance, notices=list(data.notices))


__all__ = ["VP_DIRECTIONS", "SideTransform", "VPTResult", "apply", "transform", "transform_states", "with_variance"]
