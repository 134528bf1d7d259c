"""Numbers for people: an estimate and its interval, rounded the way a test report rounds them.

The rule (one place, used by the terminal table and the HTML report):

- the interval half-width is rounded to **2 significant digits**, and the value to the **same decimal place**
  (``199.8934 ± 0.3769`` → ``199.89 ± 0.38``);
- a value never shows more than :data:`MAX_DIGITS` significant digits; a half-width too small to show at that
  precision is written ``<`` one unit of the last digit shown (``1000.00 ± <0.01``: exact data);
- **one scale per column**: every cell of a column is in the same unit, chosen from the column's largest
  magnitude. SI units built on the newton or the kilogram take an SI prefix (``kN/m``, ``MN/m``, ``kN s/m``,
  ``g``); other units (``lbf/in``) keep their name and take a power-of-ten factor in the unit label
  (``×10⁻¹⁵ lbf s/in``) only when the column's magnitude is outside 10⁻³ … 10⁵; a dimensionless quantity (the
  report's unit ``1``: loss factor, fractional order) is shown without a unit (``""``, or ``×10⁻⁶`` alone);
- fixed-point notation always (never ``1.9989e+05``), an ASCII ``-`` for negative values, never ``-0``.

Machine outputs (JSON, CSV) keep full precision; this module is for reading.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

MAX_DIGITS = 6
"""Most significant digits a value is shown with (the interval decides fewer when it is wider)."""
HALF_DIGITS = 2
"""Significant digits of the interval half-width."""

_PREFIXES = {-12: "p", -9: "n", -6: "µ", -3: "m", 0: "", 3: "k", 6: "M", 9: "G", 12: "T"}
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
PLAIN_RANGE = (1e-3, 1e5)
"""Magnitudes a unit without SI prefixes is shown at as it is (outside: a ×10ⁿ factor in the label)."""


@dataclass(frozen=True)
class Scale:
    """How a column is shown: values are divided by ``factor`` and labelled ``unit``."""

    factor: float
    unit: str


def _engineering_exponent(magnitude: float) -> int:
    """The multiple of 3 that puts ``magnitude`` in [1, 1000)."""
    if not (magnitude > 0 and math.isfinite(magnitude)):
        return 0
    return 3 * math.floor(math.log10(magnitude) / 3 + 1e-12)


def _prefixable(unit: str) -> str | None:
    """The unit's form with a ``{}`` where an SI prefix goes, or None when it takes no prefix."""
    if unit == "kg":
        return "{}g"
    if unit == "N" or unit.startswith(("N/", "N ")):
        return "{}" + unit
    return None


def choose_scale(unit: str, magnitudes: Sequence[float | None]) -> Scale:
    """The display unit of a column whose cells have these magnitudes (values and half-widths, any sign).

    Parameters
    ----------
    unit
        The column's unit as reported (``N/m``, ``N s/m``, ``kg``, ``lbf/in``, ``1`` …).
    magnitudes
        Numbers the column shows; None and non-finite entries are ignored.
    """
    if unit == "1":
        unit = ""  # dimensionless: no unit shown
    finite = [abs(m) for m in magnitudes if m is not None and math.isfinite(m) and m != 0]
    top = max(finite) if finite else 0.0
    pattern = _prefixable(unit)
    if pattern is not None:
        base = 1e-3 if unit == "kg" else 1.0  # kg = 10³ g: prefixes go on the gram
        exp = min(max(_engineering_exponent(top / base), -12), 12)
        if unit == "kg" and exp == 6:
            return Scale(1e3, "t")
        return Scale(base * 10.0 ** exp, pattern.format(_PREFIXES[exp]))
    if top == 0 or PLAIN_RANGE[0] <= top < PLAIN_RANGE[1]:
        return Scale(1.0, unit)
    exp = _engineering_exponent(top)
    label = f"×10{str(exp).translate(_SUPERSCRIPT)}"
    return Scale(10.0 ** exp, label if unit == "" else f"{label} {unit}")


def column_label(name: str, unit: str) -> str:
    """A column header: ``name [unit]``, or the name alone for a dimensionless column (display unit ``""``)."""
    return f"{name} [{unit}]" if unit else name


def _fixed(x: float, decimals: int) -> str:
    if decimals >= 0:
        text = f"{x:.{decimals}f}"
    else:
        text = f"{round(x, decimals):.0f}"
    if text.lstrip("-").strip("0.") == "":
        text = text.lstrip("-")  # no "-0" or "-0.00"
    return text


def _decimals_for_half(half: float) -> int:
    """Decimal places that show ``half`` with :data:`HALF_DIGITS` significant digits (after rounding)."""
    d = HALF_DIGITS - 1 - math.floor(math.log10(half))
    if round(half, d) >= 10.0 ** (HALF_DIGITS - d):  # 9.96 -> 10.0: one digit too many after rounding
        d -= 1
    return d


def value_and_half(value: float, half: float | None) -> tuple[str, str]:
    """``value`` and its interval half-width as two strings, rounded together (same scale, no unit).

    A half-width that is None or not finite (no interval: the parameter is not determined, its standard error
    infinite) gives ``"∞"`` and the value to :data:`MAX_DIGITS` - 1 significant digits. Examples:
    ``(199.8934, 0.37693)`` → ``("199.89", "0.38")``; ``(1000.0, 1.6e-10)`` → ``("1000.00", "<0.01")``;
    ``(5.84, 687.4)`` → ``("10", "690")``.
    """
    if not math.isfinite(value):
        return ("—", "∞")
    cap = None
    if value != 0:
        cap = MAX_DIGITS - 1 - math.floor(math.log10(abs(value)))
        if abs(round(value, cap)) >= 10.0 ** (MAX_DIGITS - cap):  # 999.9999 -> 1000.000: one digit too many
            cap -= 1
    if half is None or not math.isfinite(half):
        d = MAX_DIGITS - 2 - math.floor(math.log10(abs(value))) if value != 0 else 0
        return (_fixed(value, d), "∞")
    half = abs(half)
    d = _decimals_for_half(half) if half > 0 else (cap if cap is not None else 0)
    if cap is not None and d > cap:
        d = cap
    if half == 0 or round(half, d) == 0:
        return (_fixed(value, d), "<" + _fixed(10.0 ** -d, max(d, 0)))
    return (_fixed(value, d), _fixed(half, d))


def format_column(unit: str, cells: Sequence[tuple[float, float | None] | None]) -> tuple[str, list[str]]:
    """A column of estimates as aligned ``value ± half`` strings, and the column's display unit.

    Parameters
    ----------
    unit
        The values' unit (report units; ``1`` for dimensionless, shown as no unit).
    cells
        ``(value, half_width)`` per row, or None for a row without this parameter (shown as ``—``).

    Returns
    -------
    The display unit and one string per row; values are right-aligned on the ``±``.
    """
    mags: list[float | None] = []
    for c in cells:
        if c is not None:
            mags.extend(c)
    scale = choose_scale(unit, mags)
    parts = [None if c is None else value_and_half(c[0] / scale.factor,
                                                   None if c[1] is None else c[1] / scale.factor) for c in cells]
    wv = max((len(p[0]) for p in parts if p), default=0)
    wh = max((len(p[1]) for p in parts if p), default=0)
    out = ["—" if p is None else f"{p[0]:>{wv}} ± {p[1]:>{wh}}" for p in parts]
    return scale.unit, out


def format_estimate(value: float, half: float | None, unit: str) -> str:
    """One estimate with its unit, e.g. ``199.89 ± 0.38 kN/m`` (the column rule applied to one cell)."""
    shown, cells = format_column(unit, [(value, half)])
    return f"{cells[0]} {shown}".rstrip()
