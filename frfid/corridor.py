"""The master-curve corridor of a check, as a small inline SVG chart for the HTML report (no matplotlib).

One chart per connection and parameter: the tolerance corridor of the master curve over the bands checked
(shaded), the master curve (dashed), and each band's estimate with its interval, coloured by verdict. The
frequency axis is logarithmic (bands are spaced in proportion), the value axis linear in the report's units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from html import escape
from typing import Any

WIDTH, HEIGHT = 640, 260
"""Chart size, px."""
LEFT, RIGHT, TOP, BOTTOM = 64, 12, 24, 34
"""Margins, px (axis labels on the left and at the bottom)."""
COLOURS = {"pass": "#116611", "fail": "#b00020"}
"""Verdict colours; every other verdict (inconclusive, not determined, unreliable) is drawn amber."""
OTHER = "#b07000"


def corridor_items(items: Sequence[dict[str, Any]]) -> dict[tuple[str, str], list[dict[str, Any]]]:
    """The master-curve range items with a band and a value, grouped by ``(connection, parameter)``; the
    parameter is the item's without its ``@ … Hz``."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for it in items:
        if it.get("check") != "master_curve" or it.get("band") is None or "master" not in it:
            continue
        lo, hi = it.get("expected") or [None, None]
        if lo is None or hi is None:
            continue
        key = (str(it.get("connection", "")), str(it.get("parameter", "")).split(" @ ")[0])
        groups.setdefault(key, []).append(it)
    return groups


def _ticks(lo: float, hi: float) -> list[float]:
    """About five round ticks over ``[lo, hi]``."""
    span = hi - lo
    if not span > 0:
        return [lo]
    step = 10 ** math.floor(math.log10(span / 5))
    step *= next(m for m in (1, 2, 5, 10) if span / (step * m) <= 6)
    return [k * step for k in range(math.ceil(lo / step), math.floor(hi / step) + 1)]


def corridor_svg(group: Sequence[dict[str, Any]], title: str, unit: str) -> str:
    """One chart (SVG text) of a connection's band estimates against the corridor (items of
    :func:`corridor_items`, any order)."""
    from frfid.numfmt import choose_scale, column_label

    rows = sorted(group, key=lambda it: float(it["band"]))
    scale = choose_scale(unit, [abs(float(it["master"])) for it in rows])  # kN/m ticks, not 300000 N/m
    s = scale.factor
    f = [float(it["band"]) for it in rows]
    los = [float(it["expected"][0]) / s for it in rows]
    his = [float(it["expected"][1]) / s for it in rows]
    values = [None if it.get("value") is None else float(it["value"]) / s for it in rows]
    cis = [[None if c is None else c / s for c in (it.get("ci") or [None, None])] for it in rows]
    ys = [*los, *his, *(v for v in values if v is not None),
          *(c for ci in cis for c in ci if c is not None and math.isfinite(c))]
    y_lo, y_hi = min(ys), max(ys)
    pad = 0.08 * (y_hi - y_lo or abs(y_hi) or 1.0)
    y_lo, y_hi = y_lo - pad, y_hi + pad
    lf_lo, lf_hi = math.log10(f[0] / 1.12), math.log10(f[-1] * 1.12)

    def x(fr: float) -> float:
        return LEFT + (math.log10(fr) - lf_lo) / (lf_hi - lf_lo) * (WIDTH - LEFT - RIGHT)

    def y(v: float) -> float:
        v = min(max(v, y_lo), y_hi)
        return TOP + (y_hi - v) / (y_hi - y_lo) * (HEIGHT - TOP - BOTTOM)

    poly = " ".join(f"{x(a):.1f},{y(b):.1f}" for a, b in [*zip(f, his, strict=True),
                                                         *reversed(list(zip(f, los, strict=True)))])
    master = " ".join(f"{x(a):.1f},{y(float(it['master']) / s):.1f}" for a, it in zip(f, rows, strict=True))
    out = [f'<svg viewBox="0 0 {WIDTH} {HEIGHT}" width="{WIDTH}" height="{HEIGHT}" role="img" '
           f'aria-label="{escape(title)}" font-family="sans-serif" font-size="11">',
           f'<text x="{LEFT}" y="15" font-weight="bold">{escape(title)}</text>',
           f'<polygon points="{poly}" fill="#9ecae1" fill-opacity="0.45" stroke="none"/>',
           f'<polyline points="{master}" fill="none" stroke="#333" stroke-dasharray="4 3"/>']
    for t in _ticks(y_lo, y_hi):
        out.append(f'<line x1="{LEFT}" x2="{WIDTH - RIGHT}" y1="{y(t):.1f}" y2="{y(t):.1f}" stroke="#ddd"/>'
                   f'<text x="{LEFT - 4}" y="{y(t) + 4:.1f}" text-anchor="end">{t:g}</text>')
    for fr, it, v, ci in zip(f, rows, values, cis, strict=True):
        colour = COLOURS.get(str(it.get("verdict")), OTHER)
        if ci[0] is not None and ci[1] is not None and math.isfinite(ci[0]) and math.isfinite(ci[1]):
            out.append(f'<line x1="{x(fr):.1f}" x2="{x(fr):.1f}" y1="{y(ci[0]):.1f}" y2="{y(ci[1]):.1f}" '
                       f'stroke="{colour}" stroke-width="2"/>')
        if v is not None:
            out.append(f'<circle cx="{x(fr):.1f}" cy="{y(float(v)):.1f}" r="3.5" fill="{colour}">'
                       f'<title>{escape(str(it.get("message", "")))}</title></circle>')
        out.append(f'<text x="{x(fr):.1f}" y="{HEIGHT - BOTTOM + 14}" text-anchor="middle" '
                   f'font-size="9">{fr:g}</text>')
    out.append(f'<text x="{(LEFT + WIDTH) / 2:.0f}" y="{HEIGHT - 6}" text-anchor="middle">band centre [Hz]</text>'
               f'<text transform="translate(14 {(TOP + HEIGHT - BOTTOM) / 2:.0f}) rotate(-90)" text-anchor="middle">'
               f'{escape(column_label(title.split(": ")[-1], scale.unit))}</text></svg>')
    return "".join(out)


CAPTION = ("Band estimates against the master curve: the tolerance corridor shaded, the curve dashed, each band's "
           "estimate with its interval (green: pass, red: fail, amber: not decided); band centres on a "
           "logarithmic axis.")
"""The figure caption under each chart."""
