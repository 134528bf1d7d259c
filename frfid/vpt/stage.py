"""Virtual points inside an identification run: each state's measured channel FRFs and the geometry become
virtual-point FRFs, with the channels' noise propagated; after the fit, a joint at a virtual point whose
channels do not move as one rigid interface is marked unreliable.

:func:`frfid.pipeline.identify_files` calls :func:`to_virtual_points` when the options name a geometry or
virtual points (``--geometry``, ``--vp``), and :meth:`VirtualPoints.judge` on the result.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from frfid.errors import InputError
from frfid.frf import FRFData
from frfid.vpt.noise import measured_variance

DEFAULT_AVERAGES = 10
"""Averages assumed for the coherence noise model of channels whose file does not say (only the variance's
overall level depends on it, and the fit estimates that level from its residuals)."""


@dataclass
class VirtualPoints:
    """The transformation of every state of a run (connected first, then the free states)."""

    results: list[Any]
    """:class:`frfid.vpt.transformation.VPTResult` per state."""
    noise: str
    """The channels' noise model that was propagated."""
    notices: list[str]

    def non_rigid(self) -> dict[int, list[str]]:
        """Per virtual point, why its channels are not consistent with a rigid interface (one text per state and
        side that is not)."""
        out: dict[int, list[str]] = {}
        for r in self.results:
            c = r.consistency
            for side in (*c.sensors.values(), *c.impacts.values()):
                if not side.rigid:
                    out.setdefault(side.vp, []).append(
                        f"{r.measured.source} {side.kind}s: {100 * side.systematic:.2g} % of the rigid-mode residual "
                        f"smooth over lines, z = {side.systematic_z:.2g}, a bias of ~{side.bias_share:.2g} standard "
                        "errors")
        return out

    def judge(self, result: Any) -> list[str]:
        """Mark the connections at a non-rigid virtual point unreliable; the run's warnings about the channels."""
        warnings = []
        bad = self.non_rigid()
        for vp, why in sorted(bad.items()):
            msg = (f"virtual point {vp} is not rigid beyond its noise ({'; '.join(why)}): sensor geometry off or "
                   "a flexible interface biases its FRFs, and the interval does not include that")
            warnings.append(msg)
            for cr in result.connections:
                if vp in {d.node for d in cr.connection.dofs}:
                    cr.add_reason(msg)
        for r in self.results:
            for f in r.consistency.findings:
                warnings.append(f"{r.measured.source}: {f.detail}")
        return warnings

    def report(self) -> dict[str, Any]:
        """The ``virtual_points`` section of the report: per state the transformation and its consistency."""
        return {"channel_noise": self.noise,
                "states": [{"source": r.measured.source, "transformation": r.summary(),
                            "consistency": r.consistency.to_dict()} for r in self.results]}


def to_virtual_points(states: Sequence[FRFData], paths: Sequence[str | os.PathLike[str]],
                      geometry: Sequence[str | os.PathLike[str]], vps: Sequence[str], *,
                      length_unit: str | None = None, noise: str = "auto",
                      averages: int | None = None) -> tuple[list[FRFData], VirtualPoints]:
    """Each state's virtual-point FRFs (with their propagated noise variance) and the transformations.

    Parameters
    ----------
    states, paths
        The measured channel FRFs of each state and the files they came from.
    geometry
        Geometry files (merged); none: the measured files themselves (UFF 2411/2420 inside them).
    vps
        ``--vp`` texts (:func:`frfid.vpt.command.parse_vp`); none: the geometry's virtual points.
    length_unit
        Unit of UFF coordinates without a dataset 164 and of ``vps`` positions.
    noise
        The channels' noise model (:func:`channel_variance`).
    averages
        Averages behind the FRFs (coherence model).

    Raises
    ------
    InputError
        Bad geometry, a channel without geometry, a virtual point its channels cannot determine, a noise model
        the files cannot give.
    """
    from frfid.io.geometry import read_geometry
    from frfid.vpt.command import parse_vp
    from frfid.vpt.transformation import transform

    geo = read_geometry(*(geometry or paths), length_unit=length_unit)
    points = [parse_vp(t, length_unit) for t in vps] or None
    results, notices, used = [], [], set()
    for data in states:
        model, var, why = channel_variance(data, noise, averages)
        used.add(model)
        notices += why
        results.append(transform(data, geo, points, variance=var))
    out = [r.data for r in results]
    return out, VirtualPoints(results, "/".join(sorted(used)), notices)


def channel_variance(data: FRFData, noise: str, averages: int | None) -> tuple[str, np.ndarray, list[str]]:
    """The measured channels' noise variance for the transformation to propagate.

    ``auto``: the variance the data carry, else the coherence model when the file has coherence, else the floor
    model (relative plus additive per entry, from the FRFs' own roughness); ``relative``: ∝ |H|² (its level is
    estimated by the fit, like the engine's relative model); ``variance``, ``coherence``, ``floor``: as named.

    Returns
    -------
    model, variance, notices
    """
    notices: list[str] = []
    if noise == "auto":
        noise = "variance" if data.variance is not None else "coherence" if _has_coherence(data) else "floor"
    if noise == "variance":
        if data.variance is None:
            raise InputError("noise model 'variance': the file carries no noise variances", data.source)
        return noise, data.variance, notices
    if noise == "coherence":
        n_avg = averages or data.averages
        if not n_avg:
            n_avg = DEFAULT_AVERAGES
            notices.append(f"{data.source}: number of averages unknown: {DEFAULT_AVERAGES} assumed for the channels' "
                           "coherence noise model (only its overall level depends on it; the fit estimates that)")
        return noise, measured_variance(data, "coherence", averages=n_avg), notices
    if noise == "relative":
        return noise, measured_variance(data, "relative", 1.0), notices
    if noise == "floor":
        return noise, measured_variance(data, "floor"), notices
    raise InputError(f"unknown noise model {noise!r} for the measured channels")


def _has_coherence(data: FRFData) -> bool:
    return data.coherence is not None and bool(np.isfinite(data.coherence[:, data.measured]).all())
