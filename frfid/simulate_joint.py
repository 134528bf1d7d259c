"""Simulated truth for multi-DOF joints: two Euler–Bernoulli beams (Z bending and RY per node) joined at a node
pair by a joint with translational, rotational and coupling stiffness and damping.

The joint acts on the relative motion of its nodes over its directions, ``[[K, −K], [−K, K]]`` over
``[a; b]`` (and ``C`` likewise), with symmetric ``K`` and ``C`` in SI per entry: ``k_z`` N/m, ``k_θ`` N·m/rad,
``k_zθ`` N/rad (the force along Z per radian of RY, equal to the moment about Y per metre of Z).

Example
-------
>>> case = two_beam_joint()
>>> f = np.arange(1, 401) * 1.0
>>> H = case.assembled.receptance(f, case.measured)            # m/N, rad/N, m/(N·m), rad/(N·m)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from frfid.dof import DOF
from frfid.simulate import Structure, steel_bar


@dataclass
class JointedStructure(Structure):
    """A :class:`~frfid.simulate.Structure` with multi-DOF joints (full symmetric K and C over directions)."""

    joints: list[tuple[int, int | None, tuple[str, ...], np.ndarray, np.ndarray]] = field(default_factory=list)

    def joint(self, a: int, b: int | None, directions: Sequence[str], K: np.ndarray,
              C: np.ndarray) -> JointedStructure:
        """Add a joint between nodes ``a`` and ``b`` (``b`` None: to ground) over ``directions``, SI per entry."""
        K, C = np.asarray(K, float), np.asarray(C, float)
        n = len(directions)
        if K.shape != (n, n) or C.shape != (n, n) or not np.allclose(K, K.T) or not np.allclose(C, C.T):
            raise ValueError("K and C must be symmetric, one row per direction")
        self.joints.append((a, b, tuple(directions), K, C))
        return self

    def without_connections(self) -> JointedStructure:
        return JointedStructure(self.beams)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        K, M, D = super().matrices()
        index = {d: i for i, d in enumerate(self.dofs)}
        for a, b, dirs, Kj, Cj in self.joints:
            ia = [index[DOF(a, d)] for d in dirs]
            if b is None:
                K[np.ix_(ia, ia)] += Kj
                D[np.ix_(ia, ia)] += Cj
                continue
            ib = [index[DOF(b, d)] for d in dirs]
            for mat, J in ((K, Kj), (D, Cj)):
                mat[np.ix_(ia, ia)] += J
                mat[np.ix_(ib, ib)] += J
                mat[np.ix_(ia, ib)] -= J
                mat[np.ix_(ib, ia)] -= J
        return K, M, D


@dataclass
class JointCase:
    """Two beams joined at ``a``–``b``: the assembled structure, each beam alone, and the truth."""

    assembled: JointedStructure
    free_a: JointedStructure
    free_b: JointedStructure
    a: int
    b: int
    directions: tuple[str, ...]
    K: np.ndarray
    C: np.ndarray
    measured: list[DOF]
    """Z and RY at the joint nodes and at the other measured nodes of both beams."""

    @property
    def side_a(self) -> list[int]:
        return sorted({d.node for d in self.measured if d.node in self.free_a.beams[0].nodes})

    @property
    def side_b(self) -> list[int]:
        return sorted({d.node for d in self.measured if d.node in self.free_b.beams[0].nodes})

    def truth(self) -> dict[tuple[str, str], tuple[float, float]]:
        """``{(row, col): (k, d)}`` for every entry ``row ≤ col`` (direction order), SI."""
        n = len(self.directions)
        return {(self.directions[i], self.directions[j]): (float(self.K[i, j]), float(self.C[i, j]))
                for i in range(n) for j in range(i, n)}


def two_beam_joint(k_z: float = 1e5, k_theta: float = 2e3, k_ztheta: float = 5e3, d_z: float = 20.0,
                   d_theta: float = 0.5, d_ztheta: float = 1.0, n_elements: int = 20,
                   measured_nodes: tuple[int, ...] = (1, 11), measured_nodes_b: tuple[int, ...] = (111, 121)
                   ) -> JointCase:
    """Two 1 m steel bars (40 × 10 mm, nodes 1…21 and 101…121), free–free, joined at 21–101 over Z and RY.

    Parameters
    ----------
    k_z, k_theta, k_ztheta
        Joint stiffness: N/m, N·m/rad, N/rad (coupling; ``k_ztheta² < k_z k_theta``).
    d_z, d_theta, d_ztheta
        Joint damping: N·s/m, N·m·s/rad, N·s/rad.
    n_elements
        Elements per bar.
    measured_nodes, measured_nodes_b
        Further measured nodes on bar A and bar B (Z and RY at each), besides the joint nodes 21 and 101.
    """
    bar_a = steel_bar(1, n_elements=n_elements)
    bar_b = steel_bar(101, n_elements=n_elements)
    a, b = bar_a.nodes[-1], bar_b.nodes[0]
    K = np.array([[k_z, k_ztheta], [k_ztheta, k_theta]])
    C = np.array([[d_z, d_ztheta], [d_ztheta, d_theta]])
    if np.linalg.eigvalsh(K).min() <= 0:
        raise ValueError("joint stiffness matrix is not positive definite (k_ztheta² >= k_z k_theta)")
    assembled = JointedStructure([bar_a, bar_b]).joint(a, b, ("Z", "RY"), K, C)
    nodes = [*measured_nodes, a, b, *measured_nodes_b]
    measured = [DOF(n, d) for n in nodes for d in ("Z", "RY")]
    return JointCase(assembled, JointedStructure([bar_a]), JointedStructure([bar_b]), a, b, ("Z", "RY"), K, C,
                     measured)
