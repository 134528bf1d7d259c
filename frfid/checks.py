"""Checks (expectations): ``[CONN.]PARAM=LO:HI`` ranges and a maximum relative interval width.

Checks are evaluated on a report (values in report units), so a lab states its ranges in the units it reads.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

PARAMETERS: dict[str, str] = {
    "k": "stiffness", "stiffness": "stiffness",
    "d": "damping", "damping": "damping", "c": "damping",
    "m": "mass", "mass": "mass",
    "eta": "loss_factor", "loss_factor": "loss_factor",
}
"""Short and long parameter names accepted in expectations."""

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_RANGE = re.compile(rf"^\s*(?P<lo>{_NUMBER})?\s*:\s*(?P<hi>{_NUMBER})?\s*$")


@dataclass(frozen=True)
class Expectation:
    """A range a parameter must lie in.

    Attributes
    ----------
    parameter
        Report parameter key (``"stiffness"``, ``"damping"``, ``"mass"``, ``"loss_factor"``).
    low, high
        Bounds in report units (``-inf`` / ``inf`` when open).
    connection
        Connection name, or None for every connection.
    """

    parameter: str
    low: float
    high: float
    connection: str | None = None

    @property
    def label(self) -> str:
        return f"{self.connection + '.' if self.connection else ''}{self.parameter}"


def parse_range(text: str) -> tuple[float, float]:
    """Parse ``LO:HI`` (either side may be empty) into floats; ValueError if malformed."""
    m = _RANGE.match(text)
    if not m or (m.group("lo") is None and m.group("hi") is None):
        raise ValueError(f"range {text!r} is not LO:HI (e.g. 9.5e5:1.05e6)")
    lo = float(m.group("lo")) if m.group("lo") is not None else -math.inf
    hi = float(m.group("hi")) if m.group("hi") is not None else math.inf
    if lo > hi:
        raise ValueError(f"range {text!r} has LO > HI")
    return lo, hi


def make_expectation(key: str, low: float, high: float) -> Expectation:
    """Build from ``[CONN.]PARAM`` and bounds; ValueError on an unknown parameter."""
    conn, _, param = key.strip().rpartition(".")
    name = PARAMETERS.get(param.strip().lower())
    if name is None:
        raise ValueError(f"unknown parameter {param!r} in {key!r} (use k, d, m or eta)")
    if not low <= high:
        raise ValueError(f"range for {key!r} has LO > HI")
    return Expectation(name, low, high, conn.strip() or None)


def parse_expectation(text: str) -> Expectation:
    """Parse ``[CONN.]PARAM=LO:HI``, e.g. ``11Z+.k=9.5e5:1.05e6`` or ``d=0:100``."""
    key, sep, rng = text.partition("=")
    if not sep:
        raise ValueError(f"expectation {text!r} is not [CONN.]PARAM=LO:HI")
    lo, hi = parse_range(rng)
    return make_expectation(key, lo, hi)


_ESTIMATED = ("stiffness", "damping", "mass", "loss_factor")


def parse_max_rel_ci(text: str) -> Expectation:
    """Parse ``FRAC`` (every parameter of every connection) or ``[CONN.]PARAM=FRAC``; ``inf`` means no limit."""
    key, sep, val = text.rpartition("=")
    try:
        frac = float(val)
    except ValueError:
        raise ValueError(f"relative interval limit {text!r} is not FRAC or [CONN.]PARAM=FRAC") from None
    if not frac > 0:
        raise ValueError(f"relative interval limit {text!r} must be > 0")
    if not sep:
        return Expectation("*", 0.0, frac, None)
    return make_expectation(key, 0.0, frac)


def evaluate(report: dict[str, Any], expectations: list[Expectation],
             max_rel_ci: list[Expectation] = ()) -> dict[str, Any]:  # type: ignore[assignment]
    """Evaluate expectations on a report; returns the report's ``checks`` section.

    Returns
    -------
    ``{"passed": bool, "items": [...]}``: one item per (expectation, connection) and per connection for
    relative-interval limit, each with ``passed`` and a ``message`` saying why. ``max_rel_ci`` limits have
    ``high`` = the largest allowed interval half-width / |value| and ``parameter`` ``"*"`` for every parameter.
    """
    items: list[dict[str, Any]] = []
    conns = report["connections"]
    names = [c["name"] for c in conns]
    for exp in expectations:
        targets = [c for c in conns if exp.connection in (None, c["name"])]
        if not targets:
            items.append({"check": "range", "connection": exp.connection, "parameter": exp.parameter,
                          "expected": [_num(exp.low), _num(exp.high)], "value": None, "passed": False,
                          "message": f"no connection named {exp.connection!r} (have {', '.join(names)})"})
            continue
        for c in targets:
            est = c.get(exp.parameter)
            if est is None:
                items.append({"check": "range", "connection": c["name"], "parameter": exp.parameter,
                              "expected": [_num(exp.low), _num(exp.high)], "value": None, "passed": False,
                              "message": f"the {report['settings']['model']} model has no {exp.parameter}"})
                continue
            v = est["value"]
            ok = v is not None and exp.low <= v <= exp.high
            items.append({"check": "range", "connection": c["name"], "parameter": exp.parameter,
                          "expected": [_num(exp.low), _num(exp.high)], "value": v, "passed": ok,
                          "message": (f"{exp.parameter} = {_fmt(v)} is within [{_fmt(exp.low)}, {_fmt(exp.high)}]"
                                      if ok else
                                      f"{exp.parameter} = {_fmt(v)} is outside [{_fmt(exp.low)}, {_fmt(exp.high)}]")})
    for lim in max_rel_ci:
        if lim.high == math.inf:  # 'inf': no limit (switches off a limit given in a check file's [defaults])
            continue
        targets = [c for c in conns if lim.connection in (None, c["name"])]
        if not targets:
            items.append({"check": "max_rel_ci", "connection": lim.connection, "parameter": lim.parameter,
                          "expected": [0.0, lim.high], "value": None, "passed": False,
                          "message": f"no connection named {lim.connection!r} (have {', '.join(names)})"})
        for c in targets:
            params = [lim.parameter] if lim.parameter != "*" else [p for p in _ESTIMATED if p in c]
            for param in params:
                est = c.get(param)
                if est is None:
                    items.append({"check": "max_rel_ci", "connection": c["name"], "parameter": param,
                                  "expected": [0.0, lim.high], "value": None, "passed": False,
                                  "message": f"the {report['settings']['model']} model has no {param}"})
                    continue
                v, (lo, hi) = est["value"], est["ci"]
                rel = (hi - lo) / 2 / abs(v) if v and lo is not None and hi is not None else math.inf
                ok = rel <= lim.high
                items.append({"check": "max_rel_ci", "connection": c["name"], "parameter": param,
                              "expected": [0.0, lim.high], "value": _num(rel), "passed": ok,
                              "message": f"{param} interval half-width is {rel:.3g} of the value "
                                         f"({'within' if ok else 'over'} {lim.high:g})"})
    return {"passed": all(i["passed"] for i in items), "items": items}


def _num(x: float) -> float | None:
    return None if not math.isfinite(x) else x


def _fmt(x: float | None) -> str:
    return "none" if x is None else f"{x:.6g}"
