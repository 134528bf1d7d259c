"""Multi-DOF joints: a joint between two nodes (or from one node to ground) over several directions.

A joint acts on the relative motion ``x_a − x_b`` of its two nodes over its directions (e.g. ``Z`` and ``RY``)
with a symmetric dynamic stiffness ``K + jωC``: its contribution to the assembled dynamic stiffness over
``[a; b]`` is ``[[K, −K], [−K, K]]`` (a grounded joint: ``K`` at ``a``). Each entry of ``K`` is one connection of
the pattern machinery (:mod:`frfid.engine.connections`):

- a diagonal entry ``K_ii`` is the pair connection ``a_i : b_i`` (or the grounded connection at ``a_i``);
- an off-diagonal entry ``K_ij`` (``--joint-matrix full``) is a *coupling*: ``+1`` at ``(a_i, a_j)`` and
  ``(b_i, b_j)``, ``−1`` at ``(a_i, b_j)`` and ``(a_j, b_i)`` (grounded: ``+1`` at ``(a_i, a_j)``).

So the fit is the same weighted estimator over every touched entry of ``Zc``; the entries of one joint are
fitted as one group, which gives the covariance between them. Units follow each entry's DOF kinds: N/m between
translations, N·m/rad between rotations, N/rad for a translation–rotation coupling (:mod:`frfid.dofunits`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from frfid.dof import DIRECTIONS, DOF
from frfid.engine.connections import Connection
from frfid.engine.identity import Identity
from frfid.engine.leftout import LeftOut
from frfid.engine.stiffness import EXACT, invert, untouched_variances
from frfid.errors import InputError

MATRICES: tuple[str, ...] = ("diagonal", "full")
"""Joint parameterisations: one k, d per direction, or a symmetric K and C with coupling terms."""
ORDER: tuple[str, ...] = DIRECTIONS[1:]
"""Directions in their canonical order (X, Y, Z, RX, RY, RZ)."""


@dataclass(frozen=True)
class JointSpec:
    """A joint as the user names it.

    Attributes
    ----------
    a, b
        Node numbers; ``b`` is None for a joint to ground.
    directions
        The directions it acts in, canonical order; None: every direction measured at both nodes.
    text
        What the user wrote (for messages).
    """

    a: int
    b: int | None
    directions: tuple[str, ...] | None
    text: str

    @property
    def name(self) -> str:
        """``"21:101"`` for a joint between nodes, ``"21"`` for one to ground."""
        return f"{self.a}" if self.b is None else f"{self.a}:{self.b}"

    @classmethod
    def parse_joint(cls, text: str) -> JointSpec:
        """``"21:101"`` (every direction measured at both) or ``"21:101:Z,RY"``."""
        parts = [p.strip() for p in str(text).split(":")]
        if len(parts) not in (2, 3):
            raise InputError(f"--joint {text}: expected NODE:NODE or NODE:NODE:DIRECTIONS, e.g. 21:101 or "
                             "21:101:Z,RY")
        a, b = _node(parts[0], text, "--joint"), _node(parts[1], text, "--joint")
        if a == b:
            raise InputError(f"--joint {text}: a joint needs two different nodes")
        dirs = _directions(parts[2], text, "--joint") if len(parts) == 3 else None
        return cls(a, b, dirs, str(text))

    @classmethod
    def parse_ground(cls, text: str) -> JointSpec:
        """``"21:Z,RY"``: a grounded joint at node 21 over Z and RY."""
        parts = [p.strip() for p in str(text).split(":")]
        if len(parts) != 2:
            raise InputError(f"--ground {text}: expected NODE:DIRECTIONS for a multi-DOF ground, e.g. 21:Z,RY")
        return cls(_node(parts[0], text, "--ground"), None, _directions(parts[1], text, "--ground"), str(text))

    def resolve(self, available: Iterable[set[DOF]]) -> tuple[str, ...]:
        """The joint's directions: as given (each must be measured at both nodes in every state), or every
        direction measured at both nodes in every state."""
        sets = list(available)
        nodes = [self.a] if self.b is None else [self.a, self.b]

        def measured(d: str) -> bool:
            return all(DOF(n, d) in s for s in sets for n in nodes)

        if self.directions is not None:
            missing = [f"{n}{d}+" for d in self.directions for n in nodes if not all(DOF(n, d) in s for s in sets)]
            if missing:
                raise InputError(f"joint {self.text}: DOF(s) {', '.join(missing)} not measured (in every state): "
                                 "a joint's directions must be measured at both of its nodes")
            return self.directions
        dirs = tuple(d for d in ORDER if measured(d))
        if not dirs:
            raise InputError(f"joint {self.text}: no direction is measured at "
                             f"{'node ' + str(self.a) if self.b is None else f'both nodes {self.a} and {self.b}'}")
        return dirs

    def connections(self, directions: Sequence[str], matrix: str) -> list[Connection]:
        """The joint's entries as connections: diagonal first (direction order), then the couplings ``i < j``."""
        if matrix not in MATRICES:
            raise InputError(f"unknown joint matrix {matrix!r} (expected {' or '.join(MATRICES)})")
        out = []
        for d in directions:
            if self.b is None:
                out.append(Connection("ground", (DOF(self.a, d),), self.name))
            else:
                out.append(Connection("pair", (DOF(self.a, d), DOF(self.b, d)), self.name))
        if matrix == "full":
            for i, di in enumerate(directions):
                for dj in directions[i + 1:]:
                    if self.b is None:
                        out.append(Connection("ground_coupling", (DOF(self.a, di), DOF(self.a, dj)), self.name))
                    else:
                        out.append(Connection("joint_coupling", (DOF(self.a, di), DOF(self.a, dj), DOF(self.b, di),
                                                                 DOF(self.b, dj)), self.name))
        return out


def _node(text: str, whole: str, option: str) -> int:
    if not text.isdigit():
        raise InputError(f"{option} {whole}: {text!r} is not a node number")
    return int(text)


def _directions(text: str, whole: str, option: str) -> tuple[str, ...]:
    got = []
    for part in text.split(","):
        d = part.strip().upper().rstrip("+")
        if d not in ORDER:
            raise InputError(f"{option} {whole}: {part.strip()!r} is not a direction (X, Y, Z, RX, RY, RZ)")
        if d in got:
            raise InputError(f"{option} {whole}: direction {d} given twice")
        got.append(d)
    return tuple(d for d in ORDER if d in got)


@dataclass(frozen=True)
class Joint:
    """A resolved joint: its spec, directions, parameterisation and connections."""

    spec: JointSpec
    directions: tuple[str, ...]
    matrix: str
    connections: tuple[Connection, ...]

    def entry(self, i: int, j: int) -> Connection | None:
        """The connection holding ``K_ij`` (None for an off-diagonal entry of a diagonal joint)."""
        if i == j:
            return self.connections[i]
        if self.matrix == "diagonal":
            return None
        lo, hi = min(i, j), max(i, j)
        n = len(self.directions)
        k = n + sum(n - 1 - r for r in range(lo)) + (hi - lo - 1)
        return self.connections[k]


def is_multi_ground(text: str) -> bool:
    """``--ground`` text naming a node and several directions (``21:Z,RY``) rather than one DOF."""
    return "," in text


def resolve_joints(specs: Sequence[JointSpec], available: Sequence[set[DOF]], matrix: str) -> list[Joint]:
    """Resolve each joint's directions against the DOFs measured in every state, and build its connections."""
    out = []
    for spec in specs:
        dirs = spec.resolve(available)
        out.append(Joint(spec, dirs, matrix, tuple(spec.connections(dirs, matrix))))
    return out


def joint_reports(joints: Sequence[Joint], result: Any, units: Any) -> list[dict[str, Any]]:
    """The ``joints`` section of a report: per joint its K and C (report units, per entry), each entry's
    estimate and interval, and the covariance between all its entries' parameters.

    Parameters
    ----------
    joints
        The resolved joints.
    result
        The engine :class:`~frfid.engine.result.Result` (its ``covariance`` holds every linear parameter's).
    units
        :class:`frfid.report.ReportUnits` to report in.
    """
    cov = result.covariance or {"parameters": [], "matrix": np.zeros((0, 0))}
    pos = {name: i for i, name in enumerate(cov["parameters"])}
    C = np.asarray(cov["matrix"])
    out = []
    for jt in joints:
        n = len(jt.directions)
        mats: dict[str, list[list[float | None]]] = {}
        unit_mats: dict[str, list[list[str]]] = {}
        entries = []
        names: list[str] = []
        labels: list[str] = []
        factors: list[float] = []
        for i in range(n):
            for j in range(n):
                conn = jt.entry(i, j)
                if conn is None:
                    continue
                cr = result[conn.name]
                per = units.for_connection(conn)
                if i <= j:
                    entry: dict[str, Any] = {"row": jt.directions[i], "col": jt.directions[j], "connection": conn.name,
                                             "kind": conn.entry_kind}
                    for key, est in cr.parameters.items():
                        label, f = per[key]
                        entry[key] = {"value": est.value / f, "ci": [est.ci[0] / f, est.ci[1] / f],
                                      "std_error": est.std_error / f, "unit": label}
                    entries.append(entry)
                    for key in cr.parameters:
                        full = f"{conn.name}.{key}"
                        if full in pos:
                            names.append(full)
                            labels.append(per[key][0])
                            factors.append(per[key][1])
                for key, est in cr.parameters.items():
                    mats.setdefault(key, [[0.0] * n for _ in range(n)])[i][j] = est.value / per[key][1]
                    unit_mats.setdefault(key, [[""] * n for _ in range(n)])[i][j] = per[key][0]
        idx = [pos[nm] for nm in names]
        f = np.asarray(factors)
        sub = C[np.ix_(idx, idx)] / np.outer(f, f) if idx else np.zeros((0, 0))
        if jt.matrix == "diagonal":  # entries not estimated: shown as 0, marked as not estimated
            for key in unit_mats:
                for i in range(n):
                    for j in range(n):
                        if i != j:
                            unit_mats[key][i][j] = "not estimated (diagonal joint)"
        out.append({
            "name": jt.spec.name, "type": "ground" if jt.spec.b is None else "joint", "matrix": jt.matrix,
            "directions": list(jt.directions),
            "dofs_a": [DOF(jt.spec.a, d).name for d in jt.directions],
            "dofs_b": [] if jt.spec.b is None else [DOF(jt.spec.b, d).name for d in jt.directions],
            "entries": entries,
            "matrices": {key: {"value": m, "unit": unit_mats[key]} for key, m in mats.items()},
            "covariance": {"parameters": names, "units": labels, "matrix": sub.tolist(),
                           "note": "covariance of the entries' parameters in report units (unit_i × unit_j); "
                                   "entries of different joints are estimated independently"},
        })
    return out


UNMODELLED_CHI2 = 2.0
"""Entries between a diagonal joint's DOFs that no pattern reaches, with a median power (over lines) above this
multiple of their predicted noise (pure noise: about 0.6, the FRFs' own noise estimate erring high), and above
:data:`UNMODELLED_RATIO` of the joint entries' size: the joint has coupling terms the diagonal model leaves out
(a warning only: with noise correlated between lines the yardstick errs low)."""
UNMODELLED_RATIO = 1e-3


def coupling_check(joints: Sequence[Joint]) -> Any:
    """An identity for :func:`frfid.engine.identify` that also watches the entries between each diagonal
    joint's DOFs that the model leaves out (None when no diagonal joint has two directions or more)."""
    dofs = {d for j in joints if j.matrix == "diagonal" and len(j.directions) > 1 for c in j.connections
            for d in c.dofs}
    if not dofs:
        return None

    class CouplingCheck(Identity):
        def __init__(self) -> None:
            self.masks: dict[int, np.ndarray] = {}
            self.left_out = LeftOut()

        def patterns(self, conns: Sequence[Connection], dofset: Sequence) -> Any:
            p = super().patterns(conns, dofset)
            inside = np.array([d in dofs for d in dofset])
            self.masks[id(p)] = p.untouched & inside[:, None] & inside[None, :]
            return p

        def lines(self, Hc, Hf, Uc, Uf, patterns, check, est, inverse=EXACT):  # type: ignore[no-untyped-def]
            q = super().lines(Hc, Hf, Uc, Uf, patterns, check, est, inverse)
            mask = self.masks[id(check)]
            if mask.any():
                Zc, bc, _ = invert(Hc, inverse)
                Zf, bf, _ = invert(Hf, inverse)
                self.left_out.add(np.sum(np.abs(Zc[:, mask] - Zf[:, mask]) ** 2, axis=1),
                                  (untouched_variances(Zc, Uc, mask) + untouched_variances(Zf, Uf, mask)).sum(axis=1),
                                  bc | bf | q.singular)
            return q

        def warn(self, result: Any) -> None:
            """Add a warning to ``result`` when the left-out entries are far above their noise."""
            pl = result.per_line
            used = pl.used
            sc = result.diagnostics.get("screening_noise_scale") or {}
            s = float(sc.get("frf_second_difference") or 0.0) or result.noise_scale
            c2 = (pl.stiffness**2 + (2 * np.pi * pl.frequency[:, None] * pl.damping) ** 2)[used]
            tpow = float(np.median(c2.sum(axis=1))) if c2.size else 0.0
            stat = self.left_out.statistic(used, tpow, s**2) if s > 0 and tpow > 0 else None
            if stat is None:
                return
            chi, ratio = stat
            result.diagnostics["joint_coupling_check"] = {"chi2_median": chi, "rms_ratio": ratio}
            if chi > UNMODELLED_CHI2 and ratio > UNMODELLED_RATIO:
                result.warnings.append(f"entries between the joint's DOFs that the diagonal model leaves out are "
                                       f"{ratio:.3g} of the joint entries' size and {chi:.3g}× their noise: the "
                                       "joint has coupling terms (try --joint-matrix full)")

    return CouplingCheck()
