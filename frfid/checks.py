"""Checks (expectations): ``[CONN.]PARAM=LO:HI`` ranges and a maximum relative interval width.

Checks are evaluated on a report (values in report units), so a lab states its ranges in the units it reads.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from frfid.errors import InputError

PARAMETERS: dict[str, str] = {
    "k": "stiffness", "stiffness": "stiffness",
    "d": "damping", "damping": "damping", "c": "damping",
    "m": "mass", "mass": "mass",
    "eta": "loss_factor", "loss_factor": "loss_factor",
    "k0": "k0", "k_inf": "k_inf", "tau": "tau", "alpha": "alpha",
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


_ESTIMATED = ("stiffness", "damping", "mass", "loss_factor", "k0", "k_inf", "tau", "alpha")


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


VERDICTS = ("pass", "fail", "not determined", "unreliable")
"""Verdicts of a check item; every one but ``"pass"`` fails the run (exit 1, a JUnit failure)."""


def _same_connection(wanted: str, name: str) -> bool:
    if wanted == name:
        return True
    from frfid.engine.connections import Connection

    try:
        return Connection.parse(wanted).name == name
    except ValueError:
        return False


def _targets(report: dict[str, Any], exp: Expectation, option: str) -> list[dict[str, Any]]:
    """The connections an expectation applies to; a bad invocation (exit 2) when it names none, or a parameter
    the model does not have."""
    conns = report["connections"]
    targets = [c for c in conns if exp.connection is None or _same_connection(exp.connection, c["name"])]
    if not targets:
        raise InputError(f"{option} {exp.label}: no connection named {exp.connection!r} in this run (connections: "
                         f"{', '.join(c['name'] for c in conns)})")
    if exp.parameter != "*" and not any(exp.parameter in c for c in targets):
        raise InputError(f"{option} {exp.label}: the {report['settings']['model']} model has no {exp.parameter}")
    return targets


def _unreliable(c: dict[str, Any], param: str) -> str | None:
    """Why the interval of ``param`` of connection ``c`` is unreliable (None when it is not)."""
    est = c.get(param) or {}
    if est.get("interval_reliable", c.get("interval_reliable", True)):
        return None
    reasons = [r for r in c.get("reasons", []) if not r.startswith("systematic misfit of ") or f" {param}:" in r]
    return "; ".join(reasons or c.get("reasons") or ["a check found the interval unreliable"])


def evaluate(report: dict[str, Any], expectations: list[Expectation],
             max_rel_ci: list[Expectation] = ()) -> dict[str, Any]:  # type: ignore[assignment]
    """Evaluate expectations on a report; returns the report's ``checks`` section.

    Returns
    -------
    ``{"passed": bool, "items": [...]}``: one item per (expectation, connection) and per connection for
    relative-interval limit, each with ``passed``, a ``verdict`` (:data:`VERDICTS`) and a ``message`` saying why.
    A parameter the data do not determine (no interval) gets ``"not determined"``; a connection whose interval a
    check found unreliable (``interval_reliable`` false: systematic misfit, a missing connection beside it,
    swapped states) gets ``"unreliable"`` even when its value lies in range; both fail. ``max_rel_ci`` limits
    have ``high`` = the largest allowed interval half-width / |value| and ``parameter`` ``"*"`` for every
    parameter; they judge the total interval (statistical and declared type-B terms) when a budget was declared.

    Raises
    ------
    InputError
        An expectation names no connection of the run, or a parameter the model does not have (a bad
        invocation, not a failed expectation).
    """
    items: list[dict[str, Any]] = []
    for exp in expectations:
        for c in _targets(report, exp, "--expect"):
            est = c[exp.parameter]
            v = est["value"]
            base = {"check": "range", "connection": c["name"], "parameter": exp.parameter,
                    "expected": [_num(exp.low), _num(exp.high)], "value": v}
            inside = v is not None and exp.low <= v <= exp.high
            where = f"[{_fmt(exp.low)}, {_fmt(exp.high)}]"
            if est.get("std_error") is None:
                verdict, msg = "not determined", (f"{exp.parameter} is not determined by the data (value "
                                                  f"{_fmt(v)} has no interval): the range cannot be confirmed")
            elif not inside:
                verdict, msg = "fail", f"{exp.parameter} = {_fmt(v)} is outside {where}"
            elif (why := _unreliable(c, exp.parameter)) is not None:
                verdict, msg = "unreliable", f"{exp.parameter} = {_fmt(v)} is within {where}, but {why}"
            else:
                verdict, msg = "pass", f"{exp.parameter} = {_fmt(v)} is within {where}"
            items.append({**base, "passed": verdict == "pass", "verdict": verdict, "message": msg})
    for lim in max_rel_ci:
        if lim.high == math.inf:  # 'inf': no limit (switches off a limit given in a check file's [defaults])
            continue
        for c in _targets(report, lim, "--max-rel-ci"):
            params = [lim.parameter] if lim.parameter != "*" else [p for p in _ESTIMATED if p in c]
            for param in params:
                est = c[param]
                total = est.get("total")
                ci = total["ci"] if total else est["ci"]
                kind = "total" if total else "statistical"
                v, (lo, hi) = est["value"], ci
                rel = (hi - lo) / 2 / abs(v) if v and lo is not None and hi is not None else math.inf
                base = {"check": "max_rel_ci", "connection": c["name"], "parameter": param,
                        "expected": [0.0, lim.high], "value": _num(rel), "interval": kind}
                if est.get("std_error") is None:
                    verdict, msg = "not determined", f"{param} is not determined by the data: it has no interval"
                elif rel > lim.high:
                    verdict, msg = "fail", (f"{param} {kind} interval half-width is {rel:.3g} of the value (over "
                                            f"{lim.high:g})")
                elif (why := _unreliable(c, param)) is not None:
                    verdict, msg = "unreliable", (f"{param} {kind} interval half-width is {rel:.3g} of the value "
                                                  f"(within {lim.high:g}), but {why}")
                else:
                    verdict, msg = "pass", (f"{param} {kind} interval half-width is {rel:.3g} of the value (within "
                                            f"{lim.high:g})")
                items.append({**base, "passed": verdict == "pass", "verdict": verdict, "message": msg})
    return {"passed": all(i["passed"] for i in items), "items": items}


def _num(x: float) -> float | None:
    return None if not math.isfinite(x) else x


def _fmt(x: float | None) -> str:
    return "none" if x is None else f"{x:.6g}"
