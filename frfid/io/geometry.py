"""Reading test geometry for virtual points: one entry point over the formats.

:func:`read_geometry` recognises a file's format from its first bytes and extension — a universal file (``-1``
first: datasets 2411/15, 2420/18, 164), HDF5 (``/geometry``, :mod:`frfid.io.geometry_h5`), a TOML table
(``.toml``) or a CSV table (anything else that is text) — and merges several files into one
:class:`~frfid.vpt.geometry.Geometry` (a later file's items win, with a notice).
"""

from __future__ import annotations

import os
from pathlib import Path

from frfid.errors import InputError
from frfid.vpt.geometry import Geometry


def read_one(path: str | os.PathLike[str], length_unit: str | None = None) -> Geometry:
    """One geometry file, whatever its format."""
    from frfid.io import HDF5_SIGNATURE, read_bytes

    head = read_bytes(path, 1024)
    if not head.strip():
        raise InputError("file is empty", path)
    if head.startswith(HDF5_SIGNATURE):
        from frfid.io.geometry_h5 import read_geometry_h5

        return read_geometry_h5(path)
    if head.lstrip(b" \t\r\n").startswith(b"-1"):
        from frfid.io.geometry_uff import read_geometry_uff

        return read_geometry_uff(path, length_unit)
    if Path(path).suffix.lower() == ".toml":
        from frfid.io.geometry_table import read_geometry_toml

        return read_geometry_toml(path)
    from frfid.io.geometry_table import read_geometry_csv

    return read_geometry_csv(path)


def read_geometry(*paths: str | os.PathLike[str], length_unit: str | None = None) -> Geometry:
    """Read and merge geometry files (UFF, HDF5, CSV or TOML).

    Parameters
    ----------
    paths
        One or more files.
    length_unit
        Unit of UFF coordinates when a file has no dataset 164 (default ``m``).
    """
    if not paths:
        raise InputError("no geometry file given")
    geo = read_one(paths[0], length_unit)
    for p in paths[1:]:
        geo = geo.merge(read_one(p, length_unit))
    return geo


def find_geometry(path: str | os.PathLike[str]) -> Geometry | None:
    """The geometry a file carries (a UFF with node datasets, an HDF5 file with ``/geometry``), or None when it
    holds none — for ``frfid info``, which describes FRF files that may or may not carry geometry. Damaged
    geometry is still an :class:`InputError`."""
    from frfid.io import HDF5_SIGNATURE, read_bytes

    head = read_bytes(path, 1024)
    if head.startswith(HDF5_SIGNATURE):
        from frfid.io.h5common import open_hdf5

        with open_hdf5(path) as f:
            if "geometry" not in f:
                return None
    elif head.lstrip(b" \t\r\n").startswith(b"-1"):
        from frfid.io.geometry_uff import _sets

        types, _ = _sets(path)
        if not {15, 2411} & set(types):
            return None
    else:
        return None
    return read_one(path)
