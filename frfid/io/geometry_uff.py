"""Test geometry from a universal file: nodes (datasets 2411 and 15), coordinate systems (2420 and 18), units (164).

The file may be a geometry file alone or the FRF file itself (datasets 58 beside the geometry, as analysers
export them); only the geometry datasets are parsed, each through pyuff's own parser, one at a time, so that a
failure names its dataset.

Conventions (I-DEAS universal file definitions):

- **2411 / 15** (nodes): number, *definition* coordinate system (the system the coordinates are given in),
  *displacement* coordinate system (the system the node's DOFs are measured in: ``11X+`` is along the X axis of
  node 11's displacement system), colour, coordinates.
- **2420** (coordinate systems): label, type (0 Cartesian; 1 cylindrical and 2 spherical are refused), name and a
  4 × 3 matrix: rows 1–3 are the unit vectors of the local X, Y, Z axes in global axes, row 4 the origin.
- **18** (coordinate systems, older): origin, a point on the +X axis and a point in the +XZ plane, in the
  reference system (which must be the global one).
- **164** (units): coordinates are divided by its length factor (file units per metre) to give metres, the same
  rule frfid's FRF reader uses; without a dataset 164 the coordinates are taken in metres, or in the unit given
  by the caller.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from frfid.errors import InputError
from frfid.vpt.geometry import CoordinateSystem, Geometry, Node, check_axes

GEOMETRY_TYPES = (15, 18, 164, 2411, 2420)


def _sets(path: str | os.PathLike[str]) -> tuple[list[int], Any]:
    import pyuff

    try:
        uff = pyuff.UFF(os.fspath(path))
        types = [int(t) for t in uff.get_set_types()]
    except Exception as exc:  # pyuff raises bare Exceptions
        raise InputError(f"not a readable universal file ({exc})", path) from None
    return types, uff


def _read(uff: Any, k: int, t: int, path: str | os.PathLike[str]) -> dict[str, Any]:
    try:
        return uff.read_sets(k)
    except Exception as exc:
        raise InputError(f"dataset {k + 1} ({t}) could not be read: {exc}", path) from None


def _cs_2420(d: dict[str, Any], where: str, scale: float, path: str) -> list[CoordinateSystem]:
    out = []
    labels = list(np.atleast_1d(d.get("CS_sys_labels", [])))
    types = list(np.atleast_1d(d.get("CS_types", [0] * len(labels))))
    names = list(d.get("CS_names", [""] * len(labels)))
    mats = list(d.get("CS_matrices", []))
    if len(mats) != len(labels):
        raise InputError(f"{where}: {len(labels)} coordinate systems but {len(mats)} matrices", path)
    for lab, typ, name, mat in zip(labels, types, names, mats, strict=True):
        m = np.asarray(mat, float)
        if int(typ) != 0:
            kind = {1: "cylindrical", 2: "spherical"}.get(int(typ), f"type {int(typ)}")
            raise InputError(f"{where}: coordinate system {int(lab)} is {kind}: only Cartesian systems are "
                             "supported", path)
        if m.shape != (4, 3):
            raise InputError(f"{where}: coordinate system {int(lab)} has a {m.shape} matrix, expected 4 × 3", path)
        axes = check_axes(m[:3], f"{where}, coordinate system {int(lab)}", path)
        out.append(CoordinateSystem(int(lab), axes, m[3] / scale, str(name).strip()))
    return out


def _cs_18(d: dict[str, Any], where: str, scale: float, path: str) -> list[CoordinateSystem]:
    out = []
    nums = np.atleast_1d(d.get("cs_num", []))
    for k, num in enumerate(nums):
        if int(np.atleast_1d(d["cs_type"])[k]) != 0:
            raise InputError(f"{where}: coordinate system {int(num)} is not Cartesian", path)
        if int(np.atleast_1d(d["ref_cs_num"])[k]) != 0:
            raise InputError(f"{where}: coordinate system {int(num)} is defined in another local system "
                             f"({int(np.atleast_1d(d['ref_cs_num'])[k])}): only the global reference is supported",
                             path)
        o = np.asarray(d["ref_o"][k], float)
        x = np.asarray(d["x_point"][k], float) - o
        v = np.asarray(d["xz_point"][k], float) - o
        nx = np.linalg.norm(x)
        z = v - (v @ x) / max(nx**2, 1e-300) * x
        nz = np.linalg.norm(z)
        if nx <= 1e-12 * max(1.0, np.abs(o).max()) or nz <= 1e-9 * max(nx, 1e-300):
            raise InputError(f"{where}: coordinate system {int(num)}: its +X point and +XZ-plane point do not "
                             "define two axes (coincident or collinear points)", path)
        ex, ez = x / nx, z / nz
        axes = np.array([ex, np.cross(ez, ex), ez])
        name = d.get("cs_name", [""] * len(nums))[k]
        out.append(CoordinateSystem(int(num), axes, o / scale, str(name)))
    return out


def _nodes(d: dict[str, Any], where: str) -> list[tuple[int, int, int, np.ndarray]]:
    nums = np.atleast_1d(np.asarray(d.get("node_nums", []), float))
    cols = [np.atleast_1d(np.asarray(d.get(k, []), float)) for k in ("def_cs", "disp_cs", "x", "y", "z")]
    if any(c.size != nums.size for c in cols):
        raise InputError(f"{where}: node records are incomplete", None)
    out = []
    for k, n in enumerate(nums):
        xyz = np.array([cols[2][k], cols[3][k], cols[4][k]])
        if not np.isfinite(xyz).all() or n != int(n) or n < 0:
            raise InputError(f"{where}: node {n:g} has invalid number or coordinates", None)
        out.append((int(n), int(cols[0][k]), int(cols[1][k]), xyz))
    return out


def read_geometry_uff(path: str | os.PathLike[str], length_unit: str | None = None) -> Geometry:
    """Read nodes and coordinate systems of a universal file into a :class:`~frfid.vpt.geometry.Geometry`.

    Parameters
    ----------
    path
        The file (geometry alone, or FRFs with geometry).
    length_unit
        Unit of the coordinates when the file has no dataset 164 (default ``m``).

    Raises
    ------
    InputError
        No node dataset; a dataset pyuff cannot parse; a non-Cartesian or non-orthonormal coordinate system; a
        node defined in (or measuring in) a coordinate system the file does not define. Each names the dataset.
    """
    from frfid.units import length_factor

    src = os.fspath(path)
    types, uff = _sets(path)
    default = 1.0
    if length_unit:
        lf = length_factor(length_unit)
        if lf is None:
            raise InputError(f"length unit {length_unit!r} not recognised", path)
        default = 1.0 / lf
    sets = [(k, t, _read(uff, k, t, path)) for k, t in enumerate(types) if t in GEOMETRY_TYPES]
    factors: list[tuple[int, float]] = []
    for k, t, d in sets:
        if t == 164:
            f = float(d.get("length", 1.0) or 1.0)
            if not np.isfinite(f) or f <= 0:
                raise InputError(f"dataset {k + 1} (164): length factor {f} is not a positive number", path)
            factors.append((k, f))

    def scale_at(k: int) -> float:  # the dataset 164 in force: the last before, else the first in the file
        before = [f for j, f in factors if j < k]
        return before[-1] if before else factors[0][1] if factors else default

    geo = Geometry(source=src)
    raw_nodes: list[tuple[int, int, int, np.ndarray, str]] = []
    for k, t, d in sets:
        where = f"dataset {k + 1} ({t})"
        scale = scale_at(k)
        if t == 2420:
            geo.systems.update({cs.label: cs for cs in _cs_2420(d, where, scale, src)})
        elif t == 18:
            geo.systems.update({cs.label: cs for cs in _cs_18(d, where, scale, src)})
        elif t in (15, 2411):
            try:
                raw_nodes += [(n, dc, pc, xyz / scale, where) for n, dc, pc, xyz in _nodes(d, where)]
            except InputError as exc:
                raise InputError(exc.message, path) from None
    if not raw_nodes:
        raise InputError("no node dataset (2411 or 15): the file holds no geometry", path)
    for n, def_cs, disp_cs, xyz, where in raw_nodes:
        for label, role in ((def_cs, "is defined in"), (disp_cs, "measures in")):
            if label not in geo.systems:
                raise InputError(f"{where}: node {n} {role} coordinate system {label}, which the file does not "
                                 "define (no dataset 2420 or 18 with it)", path)
        geo.nodes[n] = Node(n, geo.systems[def_cs].to_global(xyz), disp_cs, where)
    return geo


def uff_geometry_sets(geometry: Geometry, nodes: list[int] | None = None) -> list[dict[str, Any]]:
    """pyuff dataset dictionaries (2420 with every non-global coordinate system, then 2411) for ``nodes``
    (default all), coordinates in metres (pair them with a dataset 164 in SI, as frfid's UFF writer puts)."""
    import pyuff

    wanted = sorted(geometry.nodes) if nodes is None else list(nodes)
    labels = sorted({geometry.nodes[n].disp_cs for n in wanted} - {0})
    sets = []
    if labels:
        cs = [geometry.systems[k] for k in labels]
        sets.append(pyuff.prepare_2420(Part_UID=1, Part_Name="frfid", CS_sys_labels=labels,
                                       CS_types=[0] * len(cs), CS_colors=[8] * len(cs),
                                       CS_names=[c.name or f"CS{c.label}" for c in cs],
                                       CS_matrices=[np.vstack([c.axes, c.origin]) for c in cs]))
    pts = np.array([geometry.nodes[n].position for n in wanted])
    sets.append(pyuff.prepare_2411(node_nums=np.array(wanted), def_cs=np.zeros(len(wanted), int),
                                   disp_cs=np.array([geometry.nodes[n].disp_cs for n in wanted]),
                                   color=np.full(len(wanted), 8), x=pts[:, 0], y=pts[:, 1], z=pts[:, 2]))
    return sets
