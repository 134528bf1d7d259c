"""UFF dataset 58 codes (function types, specific data types, record 6 fields) and shared patterns."""

from __future__ import annotations

import re

FUNCTION_TYPES: dict[int, str] = {
    0: "general", 1: "time response", 2: "auto spectrum", 3: "cross spectrum", 4: "frequency response function",
    5: "transmissibility", 6: "coherence", 7: "auto correlation", 8: "cross correlation",
    9: "power spectral density", 10: "energy spectral density", 11: "probability density function",
    12: "spectrum", 13: "cumulative frequency distribution", 14: "peaks valley", 15: "stress/cycles",
    16: "strain/cycles", 17: "orbit", 18: "mode indicator function", 19: "force pattern", 20: "partial power",
    21: "partial coherence", 22: "eigenvalue", 23: "eigenvector", 24: "shock response spectrum",
    25: "finite impulse response filter", 26: "multiple coherence", 27: "order function",
    28: "phase compensation",
}
"""UFF dataset 58 function types (record 6, field 1)."""

FRF_TYPE = 4
COHERENCE_TYPE = 6

SPEC_QUANTITY: dict[int, str] = {8: "receptance", 11: "mobility", 12: "accelerance"}
"""Ordinate specific data type (record 9) → quantity, over a force denominator."""
QUANTITY_SPEC: dict[str, int] = {q: s for s, q in SPEC_QUANTITY.items()}
FORCE_SPECS = frozenset({9, 13})
"""Ordinate-denominator specific data types that mean force (9 reaction force, 13 excitation force)."""
SPEC_NAMES: dict[int, str] = {
    0: "unknown", 1: "general", 2: "stress", 3: "strain", 5: "temperature", 6: "heat flux", 8: "displacement",
    9: "reaction force", 11: "velocity", 12: "acceleration", 13: "excitation force", 15: "pressure", 16: "mass",
    17: "time", 18: "frequency", 19: "rpm", 20: "order", 21: "pressure",
}
_RESPONSE_LABEL = {"receptance": "Displacement", "mobility": "Velocity", "accelerance": "Acceleration"}

# Delimiters: pyuff's own rule (``    -1`` followed by a line end, the end of the file or 74 blanks, anywhere),
# and a line-based rule that also catches non-standard ``-1`` lines pyuff would miss.
_PYUFF_DELIM = re.compile(rb"    -1(?=\r|\n|\Z| {74})")
_LINE_DELIM = re.compile(rb"\n[ \t]*(-1)[ \t]*(?=\r|\n|\Z)")
_FIRST_LINE_DELIM = re.compile(rb"[ \t]*(-1)[ \t]*(?=\r|\n|\Z)")
_D_EXPONENT = re.compile(rb"(?<=[0-9.])[dD](?=[+-]?[0-9])")
_AVERAGES = (re.compile(r"\b(?:averages?|avgs?|n_?avg|navg|number of averages)\s*[:=]?\s*(\d+)", re.IGNORECASE),
             re.compile(r"\b(\d+)\s+averages\b", re.IGNORECASE))
_WINDOW = re.compile(r"\bwindow\s*[:=]\s*([A-Za-z][\w-]*(?::[0-9.eE+-]+)?)", re.IGNORECASE)
"""An analysis window stated in an ID line (frfid writes ``window: hann`` in ID line 5)."""
WINDOW_1858 = {1: "hann", 2: "hann", 3: "flattop", 4: "exponential", 5: "rect", 6: "exponential"}
"""Dataset 1858's window types (record 2, field 2): Hanning narrow and broad, flat top, exponential, impact (a
force window on a transient: no smoothing), impact and exponential. 0 is "no window or unknown"."""
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_NONE_LABELS = frozenset({"", "none", "null", "n/a", "-", "unknown"})

# Record 6: Format(2(I5,I10),2(1X,10A1,I10,I4)) — (name, start, end) in characters.
_RECORD6 = (("function type", 0, 5), ("response node", 41, 51), ("response direction", 51, 55),
            ("reference node", 66, 76), ("reference direction", 76, 80))
_UNIT_CODES = {("m", "N"): (1, "SI: Meter (newton)"), ("ft", "lbf"): (2, "BG: Foot (pound f)"),
               ("m", "kgf"): (3, "MG: Meter (kilogram f)"), ("mm", "mN"): (5, "MM: mm (milli newton)"),
               ("in", "lbf"): (7, "IN: Inch (pound f)"), ("mm", "kgf"): (8, "GM: mm (kilogram f)")}
_CANONICAL_LENGTHS = ("m", "mm", "cm", "um", "in", "ft", "mil")
_CANONICAL_FORCES = ("N", "kN", "mN", "lbf", "kgf", "kip", "ozf")


def function_type_name(code: int) -> str:
    """``"4 frequency response function"`` style name of a dataset 58 function type."""
    return f"{code} {FUNCTION_TYPES.get(code, 'unknown')}"
