"""Units per DOF: what each FRF entry and each identified parameter is measured in, from the DOFs' kinds.

A DOF is a *translation* (``X``, ``Y``, ``Z``: a length), a *rotation* (``RX``, ``RY``, ``RZ``: an angle) or a
*scalar* (no direction; treated like a translation). A file's :class:`~frfid.units.Units` name its unit
system: the response unit of translations (``in``, ``m/s^2``, ``g`` …) and the force unit, and — for files with
rotational DOFs — the angle unit (``rad`` unless the file says otherwise) and the moment unit (the force unit
times the length unit unless the file says otherwise). Every entry ``H_ij`` then has its own unit: response of
DOF ``i``'s kind (length or angle, differentiated for mobility and accelerance) over excitation of DOF ``j``'s
kind (force or moment), e.g. ``m/N``, ``rad/N``, ``m/(N·m)``, ``rad/(N·m)``. Every label is parsed against the
one unit table (:mod:`frfid.units`); this module only decides *which* label an entry has.

Identified parameters take the units of the dynamic-stiffness entry they sit in (excitation of the row DOF over
response of the column DOF): N/m between translations, N·m/rad between rotations, N/rad for a coupling between
a translation and a rotation (the force per radian, which equals the moment per metre); damping and mass add
``s`` and ``s^2``.

Example
-------
>>> from frfid.units import make_units
>>> u = make_units("in", "lbf", "receptance")
>>> entry_label(u, "rotation", "rotation", "receptance")
'rad/(lbf·in)'
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from frfid.dof import DOF
from frfid.units import QUANTITY_TIME_POWER, Units, parse_unit, response_unit

KINDS: tuple[str, ...] = ("translation", "rotation", "scalar")
"""DOF kinds."""


def dof_kind(dof: DOF) -> str:
    """``"translation"`` (X, Y, Z), ``"rotation"`` (RX, RY, RZ) or ``"scalar"`` (no direction)."""
    if not dof.direction:
        return "scalar"
    return "rotation" if dof.direction.startswith("R") else "translation"


def angle_unit(units: Units) -> str:
    """The file's angle unit (``rad`` unless it says otherwise)."""
    return getattr(units, "angle", "") or "rad"


def moment_unit(units: Units) -> str | None:
    """The file's moment unit: as stated, else force × length (``lbf·in``); None when no length is known."""
    stated = getattr(units, "moment", "") or ""
    if stated:
        return stated
    if units.length and units.force and units.force != "unknown":
        return f"{units.force}·{units.length}"
    return None


def response_label(units: Units, kind: str, quantity: str) -> str | None:
    """Unit of the response at a DOF of ``kind`` for ``quantity`` (``in/s^2``; ``rad/s^2`` at a rotation)."""
    if kind == "rotation":
        return response_unit(angle_unit(units), quantity)
    return units.response


def excitation_label(units: Units, kind: str) -> str | None:
    """Unit of the excitation at a DOF of ``kind``: the force unit, or the moment unit at a rotation."""
    return moment_unit(units) if kind == "rotation" else units.force


def entry_label(units: Units, response_kind: str, excitation_kind: str, quantity: str) -> str:
    """The unit of one FRF entry, e.g. ``in/lbf``, ``rad/lbf``, ``in/(lbf·in)``, ``rad/(lbf·in)``."""
    r = response_label(units, response_kind, quantity) or "unknown"
    e = excitation_label(units, excitation_kind) or "unknown"
    return f"{r}/({e})" if any(c in e for c in "·*/ ") else f"{r}/{e}"


def entry_factor(units: Units, response_kind: str, excitation_kind: str, quantity: str) -> float | None:
    """Factor taking an entry from the file's units to SI (m or rad, per N or N·m, over s^p).

    Translation/translation entries use ``units.to_si`` exactly (bit-identical to files without rotations);
    entries at a rotation parse their own labels. None when a label is not recognised or of the wrong kind;
    1 when the file's units are unknown (values are left as in the file).
    """
    if not units.known:
        return 1.0
    if response_kind != "rotation" and excitation_kind != "rotation":
        return units.to_si
    r_label, e_label = response_label(units, response_kind, quantity), excitation_label(units, excitation_kind)
    if not r_label or not e_label:
        return None
    r, e = parse_unit(r_label), parse_unit(e_label)
    want_r = (0, 1) if response_kind == "rotation" else (1, 0)
    want_e = "moment" if excitation_kind == "rotation" else "force"
    if r is None or e is None or (r.dims[0], r.dims[1]) != want_r or r.dims[2] != 0 or e.kind != want_e:
        return None
    if -r.dims[3] != QUANTITY_TIME_POWER[quantity]:
        return None
    return r.si / e.si


def has_rotations(dofs: Sequence[DOF]) -> bool:
    return any(dof_kind(d) == "rotation" for d in dofs)


def factor_matrix(units: Units, responses: Sequence[DOF], references: Sequence[DOF],
                  quantity: str) -> tuple[np.ndarray, list[str]]:
    """Per-entry factors file → SI, shape ``(n_resp, n_ref)``, and the entry units that could not be resolved.

    Returns
    -------
    factors, problems
        ``problems`` names each unresolvable unit (e.g. ``"rad/(lbf·?)"``); their factors are NaN.
    """
    kinds_r = [dof_kind(d) for d in responses]
    kinds_c = [dof_kind(d) for d in references]
    cache: dict[tuple[str, str], float | None] = {}
    out = np.empty((len(responses), len(references)))
    problems: list[str] = []
    for i, kr in enumerate(kinds_r):
        for j, kc in enumerate(kinds_c):
            key = (kr, kc)
            if key not in cache:
                cache[key] = entry_factor(units, kr, kc, quantity)
                if cache[key] is None:
                    problems.append(entry_label(units, kr, kc, quantity))
            f = cache[key]
            out[i, j] = np.nan if f is None else f
    return out, problems


def uniform(units: Units, responses: Sequence[DOF], references: Sequence[DOF]) -> bool:
    """True when every entry converts with ``units.to_si`` alone (no rotational DOF, or unknown units)."""
    return not units.known or not (has_rotations(responses) or has_rotations(references))


def si_factors(units: Units, responses: Sequence[DOF], references: Sequence[DOF],
               quantity: str) -> tuple[float | np.ndarray, list[str]]:
    """The factor(s) file → SI of an FRF matrix: ``units.to_si`` when it serves every entry (:func:`uniform`),
    else the per-entry ``(n_resp, n_ref)`` matrix of :func:`factor_matrix`.

    Returns
    -------
    factors, problems
        A float or the matrix, and the entry units that could not be resolved (always empty for a float).
    """
    if uniform(units, responses, references):
        return units.to_si, []
    return factor_matrix(units, responses, references, quantity)


# ---------------------------------------------------------------------- parameters
def entry_kind(row: DOF, col: DOF) -> str:
    """``"translation"``, ``"rotation"`` or ``"coupling"``: the kind of a dynamic-stiffness entry."""
    a, b = dof_kind(row) == "rotation", dof_kind(col) == "rotation"
    if a and b:
        return "rotation"
    return "coupling" if a or b else "translation"


SI_PARAMETER_UNITS: dict[str, dict[str, str]] = {
    "translation": {"stiffness": "N/m", "damping": "N s/m", "mass": "kg", "loss_factor": "1"},
    "rotation": {"stiffness": "N·m/rad", "damping": "N·m·s/rad", "mass": "N·m·s^2/rad", "loss_factor": "1"},
    "coupling": {"stiffness": "N/rad", "damping": "N·s/rad", "mass": "N·s^2/rad", "loss_factor": "1"},
}
"""SI unit of each parameter by entry kind (a rotational mass term is a rotary inertia, kg·m²/rad)."""


def parameter_units(kind: str, units: Units | None = None) -> dict[str, tuple[str, float]]:
    """Unit label and factor (SI value = reported value × factor) of each parameter for an entry kind.

    Parameters
    ----------
    kind
        ``"translation"``, ``"rotation"`` or ``"coupling"`` (:func:`entry_kind`).
    units
        Report in these file units (force, length, angle, moment); None: SI.
    """
    if units is None:
        return {p: (label, 1.0) for p, label in SI_PARAMETER_UNITS[kind].items()}
    from frfid.units import force_factor, length_factor

    force, length, angle = units.force, units.length or "", angle_unit(units)
    ff, lf = force_factor(force), length_factor(length) if length else None
    af_m = parse_unit(angle)
    af = af_m.si if af_m is not None and af_m.kind == "angle" else None
    moment = moment_unit(units)
    mm = parse_unit(moment) if moment else None
    mf = mm.si if mm is not None and mm.kind == "moment" else None
    if kind == "translation":
        top, bottom, tf, bf = force, length, ff, lf
    elif kind == "rotation":
        top, bottom, tf, bf = moment, angle, mf, af
    else:
        top, bottom, tf, bf = force, angle, ff, af
    if tf is None or bf is None or not top or not bottom:
        return parameter_units(kind)
    k = tf / bf
    s = " s" if kind == "translation" else "·s"
    return {"stiffness": (f"{top}/{bottom}", k), "damping": (f"{top}{s}/{bottom}", k),
            "mass": (f"{top}{s}^2/{bottom}", k), "loss_factor": ("1", 1.0)}
