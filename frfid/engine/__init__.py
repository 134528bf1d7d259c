"""The identification engine: connection stiffness and damping from FRFs with and without the connections.

::

    from frfid.engine import identify, Connection
    result = identify(connected, free, [Connection.ground("11Z+"), Connection.pair("21Z+", "101Z+")])
    result.connections[0].parameters["stiffness"].value      # N/m
    result = identify(connected, free, options=Options(model="hysteretic", bands="third-octave"))

The stages of :func:`identify` and where each lives: :mod:`frfid.engine.core`.
"""

from __future__ import annotations

from frfid.engine.connections import Connection
from frfid.engine.core import identify
from frfid.engine.options import Options
from frfid.engine.result import ConnectionResult, Estimate, PerLine, Result

__all__ = ["Connection", "ConnectionResult", "Estimate", "Options", "PerLine", "Result", "identify"]
