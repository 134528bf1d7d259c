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
from frfid.errors import InputError


@dataclass(frozen=True)
class Connection:
    """A connection under study.

    Attributes
    ----------
    kind
        ``"ground"`` (from one DOF to ground) or ``"pair"`` (between two DOFs).
    dofs
        The DOF(s) it acts on, positive directions: ``(a,)`` or ``(a, b)``.
    """

    kind: str
    dofs: tuple[DOF, ...]

    def __post_init__(self) -> None:
        if self.kind not in ("ground", "pair"):
            raise ValueError(f"unknown connection kind {self.kind!r} (expected 'ground' or 'pair')")
        want = 1 if self.kind == "ground" else 2
        if len(self.dofs) != want:
            raise ValueError(f"a {self.kind} connection acts on {want} DOF(s), got {len(self.dofs)}")
        if self.kind == "pair" and self.dofs[0] == self.dofs[1]:
            raise ValueError(f"a pair connection needs two different DOFs, got {self.dofs[0].name} twice")

    @property
    def name(self) -> str:
        """``"11Z+"`` for a grounded connection, ``"21Z+:101Z+"`` for a pair."""
        return ":".join(d.name for d in self.dofs)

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
        if conn.kind == "ground":
            a = index[conn.dofs[0]]
            items = [((a, a), 1.0)]
        else:
            a, b = index[conn.dofs[0]], index[conn.dofs[1]]
            items = [((a, a), 1.0), ((b, b), 1.0), ((min(a, b), max(a, b)), -1.0)]
        for key, val in items:
            t = entries.setdefault(key, len(entries))
            if t == len(coef):
                coef.append({})
            coef[t][e] = val
    touched = np.array(sorted(entries, key=entries.get), dtype=np.intp).reshape(-1, 2)
    B = np.zeros((len(entries), len(connections)))
    for t, row in enumerate(coef):
        for e, val in row.items():
            B[t, e] = val
    if np.linalg.matrix_rank(B) < len(connections):
        dup = [c.name for e, c in enumerate(connections)
               if np.linalg.matrix_rank(np.delete(B, e, axis=1)) == np.linalg.matrix_rank(B)]
        raise InputError(f"connections {', '.join(dup)} cannot be told apart: they act on the same FRF entries")
    untouched = np.triu(np.ones((m, m), dtype=bool))
    untouched[touched[:, 0], touched[:, 1]] = False
    # groups: connections linked through shared entries
    parent = list(range(len(connections)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for row in coef:
        es = list(row)
        for e in es[1:]:
            parent[find(e)] = find(es[0])
    comp: dict[int, list[int]] = {}
    for e in range(len(connections)):
        comp.setdefault(find(e), []).append(e)
    groups = tuple(tuple(v) for v in comp.values())
    entry_group = {t: find(next(iter(row))) for t, row in enumerate(coef)}
    pairs = [(t, u) for t in range(len(coef)) for u in range(t + 1, len(coef)) if entry_group[t] == entry_group[u]]
    cov_pairs = np.array(pairs, dtype=np.intp).reshape(-1, 2)
    return Patterns(touched, B, untouched, groups, cov_pairs)
