"""Connections and their pattern matrices over a DOF set.

A connection adds ``c(ω) B`` to the dynamic stiffness, with ``c`` its (complex) dynamic stiffness and ``B`` a
fixed pattern over the DOF set: ``e_a e_aᵀ`` for a connection from DOF ``a`` to ground, ``(e_a − e_b)(e_a − e_b)ᵀ``
for a connection between DOFs ``a`` and ``b``. Only the upper triangle (``k ≤ l``) of the symmetric dynamic
stiffness is used: the *touched entries* are the entries some pattern reaches.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfid.dof import DOF, parse_dof
from frfid.dofunits import entry_kind
from frfid.errors import InputError

KIND_DOFS: dict[str, int] = {"ground": 1, "pair": 2, "ground_coupling": 2, "joint_coupling": 4}
"""Connection kinds and the number of DOFs each names."""


@dataclass(frozen=True)
class Connection:
    """A connection under study.

    Attributes
    ----------
    kind
        ``"ground"`` (from one DOF to ground), ``"pair"`` (between two DOFs), or a coupling term of a
        multi-DOF connection: ``"ground_coupling"`` (the off-diagonal entry ``k_ac`` of a grounded connection's
        matrix over DOFs ``a, c`` at one node) or ``"joint_coupling"`` (the off-diagonal entry ``K_ij`` of a
        joint's matrix between directions ``i, j``; the joint acts on ``x_a − x_b``).
    dofs
        The DOF(s) it acts on, positive directions: ``(a,)``, ``(a, b)``, ``(a, c)`` for a ground coupling or
        ``(a_i, a_j, b_i, b_j)`` for a joint coupling.
    """

    kind: str
    dofs: tuple[DOF, ...]
    joint: str = ""
    """Name of the multi-DOF joint this connection is an entry of (``""``: none). Entries of one joint are fitted
    as one group, so that the covariance between them is estimated (it is in the report)."""

    def __post_init__(self) -> None:
        if self.kind not in KIND_DOFS:
            raise ValueError(f"unknown connection kind {self.kind!r} (expected one of {', '.join(KIND_DOFS)})")
        want = KIND_DOFS[self.kind]
        if len(self.dofs) != want:
            raise ValueError(f"a {self.kind} connection acts on {want} DOF(s), got {len(self.dofs)}")
        if self.kind != "ground" and len(set(self.dofs)) != len(self.dofs):
            raise ValueError(f"a {self.kind} connection needs different DOFs, got {self.name}")

    @property
    def name(self) -> str:
        """``"11Z+"`` for a grounded connection, ``"21Z+:101Z+"`` for a pair, ``"21Z+/21RY+"`` for a ground
        coupling, ``"21Z+/21RY+:101Z+/101RY+"`` for a joint coupling."""
        d = self.dofs
        if self.kind == "ground_coupling":
            return f"{d[0].name}/{d[1].name}"
        if self.kind == "joint_coupling":
            return f"{d[0].name}/{d[1].name}:{d[2].name}/{d[3].name}"
        return ":".join(x.name for x in d)

    @property
    def row_col(self) -> tuple[DOF, DOF]:
        """The DOFs of the dynamic-stiffness entry the parameter is (its row and column): its units follow."""
        d = self.dofs
        return (d[0], d[0]) if self.kind == "ground" else (d[0], d[1])

    @property
    def entry_kind(self) -> str:
        """``"translation"``, ``"rotation"`` or ``"coupling"`` (:func:`frfid.dofunits.entry_kind`)."""
        return entry_kind(*self.row_col)

    def entries(self, index: dict[DOF, int]) -> list[tuple[tuple[int, int], float]]:
        """The upper-triangle entries ``(k, l)``, ``k ≤ l``, of the pattern over a DOF index, with coefficients."""
        ix = [index[d] for d in self.dofs]

        def up(a: int, b: int) -> tuple[int, int]:
            return (min(a, b), max(a, b))

        if self.kind == "ground":
            return [((ix[0], ix[0]), 1.0)]
        if self.kind == "pair":
            a, b = ix
            return [((a, a), 1.0), ((b, b), 1.0), (up(a, b), -1.0)]
        if self.kind == "ground_coupling":
            return [(up(ix[0], ix[1]), 1.0)]
        ai, aj, bi, bj = ix
        return [(up(ai, aj), 1.0), (up(bi, bj), 1.0), (up(ai, bj), -1.0), (up(aj, bi), -1.0)]

    def __str__(self) -> str:
        return self.name

    @classmethod
    def ground(cls, dof: str | DOF) -> Connection:
        """A connection from ``dof`` to ground (the sign of the direction is dropped)."""
        return cls("ground", (parse_dof(dof).positive(),))

    @classmethod
    def pair(cls, a: str | DOF, b: str | DOF) -> Connection:
        """A connection between DOFs ``a`` and ``b`` (relative displacement ``x_a − x_b``)."""
        return cls("pair", (parse_dof(a).positive(), parse_dof(b).positive()))

    @classmethod
    def parse(cls, text: str) -> Connection:
        """Parse command-line text: ``"11Z+"`` (to ground) or ``"21Z+:101Z+"`` (between two DOFs).

        Raises
        ------
        ValueError
            If the text names no DOF, or more than two.
        """
        s = str(text).strip()
        if not s:
            raise ValueError("empty connection (expected e.g. 11Z+ or 21Z+:101Z+)")
        parts = [p.strip() for p in s.split(":")]
        if len(parts) == 2 and all(parts):
            try:
                return cls.pair(parts[0], parts[1])
            except ValueError as exc:
                try:  # "101:Z+" is a DOF name in node:direction form
                    return cls.ground(s)
                except ValueError:
                    raise ValueError(f"{text!r} is not a connection: {exc} (expected e.g. 11Z+ or "
                                     "21Z+:101Z+)") from None
        try:
            return cls.ground(s)
        except ValueError:
            raise ValueError(f"{text!r} is not a connection (expected a DOF such as 11Z+ for a connection to "
                             "ground, or two DOFs such as 21Z+:101Z+ for one between them)") from None


@dataclass(frozen=True)
class Patterns:
    """The connections' patterns over a DOF set, restricted to the upper triangle.

    Attributes
    ----------
    touched
        ``(k, l)`` index pairs (``k ≤ l``) of the entries some pattern reaches, shape ``(T, 2)``.
    B
        Pattern coefficients, shape ``(T, E)``: ``z_t = Σ_e B[t, e] c_e``.
    untouched
        Boolean ``(m, m)`` upper-triangle mask of entries no pattern reaches.
    groups
        Connected components of connections that share entries (each a tuple of connection indices).
    cov_pairs
        ``(t, t')`` with ``t < t'`` in the same group: the entry covariances the fit needs, shape ``(P, 2)``.
    """

    touched: np.ndarray
    B: np.ndarray
    untouched: np.ndarray
    groups: tuple[tuple[int, ...], ...]
    cov_pairs: np.ndarray


def build_patterns(connections: Sequence[Connection], dofs: Sequence[DOF]) -> Patterns:
    """Pattern matrices of ``connections`` over ``dofs``.

    Raises
    ------
    InputError
        If two connections act on exactly the same entries (they cannot be told apart).
    """
    index = {d: i for i, d in enumerate(dofs)}
    m = len(dofs)
    entries: dict[tuple[int, int], int] = {}
    coef: list[dict[int, float]] = []
    for e, conn in enumerate(connections):
        for key, val in conn.entries(index):
            t = entries.setdefault(key, len(entries))
            if t == len(coef):
                coef.append({})
            coef[t][e] = val
    touched = np.array(sorted(entries, key=entries.get), dtype=np.intp).reshape(-1, 2)
    B = np.zeros((len(entries), len(connections)))
    for t, row in enumerate(coef):
        for e, val in row.items():
            B[t, e] = val
    return _assemble(touched, B, np.triu(np.ones((m, m), dtype=bool)), connections)


def restrict(patterns: Patterns, allowed: np.ndarray, connections: Sequence[Connection]) -> Patterns:
    """The patterns restricted to the entries in ``allowed`` (an ``(m, m)`` boolean mask, upper triangle used).

    Untouched entries are then only the allowed ones no pattern reaches (e.g. for in-situ identification, the
    off-diagonal block between the two sides).

    Raises
    ------
    InputError
        If a connection has no allowed entry left, or two act on the same allowed entries.
    """
    keep = allowed[patterns.touched[:, 0], patterns.touched[:, 1]]
    B = patterns.B[keep]
    empty = [c.name for e, c in enumerate(connections) if not np.any(B[:, e] != 0)]
    if empty:
        raise InputError(f"connection(s) {', '.join(empty)} act on no entry this estimate may use")
    return _assemble(patterns.touched[keep], B, np.triu(allowed), connections)


def _assemble(touched: np.ndarray, B: np.ndarray, allowed: np.ndarray,
              connections: Sequence[Connection]) -> Patterns:
    """Rank check, untouched entries (allowed and reached by no pattern), groups and covariance pairs."""
    if np.linalg.matrix_rank(B) < len(connections):
        dup = [c.name for e, c in enumerate(connections)
               if np.linalg.matrix_rank(np.delete(B, e, axis=1)) == np.linalg.matrix_rank(B)]
        raise InputError(f"connections {', '.join(dup)} cannot be told apart: they act on the same FRF entries")
    untouched = allowed.copy()
    untouched[touched[:, 0], touched[:, 1]] = False
    # groups: connections linked through shared entries
    E = len(connections)
    parent = list(range(E))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    rows = [np.nonzero(B[t] != 0)[0].tolist() for t in range(B.shape[0])]
    for es in rows:
        for e in es[1:]:
            parent[find(e)] = find(es[0])
    first_of: dict[str, int] = {}
    for e, c in enumerate(connections):  # the entries of one joint: one group
        if c.joint:
            parent[find(e)] = find(first_of.setdefault(c.joint, e))
    comp: dict[int, list[int]] = {}
    for e in range(E):
        comp.setdefault(find(e), []).append(e)
    groups = tuple(tuple(v) for v in comp.values())
    entry_group = [find(es[0]) for es in rows]
    T = len(rows)
    pairs = [(t, u) for t in range(T) for u in range(t + 1, T) if entry_group[t] == entry_group[u]]
    cov_pairs = np.array(pairs, dtype=np.intp).reshape(-1, 2)
    return Patterns(touched, B, untouched, groups, cov_pairs)
