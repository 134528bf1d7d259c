"""Virtual points: measured sensor channels and impacts around an interface turned into its 6 rigid DOFs.

::

    from frfid.vpt import read_geometry, transform
    geometry = read_geometry("bench_channels.csv")
    vp = transform(measured, geometry)       # measured: FRFData (sensor channels × impacts)
    vp.data                                  # FRFData over DOF(vp, "X") … DOF(vp, "RZ"), SI per kind
    vp.consistency.to_dict()                 # sensor / impact consistency, conditioning, named bad channels

The method is in ``docs/virtual-points.md``; modules: :mod:`~frfid.vpt.geometry` (data model),
:mod:`~frfid.vpt.modes` (interface modes, rank), :mod:`~frfid.vpt.transform`, :mod:`~frfid.vpt.consistency`,
:mod:`~frfid.vpt.diagnose`, :mod:`~frfid.vpt.noise`, :mod:`~frfid.vpt.command` (the ``frfid vpt`` command).
"""

from __future__ import annotations

from typing import Any

from frfid.vpt.geometry import Channel, CoordinateSystem, Geometry, Node, VirtualPoint
from frfid.vpt.transform import VPTResult, transform, transform_states

__all__ = ["Channel", "CoordinateSystem", "Geometry", "Node", "VPTResult", "VirtualPoint", "read_geometry",
           "transform", "transform_states"]


def read_geometry(*paths: Any, **kw: Any) -> Geometry:
    """Read and merge geometry files (:func:`frfid.io.geometry.read_geometry`)."""
    from frfid.io.geometry import read_geometry as _read

    return _read(*paths, **kw)
