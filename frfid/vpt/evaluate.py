"""The consistency indicators and the diagnosis of a virtual-point transformation, together
(:mod:`frfid.vpt.consistency` computes the indicators, :mod:`frfid.vpt.diagnose` names the channels that do not
fit)."""

from __future__ import annotations

from typing import Any

import numpy as np

from frfid.vpt.consistency import Consistency, SideConsistency, indicators, scaled_cond, side_data
from frfid.vpt.diagnose import diagnose


def evaluate(result: Any, variance: np.ndarray | None = None) -> Consistency:
    """The indicators and diagnosis of a :class:`~frfid.vpt.transformation.VPTResult`.

    Parameters
    ----------
    result
        The transformation.
    variance
        Noise variance of the measured entries (default the measured data's own ``variance``), for χ².
    """
    data = result.measured
    H = data.values
    V = variance if variance is not None else data.variance
    sides: dict[str, dict[int, SideConsistency]] = {"sensor": {}, "impact": {}}
    for side in (*result.sensors, *result.impacts):
        Y, other = side_data(H, side, 0)
        Vs = None
        if V is not None:
            Vs = V[:, side.index][:, :, other] if side.kind == "sensor" else np.swapaxes(
                V[:, other][:, :, side.index], 1, 2)
        names = [c.name for c in side.channels]
        if Y.shape[2] == 0:
            n = len(names)
            sc = SideConsistency(side.vp.node, side.kind, names, np.full(H.shape[0], np.nan),
                                 np.full((H.shape[0], n), np.nan), side.rank.condition, side.directions)
        else:
            overall, resid, chi2, (share, z) = indicators(Y, side.R, side.weights, Vs)
            sc = SideConsistency(side.vp.node, side.kind, names, overall, resid, side.rank.condition,
                                 side.directions, chi2, systematic=share, systematic_z=z)
            sc.findings = diagnose(side, Y, resid)
        sides[side.kind][side.vp.node] = sc
    cond: dict[int, np.ndarray] = {}
    length: dict[int, float] = {}
    out = result.data
    for sa in result.sensors:
        for sb in result.impacts:
            if sa.vp.node != sb.vp.node or sa.directions != sb.directions:
                continue
            rows = [out.responses.index(d) for d in sa.dofs]
            cols = [out.references.index(d) for d in sb.dofs]
            L = sa.rank.length
            cond[sa.vp.node] = scaled_cond(out.values[:, rows][:, :, cols], sa.directions, L)
            length[sa.vp.node] = L
    return Consistency(data.frequency, sides["sensor"], sides["impact"], cond, length)
