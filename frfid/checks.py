"""Checks (expectations): ``[CONN.]PARAM=LO:HI`` ranges and a maximum relative interval width, decided by one
decision rule.

Checks are evaluated on a report (values in report units), so a lab states its ranges in the units it reads; a
range may name its unit (``k=200kN/m:300kN/m``) and is then converted to the report's.

Decision rule (after ISO 14253-1 and the guard bands of JCGM 106; docs/checks.md): a check item is decided on a
parameter's *decision interval* (:func:`decision_interval`): its statistical interval, or the total interval of a
declared budget, widened on both sides by a systematic bound where a set-up check found systematic error it could
bound (:mod:`frfid.engine.judge`). With the ``guarded`` rule (default) an item

- **passes** when conformance is shown: the whole decision interval lies inside the range;
- **fails** when non-conformance is shown: the whole decision interval lies outside it;
- is **inconclusive** otherwise (the interval straddles a limit), or **unreliable** when only the systematic bound
  keeps it from a decision, or when a check found the interval untrustworthy for a reason no bound covers
  (a connection missing beside it, swapped states, a mislabelled quantity);
- is **not determined** when the parameter has no interval.

Every verdict but ``pass`` fails the gate. The ``simple`` rule (a lab that documents simple acceptance) decides
on the value alone: inside passes, outside fails (a parameter without interval, or with an unbounded unreliable
one, still gets ``not determined`` / ``unreliable``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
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

DECISION_RULES = ("guarded", "simple")
"""``guarded``: decide on the decision interval (conformance or non-conformance shown, else inconclusive);
``simple``: decide on the value alone."""

VERDICTS = ("pass", "fail", "inconclusive", "unreliable", "not determined")
"""Verdicts of a check item; every one but ``"pass"`` fails the run (exit 1, a JUnit failure)."""
VERDICT_LABEL = {"pass": "PASS", "fail": "FAIL", "inconclusive": "INCONCLUSIVE", "not determined": "NOT DETERMINED",
                 "unreliable": "UNRELIABLE"}
"""How each verdict (:data:`VERDICTS`) is shown to people (terminal, HTML)."""

UNIT_HINT_DECADES = (3, 6)
"""A unitless range whose numbers sit this many decades (within a factor 2) from the estimate gets a hint that
it may be in another unit (N/mm or kN/m against a report in N/m)."""

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_BOUND = re.compile(rf"^\s*(?P<num>{_NUMBER})?\s*(?P<unit>[^\s:].*?)?\s*$")


@dataclass(frozen=True)
class Expectation:
    """A range a parameter must lie in.

    Attributes
    ----------
    parameter
        Report parameter key (``"stiffness"``, ``"damping"``, ``"mass"``, ``"loss_factor"``).
    low, high
        Bounds in ``unit`` (``-inf`` / ``inf`` when open).
    connection
        Connection name, or None for every connection.
    unit
        The bounds' unit (e.g. ``"kN/m"``); None: the report's unit of the parameter.
    """

    parameter: str
    low: float
    high: float
    connection: str | None = None
    unit: str | None = None

    @property
    def label(self) -> str:
        return f"{self.connection + '.' if self.connection else ''}{self.parameter}"


def _bound(text: str, whole: str) -> tuple[float | None, str | None]:
    """One side of a range: a number, optionally followed by its unit (``200kN/m``, ``2e5``); empty: open."""
    m = _BOUND.match(text)
    if not text.strip():
        return None, None
    if not m or m.group("num") is None:
        raise ValueError(f"range {whole!r} is not LO:HI (e.g. 9.5e5:1.05e6 or 950kN/m:1050kN/m)")
    unit = (m.group("unit") or "").strip() or None
    if unit is not None:
        unit_measure(unit, whole)
    return float(m.group("num")), unit


def unit_measure(unit: str, where: str) -> Any:
    """``unit`` parsed (:func:`frfid.units.parse_unit`, a :class:`frfid.units.Measure`); ValueError naming
    ``where`` when it is not a unit frfid knows."""
    from frfid.units import AmbiguousUnitError, parse_unit

    try:
        m = parse_unit(unit)
    except AmbiguousUnitError as exc:
        raise ValueError(f"{where!r}: {exc}") from None
    if m is None:
        raise ValueError(f"{where!r}: unit {unit!r} is not recognised (e.g. N/m, kN/m, N/mm, lbf/in, N s/m, kg)")
    return m


def parse_range_with_unit(text: str) -> tuple[float, float, str | None]:
    """Parse ``LO:HI`` where either side may be empty and each may carry a unit (``200kN/m:300kN/m``; a unit on
    one side only applies to both); ValueError if malformed or the two units differ."""
    if text.count(":") != 1:
        raise ValueError(f"range {text!r} is not LO:HI (e.g. 9.5e5:1.05e6 or 950kN/m:1050kN/m)")
    lo_text, hi_text = text.split(":")
    lo, lo_unit = _bound(lo_text, text)
    hi, hi_unit = _bound(hi_text, text)
    if lo is None and hi is None:
        raise ValueError(f"range {text!r} is not LO:HI (e.g. 9.5e5:1.05e6)")
    a, b = (unit_measure(u, text) if u else None for u in (lo_unit, hi_unit))
    if a is not None and b is not None:
        if a.dims != b.dims:
            raise ValueError(f"range {text!r}: its two bounds are not of one kind ({lo_unit}, {hi_unit})")
        if hi is not None:
            hi = hi * b.si / a.si  # both in the first bound's unit
    low = lo if lo is not None else -math.inf
    high = hi if hi is not None else math.inf
    if low > high:
        raise ValueError(f"range {text!r} has LO > HI")
    return low, high, lo_unit or hi_unit


def parse_range(text: str) -> tuple[float, float]:
    """Parse ``LO:HI`` (either side may be empty) into floats, no unit; ValueError if malformed."""
    low, high, unit = parse_range_with_unit(text)
    if unit is not None:
        raise ValueError(f"range {text!r}: a unit is not allowed here")
    return low, high


def make_expectation(key: str, low: float, high: float, unit: str | None = None) -> Expectation:
    """Build from ``[CONN.]PARAM`` and bounds (in ``unit``, default the report's); ValueError on an unknown
    parameter or unit."""
    conn, _, param = key.strip().rpartition(".")
    name = PARAMETERS.get(param.strip().lower())
    if name is None:
        raise ValueError(f"unknown parameter {param!r} in {key!r} (use k, d, m or eta)")
    if not low <= high:
        raise ValueError(f"range for {key!r} has LO > HI")
    if unit is not None:
        unit_measure(unit, key)
    return Expectation(name, low, high, conn.strip() or None, unit)


def parse_expectation(text: str) -> Expectation:
    """Parse ``[CONN.]PARAM=LO:HI``, e.g. ``11Z+.k=9.5e5:1.05e6``, ``d=0:100`` or ``k=200kN/m:300kN/m``."""
    key, sep, rng = text.partition("=")
    if not sep:
        raise ValueError(f"expectation {text!r} is not [CONN.]PARAM=LO:HI")
    lo, hi, unit = parse_range_with_unit(rng)
    return make_expectation(key, lo, hi, unit)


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


def check_rule(rule: str) -> str:
    """``rule`` if it is one of :data:`DECISION_RULES`, else an :class:`InputError`."""
    if rule not in DECISION_RULES:
        raise InputError(f"unknown decision rule {rule!r} (use {' or '.join(DECISION_RULES)})")
    return rule


# ---------------------------------------------------------------------------------------------------- decisions
@dataclass(frozen=True)
class DecisionInterval:
    """A parameter's intervals as a decision reads them, in report units.

    Attributes
    ----------
    value
        The estimate (None when there is none).
    statistical
        The report's ``ci``: the statistical (type A) interval, with the systematic terms frfid estimated itself
        when there are any (:attr:`estimated`); None when the parameter is not determined.
    total
        The total interval of a declared uncertainty budget (statistical and type-B terms), or None.
    systematic
        A bound on the systematic error a set-up check found and could bound (0: none); the decision interval is
        the total (else statistical) interval widened by it on both sides.
    unbounded
        Why the interval cannot be trusted, for reasons no bound covers (empty: none).
    sources
        What the systematic bound is made of (``{component: bound}``).
    estimated
        The report's interval holds systematic terms frfid estimated itself (``systematic_terms``: the H1
        correction's uncertainty, a window's smoothing carried): it is then the headline interval, not the
        statistical one alone.
    """

    value: float | None
    statistical: tuple[float, float] | None
    total: tuple[float, float] | None = None
    systematic: float = 0.0
    unbounded: tuple[str, ...] = ()
    sources: tuple[tuple[str, float], ...] = ()
    estimated: bool = False

    @property
    def determined(self) -> bool:
        return self.value is not None and self.statistical is not None

    @property
    def basis(self) -> str:
        """``"total"``, ``"headline"`` (statistical and estimated systematic terms) or ``"statistical"``: the
        interval the bound widens."""
        return "total" if self.total is not None else "headline" if self.estimated else "statistical"

    @property
    def base(self) -> tuple[float, float]:
        """The total interval when declared, else the statistical one."""
        iv = self.total if self.total is not None else self.statistical
        return iv if iv is not None else (-math.inf, math.inf)

    @property
    def interval(self) -> tuple[float, float]:
        """The decision interval: :attr:`base` widened by :attr:`systematic` on both sides."""
        lo, hi = self.base
        return lo - self.systematic, hi + self.systematic

    def to_dict(self, rule: str) -> dict[str, Any]:
        return {"rule": rule, "interval": list(self.interval) if self.determined else None,
                "statistical": list(self.statistical) if self.statistical else None,
                "total": list(self.total) if self.total else None, "basis": self.basis,
                "systematic_bound": self.systematic, "systematic_sources": dict(self.sources),
                "unbounded_reasons": list(self.unbounded)}


def _pair(ci: Any) -> tuple[float, float] | None:
    if not ci or ci[0] is None or ci[1] is None:
        return None
    lo, hi = float(ci[0]), float(ci[1])
    return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else None


def decision_interval(est: dict[str, Any] | None, connection: dict[str, Any] | None = None,
                      param: str = "", extra_reasons: Sequence[str] = ()) -> DecisionInterval:
    """The one place a check reads a parameter's intervals (a report's ``connections[].<parameter>`` or a band
    row's estimate): statistical ``ci``, the budget's ``total.ci`` when declared, the ``systematic`` bound a
    set-up check attached, and the reasons its interval is unreliable that no bound covers.

    Parameters
    ----------
    est
        The parameter's report entry (``value``, ``ci``, ``std_error``; optional ``total``, ``systematic``,
        ``reasons``, ``interval_reliable``).
    connection
        Its connection's report entry (for reports without per-parameter ``reasons``: the connection's reasons
        that concern ``param``).
    param
        The parameter's key.
    extra_reasons
        Further unbounded reasons (a band's misfit status).

    Notes
    -----
    Terms that belong in the interval (declared type-B terms, systematic terms of the FRF estimator) flow in
    through ``total``; a bound on a systematic misfit through ``systematic.bound`` (:mod:`frfid.engine.judge`).
    """
    est = est or {}
    value = est.get("value")
    stat = _pair(est.get("ci")) if est.get("std_error") is not None else None
    total = _pair((est.get("total") or {}).get("ci"))
    sysd = est.get("systematic") or {}
    bound = float(sysd.get("bound") or 0.0)
    covers = set(sysd.get("covers", []))
    reasons = _reasons(est, connection or {}, param)
    unbounded = tuple([r for r in reasons if r not in covers] + list(extra_reasons))
    sources = tuple((k, float(v)) for k, v in (sysd.get("components") or {}).items())
    return DecisionInterval(value, stat, total, bound if math.isfinite(bound) else math.inf, unbounded, sources,
                            bool(est.get("systematic_terms")))


def _reasons(est: dict[str, Any], c: dict[str, Any], param: str) -> list[str]:
    """Why the interval of ``param`` is unreliable (empty when it is not)."""
    if "reasons" in est:
        return list(est["reasons"])
    if est.get("interval_reliable", c.get("interval_reliable", True)):
        return []
    reasons = [r for r in c.get("reasons", []) if not r.startswith("systematic misfit of ") or f" {param}:" in r]
    return reasons or list(c.get("reasons") or ["a check found the interval unreliable"])


def decide_range(di: DecisionInterval, low: float, high: float, rule: str = "guarded") -> tuple[str, str]:
    """Verdict (:data:`VERDICTS`) of ``low ≤ parameter ≤ high`` and the reason in words (without the value)."""
    if not di.determined:
        return "not determined", "it is not determined by the data (no interval): conformance cannot be shown"
    v = float(di.value)  # type: ignore[arg-type]
    if di.unbounded:
        return "unreliable", f"its interval cannot be trusted: {'; '.join(di.unbounded)}"
    if rule == "simple":
        return ("pass", "the value is inside (simple acceptance)") if low <= v <= high else \
            ("fail", "the value is outside (simple acceptance)")
    lo, hi = di.interval
    b_lo, b_hi = di.base
    with_bound = f"{di.basis} interval widened by the systematic bound" if di.systematic > 0 else \
        f"{di.basis} interval"
    if low <= lo and hi <= high:
        return "pass", f"its {with_bound} lies inside: conformance shown"
    if hi < low or lo > high:
        return "fail", f"its {with_bound} lies outside: non-conformance shown"
    if di.systematic > 0 and ((low <= b_lo and b_hi <= high) or b_hi < low or b_lo > high):
        return "unreliable", ("the decision depends on the systematic error a set-up check found: its "
                              f"{di.basis} interval alone would decide, but widened by the bound it reaches "
                              "across a limit")
    return "inconclusive", f"its {with_bound} reaches across a limit: neither conformance nor non-conformance shown"


def decide_width(di: DecisionInterval, limit: float, rule: str = "guarded") -> tuple[str, str, float]:
    """Verdict of ``half-width / |value| ≤ limit``, the reason, and the relative half-width judged (the
    systematic bound included with the guarded rule)."""
    if not di.determined or not di.value:
        return "not determined", "it is not determined by the data: it has no interval", math.inf
    v = abs(float(di.value))  # type: ignore[arg-type]
    lo, hi = di.base
    rel = (hi - lo) / 2 / v
    rel_sys = rel + di.systematic / v
    if di.unbounded:
        return "unreliable", f"its interval cannot be trusted: {'; '.join(di.unbounded)}", rel
    if rule == "simple" or di.systematic == 0:
        return ("pass" if rel <= limit else "fail"), "", rel
    if rel_sys <= limit:
        return "pass", f"with the systematic bound {rel_sys:.3g}", rel_sys
    if rel > limit:
        return "fail", "", rel
    return "unreliable", (f"the decision depends on the systematic error a set-up check found: with its bound the "
                          f"half-width is {rel_sys:.3g} of the value"), rel_sys


# ---------------------------------------------------------------------------------------------------- evaluation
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


def unit_of(report: dict[str, Any], c: dict[str, Any], param: str) -> str:
    """The report unit of ``param`` of connection ``c`` (``"1"`` for dimensionless)."""
    return (c.get("units") or {}).get(param) or (report.get("units") or {}).get(param) or "1"


def to_report_units(exp: Expectation, report_unit: str) -> tuple[float, float]:
    """The expectation's bounds in the report's unit of its parameter.

    Raises
    ------
    InputError
        The expectation's unit is not of the parameter's kind (``kN`` for a stiffness), or the report's unit is
        not one frfid can convert to (a file's unrecognised units).
    """
    if exp.unit is None:
        return exp.low, exp.high
    from frfid.units import parse_unit

    mine = unit_measure(exp.unit, exp.label)
    theirs = parse_unit(report_unit) if report_unit not in ("1", "") else parse_unit("1")
    if theirs is None:
        raise InputError(f"--expect {exp.label}: the report's unit {report_unit!r} is not one a range in "
                         f"{exp.unit} can be converted to")
    if mine.dims != theirs.dims:
        raise InputError(f"--expect {exp.label}: {exp.unit} is not a unit of {exp.parameter} (reported in "
                         f"{report_unit})")
    f = mine.si / theirs.si
    return exp.low * f, exp.high * f


def unit_hint(value: float | None, low: float, high: float, unit: str) -> str:
    """A hint when a unitless range's numbers sit about 10³ or 10⁶ times from the estimate ("" otherwise)."""
    ends = [abs(x) for x in (low, high) if math.isfinite(x) and x != 0]
    if value is None or not value or not ends:
        return ""
    mid = math.sqrt(ends[0] * ends[-1]) if len(ends) == 2 else ends[0]
    r = math.log10(mid / abs(value))
    for dec in UNIT_HINT_DECADES:
        if abs(abs(r) - dec) < math.log10(2):
            way = "larger" if r > 0 else "smaller"
            return (f" (the range's numbers are about 10^{dec} times {way} than the estimate: a range in another "
                    f"unit than the report's {unit}? give it, e.g. k=200kN/m:300kN/m)")
    return ""


def shown(value: float | None, interval: tuple[float, float] | None, unit: str) -> tuple[str, Any]:
    """``value ± half-width unit`` with the table's rounding (:mod:`frfid.numfmt`), or ``value [lo, hi] unit``
    for an interval not centred on the value; and the display scale."""
    from frfid.numfmt import choose_scale, format_column, value_and_half

    if value is None or not math.isfinite(value):
        return "none", choose_scale(unit, [])
    half = None if interval is None else (interval[1] - interval[0]) / 2
    scale = choose_scale(unit, [value, half])
    if interval is not None and half and abs((interval[0] + interval[1]) / 2 - value) > 0.01 * half:
        v, _ = value_and_half(value / scale.factor, half / scale.factor)
        return f"{v} {range_text(interval[0], interval[1], scale)}", scale
    shown_unit, cells = format_column(unit, [(value, half)])
    return f"{' '.join(cells[0].split())} {shown_unit}".rstrip(), scale


def range_text(low: float, high: float, scale: Any) -> str:
    """``[lo, hi] unit`` in a display scale (:class:`frfid.numfmt.Scale`)."""
    def one(x: float) -> str:
        return "−∞" if x == -math.inf else "∞" if x == math.inf else f"{x / scale.factor:.6g}"

    return f"[{one(low)}, {one(high)}] {scale.unit}".rstrip()


def range_item(c: dict[str, Any], param: str, di: DecisionInterval, low: float, high: float, unit: str,
               rule: str, check: str = "range", hint: str = "") -> dict[str, Any]:
    """A check item ``low ≤ param ≤ high`` (report units) decided by :func:`decide_range`."""
    verdict, why = decide_range(di, low, high, rule)
    iv = di.interval if di.determined and rule == "guarded" else (di.base if di.determined else None)
    text, scale = shown(di.value, iv, unit)
    where = range_text(low, high, scale)
    label = "value ± decision half-width" if rule == "guarded" and di.determined else "value"
    msg = f"{param} = {text} ({label}) against {where}: {why}"
    if verdict in ("fail", "inconclusive") and hint:
        msg += hint
    return {"check": check, "connection": c["name"], "parameter": param, "expected": [_num(low), _num(high)],
            "value": di.value, "unit": unit, "passed": verdict == "pass", "verdict": verdict, "message": msg,
            "decision": di.to_dict(rule)}


def evaluate(report: dict[str, Any], expectations: Sequence[Expectation],
             max_rel_ci: Sequence[Expectation] = (), rule: str = "guarded") -> dict[str, Any]:
    """Evaluate expectations on a report; returns the report's ``checks`` section.

    Returns
    -------
    ``{"passed": bool, "decision_rule": rule, "items": [...]}``: one item per (expectation, connection) and per
    connection for a relative-interval limit, each with ``passed``, a ``verdict`` (:data:`VERDICTS`), a
    ``message`` saying why and ``decision`` (the intervals decided on: statistical, total, systematic bound).
    ``max_rel_ci`` limits have ``high`` = the largest allowed interval half-width / |value| and ``parameter``
    ``"*"`` for every parameter; they judge the total interval when a budget was declared.

    Raises
    ------
    InputError
        An expectation names no connection of the run, or a parameter the model does not have, or a unit not of
        its parameter's kind (a bad invocation, not a failed expectation).
    """
    check_rule(rule)
    items: list[dict[str, Any]] = []
    for exp in expectations:
        for c in _targets(report, exp, "--expect"):
            unit = unit_of(report, c, exp.parameter)
            low, high = to_report_units(exp, unit)
            di = decision_interval(c[exp.parameter], c, exp.parameter)
            hint = "" if exp.unit else unit_hint(di.value, low, high, unit)
            items.append(range_item(c, exp.parameter, di, low, high, unit, rule, hint=hint))
    for lim in max_rel_ci:
        if lim.high == math.inf:  # 'inf': no limit (switches off a limit given in a check file's [defaults])
            continue
        for c in _targets(report, lim, "--max-rel-ci"):
            params = [lim.parameter] if lim.parameter != "*" else [p for p in _ESTIMATED if p in c]
            for param in params:
                di = decision_interval(c[param], c, param)
                items.append(width_item(c["name"], param, di, lim.high, rule))
    return {"passed": all(i["passed"] for i in items), "decision_rule": rule, "items": items}


def width_item(name: str, param: str, di: DecisionInterval, limit: float, rule: str,
               check: str = "max_rel_ci") -> dict[str, Any]:
    """A check item ``half-width / |value| ≤ limit`` decided by :func:`decide_width`."""
    verdict, why, rel = decide_width(di, limit, rule)
    kind = di.basis
    if verdict == "not determined":
        msg = f"{param} is not determined by the data: it has no interval"
    elif verdict == "unreliable" and di.unbounded:
        msg = f"{param}: {why}"
    else:
        rel_plain = (di.base[1] - di.base[0]) / 2 / abs(di.value)  # type: ignore[arg-type]
        word = "within" if rel_plain <= limit else "over"
        msg = f"{param} {kind} interval half-width is {rel_plain:.3g} of the value ({word} {limit:g})"
        if why:
            msg += f"; {why}"
    return {"check": check, "connection": name, "parameter": param, "expected": [0.0, limit], "value": _num(rel),
            "interval": kind, "passed": verdict == "pass", "verdict": verdict, "message": msg,
            "decision": di.to_dict(rule)}


def _num(x: float) -> float | None:
    return None if not math.isfinite(x) else x
