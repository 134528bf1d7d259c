"""Simulated 3-D truth for virtual points: frames of 6-DOF beam elements, interface blocks, a 6-DOF bushing, and
the FRFs a lab measures on them with tri-axial sensors and impacts.

The bench (:func:`bushing_bench`): substructure A, an L-frame of steel bars, and substructure B, a straight
aluminium bar, each end in a small interface block (a lumped mass with rotary inertia at the virtual-point node)
and are joined there by a bushing with known 6 × 6 stiffness ``K`` and damping ``C`` acting on the relative motion
of the two (coincident) virtual-point nodes. Three tri-axial sensors (one mounted rotated) and nine impacts sit on
each block, 20–40 mm from its virtual point. Their points are FE nodes tied to the virtual-point node either
rigidly (``block="rigid"``: the slave node moves as ``u + θ × r`` of its master, an RBE2 element) or by short
stiff steel spokes (``block="elastic"``: the block deforms a little, as a real one does). A sensor reads the
translation of its own node along its own (true) axis; an impact loads its own node: the measured FRFs come
from the FE solution at those nodes, so a non-rigid block gives a real rigid-mode residual.

Example
-------
>>> bench = bushing_bench()
>>> f = np.linspace(10, 1000, 200)
>>> states = bench.measure(f)                   # {"assembled": FRFData, "free_a": ..., "free_b": ...}
>>> truth = bench.vp_receptance(f, "free_a")    # (200, 6, 6) at the VP node, m/N … rad/(N·m)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from frfid.dof import DOF
from frfid.frf import FRFData
from frfid.vpt.geometry import Channel, CoordinateSystem, Geometry, Node, VirtualPoint
from frfid.vpt.modes import rotation, skew

DIRS = ("X", "Y", "Z", "RX", "RY", "RZ")


@dataclass(frozen=True)
class Section:
    """A beam section and its material (SI): moduli, density, area, second moments about local y and z, torsion
    constant."""

    E: float
    G: float
    rho: float
    A: float
    Iy: float
    Iz: float
    J: float

    @classmethod
    def rectangle(cls, b: float, h: float, E: float = 210e9, G: float = 81e9, rho: float = 7850.0) -> Section:
        """A solid ``b`` (local y) × ``h`` (local z) rectangle, m."""
        a, c = max(b, h), min(b, h)
        J = a * c**3 * (1 / 3 - 0.21 * (c / a) * (1 - c**4 / (12 * a**4)))
        return cls(E, G, rho, b * h, b * h**3 / 12, h * b**3 / 12, J)


def _plane(EI: float, L: float) -> np.ndarray:
    return EI / L**3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L**2, -6 * L, 2 * L**2],
                                 [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L**2, -6 * L, 4 * L**2]])


def _plane_mass(m: float, L: float) -> np.ndarray:
    return m / 420 * np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                               [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L**2, -22 * L, 4 * L**2]])


def element_matrices(p1: np.ndarray, p2: np.ndarray, s: Section) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass ``(12, 12)`` of a 3-D Euler–Bernoulli frame element in global axes (DOFs
    ``u, v, w, θx, θy, θz`` at each end)."""
    d = np.asarray(p2, float) - np.asarray(p1, float)
    L = float(np.linalg.norm(d))
    x = d / L
    ref = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(ref, x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    lam = np.array([x, y, z])
    k = np.zeros((12, 12))
    m = np.zeros((12, 12))
    ax, tor = [0, 6], [3, 9]
    k[np.ix_(ax, ax)] = s.E * s.A / L * np.array([[1, -1], [-1, 1]])
    k[np.ix_(tor, tor)] = s.G * s.J / L * np.array([[1, -1], [-1, 1]])
    mass = s.rho * s.A * L
    m[np.ix_(ax, ax)] = mass / 6 * np.array([[2, 1], [1, 2]])
    m[np.ix_(tor, tor)] = s.rho * (s.Iy + s.Iz) * L / 6 * np.array([[2, 1], [1, 2]])
    vz = [1, 5, 7, 11]  # v, θz: bending in the local x–y plane (about z)
    k[np.ix_(vz, vz)] = _plane(s.E * s.Iz, L)
    m[np.ix_(vz, vz)] = _plane_mass(mass, L)
    wy = [2, 4, 8, 10]  # w, θy: bending in x–z (θy = −dw/dx)
    flip = np.diag([1.0, -1.0, 1.0, -1.0])
    k[np.ix_(wy, wy)] = flip @ _plane(s.E * s.Iy, L) @ flip
    m[np.ix_(wy, wy)] = flip @ _plane_mass(mass, L) @ flip
    T = np.kron(np.eye(4), lam)
    return T.T @ k @ T, T.T @ m @ T


@dataclass
class Frame:
    """A 3-D frame: nodes (m), beam elements, rigid links (RBE2), lumped masses and 6-DOF springs."""

    nodes: dict[int, np.ndarray] = field(default_factory=dict)
    elements: list[tuple[int, int, Section]] = field(default_factory=list)
    rigid: dict[int, int] = field(default_factory=dict)
    """Slave node → master node."""
    masses: list[tuple[int, float, np.ndarray]] = field(default_factory=list)
    springs: list[tuple[int, int, np.ndarray, np.ndarray]] = field(default_factory=list)
    rayleigh: tuple[float, float] = (2.0, 2e-6)

    def member(self, start: int, end_pos: Sequence[float], n: int, first: int, section: Section) -> int:
        """Add ``n`` elements from node ``start`` to a new node at ``end_pos`` (nodes ``first`` …); returns the
        end node."""
        p0 = self.nodes[start]
        p1 = np.asarray(end_pos, float)
        prev = start
        for i in range(1, n + 1):
            node = first + i - 1
            self.nodes[node] = p0 + (p1 - p0) * i / n
            self.elements.append((prev, node, section))
            prev = node
        return prev

    def union(self, other: Frame) -> Frame:
        if set(self.nodes) & set(other.nodes):
            raise ValueError("frames share node numbers")
        return Frame({**self.nodes, **other.nodes}, self.elements + other.elements, {**self.rigid, **other.rigid},
                     self.masses + other.masses, self.springs + other.springs, self.rayleigh)

    @property
    def order(self) -> list[int]:
        return sorted(self.nodes)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(K, M, D)`` over the independent DOFs and the map ``G`` from them to every node's 6 DOFs."""
        order = self.order
        idx = {n: i for i, n in enumerate(order)}
        N = 6 * len(order)
        K, M, Dv = np.zeros((N, N)), np.zeros((N, N)), np.zeros((N, N))
        for a, b, s in self.elements:
            k, m = element_matrices(self.nodes[a], self.nodes[b], s)
            ix = [*range(6 * idx[a], 6 * idx[a] + 6), *range(6 * idx[b], 6 * idx[b] + 6)]
            K[np.ix_(ix, ix)] += k
            M[np.ix_(ix, ix)] += m
        al, be = self.rayleigh
        Dv = al * M + be * K
        for node, mass, inertia in self.masses:
            i = 6 * idx[node]
            M[i:i + 3, i:i + 3] += mass * np.eye(3)
            M[i + 3:i + 6, i + 3:i + 6] += inertia
        for a, b, Ks, Cs in self.springs:
            ia, ib = slice(6 * idx[a], 6 * idx[a] + 6), slice(6 * idx[b], 6 * idx[b] + 6)
            for mat, J in ((K, Ks), (Dv, Cs)):
                mat[ia, ia] += J
                mat[ib, ib] += J
                mat[ia, ib] -= J
                mat[ib, ia] -= J
        free = [n for n in order if n not in self.rigid]
        fidx = {n: i for i, n in enumerate(free)}
        G = np.zeros((N, 6 * len(free)))
        for n in order:
            i = 6 * idx[n]
            if n in self.rigid:
                master = self.rigid[n]
                j = 6 * fidx[master]
                r = self.nodes[n] - self.nodes[master]
                G[i:i + 3, j:j + 3] = np.eye(3)
                G[i:i + 3, j + 3:j + 6] = -skew(r)  # u + θ × r = u − r × θ
                G[i + 3:i + 6, j + 3:j + 6] = np.eye(3)
            else:
                j = 6 * fidx[n]
                G[i:i + 6, j:j + 6] = np.eye(6)
        return G.T @ K @ G, G.T @ M @ G, G.T @ Dv @ G, G

    def receptance(self, frequency: np.ndarray, rows: np.ndarray, chunk: int = 256) -> np.ndarray:
        """Receptance between linear combinations of nodal DOFs: ``rows`` ``(m, 6 n_nodes)`` over
        :attr:`order`'s DOFs (a row picks a DOF, or a direction at a node); shape ``(n_lines, m, m)``."""
        K, M, D, G = self.matrices()
        B = np.asarray(rows, float) @ G  # (m, n_free)
        w = 2 * np.pi * np.asarray(frequency, float)
        out = np.empty((w.size, B.shape[0], B.shape[0]), dtype=complex)
        for s in range(0, w.size, chunk):
            ww = w[s:s + chunk, None, None]
            Z = K[None] + 1j * ww * D[None] - ww**2 * M[None]
            X = np.linalg.solve(Z, np.broadcast_to(B.T, (ww.shape[0], *B.T.shape)))
            out[s:s + chunk] = B[None] @ X
        return out

    def selector(self, picks: Sequence[tuple[int, np.ndarray]]) -> np.ndarray:
        """Rows for :meth:`receptance`: each pick ``(node, v6)`` weights the node's 6 DOFs by ``v6``."""
        idx = {n: i for i, n in enumerate(self.order)}
        S = np.zeros((len(picks), 6 * len(idx)))
        for k, (node, v) in enumerate(picks):
            S[k, 6 * idx[node]:6 * idx[node] + 6] = v
        return S


@dataclass
class Sensor:
    """A tri-axial sensor: node, nominal position (m) and axes (rows, global), and its true pose."""

    node: int
    position: np.ndarray
    axes: np.ndarray
    true_position: np.ndarray
    true_axes: np.ndarray
    vp: int


@dataclass
class Impact:
    """An impact: node, axis name (its DOF), nominal position and direction, and the true ones."""

    node: int
    axis: str
    position: np.ndarray
    direction: np.ndarray
    true_position: np.ndarray
    true_direction: np.ndarray
    vp: int


_SENSORS_A = ((101, (-0.025, 0.020, 0.010)), (102, (-0.015, -0.025, 0.015)), (103, (-0.030, 0.005, -0.020)))
_IMPACTS_A = ((111, (-0.035, 0.015, 0.020), "ZX"), (112, (-0.010, 0.025, -0.015), "ZY"),
              (113, (-0.030, -0.020, 0.005), "YX"), (114, (-0.020, -0.010, 0.025), "Z"),
              (115, (-0.015, 0.030, 0.010), "X"), (116, (-0.025, -0.005, -0.025), "Y"))
ROTATED = {102: ((0.3, 0.2, 1.0), 35.0), 202: ((1.0, -0.4, 0.2), -50.0)}
"""The sensor mounted rotated on each block: axis and angle (degrees) of its axes against the global ones."""


def joint_entry(connection) -> tuple[int, int]:
    """The ``(row, column)`` of a 6 × 6 joint matrix (:data:`DIRS` order) a connection of a joint stands for: a
    direction's pair its diagonal entry, a coupling its off-diagonal one (``connection`` a
    :class:`frfid.engine.Connection` of :func:`frfid.engine.joints.resolve_joints`)."""
    i = DIRS.index(connection.dofs[0].direction)
    return i, (i if connection.kind == "pair" else DIRS.index(connection.dofs[1].direction))


def default_joint() -> tuple[np.ndarray, np.ndarray]:
    """The bushing's ``K`` and ``C`` (SI: N/m, N·m/rad, N/rad; N·s/m …): diagonal plus a coupling between X and
    RY (``k_x,ry`` = 2e3 N/rad, ``c_x,ry`` = 0.2 N·s/rad)."""
    K = np.diag([2e5, 3e5, 5e5, 300.0, 400.0, 250.0])
    C = np.diag([20.0, 30.0, 50.0, 0.03, 0.04, 0.025])
    K[0, 4] = K[4, 0] = 2e3
    C[0, 4] = C[4, 0] = 0.2
    return K, C


@dataclass
class BushingBench:
    """Two substructures joined by a 6-DOF bushing at coincident virtual points 100 (A) and 200 (B), with the
    sensors and impacts a lab would place (see the module docstring)."""

    K: np.ndarray
    C: np.ndarray
    sensors: list[Sensor]
    impacts: list[Impact]
    block: str = "rigid"
    reversed: tuple[str, ...] = ()
    vp_a: int = 100
    vp_b: int = 200

    # ------------------------------------------------------------------ structures
    def _substructure(self, side: str) -> Frame:
        fr = Frame()
        if side == "a":
            fr.nodes[self.vp_a] = np.zeros(3)
            bar = Section.rectangle(0.03, 0.02)
            corner = fr.member(self.vp_a, (-0.45, 0.0, 0.0), 5, 1, bar)
            fr.member(corner, (-0.45, 0.0, 0.35), 3, 6, bar)
            fr.masses.append((self.vp_a, 0.15, 4e-5 * np.eye(3)))
        else:
            fr.nodes[self.vp_b] = np.zeros(3)
            fr.member(self.vp_b, (0.5, 0.0, 0.0), 5, 301, Section.rectangle(0.025, 0.025, 70e9, 26e9, 2700.0))
            fr.masses.append((self.vp_b, 0.10, 3e-5 * np.eye(3)))
        vp = self.vp_a if side == "a" else self.vp_b
        spoke = Section.rectangle(0.02, 0.02)
        points = {s.node: s.true_position for s in self.sensors if s.vp == vp}
        points.update({i.node: i.true_position for i in self.impacts if i.vp == vp})
        for node, p in points.items():
            fr.nodes[node] = np.asarray(p, float)
            if self.block == "rigid":
                fr.rigid[node] = vp
            else:
                fr.elements.append((vp, node, spoke))
        return fr

    def frame(self, state: str) -> Frame:
        """``"free_a"``, ``"free_b"`` or ``"assembled"`` (both, and the bushing)."""
        if state == "free_a":
            return self._substructure("a")
        if state == "free_b":
            return self._substructure("b")
        fr = self._substructure("a").union(self._substructure("b"))
        fr.springs.append((self.vp_a, self.vp_b, self.K, self.C))
        return fr

    def _vps(self, state: str) -> list[int]:
        return {"free_a": [self.vp_a], "free_b": [self.vp_b]}.get(state, [self.vp_a, self.vp_b])

    # ------------------------------------------------------------------ FRFs
    def channels(self, state: str) -> tuple[list[tuple[DOF, int, np.ndarray]], list[tuple[DOF, int, np.ndarray]]]:
        """Sensor channels and impacts of a state: ``(DOF, node, true unit direction)``."""
        vps = self._vps(state)
        sens = []
        for s in self.sensors:
            if s.vp in vps:
                for k, ax in enumerate("XYZ"):
                    dof = DOF(s.node, ax)
                    sign = -1.0 if dof.name in self.reversed else 1.0
                    sens.append((dof, s.node, sign * s.true_axes[k]))
        imps = [(DOF(i.node, i.axis), i.node, i.true_direction) for i in self.impacts if i.vp in vps]
        return sens, imps

    def measure(self, frequency: np.ndarray, states: Sequence[str] = ("assembled", "free_a", "free_b")
                ) -> dict[str, FRFData]:
        """The measured receptances (m/N) of each state: sensor channels × impacts."""
        out = {}
        for st in states:
            fr = self.frame(st)
            sens, imps = self.channels(st)
            picks = [(node, np.r_[d, 0, 0, 0]) for _, node, d in sens + imps]
            H = fr.receptance(frequency, fr.selector(picks))[:, :len(sens), len(sens):]
            out[st] = FRFData(np.asarray(frequency, float), H, tuple(d for d, _, _ in sens),
                              tuple(d for d, _, _ in imps), source=f"bench {st}", window="rect")
        return out

    def vp_receptance(self, frequency: np.ndarray, state: str) -> FRFData:
        """The model's receptance at the virtual-point nodes' 6 DOFs (m/N, rad/N, m/(N·m), rad/(N·m))."""
        fr = self.frame(state)
        picks, dofs = [], []
        for vp in self._vps(state):
            for k, d in enumerate(DIRS):
                picks.append((vp, np.eye(6)[k]))
                dofs.append(DOF(vp, d))
        H = fr.receptance(frequency, fr.selector(picks))
        return FRFData(np.asarray(frequency, float), H, tuple(dofs), tuple(dofs), source=f"model {state}")

    # ------------------------------------------------------------------ geometry
    def geometry(self) -> Geometry:
        """The nominal geometry a lab would write down: nodes, the rotated sensors' coordinate systems, the
        virtual points with their member nodes."""
        g = Geometry(source="bench geometry")
        for s in self.sensors:
            cs = 0
            if not np.allclose(s.axes, np.eye(3)):
                cs = 1000 + s.node
                g.systems[cs] = CoordinateSystem(cs, s.axes.copy(), np.zeros(3), f"sensor {s.node}")
            g.nodes[s.node] = Node(s.node, s.position.copy(), cs, "bench")
        for i in self.impacts:
            g.nodes.setdefault(i.node, Node(i.node, i.position.copy(), 0, "bench"))
            g.channels[("impact", DOF(i.node, i.axis))] = Channel(DOF(i.node, i.axis), i.position.copy(),
                                                                  i.direction.copy(), "impact", None, "bench")
        for vp in (self.vp_a, self.vp_b):
            members = frozenset([s.node for s in self.sensors if s.vp == vp] + [i.node for i in self.impacts
                                                                                if i.vp == vp])
            g.virtual_points.append(VirtualPoint(vp, np.zeros(3), None, "A" if vp == self.vp_a else "B", members))
        return g

    def perturbed(self, seed: int = 0, position: float = 0.0, orientation: float = 0.0,
                  reversed: Sequence[str] = (), offsets: dict[int, Sequence[float]] | None = None) -> BushingBench:
        """The same bench with the sensors' true poses off their nominal ones.

        Parameters
        ----------
        seed
            Random seed for the errors.
        position
            Each sensor's true position is off by a uniform error in ``±position`` m per axis.
        orientation
            Each sensor's true axes are rotated by a uniform angle in ``±orientation`` degrees about a random axis.
        reversed
            Sensor channels (DOF names, e.g. ``"102Y+"``) mounted or wired reversed.
        offsets
            Node → true-position offset (m) of particular sensors (e.g. ``{103: (0.01, 0, 0)}``).
        """
        rng = np.random.default_rng(seed)
        sensors = []
        for s in self.sensors:
            p = s.position + rng.uniform(-position, position, 3) if position else s.position.copy()
            if offsets and s.node in offsets:
                p = p + np.asarray(offsets[s.node], float)
            ax = s.axes
            if orientation:
                ax = s.axes @ rotation(rng.standard_normal(3), rng.uniform(-orientation, orientation)).T
            sensors.append(replace(s, true_position=p, true_axes=ax))
        return replace(self, sensors=sensors, reversed=tuple(reversed))


def bushing_bench(block: str = "rigid", K: np.ndarray | None = None, C: np.ndarray | None = None) -> BushingBench:
    """The bench of the module docstring (``block``: ``"rigid"`` or ``"elastic"``), default joint
    :func:`default_joint`."""
    K0, C0 = default_joint()
    K = K0 if K is None else np.asarray(K, float)
    C = C0 if C is None else np.asarray(C, float)
    sensors, impacts = [], []
    for side, vp in ((1.0, 100), (-1.0, 200)):
        mirror = np.array([side, 1.0, 1.0])
        for node, p in _SENSORS_A:
            n = node + (vp - 100)
            axes = np.eye(3)
            if n in ROTATED:
                axes = rotation(*ROTATED[n]).T  # rows: the sensor's axes in global
            pos = np.asarray(p) * mirror
            sensors.append(Sensor(n, pos, axes, pos.copy(), axes.copy(), vp))
        for node, p, axes_ in _IMPACTS_A:
            n = node + (vp - 100)
            pos = np.asarray(p) * mirror
            for ax in axes_:
                e = np.eye(3)["XYZ".index(ax)]
                impacts.append(Impact(n, ax, pos, e, pos.copy(), e.copy(), vp))
    return BushingBench(K, C, sensors, impacts, block)
