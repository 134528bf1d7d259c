"""Test geometry for the virtual-point transformation: where each sensor channel and impact is, and which way.

The model is small on purpose: every reader (UFF 15/2411/2420/18, channel tables in CSV or TOML, HDF5 in
frfid's layout) fills the same three things, in SI (metres) and global axes:

- :class:`CoordinateSystem` — a label, its axes as the rows of a rotation matrix (each row a unit vector of the
  local system expressed in global axes) and its origin;
- :class:`Node` — a point with its global position and the coordinate system its DOFs are measured in (UFF's
  *displacement coordinate system*: a tri-axial sensor mounted rotated has its own);
- :class:`Channel` — one measured channel (a sensor axis or an impact): the FRF DOF it is stored under, its
  position, its unit direction in global axes, its kind and (optionally) the virtual point it belongs to;
- :class:`VirtualPoint` — a node number, a position and, optionally, a radius within which channels are
  assigned to it.

A UFF direction code (``11X+``) is measured along the X axis of node 11's displacement coordinate system, so
:meth:`Geometry.channel` resolves any FRF DOF into a :class:`Channel` from its node; a channel table can also
give each channel's direction explicitly.

Notes
-----
Orthonormality of a coordinate system's axes is checked to :data:`ORTHONORMAL_TOL` (files store 6–16 digits;
an error of 1e-4 in a direction cosine is an angle of 0.006°, far below any mounting tolerance): a matrix that
fails it is not a rotation (a typo, a scaled or sheared matrix) and is refused, naming the record.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from frfid.dof import DOF
from frfid.errors import InputError

ORTHONORMAL_TOL = 1e-4
"""Largest |RRᵀ − I| entry accepted for a coordinate system's axes (and |det R − 1|)."""
DIRECTION_MIN = 1e-9
"""A direction vector shorter than this (in the file's numbers) is no direction."""
KINDS = ("sensor", "impact")

_AXIS = {"X": 0, "Y": 1, "Z": 2}


@dataclass(frozen=True)
class CoordinateSystem:
    """A Cartesian coordinate system.

    Attributes
    ----------
    label
        Its number (UFF's coordinate system label; 0 is the global system).
    axes
        ``(3, 3)``: row ``k`` is the unit vector of local axis ``k`` (X, Y, Z) in global axes, so a local vector
        ``v`` is ``axesᵀ v`` in global axes.
    origin
        Its origin in global axes, m.
    name
        Its name, when the file gives one.
    """

    label: int
    axes: np.ndarray
    origin: np.ndarray
    name: str = ""

    def to_global(self, local: np.ndarray) -> np.ndarray:
        """A point given in this system, in global axes (m)."""
        return self.origin + np.asarray(local, float) @ self.axes


GLOBAL = CoordinateSystem(0, np.eye(3), np.zeros(3), "global")


def check_axes(axes: np.ndarray, what: str, source: str | None) -> np.ndarray:
    """``axes`` as a ``(3, 3)`` float array, refused (naming ``what``) unless it is a proper rotation."""
    a = np.asarray(axes, dtype=float)
    if a.shape != (3, 3) or not np.isfinite(a).all():
        raise InputError(f"{what}: axes must be 3 × 3 finite numbers", source)
    err = float(np.abs(a @ a.T - np.eye(3)).max())
    if err > ORTHONORMAL_TOL:
        raise InputError(f"{what}: axes are not orthonormal (|R Rᵀ − I| = {err:.3g}): not a rotation", source)
    det = float(np.linalg.det(a))
    if det < 0:
        raise InputError(f"{what}: axes form a left-handed system (det = {det:.3g}): not a rotation", source)
    return a


def unit_vector(v: Sequence[float] | np.ndarray, what: str, source: str | None) -> np.ndarray:
    """``v`` normalised, refused when it is not three finite numbers or has (nearly) zero length."""
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise InputError(f"{what}: a direction needs three finite numbers", source)
    n = float(np.linalg.norm(a))
    if n < DIRECTION_MIN:
        raise InputError(f"{what}: direction vector has zero length", source)
    return a / n


@dataclass(frozen=True)
class Node:
    """A measurement point: its number, global position (m) and displacement coordinate system label."""

    number: int
    position: np.ndarray
    disp_cs: int = 0
    where: str = ""
    """Where it was defined (``"dataset 3 (2411)"``, ``"row 7"``), for messages."""


@dataclass(frozen=True)
class Channel:
    """One measured channel: a sensor axis (a response of the FRF file) or an impact (a reference).

    Attributes
    ----------
    dof
        The FRF file's DOF (positive direction; the sign of the measurement axis is in ``direction``).
    position
        Global position, m.
    direction
        Unit vector in global axes along which the sensor measures or the impact acts.
    kind
        ``"sensor"`` or ``"impact"``.
    vp
        Virtual point (its node number) the channel belongs to; None: assigned by radius.
    where
        Where it was defined, for messages.
    """

    dof: DOF
    position: np.ndarray
    direction: np.ndarray
    kind: str
    vp: int | None = None
    where: str = ""

    @property
    def name(self) -> str:
        return self.dof.name


@dataclass(frozen=True)
class VirtualPoint:
    """A virtual point: node number (its DOFs are ``DOF(node, "X")`` … ``DOF(node, "RZ")``), position (m) and
    optional radius (m) within which channels without an explicit assignment belong to it."""

    node: int
    position: np.ndarray
    radius: float | None = None
    name: str = ""
    members: frozenset[int] | None = None
    """Node numbers of the channels that belong to it (an explicit assignment; two coincident virtual points —
    the two sides of a zero-length joint — cannot be told apart by radius)."""


@dataclass
class Geometry:
    """Nodes, coordinate systems, explicit channels and virtual points of one test (SI, global axes).

    ``channels`` holds channels a table defines explicitly (keyed by ``(kind, DOF)``); any other FRF DOF is
    resolved from its node and the node's displacement coordinate system (:meth:`channel`).
    """

    nodes: dict[int, Node] = field(default_factory=dict)
    systems: dict[int, CoordinateSystem] = field(default_factory=lambda: {0: GLOBAL})
    channels: dict[tuple[str, DOF], Channel] = field(default_factory=dict)
    virtual_points: list[VirtualPoint] = field(default_factory=list)
    source: str = "<memory>"
    notices: list[str] = field(default_factory=list)

    def merge(self, other: Geometry) -> Geometry:
        """This geometry with ``other``'s items added (``other`` wins on a clash, with a notice)."""
        clash = sorted(set(self.nodes) & set(other.nodes))
        notices = [*self.notices, *other.notices]
        if clash:
            notices.append(f"{other.source}: redefines node(s) {', '.join(map(str, clash[:8]))} of {self.source}")
        vps = {vp.node: vp for vp in self.virtual_points}
        vps.update({vp.node: vp for vp in other.virtual_points})
        return Geometry({**self.nodes, **other.nodes}, {**self.systems, **other.systems},
                        {**self.channels, **other.channels}, list(vps.values()),
                        f"{self.source} + {other.source}", notices)

    def direction(self, node: Node, axis: str) -> np.ndarray:
        """Global unit vector of ``axis`` (X, Y, Z) of the node's displacement coordinate system."""
        cs = self.systems.get(node.disp_cs)
        if cs is None:
            raise InputError(f"node {node.number} ({node.where}) measures in coordinate system {node.disp_cs}, "
                             "which the geometry does not define", self.source)
        return cs.axes[_AXIS[axis]].copy()

    def channel(self, dof: DOF, kind: str, data_source: str | None = None) -> Channel:
        """The channel of an FRF DOF: the table's explicit entry, else from its node's position and
        displacement coordinate system.

        Raises
        ------
        InputError
            The DOF has no geometry (naming the FRF file and the geometry file), or is rotational (a virtual
            point is built from translational channels and forces).
        """
        explicit = self.channels.get((kind, dof.positive()))
        if explicit is not None:
            return explicit
        if dof.direction not in _AXIS:
            raise InputError(f"{kind} {dof.name}: only translational channels (X, Y, Z) can be transformed to a "
                             "virtual point", data_source)
        node = self.nodes.get(dof.node)
        if node is None:
            listed = sorted(d.name for k, d in self.channels if k == kind and d.node == dof.node)
            hint = f" (it lists {', '.join(listed)} at that node)" if listed else ""
            raise InputError(f"{kind} {dof.name} has no geometry: neither a {kind} row nor node {dof.node} in "
                             f"{self.source}{hint}", data_source)
        return Channel(dof.positive(), node.position, self.direction(node, dof.direction), kind, None,
                       node.where)

    def channels_of(self, dofs: Iterable[DOF], kind: str, data_source: str | None = None) -> list[Channel]:
        """:meth:`channel` of each DOF, in order."""
        return [self.channel(d, kind, data_source) for d in dofs]

    def summary(self) -> dict[str, object]:
        """Counts and virtual points, for ``frfid info`` and reports."""
        return {"source": self.source, "nodes": len(self.nodes), "coordinate_systems": len(self.systems),
                "explicit_channels": len(self.channels),
                "virtual_points": [{"node": vp.node, "position_m": vp.position.tolist(), "radius_m": vp.radius,
                                    "name": vp.name,
                                    "members": None if vp.members is None else sorted(vp.members)}
                                   for vp in self.virtual_points]}


def assign(channels: Sequence[Channel], vps: Sequence[VirtualPoint], source: str | None = None
           ) -> tuple[dict[int, list[int]], list[int]]:
    """Which channels belong to which virtual point.

    A channel's explicit ``vp`` wins; then a virtual point listing the channel's node among its ``members``;
    otherwise it belongs to the virtual point whose radius contains it (the nearest when several do). A channel
    inside no radius and without an assignment is left out.

    Returns
    -------
    groups, unassigned
        ``{vp node: [channel index, ...]}`` in channel order, and the indices left out.

    Raises
    ------
    InputError
        A channel names a virtual point that is not defined.
    """
    known = {vp.node: vp for vp in vps}
    groups: dict[int, list[int]] = {vp.node: [] for vp in vps}
    unassigned: list[int] = []
    for i, ch in enumerate(channels):
        if ch.vp is not None:
            if ch.vp not in known:
                raise InputError(f"{ch.kind} {ch.name} ({ch.where}) belongs to virtual point {ch.vp}, which is not "
                                 "defined", source)
            groups[ch.vp].append(i)
            continue
        listed = [vp.node for vp in vps if vp.members is not None and ch.dof.node in vp.members]
        if len(listed) > 1:
            raise InputError(f"{ch.kind} {ch.name}: node {ch.dof.node} is listed by virtual points "
                             f"{', '.join(map(str, listed))}", source)
        if listed:
            groups[listed[0]].append(i)
            continue
        best, dist = None, np.inf
        for vp in vps:
            d = float(np.linalg.norm(ch.position - vp.position))
            if vp.radius is not None and d <= vp.radius and d < dist:
                best, dist = vp.node, d
        if best is None:
            unassigned.append(i)
        else:
            groups[best].append(i)
    return groups, unassigned
