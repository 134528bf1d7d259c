"""Stage 1 of an identification: the states aligned on common lines, the connections and the DOF sets."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfid.dof import DOF
from frfid.engine.connections import Connection, Patterns
from frfid.engine.identity import Identity
from frfid.engine.inputs import State, align, dof_sets, names
from frfid.engine.options import Options
from frfid.engine.stiffness import EXACT, Inverse
from frfid.errors import InputError
from frfid.frf import FRFData


@dataclass
class Problem:
    """What is identified from what: the aligned states, the connections and the DOF sets.

    Attributes
    ----------
    connected, frees
        The datasets as given (for messages and the set-up checks on their own FRFs).
    conn, fr
        The connected and the free state aligned on the lines they share (:class:`frfid.engine.inputs.State`).
    connections
        The connections to identify, in the result's order.
    dofs
        The estimation DOF set (the connections' DOFs first; every complete DOF with ``extra_dofs``).
    check_dofs
        Every DOF complete in both states: the set the untouched-entry check (topology) works on.
    patterns, check
        The connections' patterns over ``dofs`` and over ``check_dofs``.
    identity
        The identity that forms the per-line quantities.
    frequency
        Hz, every aligned line (the connected dataset's lines).
    notices
        The readers' and the alignment's notices.
    """

    connected: FRFData
    frees: list[FRFData]
    conn: State
    fr: State
    connections: list[Connection]
    dofs: list[DOF]
    check_dofs: list[DOF]
    patterns: Patterns
    check: Patterns
    identity: Identity
    frequency: np.ndarray
    notices: list[str]
    inverse: Inverse = EXACT
    """How the states are inverted (:class:`frfid.engine.stiffness.Inverse`)."""

    @property
    def omega(self) -> np.ndarray:
        """rad/s, every aligned line."""
        return 2.0 * np.pi * self.frequency

    @property
    def source(self) -> str:
        """The connected file (errors about the run name it)."""
        return self.connected.source


def prepare(connected: FRFData, frees: Sequence[FRFData], connections: Sequence[Connection] | None,
            options: Options, identity: Identity) -> Problem:
    """Align the states, choose the connections (default: grounded at every DOF both states share) and the DOF
    sets.

    Raises
    ------
    InputError
        No DOF measured in both states, no connection, a connection listed twice, a connection DOF not measured
        in a state (:func:`frfid.engine.inputs.dof_sets`), grids that differ.
    """
    notices = [n for ds in (connected, *frees) for n in ds.notices]
    conn, fr, align_notices = align(connected, list(frees), options.common_lines)
    notices += align_notices
    free_dofs = set(fr.dofs)
    common = [d for d in conn.dofs if d in free_dofs]
    if not common:
        raise InputError(f"no DOF is measured in both states (connected: {names(conn.dofs)}; free {fr.source}: "
                         f"{names(fr.dofs)})", connected.source)
    conns = [Connection.ground(d) for d in common] if connections is None else list(connections)
    if not conns:
        raise InputError("no connection to identify")
    _refuse_duplicates(conns)
    conn_dofs, check_dofs = identity.dof_sets(*dof_sets(conn, fr, conns))
    dofs = check_dofs if options.extra_dofs else conn_dofs
    return Problem(connected, list(frees), conn, fr, conns, dofs, check_dofs, identity.patterns(conns, dofs),
                   identity.patterns(conns, check_dofs), identity, connected.frequency[conn.index[0]], notices,
                   Inverse.parse(options.inverse))


def _refuse_duplicates(conns: Sequence[Connection]) -> None:
    """The same pattern twice (11Z+:21Z+ and 21Z+:11Z+ are one spring) cannot be told apart."""
    seen: dict[tuple[str, frozenset], str] = {}
    for c in conns:
        key = (c.kind, frozenset(c.dofs))
        if key in seen:
            same = "" if seen[key] == c.name else f" (as {seen[key]} and as {c.name}: the same connection)"
            raise InputError(f"connection {c.name} is listed twice{same}")
        seen[key] = c.name
