"""What the exporters share: number text, ``$`` comment lines in ASCII, statuses, unit helpers."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping

from frfid.errors import InputError
from frfid.export.report_input import Param
from frfid.units import Dims, UnitSystem, parse_unit

MAX_ID = 99_999_999
"""Largest Nastran ID (8 digits)."""
LEFT_OUT = ("undetermined", "zero", "negative")
"""Parameter statuses that are not written as a card value (:mod:`frfid.export.nastran` notes)."""
STATUS_WORDS = {"undetermined": "not determined", "zero": "consistent with 0", "negative": "not positive",
                "weak": "weakly determined", "ok": "ok"}
MATRIX_NAMES = {"stiffness": "FRFIDK", "viscous": "FRFIDB", "structural": "FRFIDK4"}
"""DMIG names (≤ 8 characters) and the case-control matrices they are for: K2GG, B2GG, K4GG."""
COMMENT_WIDTH = 78
ASCII = {"·": "*", "²": "^2", "³": "^3", "±": "+/-", "χ": "chi", "ρ": "rho", "−": "-", "η": "eta", "τ": "tau",
         "α": "alpha", "ω": "w", "×": "x", "≤": "<=", "≥": ">=", "∞": "inf", "θ": "theta", "–": "-", "—": "-",
         "…": "...", "°": "deg", "µ": "u", "μ": "u", "′": "'", "″": "''", "→": "->", "≈": "~", "√": "sqrt",
         "Δ": "d", "σ": "sigma", "ν": "nu", "₀": "0", "∞ ": "inf "}
"""Non-ASCII characters of frfid's messages and units, spelled in ASCII for a deck (solvers read ASCII)."""


def ascii_text(text: str) -> str:
    """``text`` in ASCII: :data:`ASCII` spellings, anything else as ``?``."""
    for a, b in ASCII.items():
        text = text.replace(a, b)
    return text.encode("ascii", "replace").decode("ascii")


def comment_lines(lines: list[str]) -> str:
    """``$`` comment lines, each wrapped to :data:`COMMENT_WIDTH` columns (continued lines indented)."""
    out = []
    for line in lines:
        for i, part in enumerate(textwrap.wrap(ascii_text(line), COMMENT_WIDTH - 2 - 4) or [""]):
            out.append("$ " + ("    " if i else "") + part)
    return "\n".join(out) + "\n" if out else ""


def fmt(x: float | None) -> str:
    """A number for a comment: 10 significant digits (the report's), ``none`` for None or NaN."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "none"
    return f"{x:.10g}"


def damping_dims(k_dims: Dims) -> Dims:
    """The dimensions of the viscous damping that goes with a stiffness of ``k_dims`` (one more second)."""
    length, angle, force, t, mass = k_dims
    return (length, angle, force, t + 1, mass)


def report_factor(p: Param) -> float:
    """SI per unit of the report's label of ``p``."""
    m = parse_unit(p.unit)
    return m.si if m is not None else 1.0


def describe(p: Param, system: UnitSystem) -> str:
    """``key value unit (report: value unit), interval [...], status ...`` for a comment."""
    f = system.factor(p.dims)
    ci = f"{fmt(p.ci[0] * f)}, {fmt(p.ci[1] * f)}" if p.ci else "none"
    return (f"{p.key} {fmt(p.value * f)} {system.label(p.dims)} (report: {fmt(p.value / report_factor(p))} "
            f"{p.unit}), interval [{ci}], status {STATUS_WORDS.get(p.status, p.status)}"
            + ("" if p.reliable else ", interval NOT reliable"))


def flag_notes(p: Param) -> list[str]:
    """The WARNING comments a written value carries (weakly determined, interval not reliable)."""
    if p.status == "weak":
        return [f"WARNING {p.key} is weakly determined: " + "; ".join(p.notes)]
    if not p.reliable:
        return [f"WARNING {p.key}: interval not reliable: " + "; ".join(p.notes)]
    return []


def grid_id(node: int, grid_map: Mapping[int, int]) -> int:
    """The FE grid ID of a test node (``grid_map``, else the node number).

    Raises
    ------
    InputError
        When it is not a valid Nastran ID.
    """
    g = int(grid_map.get(node, node))
    if not 0 < g <= MAX_ID:
        raise InputError(f"grid ID {g} (test node {node}) is not in 1..{MAX_ID}: map it with --grid NODE=GRID")
    return g
