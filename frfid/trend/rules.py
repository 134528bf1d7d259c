"""Out-of-control rules on an individuals chart: the Western Electric rules 1–4 and Nelson's trend rule.

Every rule reads a sequence of standardised values ``z = (x − centre) / σ`` (gaps already left out) and returns
the positions where it fires: the point that completes the pattern, and that point is itself part of it (for
"2 of 3 beyond 2σ", the point is beyond 2σ on the side of the other one). "Beyond" is strict: a point exactly on a
limit is not beyond it; a point exactly on the centre line is on neither side (it ends a run of rule 4).

At the start of the sequence a window is the points there are: two points beyond 2σ on one side fire rule 2 at
the second point already (two of the first three are beyond, whatever the third is).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

RULES: dict[str, str] = {
    "we1": "1 point beyond 3σ",
    "we2": "2 of 3 points in a row beyond 2σ, same side",
    "we3": "4 of 5 points in a row beyond 1σ, same side",
    "we4": "8 points in a row on one side of the centre line",
    "trend": "6 points in a row steadily rising or falling (Nelson)",
}
"""The out-of-control rules, by name (``--fail-on`` names)."""
WESTERN_ELECTRIC = ("we1", "we2", "we3", "we4")


def _zone(k: int, m: int, limit: float) -> Callable[[Sequence[float]], list[tuple[int, int]]]:
    """``k`` of ``m`` points in a row beyond ``limit`` σ on one side; returns ``(position, side)`` pairs."""

    def rule(z: Sequence[float]) -> list[tuple[int, int]]:
        out = []
        for i, zi in enumerate(z):
            for side in (1, -1):
                if side * zi > limit:
                    window = z[max(0, i - m + 1):i + 1]
                    if sum(1 for w in window if side * w > limit) >= k:
                        out.append((i, side))
        return out

    return rule


def _run_on_side(z: Sequence[float], length: int = 8) -> list[tuple[int, int]]:
    out = []
    count, side = 0, 0
    for i, zi in enumerate(z):
        s = 1 if zi > 0 else -1 if zi < 0 else 0
        count = count + 1 if s != 0 and s == side else (1 if s != 0 else 0)
        side = s
        if count >= length:
            out.append((i, side))
    return out


def _trend(z: Sequence[float], length: int = 6) -> list[tuple[int, int]]:
    out = []
    count, direction = 1, 0
    for i in range(1, len(z)):
        d = 1 if z[i] > z[i - 1] else -1 if z[i] < z[i - 1] else 0
        count = count + 1 if d != 0 and d == direction else (2 if d != 0 else 1)
        direction = d
        if count >= length:
            out.append((i, direction))
    return out


_CHECKS: dict[str, Callable[[Sequence[float]], list[tuple[int, int]]]] = {
    "we1": _zone(1, 1, 3.0), "we2": _zone(2, 3, 2.0), "we3": _zone(4, 5, 1.0), "we4": _run_on_side,
    "trend": _trend,
}


def fire(rule: str, z: Sequence[float]) -> list[tuple[int, int]]:
    """Where ``rule`` (a key of :data:`RULES`) fires on ``z``: ``(position, side)`` with side +1 above the
    centre (or rising), −1 below (or falling).

    Parameters
    ----------
    rule
        ``we1`` … ``we4`` or ``trend``.
    z
        Standardised values, dimensionless (σ units from the centre line), in run order, no gaps.
    """
    return _CHECKS[rule](z)


def parse_rules(text: str, known: Sequence[str] = tuple(RULES)) -> tuple[str, ...]:
    """A comma list of rule names (``we1,we2``; ``all``: every known one; ``spec``, ``measurable`` and ``none``
    too, see :data:`frfid.trend.chart.FINDINGS`); ValueError naming an unknown one."""
    names = [t.strip().lower() for t in text.split(",") if t.strip()]
    if names == ["none"]:
        return ()
    if "all" in names:
        return tuple(known)
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise ValueError(f"unknown rule {bad[0] if bad else text!r} (use {', '.join(known)}, all or none)")
    return tuple(dict.fromkeys(names))
