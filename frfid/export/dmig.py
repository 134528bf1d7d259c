"""DMIG matrices of full joints (and of connections a CBUSH cannot hold), for ``K2GG``/``B2GG``/``K4GG``.

A joint frfid fits with ``--joint-matrix full`` acts on the relative displacement ``x_a − x_b`` of its two
nodes with a symmetric matrix ``K`` (and ``D``); over (side a, side b) its element matrix is
``[[K, −K], [−K, K]]`` — the patterns of :class:`frfid.engine.connections.Connection`: ``e_a e_aᵀ`` to ground,
``(e_a − e_b)(e_a − e_b)ᵀ`` for a pair, ``k_ij`` at (a_i, a_j), (b_i, b_j) and ``−k_ij`` at (a_i, b_j),
(a_j, b_i) for a joint coupling, ``k_ac`` at (a, c) for a grounded one. Every connection's terms are summed
into one stiffness and one damping DMIG (symmetric, IFO = 6, real double TIN = 2, each off-diagonal term once,
in the upper triangle by (grid, component); always large field, 16 characters, ``D`` exponents).

Notes
-----
The assembled stiffness is checked for positive semi-definiteness (its smallest eigenvalue above −1e-9 of the
largest; a congruence-invariant test, so mixed units do not matter): a joint matrix that is not would make the
model unstable, and the deck says so in a WARNING.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from frfid.dof import DIRECTIONS
from frfid.errors import InputError
from frfid.export.bulkdata import Double, card
from frfid.export.common import (
    LEFT_OUT,
    MATRIX_NAMES,
    comment_lines,
    damping_dims,
    describe,
    flag_notes,
    fmt,
    grid_id,
)
from frfid.export.report_input import Conn, Param, ReportInput
from frfid.units import UnitSystem

Key = tuple[int, int]
"""(grid, component)."""
PSD_TOL = 1e-9


def patterns(conn: Conn, grid_map: Mapping[int, int]) -> list[tuple[Key, Key, float]]:
    """The connection's matrix terms ``(row, column, coefficient)`` over (grid, component), each symmetric pair
    once."""
    keys = [(grid_id(d.node, grid_map), DIRECTIONS.index(d.direction)) for d in conn.dofs]
    if conn.kind == "ground":
        return [(keys[0], keys[0], 1.0)]
    if conn.kind == "pair":
        a, b = keys
        return [(a, a, 1.0), (b, b, 1.0), (a, b, -1.0)]
    if conn.kind == "ground_coupling":
        return [(keys[0], keys[1], 1.0)]
    if conn.kind == "joint_coupling":
        ai, aj, bi, bj = keys
        return [(ai, aj, 1.0), (bi, bj, 1.0), (ai, bj, -1.0), (aj, bi, -1.0)]
    raise InputError(f"connection {conn.name}: unknown kind {conn.kind!r}")


def _damping_value(c: Conn, system: UnitSystem, damping: str, f_ref: float | None) -> tuple[Param, float] | None:
    """The connection's damping term in target units: viscous ``d`` or loss stiffness ``k''`` (structural)."""
    p, k = c.params.get("damping"), c.params["stiffness"]
    if "loss_factor" in c.params:
        eta = c.params["loss_factor"]
        if damping == "structural":
            return eta, eta.value * k.value * system.factor(k.dims)
        w = _omega(f_ref, c.name)
        return eta, eta.value * k.value / w * system.factor(damping_dims(k.dims))
    if p is None:
        return None
    if damping == "viscous":
        return p, p.value * system.factor(p.dims)
    return p, _omega(f_ref, c.name) * p.value * system.factor(k.dims)


def _omega(f_ref: float | None, name: str) -> float:
    if f_ref is None or not (f_ref > 0 and math.isfinite(f_ref)):
        raise InputError(f"connection {name}: converting its damping needs a frequency: give --reference-frequency HZ")
    return 2.0 * math.pi * f_ref


def dmig_cards(rep: ReportInput, groups: dict[str, list[Conn]], system: UnitSystem, damping: str,
               grid_map: Mapping[int, int], f_ref: float | None) -> tuple[str, list[str], int]:
    """The DMIG text of every group, header comments, and the number of matrix terms written."""
    K: dict[tuple[Key, Key], float] = {}
    D: dict[tuple[Key, Key], float] = {}
    comments: list[str] = []
    for name, conns in groups.items():
        comments.append(f"---- {name}: DMIG {MATRIX_NAMES['stiffness']} and "
                        f"{MATRIX_NAMES[damping]} terms of " + ", ".join(c.name for c in conns))
        for c in conns:
            if "stiffness" not in c.params:
                raise InputError(f"connection {c.name} has no stiffness: a DMIG needs the constant model")
            k = c.params["stiffness"]
            _term(K, c, k, k.value * system.factor(k.dims), "stiffness", system, grid_map, comments)
            dv = _damping_value(c, system, damping, f_ref)
            if dv is not None:
                _term(D, c, dv[0], dv[1], "viscous damping" if damping == "viscous" else "loss stiffness",
                      system, grid_map, comments, also=k if dv[0].key == "loss_factor" or damping == "structural"
                      else None)
    comments += _psd_warning(K)
    text = _matrix(MATRIX_NAMES["stiffness"], K) + _matrix(MATRIX_NAMES[damping], D)
    return comment_lines(comments) + text, [], len(K) + len(D)


def _term(M: dict[tuple[Key, Key], float], c: Conn, p: Param, value: float, what: str, system: UnitSystem,
          grid_map: Mapping[int, int], comments: list[str], also: Param | None = None) -> None:
    for q in (p, also) if also is not None else (p,):
        if q.status in LEFT_OUT:
            comments.append(f"LEFT OUT {c.name} {what}: {describe(q, system)}: " + "; ".join(q.notes or ("-",)))
            return
    terms = patterns(c, grid_map)
    comments.append(f"{c.name} {what} <- {describe(p, system)}; terms "
                    + ", ".join(f"({r[0]},{r[1]})-({s[0]},{s[1]}) {'+' if f > 0 else '-'}" for r, s, f in terms))
    for q in (p, also) if also is not None else (p,):
        comments.extend(flag_notes(q))
    for r, s, f in terms:
        key = (min(r, s), max(r, s))
        M[key] = M.get(key, 0.0) + f * value


def _psd_warning(K: dict[tuple[Key, Key], float]) -> list[str]:
    import numpy as np

    keys = sorted({k for pair in K for k in pair})
    if not keys:
        return []
    ix = {k: i for i, k in enumerate(keys)}
    A = np.zeros((len(keys), len(keys)))
    for (r, s), v in K.items():
        A[ix[r], ix[s]] = A[ix[s], ix[r]] = v
    d = np.sqrt(np.abs(np.diag(A)))
    d[d == 0] = 1.0
    ev = np.linalg.eigvalsh(A / np.outer(d, d))  # scaled: the same signs of eigenvalues (congruence)
    if ev.min() < -PSD_TOL * max(abs(ev.max()), 1.0):
        return [f"WARNING the stiffness matrix is not positive semi-definite (scaled eigenvalues {fmt(ev.min())} "
                f"... {fmt(ev.max())}): the model would be unstable; check the joint's estimates"]
    return []


def _matrix(name: str, M: dict[tuple[Key, Key], float]) -> str:
    """One symmetric DMIG: header, then one column card per column (rows at or above the diagonal)."""
    if not M:
        return ""
    out = card("DMIG", [name, 0, 6, 2, 0, None, None, None], True)
    cols = sorted({s for (_, s) in M})
    for col in cols:
        rows = sorted(r for (r, s) in M if s == col)
        fields: list[object] = [name, col[0], col[1], None]
        for r in rows:
            fields += [r[0], r[1], Double(M[(r, col)]), None]
        out += card("DMIG", fields, True)
    return out
