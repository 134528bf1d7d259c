"""Frequency bands: standard octave and third-octave bands (IEC 61260-1, ISO 266 nominal centres), bands
between given edges, ``--bands`` specs, and which band each line falls in. No fitting here
(:mod:`frfid.engine.bands` fits per band)."""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfid.errors import InputError

R10 = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)
"""ISO 266 / IEC 61260 preferred (nominal) third-octave centres within a decade."""


@dataclass(frozen=True)
class Band:
    """One frequency band: edges and centres, Hz."""

    lo: float
    hi: float
    centre: float
    """Exact (geometric) centre, Hz."""
    nominal: float
    """Nominal centre for labels (ISO 266 preferred frequencies for octaves and third-octaves), Hz."""


def standard_bands(kind: str, fmin: float, fmax: float) -> list[Band]:
    """Base-10 octave or third-octave bands (IEC 61260-1) that overlap ``[fmin, fmax]`` Hz.

    Exact centres ``1000 · 10^(x/10)`` Hz (every third ``x`` for octaves), edges at ``10^(±1/20)`` (±3/20 for
    octaves) of the centre; nominal centres from the ISO 266 R10 series.
    """
    step = {"third-octave": 1, "octave": 3}[kind]
    half = 10.0 ** (step / 20.0)
    lo_x = math.floor(10.0 * math.log10(max(fmin, 1e-3) / 1000.0)) - step
    hi_x = math.ceil(10.0 * math.log10(max(fmax, 1e-3) / 1000.0)) + step
    out = []
    for x in range(lo_x - lo_x % step, hi_x + 1, step):
        fc = 1000.0 * 10.0 ** (x / 10.0)
        lo, hi = fc / half, fc * half
        if hi <= fmin or lo > fmax:
            continue
        nominal = R10[x % 10] * 10.0 ** (x // 10 + 3)
        out.append(Band(lo, hi, fc, float(f"{nominal:.4g}")))
    return out


def edge_bands(edges: Sequence[float]) -> list[Band]:
    """Bands between consecutive ``edges`` (Hz, strictly increasing, > 0); centres are geometric means."""
    e = [float(x) for x in edges]
    if len(e) < 2:
        raise InputError("--bands: give at least two band edges (Hz)")
    if not all(math.isfinite(x) and x > 0 for x in e):
        raise InputError("--bands: band edges must be positive numbers of Hz")
    if any(b <= a for a, b in itertools.pairwise(e)):
        raise InputError("--bands: band edges must increase strictly")
    return [Band(a, b, math.sqrt(a * b), float(f"{math.sqrt(a * b):.4g}")) for a, b in itertools.pairwise(e)]


def parse_bands(spec: str) -> tuple[str, tuple[float, ...]]:
    """``third-octave``, ``octave``, a comma list of edges in Hz, or a file of edges (commas, spaces or lines).

    Returns
    -------
    kind, edges
        ``("third-octave", ())``, ``("octave", ())`` or ``("edges", (e0, e1, ...))``.
    """
    text = spec.strip()
    if text in ("third-octave", "octave"):
        return text, ()
    if os.path.isfile(text):
        try:
            with open(text, encoding="utf-8-sig") as fh:  # a byte-order mark is not part of the first edge
                body = "\n".join(ln.split("#", 1)[0] for ln in fh)
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read band edges: {exc}", text) from None
        where = text
    else:
        body, where = text, None
    try:
        edges = tuple(float(t) for t in body.replace(",", " ").split())
    except ValueError:
        msg = "band edges must be numbers (Hz), separated by commas, spaces or lines"
        raise InputError(msg if where else f"--bands {spec!r}: expected third-octave, octave, a comma list of "
                         "edges in Hz or a file of edges", where) from None
    try:
        edge_bands(edges)
    except InputError as exc:
        raise InputError(str(exc), where) from None
    return "edges", edges


def make_bands(kind: str, edges: Sequence[float], freq: np.ndarray) -> list[Band]:
    """The bands of a ``--bands`` spec over a frequency grid (Hz; only bands that hold a line)."""
    bands = edge_bands(edges) if kind == "edges" else standard_bands(kind, float(freq.min()), float(freq.max()))
    return [b for b in bands if np.any(_in_band(freq, b.lo, b.hi, b is bands[-1]))]


def _in_band(f: np.ndarray, lo: float, hi: float, last: bool) -> np.ndarray:
    return (f >= lo) & ((f <= hi) if last else (f < hi))


def band_index(freq: np.ndarray, bands: Sequence[Band]) -> np.ndarray:
    """Band of each line (``-1``: in none). A line on an edge belongs to the band above (the last band is closed)."""
    idx = np.full(freq.shape, -1, dtype=np.intp)
    for b, band in enumerate(bands):
        idx[(idx < 0) & _in_band(freq, band.lo, band.hi, b == len(bands) - 1)] = b
    return idx
