"""Virtual points: measured sensor channels and impacts around an interface turned into its 6 rigid DOFs.

::

    from frfid.vpt import read_geometry, transform
    geometry = read_geometry("bench_channels.csv")
    vp = transform(measured, geometry)       # measured: FRFData (sensor channels × impacts)
    vp.data                                  # FRFData over DOF(vp, "X") … DOF(vp, "RZ"), SI per kind
    vp.consistency.to_dict()                 # sensor / impact consistency, conditioning, named bad channels

The method is in ``docs/virtual-points.md``; modules: :mod:`~frfid.vpt.geometry` (data model),
:mod:`~frfid.vpt.modes` (interface modes, rank), :mod:`~frfid.vpt.transformation`, :mod:`~frfid.vpt.consistency`,
:mod:`~frfid.vpt.diagnose`, :mod:`~frfid.vpt.noise`, :mod:`~frfid.vpt.command` (the ``frfid vpt`` command).

Names are loaded on first use, so that ``from frfid.vpt.command import vpt_command`` (the CLI) imports click
only.
"""

from __future__ import annotations

import importlib
from typing import Any

_NAMES = {
    "Channel": "frfid.vpt.geometry", "CoordinateSystem": "frfid.vpt.geometry", "Geometry": "frfid.vpt.geometry",
    "Node": "frfid.vpt.geometry", "VirtualPoint": "frfid.vpt.geometry", "VPTResult": "frfid.vpt.transformation",
    "transform": "frfid.vpt.transformation", "transform_states": "frfid.vpt.transformation",
    "read_geometry": "frfid.io.geometry",
}

__all__ = sorted(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        return getattr(importlib.import_module(_NAMES[name]), name)
    raise AttributeError(f"module 'frfid.vpt' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
