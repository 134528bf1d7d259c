"""Connections found from the data, when several free states (substructures) are given and no connection is.

Grounding every DOF is the wrong default for substructures measured separately: the connection between them acts
on ``Zc``'s entries between the substructures, which a grounded model leaves untouched. Instead, every candidate
the data could show — a connection to ground at every common DOF and one between every pair of DOFs on different
substructures (same direction) — is fitted jointly; those with a parameter significantly non-zero are kept and
fitted again alone.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from frfid.dof import DOF
from frfid.engine.connections import Connection
from frfid.engine.result import Result
from frfid.errors import InputError
from frfid.frf import FRFData

DISCOVER_Z = 5.0
"""A candidate is kept when one of its parameters is this many standard errors from 0 (with ~10 candidates and
two parameters each, a false discovery from noise alone has probability ~1e-5)."""
MAX_CANDIDATES = 60
"""More candidates than this: refuse and ask for the connections (the joint fit would be too weak)."""


def candidates(connected: FRFData, frees: Sequence[FRFData]) -> list[Connection]:
    """Grounded connections at every DOF both states share, and pairs across substructures in one direction."""
    cdofs = set(connected.dofs)
    home: dict[DOF, int] = {}
    for k, f in enumerate(frees):
        for d in f.dofs:
            if d in cdofs:
                home.setdefault(d.positive(), k)
    dofs = list(home)
    out = [Connection.ground(d) for d in dofs]
    for i, a in enumerate(dofs):
        for b in dofs[i + 1:]:
            if home[a] != home[b] and a.direction == b.direction:
                out.append(Connection.pair(a, b))
    return out


def discover(connected: FRFData, frees: Sequence[FRFData], run: Callable[[list[Connection]], Result],
             ) -> tuple[Result, list[str]]:
    """Identify with the connections the data show.

    Parameters
    ----------
    connected, frees
        The states (several free datasets: separately measured substructures).
    run
        Identifies with a given list of connections.

    Returns
    -------
    result, warnings
        The result with the connections found, and a warning saying what was found and how to state it.

    Raises
    ------
    InputError
        Too many candidates, or none significant: the user is asked to give the connections.
    """
    cands = candidates(connected, frees)
    hint = "give them with --pair A:B (between substructures) and --ground DOF"
    if not cands:
        raise InputError(f"no connection given and no DOF is shared by the states: {hint}", connected.source)
    if len(cands) > MAX_CANDIDATES:
        raise InputError(f"no connection given, and {len(cands)} candidate connections between the "
                         f"{len(frees)} substructures are too many to find from the data: {hint}", connected.source)
    trial = run(cands)
    keep = []
    for cr in trial.connections:
        sig = [abs(v.value) > DISCOVER_Z * v.std_error for k, v in cr.parameters.items()
               if k in ("stiffness", "damping") and v.std_error > 0 and v.std_error != float("inf")]
        if any(sig):
            keep.append(cr.connection)
    if not keep:
        raise InputError("no connection given, and no connection between or on the substructures stands out of "
                         f"the noise: {hint}", connected.source)
    result = run(keep)
    opts = " ".join(f"--pair {c.name}" if c.kind == "pair" else f"--ground {c.name}" for c in keep)
    msg = (f"no connection was given: found from the data (significant entries of Zc among {len(cands)} "
           f"candidates): {', '.join(c.name for c in keep)}; state them to fix the model: {opts}")
    return result, [msg]
