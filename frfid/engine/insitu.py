"""In-situ (inverse-substructuring) identification: joints from the assembled structure alone, no free state.

Split the assembled structure into side A and side B, coupled only through joints between nodes ``a`` (on A)
and ``b`` (on B). Its dynamic stiffness is ``blockdiag(Z_A, Z_B) + Z_J`` with the joint's ``Z_J`` non-zero only
over the joint DOFs. Reducing to the measured DOFs ``M`` eliminates the unmeasured ones (a Schur complement);
when every DOF through which A and B interact is measured, every eliminated DOF lies inside A or inside B and
couples to nothing on the other side, so the elimination changes only the A–A and B–B blocks. Hence the
off-diagonal block of the measured FRF matrix's inverse is the joint's own:

    [H_MM⁻¹]_{a_i b_j} = Z_J,{a_i b_j} = −(K_ij + jω C_ij)        (zero-length joint, x_a − x_b)

and every other A–B entry of ``H_MM⁻¹`` is zero. The diagonal blocks hold the substructures' condensed dynamic
stiffness plus the joint and cannot give the joint alone. The estimate uses the same weighted fit as the
standard method with the noise propagated through one inverse; the zero A–B entries no joint reaches are the
check of the condition: when a joint DOF (e.g. a rotation) is not measured, the elimination couples A and B
through it, those entries fill in and the joint entries are biased — frfid then refuses the estimate.

See docs/joints.md for the derivation and the rules for which DOF is on which side.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from frfid.dof import DOF
from frfid.engine.connections import Connection, Patterns, build_patterns, restrict
from frfid.engine.core import identify
from frfid.engine.identity import Identity
from frfid.engine.joints import UNMODELLED_CHI2
from frfid.engine.leftout import LeftOut
from frfid.engine.noise import second_difference_ratio
from frfid.engine.options import Options
from frfid.engine.result import Result
from frfid.engine.stiffness import (
    EXACT,
    Inverse,
    LineQuantities,
    invert,
    propagate,
    second_order_ratio,
    untouched_variances,
)
from frfid.errors import InputError
from frfid.frf import FRFData

CONDITION_CHI2 = 3.0
"""A–B entries away from the joint nodes with a median power (over lines) above this multiple of their
predicted noise: the in-situ condition fails (a joint DOF not measured, or the two sides coupled elsewhere); the
estimate is refused."""
CONDITION_RATIO = 1e-3
"""… and above this fraction of the joint entries' RMS (so that round-off on exact data never counts)."""


class InSitu(Identity):
    """The in-situ identity: joint entries from the off-diagonal block of ``H⁻¹`` over the sides' DOFs."""

    two_states = False  # one assembled measurement: no pair of states to swap or scale

    def __init__(self, side: dict[int, str], joint_nodes: set[int]) -> None:
        self.side = side
        self.joint_nodes = joint_nodes
        self._masks: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.other = LeftOut()
        """A–B entries away from the joint nodes (the in-situ condition: they must be noise)."""
        self.joint_extra = LeftOut()
        """Entries between the joint nodes that no joint pattern reaches (couplings the model lacks)."""

    def dof_sets(self, conn_dofs: list, check_dofs: list) -> tuple[list, list]:
        return conn_dofs, [d for d in check_dofs if d.node in self.side]

    def cross(self, dofs: Sequence[DOF]) -> np.ndarray:
        """``(m, m)`` mask of the entries between a DOF on side A and one on side B."""
        s = np.array([self.side.get(d.node, "") for d in dofs])
        return (s[:, None] != s[None, :]) & (s[:, None] != "") & (s[None, :] != "")

    def patterns(self, conns: Sequence[Connection], dofs: Sequence) -> Patterns:
        p = restrict(build_patterns(conns, dofs), self.cross(dofs), conns)
        at_joint = np.array([d.node in self.joint_nodes for d in dofs])
        both = at_joint[:, None] & at_joint[None, :]
        self._masks[id(p)] = (p.untouched & ~both, p.untouched & both)
        return p

    def lines(self, Hc: np.ndarray, Hf: np.ndarray, Uc: np.ndarray, Uf: np.ndarray, patterns: Patterns,
              check: Patterns, est: np.ndarray, inverse: Inverse = EXACT) -> LineQuantities:
        q = insitu_line_quantities(Hc, Uc, patterns, check, est, inverse)
        other, joint = self._masks[id(check)]
        Z, bad, _ = invert(Hc, inverse)
        for mask, store in ((other, self.other), (joint, self.joint_extra)):
            if mask.any():
                store.add(np.sum(np.abs(Z[:, mask]) ** 2, axis=1), untouched_variances(Z, Uc, mask).sum(axis=1),
                          bad | q.singular)
        return q


    def bias(self, Hc: np.ndarray, Hf: np.ndarray, bc: np.ndarray, bf: np.ndarray, patterns: Patterns,
             est: np.ndarray) -> np.ndarray:
        """The in-situ entries are those of the assembled state's own inverse: ``δ(H⁻¹) = −H⁻¹ δH H⁻¹``."""
        ix = np.ix_(est, est)
        Z, bad, _ = invert(Hc[:, ix[0], ix[1]])
        dZ = -np.matmul(np.matmul(Z, bc[:, ix[0], ix[1]]), Z)
        out = dZ[:, patterns.touched[:, 0], patterns.touched[:, 1]]
        out[bad] = 0.0
        return out


def insitu_line_quantities(H: np.ndarray, U: np.ndarray, patterns: Patterns, check: Patterns,
                           est: np.ndarray, inverse: Inverse = EXACT) -> LineQuantities:
    """Touched entries of ``H⁻¹`` (joint entries of the A–B block) and their noise propagated through the one
    inverse, for a chunk of lines (the in-situ counterpart of :func:`frfid.engine.stiffness.line_quantities`)."""
    whole = len(est) == H.shape[1]
    Z_all, bad_all, cond_all = invert(H, inverse)
    if whole:
        Z, He, Ue, bad, cond = Z_all, H, U, bad_all, cond_all
    else:
        ix = np.ix_(est, est)
        He, Ue = H[:, ix[0], ix[1]], U[:, ix[0], ix[1]]
        Z, bad, cond = invert(He, inverse)
    tk, tl = patterns.touched[:, 0], patterns.touched[:, 1]
    z = Z[:, tk, tl].copy()
    pq = patterns.cov_pairs
    quads = np.concatenate([np.column_stack([tk, tl, tk, tl]),
                            np.column_stack([tk[pq[:, 0]], tl[pq[:, 0]], tk[pq[:, 1]], tl[pq[:, 1]]]) if len(pq)
                            else np.zeros((0, 4), dtype=np.intp)])
    C = propagate(Z, Ue, quads)
    T = len(tk)
    var, cov = C[:, :T].real.copy(), C[:, T:].copy()
    entry_nl = second_order_ratio(Z, Ue, tk, tl)
    nonlin = np.einsum("nj,nji->n", (np.abs(Z) ** 2).sum(axis=1), Ue)
    ck, cl = check.touched[:, 0], check.touched[:, 1]
    touched_power = np.sum(np.abs(Z_all[:, ck, cl]) ** 2, axis=1)
    if check.untouched.any():
        uz = Z_all[:, check.untouched].copy()
        uv = untouched_variances(Z_all, U, check.untouched)
    else:
        uz, uv = np.zeros((len(z), 0), complex), np.zeros((len(z), 0))
    singular = bad
    uz[bad_all | bad] = 0.0
    uv[bad_all | bad] = 0.0
    touched_power[bad_all | bad] = 0.0
    untouched_power = np.sum(np.abs(uz) ** 2, axis=1)
    untouched_var = uv.sum(axis=1)
    for arr in (z, var, cov, nonlin, entry_nl):
        arr[singular] = 0.0
    r, k = second_difference_ratio(He, Ue)
    curv = np.nan_to_num(r) if k else np.full(len(z), np.nan)
    if k:
        curv[np.isnan(r) | singular] = np.nan
    return LineQuantities(z, var, cov, singular, cond, nonlin, entry_nl, curv, k, touched_power, untouched_power,
                          untouched_var, uz, uv, z.copy())  # one state: its inverse is the whole estimate


def sides(connections: Sequence[Connection], side_a: Sequence[int], side_b: Sequence[int],
          measured: Sequence[DOF]) -> tuple[dict[int, str], list[str]]:
    """Which side each node is on, and notices.

    Rule: the first node of every joint (``a`` of ``a:b``) is on side A, the second on side B; ``side_a`` and
    ``side_b`` add other nodes. A node on both sides is refused; measured nodes on neither side are left out
    of the check (a notice names them).
    """
    side: dict[int, str] = {}

    def put(node: int, s: str, why: str) -> None:
        if side.get(node, s) != s:
            raise InputError(f"node {node} is on both sides of the joint ({why}): the two sides must not share "
                             "a node")
        side[node] = s

    for c in connections:
        if c.kind not in ("pair", "joint_coupling"):
            raise InputError(f"--in-situ identifies joints between the two sides (--pair, --joint); {c.name} is "
                             "a connection to ground, which needs a free state")
        half = len(c.dofs) // 2
        for d in c.dofs[:half]:
            put(d.node, "A", f"joint {c.name}")
        for d in c.dofs[half:]:
            put(d.node, "B", f"joint {c.name}")
    for n in side_a:
        put(int(n), "A", "--side-a")
    for n in side_b:
        put(int(n), "B", "--side-b")
    notices = []
    left = sorted({d.node for d in measured} - set(side))
    if left:
        notices.append(f"in-situ: node(s) {', '.join(map(str, left))} on neither side (give --side-a / --side-b): "
                       "left out of the check of the in-situ condition")
    return side, notices


def check_directions(connections: Sequence[Connection], side: dict[int, str], measured: Sequence[DOF]) -> None:
    """Refuse when a joint node has a DOF measured that no joint connects while the other node of the joint
    measures none in that direction, or the reverse: the joint may act there, and the in-situ condition (every
    DOF through which the sides interact is measured) cannot hold."""
    have = set(measured)
    pairs = {(c.dofs[0].node, c.dofs[len(c.dofs) // 2].node) for c in connections}
    for a, b in sorted(pairs):
        dirs_a = {d.direction for d in have if d.node == a}
        dirs_b = {d.direction for d in have if d.node == b}
        odd = sorted((dirs_a ^ dirs_b) - {""})
        if odd:
            where = [f"{a if d in dirs_a else b}{d}+" for d in odd]
            other = [f"{b if d in dirs_a else a}{d}+" for d in odd]
            raise InputError(f"in-situ condition cannot be met: {', '.join(where)} measured but "
                             f"{', '.join(other)} not; every DOF through which the two sides interact must be "
                             "measured at both joint nodes (the diagonal blocks of the inverse cannot stand in)")


def identify_in_situ(assembled: FRFData, connections: Sequence[Connection], options: Options | None = None, *,
                     side_a: Sequence[int] = (), side_b: Sequence[int] = (),
                     progress: Callable[[int, int], None] | None = None, **overrides: Any) -> Result:
    """Identify joints from the assembled structure's FRFs alone.

    Parameters
    ----------
    assembled
        FRFs of the assembled structure at the joint DOFs on both sides (and any others).
    connections
        The joints' connections (pairs, joint couplings; :mod:`frfid.engine.joints`).
    options, **overrides
        The engine's options (:class:`frfid.engine.options.Options`; ``common_lines`` does not apply: one file).
    side_a, side_b
        Further node numbers on each side (the joints' own nodes are assigned by the rule in :func:`sides`).
    progress
        Called as ``progress(lines_done, lines_total)``.

    Returns
    -------
    Result
        As the standard method's, SI units per entry (N/m, N·m/rad, N/rad …).

    Raises
    ------
    InputError
        No joint given, a grounded connection, a node on both sides, a joint direction measured at one joint
        node only, or the A–B entries no joint reaches far larger than their noise (the in-situ condition is
        violated: a joint DOF, e.g. its rotation, is not measured, or the sides are coupled elsewhere).
    """
    if not connections:
        raise InputError("--in-situ needs the joints to identify (--pair A:B or --joint NODE:NODE)",
                         assembled.source)
    side, notices = sides(connections, side_a, side_b, assembled.dofs)
    check_directions(connections, side, assembled.dofs)
    opts = Options.build(Options.build(options, **overrides), common_lines=False)
    joint_nodes = {d.node for c in connections for d in c.dofs}
    ins = InSitu(side, joint_nodes)
    result = identify(assembled, assembled, connections, opts, identity=ins, progress=progress)
    used = result.per_line.used
    sc = result.diagnostics.get("screening_noise_scale") or {}
    s_frf = float(sc.get("frf_second_difference") or 0.0)  # the FRFs' own noise: a wrong model inflates the fit's
    s2 = (s_frf if s_frf > 0 else result.noise_scale) ** 2
    T = int(result.diagnostics.get("touched_entries") or 1)
    tpow = _joint_power(result) / T
    other = ins.other.statistic(used, tpow, s2)
    extra = ins.joint_extra.statistic(used, tpow, s2)
    if other is not None and other[0] > CONDITION_CHI2 and other[1] > CONDITION_RATIO:
        raise InputError(f"in-situ condition violated: entries of the FRF matrix's inverse between DOFs on the two "
                         f"sides away from the joint are {other[1]:.3g} of the joint entries' size and "
                         f"{other[0]:.3g}× what their noise explains (they must be 0): the sides interact through "
                         "a DOF that is not measured (e.g. the joint's rotation) or are coupled elsewhere, so the "
                         "joint estimate would be biased. Measure every joint direction, rotations included, at "
                         "both joint nodes, or check --side-a / --side-b", assembled.source)
    if extra is not None and extra[0] > UNMODELLED_CHI2 and extra[1] > CONDITION_RATIO:
        result.warnings.append(f"entries between the joint nodes that the joint model leaves out are "
                               f"{extra[1]:.3g} of the joint entries' size and {extra[0]:.3g}× their noise: the "
                               "joint has coupling terms the model lacks (try --joint-matrix full)")
    if other is None:
        notice = ("in-situ: no DOF away from the joint nodes is on a side, so the in-situ condition (every DOF "
                  "through which the sides interact measured) is checked only against the joint's directions; "
                  "give --side-a / --side-b with further measured nodes to check it from the data")
    else:
        notice = (f"in-situ: the inverse's entries between the sides away from the joint are {other[1]:.2g} of "
                  f"the joint entries' size ({other[0]:.2g}× their noise): the in-situ condition holds")
    result.notices = list(dict.fromkeys([*notices, notice, *result.notices]))  # the one file serves both roles
    result.diagnostics["in_situ"] = {
        "sides": {str(n): s for n, s in sorted(side.items())},
        "away_from_joint": None if other is None else {"chi2_median": other[0], "rms_ratio": other[1]},
        "joint_nodes_unmodelled": None if extra is None else {"chi2_median": extra[0], "rms_ratio": extra[1]},
        "limits": {"chi2_median": CONDITION_CHI2, "rms_ratio": CONDITION_RATIO}}
    return result


def _joint_power(result: Result) -> float:
    """Median over used lines of the joint entries' summed power, from the per-line estimates (|c|², SI)."""
    pl = result.per_line
    c2 = pl.stiffness**2 + (2 * np.pi * pl.frequency[:, None] * pl.damping) ** 2
    return float(np.median(c2[pl.used].sum(axis=1))) if pl.used.any() else 0.0
