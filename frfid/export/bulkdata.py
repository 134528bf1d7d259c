"""Nastran bulk-data cards in fixed format: small field (8 characters) or large field (16, ``*`` continuation).

A card is its name and a list of fields (int, float, str or None for blank), numbered as in the Quick
Reference Guide's small-field layout: fields 2–9 of the first line, then 8 per continuation line. The same list
is written in large field as 4 fields per line (each pair of large-field lines is one small-field line), so a
card's meaning does not depend on the format.

Notes
-----
A real is written in the shortest text that reads back as the same double where the field allows it, else with
as many significant digits as fit: Nastran's exponent form without ``E`` (``1.2345678+5``). In 8 characters
that is 5 to 6 significant digits (relative error up to 5e-6); in 16 characters 11 to 12 (≤ 5e-12).
:func:`fits_small` tells whether every real of a deck round-trips to :data:`ROUND_TRIP` in 8 characters; the deck
is written in large field otherwise. Continuation lines have blank continuation fields (implicit continuation,
read by MSC, NX/Simcenter, Optistruct and pyNastran).
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class Double(float):
    """A real written in double-precision form (``1.2345678901D+05``), as DMIG entries of TIN = 2 are."""


Field = int | float | str | None
ROUND_TRIP = 1e-9
"""Relative error a written real may have for a deck to stay in small field (the values are the report's
10-significant-digit estimates; a large field keeps ≤ 5e-12)."""


def real_text(x: float, width: int) -> str:
    """``x`` as a Nastran real in at most ``width`` characters (with a decimal point): the shortest text that
    reads back as exactly ``x`` when one fits, else the closest that fits.

    Raises
    ------
    ValueError
        For a non-finite value (Nastran has none).
    """
    if not math.isfinite(x):
        raise ValueError(f"{x!r} cannot be written as a Nastran real")
    if x == 0.0:
        return "0."
    x = float(x)
    cands = [t for t in _candidates(x) if len(t) <= width]
    if not cands:
        raise ValueError(f"{x!r} does not fit in {width} characters")
    # the closest; among equals positional (300000.) before exponent form (3.+5), then the shortest
    return min(cands, key=lambda t: (abs(_read(t) - x), any(c in t[1:] for c in "+-"), len(t)))


def double_text(x: float, width: int) -> str:
    """``x`` in double-precision form ``-1.234567890D+05`` with as many digits as ``width`` allows."""
    if not math.isfinite(x):
        raise ValueError(f"{x!r} cannot be written as a Nastran real")
    for digits in range(16, -1, -1):
        text = f"{x:.{digits}E}".replace("E", "D")
        if len(text) <= width:
            return text
    raise ValueError(f"{x!r} does not fit in {width} characters")


def _candidates(x: float) -> list[str]:
    """Texts of ``x``: exponent form without ``E`` (``1.25+3``) and positional (``1250.``), 0–16 digits."""
    out = []
    for digits in range(17):
        mant, exp = f"{x:.{digits}e}".split("e")
        e = int(exp)
        out.append((mant if "." in mant else mant + ".") + (f"+{e}" if e >= 0 else f"{e}"))
        if 1e-4 <= abs(x) < 1e17:
            text = f"{x:.{digits}f}"
            out.append(text if "." in text else text + ".")
    return out


def _read(text: str) -> float:
    """A Nastran real read back (``1.25+3`` = 1250.0)."""
    t = text.strip()
    t = t.replace("D", "E").replace("d", "e")
    for i in range(len(t) - 1, 0, -1):
        if t[i] in "+-" and t[i - 1] not in "eE":
            return float(t[:i] + "e" + t[i:])
    return float(t)


def fits_small(values: Sequence[float], tol: float = ROUND_TRIP) -> bool:
    """True when every value reads back from 8 characters within relative error ``tol``."""
    for v in values:
        if v == 0.0:
            continue
        if abs(_read(real_text(v, 8)) - v) > tol * abs(v):
            return False
    return True


def field_text(v: Field, width: int) -> str:
    """One field, left-justified (blank for None)."""
    if v is None:
        return " " * width
    if isinstance(v, bool):
        raise TypeError("a bool is not a Nastran field")
    if isinstance(v, int):
        text = str(v)
    elif isinstance(v, Double):
        text = double_text(float(v), width)  # all 16 characters: a D exponent costs 4 of them
    elif isinstance(v, float):
        text = real_text(v, width - 1 if width > 8 else width)  # a large field keeps a blank between numbers
    else:
        text = str(v)
    if len(text) > width:
        raise ValueError(f"field {text!r} is wider than {width} characters")
    return text.ljust(width)


def card(name: str, fields: Sequence[Field], large: bool) -> str:
    """A card in small-field (8 per line) or large-field (``NAME*``, 4 × 16 per line) format, newline-ended;
    trailing blank fields and empty continuation lines are dropped."""
    fields = list(fields)
    while fields and fields[-1] is None:
        fields.pop()
    per, width = (4, 16) if large else (8, 8)
    head = (name + "*") if large else name
    lines = []
    for start in range(0, max(len(fields), 1), per):
        chunk = fields[start:start + per]
        lead = head if start == 0 else ("*" if large else "")
        lines.append((lead.ljust(8) + "".join(field_text(v, width) for v in chunk)).rstrip())
    if large and len(lines) % 2:  # a large-field card ends on a whole small-field line
        lines.append("*")
    return "\n".join(lines) + "\n"
