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
    ignored
        Every DOF of the files the run does not use, and why (``{dof name: reason}``).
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
    ignored: dict[str, str]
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
    raw = dof_sets(conn, fr, conns)
    conn_dofs, check_dofs = identity.dof_sets(*raw)
    dofs = check_dofs if options.extra_dofs else conn_dofs
    ignored = ignored_dofs(conn, fr, check_dofs, raw[1])
    one_state = [d for d, why in ignored.items() if "state only" in why]
    if one_state:
        notices.append(f"not used, as the connections given do not reach them: "
                       f"{', '.join(f'{d} ({ignored[d]})' for d in one_state)}")
    return Problem(connected, list(frees), conn, fr, conns, dofs, check_dofs, identity.patterns(conns, dofs),
                   identity.patterns(conns, check_dofs), identity, connected.frequency[conn.index[0]], notices,
                   ignored, Inverse.parse(options.inverse))


def one_state_dofs(connected: FRFData, frees: Sequence[FRFData]) -> tuple[list[DOF], list[DOF]]:
    """The DOFs measured in the connected state only, and those measured in the free state(s) only."""
    free = {d for f in frees for d in f.dofs}
    conn = set(connected.dofs)
    return [d for d in connected.dofs if d not in free], [d for f in frees for d in f.dofs if d not in conn]


def refuse_one_state(connected: FRFData, frees: Sequence[FRFData]) -> None:
    """With the default connections (no connection given), a DOF measured in one state only is an error naming
    it: grounding every shared DOF would leave it out silently, and a connection at it would be missed (its
    stiffness then lands on its neighbours)."""
    conn_only, free_only = one_state_dofs(connected, frees)
    if (not conn_only and not free_only) or len(conn_only) == len(connected.dofs):
        return  # nothing in one state only, or nothing shared (prepare says that)
    free_src = " + ".join(f.source for f in frees)
    if conn_only:
        what, src = f"{names(conn_only)} {'is' if len(conn_only) == 1 else 'are'} measured in the connected state " \
                    f"only, not in the free state ({free_src})", connected.source
    else:
        what, src = f"{names(free_only)} {'is' if len(free_only) == 1 else 'are'} measured in the free state only, " \
                    "not in the connected state", free_src
    raise InputError(f"{what}: with no connection given frfid grounds one at every DOF both states share and would "
                     "ignore it (a connection there would be missed and its stiffness land on its neighbours); "
                     "measure it in both states, or name the connections (--ground, --pair, --joint) to identify "
                     "without it", src)


def ignored_dofs(conn: State, fr: State, used: Sequence[DOF], complete: Sequence[DOF] = ()) -> dict[str, str]:
    """Every DOF of either state outside ``used`` (the DOF set the run forms its matrices over), with why
    (``complete``: the DOFs complete in both states, before the identity chose its set)."""
    out: dict[str, str] = {}
    used_set, conn_set, free_set = set(used), set(conn.dofs), set(fr.dofs)
    for d in [*conn.dofs, *[x for x in fr.dofs if x not in conn_set]]:
        if d in used_set:
            continue
        if d not in free_set:
            out[d.name] = "measured in the connected state only"
        elif d not in conn_set:
            out[d.name] = "measured in the free state only"
        elif d in complete:
            out[d.name] = "outside the DOF set this estimator uses (in situ: on neither side)"
        else:
            out[d.name] = "its FRFs with the connection DOFs are not all measured in both states"
    return out


def _refuse_duplicates(conns: Sequence[Connection]) -> None:
    """The same pattern twice (11Z+:21Z+ and 21Z+:11Z+ are one spring) cannot be told apart."""
    seen: dict[tuple[str, frozenset], str] = {}
    for c in conns:
        key = (c.kind, frozenset(c.dofs))
        if key in seen:
            same = "" if seen[key] == c.name else f" (as {seen[key]} and as {c.name}: the same connection)"
            raise InputError(f"connection {c.name} is listed twice{same}")
        seen[key] = c.name
