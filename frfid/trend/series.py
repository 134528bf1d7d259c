"""The parameters of a trend: one series per (connection, quantity, band) across the runs, in one unit.

A parameter is named ``CONN.Q`` (``3Z+.k``, ``21:101.d``; Q as in ``--expect``: ``k``, ``d``, ``m``, ``eta``,
``k0``, ``k_inf``, ``tau``, ``alpha``) or, for a band estimate, ``CONN.Q@FHz`` at the band's nominal centre
(``3Z+.k@100Hz``; Q one of ``k`` (Re k), ``imag`` (Im k), ``eta``, ``magnitude`` (|k|), ``level`` (L_k) and
``d``). A joint's matrix entries are connections of their own in a report (``21Z+:101Z+``, the coupling
``21Z+/21RY+:101Z+/101RY+``), so each entry is a parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from frfid.errors import InputError
from frfid.trend.load import TrendRun

SHORT = {"stiffness": "k", "damping": "d", "mass": "m", "loss_factor": "eta", "k0": "k0", "k_inf": "k_inf",
         "tau": "tau", "alpha": "alpha"}
"""Report parameter key -> the short name in parameter names (the ``--expect`` names)."""
BAND_SHORT = {"stiffness": "k", "imag": "imag", "loss_factor": "eta", "magnitude": "magnitude", "level": "level",
              "damping": "d"}
"""Per-band report key -> its short name."""
BAND_QUANTITIES_DEFAULT = ("k", "eta")
"""Band quantities trended unless others are asked for: Re k and η, what a master curve holds."""
BAND_USABLE = ("ok", "weakly_determined")
"""Band statuses whose values are estimates (others — too few lines, a misfit — are gaps)."""


@dataclass(frozen=True)
class Point:
    """One run's estimate of one parameter (values in the parameter's unit).

    Attributes
    ----------
    value
        The estimate.
    ci
        Its confidence interval ``(low, high)`` at the report's confidence level, or None.
    std_error
        Its standard uncertainty, or None.
    reliable
        False when the report marks the interval unreliable (a set-up check found it understates the error).
    note
        Why the point is special (a band's status), or ``""``.
    """

    value: float
    ci: tuple[float, float] | None
    std_error: float | None
    reliable: bool = True
    note: str = ""


@dataclass
class Series:
    """One parameter across the runs: ``points[i]`` is run ``i + 1``'s (None: a gap)."""

    name: str
    connection: str
    quantity: str
    band_hz: float | None
    unit: str
    points: list[Point | None]


def _num(x: Any) -> float | None:
    return float(x) if isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) else None


def _point(est: Any, note: str = "", reliable: bool = True) -> Point | None:
    if not isinstance(est, dict):
        return None
    v = _num(est.get("value"))
    if v is None:
        return None
    ci = est.get("ci")
    lo, hi = (_num(ci[0]), _num(ci[1])) if isinstance(ci, list) and len(ci) == 2 else (None, None)
    return Point(v, (lo, hi) if lo is not None and hi is not None else None, _num(est.get("std_error")),
                 reliable and bool(est.get("interval_reliable", True)), note)


def band_name(nominal: float) -> str:
    return f"{nominal:g}Hz"


def report_points(report: dict[str, Any], band_quantities: tuple[str, ...] = BAND_QUANTITIES_DEFAULT
                  ) -> dict[str, tuple[str, str, float | None, str, Point | None]]:
    """A report's parameters: ``name -> (connection, quantity, band Hz or None, unit, point or None)``."""
    out: dict[str, tuple[str, str, float | None, str, Point | None]] = {}
    units = report.get("units") or {}
    band_units = (report.get("bands") or {}).get("units") or {}
    for c in report["connections"]:
        if not isinstance(c, dict) or "name" not in c:
            continue
        conn = str(c["name"])
        cu = c.get("units") or {}
        for key, short in SHORT.items():
            if isinstance(c.get(key), dict):
                out[f"{conn}.{short}"] = (conn, short, None, str(cu.get(key, units.get(key, ""))), _point(c[key]))
        for row in c.get("bands") or []:
            nominal = _num(row.get("f_nominal")) if isinstance(row, dict) else None
            if nominal is None:
                continue
            status = str(row.get("status", "ok"))
            for key, short in BAND_SHORT.items():
                if short not in band_quantities:
                    continue
                p = _point(row.get(key), "" if status == "ok" else status.replace("_", " "))
                if status not in BAND_USABLE:
                    p = None
                out[f"{conn}.{short}@{band_name(nominal)}"] = (conn, short, nominal, str(band_units.get(key, "")), p)
    return out


def _converter(unit: str, ref: str, run: TrendRun, name: str) -> float:
    """The factor taking a value in ``unit`` to ``ref`` (1 when they are the same label)."""
    if unit == ref:
        return 1.0
    from frfid.units import parse_unit

    try:
        a, b = parse_unit(unit), parse_unit(ref)
    except ValueError:
        a = b = None
    if a is None or b is None or a.dims != b.dims:
        raise InputError(f"{name} is in {unit!r} here but in {ref!r} in an earlier run, and frfid cannot convert "
                         "one into the other: trend reports made with the same --units", run.source)
    return a.si / b.si


def _scaled(p: Point, f: float) -> Point:
    if f == 1.0:
        return p
    ci = None if p.ci is None else (p.ci[0] * f, p.ci[1] * f)
    return Point(p.value * f, ci, None if p.std_error is None else p.std_error * f, p.reliable, p.note)


def collect(runs: list[TrendRun], band_quantities: tuple[str, ...] = BAND_QUANTITIES_DEFAULT
            ) -> tuple[list[Series], list[str]]:
    """Every parameter of every run, as series over the runs in their order, and notices.

    A parameter a run does not have (another connection set, a band not estimated, an error record) is a gap
    in that run. Values are converted to the unit of the first run that has the parameter (N/m and kN/m, or
    lbf/in from ``--units file``); units that cannot be converted are bad input.

    Raises
    ------
    InputError
        Unconvertible units, or reports of different models (their k are not the same quantity).
    """
    series: dict[str, Series] = {}
    notices: list[str] = []
    model_of: tuple[str, TrendRun] | None = None
    converted: set[str] = set()
    n = len(runs)
    for i, run in enumerate(runs):
        if run.report is None:
            continue
        model = str((run.report.get("settings") or {}).get("model", ""))
        if model_of is None:
            model_of = (model, run)
        elif model != model_of[0]:
            raise InputError(f"this report's model is {model!r} but {model_of[1].source}'s is {model_of[0]!r}: the "
                             "parameters of different models are not the same quantity (k of kd and of kdm differ)",
                             run.source)
        for name, (conn, q, band, unit, p) in report_points(run.report, band_quantities).items():
            s = series.get(name)
            if s is None:
                s = series[name] = Series(name, conn, q, band, unit, [None] * n)
            if p is not None:
                f = _converter(unit, s.unit, run, name)
                if f != 1.0:
                    converted.add(name)
                s.points[i] = _scaled(p, f)
    _one_design(runs, list(series.values()))
    if converted:
        notices.append(f"values converted to one unit per parameter ({len(converted)} parameters had runs in "
                       "another unit)")
    errors = [r for r in runs if r.report is None]
    if errors:
        notices.append(f"{len(errors)} run(s) hold no report (an error record: {errors[0].source}: "
                       f"{errors[0].error}): gaps in every chart")
    gapped = [s.name for s in series.values() if any(p is None for p, r in zip(s.points, runs, strict=True)
                                                     if r.report is not None)]
    if gapped:
        notices.append(f"{len(gapped)} parameter(s) missing in some runs (shown as gaps), e.g. {gapped[0]}")
    return list(series.values()), notices


def _one_design(runs: list[TrendRun], series: list[Series]) -> None:
    """Refuse a run that shares no parameter with any other run (another design, or another connection set).

    Raises
    ------
    InputError
        Naming the first such run's file.
    """
    reports = [i for i, r in enumerate(runs) if r.report is not None]
    if len(reports) < 2:
        return
    shared = [s for s in series if sum(p is not None for p in s.points) >= 2]
    for i in reports:
        own = [s for s in series if s.points[i] is not None]
        if own and not any(s.points[i] is not None for s in shared):
            names = ", ".join(s.name for s in own[:3]) + (", …" if len(own) > 3 else "")
            raise InputError(f"this report shares no parameter with the other runs ({names}): a different design "
                             "or connection set?", runs[i].source)
