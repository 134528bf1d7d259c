"""Test geometry in an HDF5 file in frfid's layout: the group ``/geometry`` (beside the FRF datasets, or alone).

Layout (every dataset optional except where said; lengths in the unit of the group attribute ``length_unit``,
default ``m``):

===========================  ============  ====================================================================
dataset                      shape         meaning
===========================  ============  ====================================================================
``channel_dofs``             (n,) text     the FRF DOF of each channel, e.g. ``101X+`` (required with channels)
``channel_kinds``            (n,) text     ``sensor`` or ``impact``
``channel_positions``        (n, 3)        positions
``channel_directions``       (n, 3)        unit directions in global axes
``channel_vps``              (n,) int      virtual point node of each channel, 0 for none
``vp_nodes``                 (k,) int      virtual point node numbers
``vp_positions``             (k, 3)        their positions
``vp_radii``                 (k,)          assignment radius, NaN for none
===========================  ============  ====================================================================

:func:`write_geometry_h5` writes this layout into an open group (the ``frfid vpt`` output and tests use it).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from frfid.dof import parse_dof
from frfid.errors import InputError
from frfid.vpt.geometry import Channel, Geometry, VirtualPoint, unit_vector

GROUP = "geometry"


def _array(g: Any, name: str, shape_tail: tuple[int, ...], path: str) -> np.ndarray | None:
    if name not in g:
        return None
    try:
        a = np.asarray(g[name][()])
    except Exception as exc:  # h5py raises several types on damaged data
        raise InputError(f"/{GROUP}/{name} cannot be read: {exc}", path) from None
    if a.shape[1:] != shape_tail:
        raise InputError(f"/{GROUP}/{name} has shape {a.shape}, expected (n{', ' if shape_tail else ''}"
                         f"{', '.join(map(str, shape_tail))})", path)
    return a


def _texts(a: np.ndarray) -> list[str]:
    return [x.decode("utf-8") if isinstance(x, bytes) else str(x) for x in a.tolist()]


def read_geometry_h5(path: str | os.PathLike[str]) -> Geometry:
    """Read ``/geometry`` of an HDF5 file (see the module docstring)."""
    from frfid.io.h5common import open_hdf5
    from frfid.units import length_factor

    src = os.fspath(path)
    with open_hdf5(path) as f:
        if GROUP not in f:
            raise InputError(f"no /{GROUP} group: the file holds no geometry", path)
        g = f[GROUP]
        unit = g.attrs.get("length_unit", "m")
        unit = unit.decode() if isinstance(unit, bytes) else str(unit)
        scale = length_factor(unit)
        if scale is None:
            raise InputError(f"/{GROUP} length_unit {unit!r} not recognised", path)
        dofs = _array(g, "channel_dofs", (), src)
        kinds = _array(g, "channel_kinds", (), src)
        pos = _array(g, "channel_positions", (3,), src)
        dirs = _array(g, "channel_directions", (3,), src)
        vps = _array(g, "channel_vps", (), src)
        vp_nodes = _array(g, "vp_nodes", (), src)
        vp_pos = _array(g, "vp_positions", (3,), src)
        vp_rad = _array(g, "vp_radii", (), src)
    geo = Geometry(source=src)
    if dofs is not None:
        n = dofs.shape[0]
        for name, a in (("channel_kinds", kinds), ("channel_positions", pos), ("channel_directions", dirs)):
            if a is None or a.shape[0] != n:
                raise InputError(f"/{GROUP}/{name} missing or not one per channel ({n})", path)
        for k, (d, kind) in enumerate(zip(_texts(dofs), _texts(kinds), strict=True)):
            where = f"/{GROUP} channel {k}"
            try:
                dof = parse_dof(d)
            except ValueError as exc:
                raise InputError(f"{where}: {exc}", path) from None
            if kind not in ("sensor", "impact"):
                raise InputError(f"{where}: kind {kind!r} is not sensor or impact", path)
            if not np.isfinite(pos[k]).all():
                raise InputError(f"{where}: position is not finite", path)
            e = unit_vector(dirs[k], where, src) * dof.sign
            vp = None if vps is None or int(vps[k]) == 0 else int(vps[k])
            geo.channels[(kind, dof.positive())] = Channel(dof.positive(), pos[k] * scale, e, kind, vp, where)
    if vp_nodes is not None:
        if vp_pos is None or vp_pos.shape[0] != vp_nodes.shape[0]:
            raise InputError(f"/{GROUP}/vp_positions missing or not one per virtual point", path)
        for k, node in enumerate(vp_nodes.tolist()):
            r = None if vp_rad is None or not np.isfinite(vp_rad[k]) else float(vp_rad[k]) * scale
            geo.virtual_points.append(VirtualPoint(int(node), vp_pos[k] * scale, r))
    return geo


def write_geometry_h5(geometry: Geometry, group: Any) -> None:
    """Write ``geometry``'s explicit channels and virtual points into an open h5py group (SI, ``length_unit``
    ``m``)."""
    chans = list(geometry.channels.values())
    group.attrs["length_unit"] = "m"
    if chans:
        group.create_dataset("channel_dofs", data=np.array([c.dof.name for c in chans], dtype="S"))
        group.create_dataset("channel_kinds", data=np.array([c.kind for c in chans], dtype="S"))
        group.create_dataset("channel_positions", data=np.array([c.position for c in chans], float))
        group.create_dataset("channel_directions", data=np.array([c.direction for c in chans], float))
        group.create_dataset("channel_vps", data=np.array([c.vp or 0 for c in chans], np.int64))
    vps = geometry.virtual_points
    if vps:
        group.create_dataset("vp_nodes", data=np.array([v.node for v in vps], np.int64))
        group.create_dataset("vp_positions", data=np.array([v.position for v in vps], float))
        group.create_dataset("vp_radii", data=np.array([np.nan if v.radius is None else v.radius for v in vps]))
