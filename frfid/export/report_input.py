"""The JSON report of ``frfid identify`` read back for export: every estimate in SI with its status.

An export never re-runs the engine: it takes the report's numbers (``frfid.report/2``), turns every value into
SI with the unit label the report gives it (:func:`frfid.units.parse_unit`), and records for each parameter
what the report says of it, as a *status*:

- ``ok``;
- ``weak`` — "is weakly determined" (its interval wider than ±50 % of the estimate);
- ``zero`` — "is consistent with 0" (its interval contains 0);
- ``undetermined`` — no finite standard error or interval, or the connection is "not determined";
- ``negative`` — a stiffness or damping ≤ 0 on the diagonal of a connection (to ground or between two DOFs),
  which no spring or damper element can hold (couplings may be negative).

and whether its interval is reliable (``interval_reliable``: false when a set-up check found it understates
the error; the reasons are kept). The exporters decide from these what becomes a card or a table cell.

Notes
-----
Band values are stored in the report divided by one factor, the report's stiffness factor (``bands.units``),
whatever the connection's kind; multiplying them back by it gives SI exactly. Parameters of the whole-band fit
carry their own unit labels (``connections[].units``), parsed one by one.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

from frfid.dof import DOF, parse_dof
from frfid.errors import InputError
from frfid.units import Dims, parse_unit

SCHEMA_PREFIX = "frfid.report/"
"""Reports an export reads: ``frfid.report/1`` and ``/2`` (2 adds bands and the fractional model)."""
STATUSES = ("ok", "weak", "zero", "undetermined", "negative")
"""A parameter's status (module docstring)."""
DIAGONAL_KINDS = ("ground", "pair")
"""Connection kinds whose stiffness and damping are diagonal spring and damper values (must be positive)."""


@dataclass(frozen=True)
class Param:
    """One parameter estimate of a connection, in SI.

    Attributes
    ----------
    key
        ``stiffness``, ``damping``, ``loss_factor``, ``mass``, ``k0``, ``k_inf``, ``tau``, ``alpha``.
    value, ci, std_error
        SI value, interval (None when the report has none) and standard error (inf when not determined).
    dims
        SI dimensions over :data:`frfid.units.BASE_KINDS`.
    unit
        The report's unit label for it (``N/m``, ``lbf/in``, ``N·m/rad``).
    status, reliable, notes
        See the module docstring; ``notes`` are the report's warnings and reasons that concern it.
    """

    key: str
    value: float
    ci: tuple[float, float] | None
    std_error: float
    dims: Dims
    unit: str
    status: str
    reliable: bool
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class BandPoint:
    """One band of a connection (``connections[].bands[]``), values in SI (None where not estimated)."""

    f_centre: float
    f_lo: float
    f_hi: float
    status: str
    reason: str
    values: dict[str, tuple[float, tuple[float, float]] | None]
    """``stiffness`` (Re k), ``imag`` (Im k), ``damping`` (Im k / ω at the centre), ``loss_factor``: (value,
    interval)."""


@dataclass(frozen=True)
class Conn:
    """One connection of the report."""

    name: str
    kind: str
    dofs: tuple[DOF, ...]
    params: dict[str, Param]
    reliable: bool
    warnings: tuple[str, ...]
    reasons: tuple[str, ...]
    joint: str = ""
    """The name of the full-matrix joint it is an entry of (``""``: none, or a diagonal joint)."""
    bands: tuple[BandPoint, ...] | None = None


@dataclass(frozen=True)
class ReportInput:
    """A report read for export (see :func:`read_report`)."""

    source: str
    """The report's path (``"<report>"`` for a dictionary passed in)."""
    sha256: str | None
    """SHA-256 of the report file's bytes (None for a dictionary)."""
    version: str
    schema: str
    model: str
    confidence: float
    inputs: tuple[tuple[str, str, str], ...]
    """(role, path, sha256) of every FRF file the report was made from."""
    conns: tuple[Conn, ...]
    joints: tuple[dict[str, Any], ...]
    """The report's full-matrix joints (``joints[]`` with ``matrix == "full"``)."""
    fractional: dict[str, Any] | None
    """``diagnostics.fractional`` (frequency range, SI covariance, dof, misfit) of a fractional-model report."""
    run_warnings: tuple[str, ...] = ()
    checks_passed: bool = True
    band_kind: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def load_report(path: str | os.PathLike[str]) -> ReportInput:
    """Read a JSON report file written by ``frfid identify -o``.

    Raises
    ------
    InputError
        Naming the file: it cannot be read, is not JSON, or is not an frfid report (or lacks what an export
        needs).
    """
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", path) from None
    try:
        report = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"is not a JSON file ({exc.__class__.__name__}: {str(exc)[:80]}); expected a report of "
                         "'frfid identify -o'", path) from None
    return read_report(report, os.fspath(path), hashlib.sha256(raw).hexdigest())


def read_report(report: Any, source: str = "<report>", sha256: str | None = None) -> ReportInput:
    """Read a report dictionary (``Run.to_dict()``, or a parsed JSON report) for export.

    Raises
    ------
    InputError
        When it is not an frfid report, or a connection lacks what an export needs (names ``source``).
    """
    where = None if source == "<report>" else source
    if not isinstance(report, dict) or not str(report.get("schema", "")).startswith(SCHEMA_PREFIX):
        raise InputError("is not an frfid report (no \"schema\": \"frfid.report/…\"); expected the JSON report of "
                         "'frfid identify -o'" if where else "not an frfid report (no \"schema\": "
                         "\"frfid.report/…\")", where)
    try:
        return _read(report, source, sha256)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise InputError(f"is an frfid report without what an export needs ({exc.__class__.__name__}: "
                         f"{str(exc)[:80]})", where) from None


def _read(report: dict[str, Any], source: str, sha256: str | None) -> ReportInput:
    settings = report.get("settings", {})
    full = [j for j in report.get("joints", []) or [] if j.get("matrix") == "full"]
    in_joint = {e["connection"]: j["name"] for j in full for e in j["entries"]}
    band_factor = _band_factors(report)
    conns = tuple(_conn(c, in_joint.get(c["name"], ""), band_factor, source) for c in report["connections"])
    if not conns:
        raise InputError("the report holds no connection", None if source == "<report>" else source)
    inputs = report.get("inputs", {})
    files = [("connected", inputs.get("connected", {}))] + [("free", f) for f in inputs.get("free", []) or []]
    diagnosis = report.get("diagnosis")
    run_warnings = ([f"DIAGNOSIS: {diagnosis['headline']}"] if isinstance(diagnosis, dict) and diagnosis.get(
        "headline") else []) + list(report.get("warnings", []))
    diag = report.get("diagnostics", {}) or {}
    return ReportInput(
        source=source, sha256=sha256, version=str(report.get("frfid_version", "?")), schema=str(report["schema"]),
        model=str(settings.get("model", "kd")), confidence=float(settings.get("confidence", 0.95)),
        inputs=tuple((role, str(f.get("path", "")), str(f.get("sha256", ""))) for role, f in files if f),
        conns=conns, joints=tuple(full),
        fractional=diag.get("fractional") if settings.get("model") == "fractional" else None,
        run_warnings=tuple(run_warnings), checks_passed=bool(report.get("checks", {}).get("passed", True)),
        band_kind=(report.get("bands") or {}).get("kind"))


def _band_factors(report: dict[str, Any]) -> dict[str, float]:
    """SI per report unit of the band values (one factor for Re k, Im k, |k| and the damping)."""
    units = (report.get("bands") or {}).get("units")
    if not units:
        return {}
    k, d = parse_unit(units["stiffness"]), parse_unit(units["damping"])
    if k is None or d is None:
        raise ValueError(f"band units {units['stiffness']!r}, {units['damping']!r} not recognised")
    return {"stiffness": k.si, "imag": k.si, "damping": d.si, "loss_factor": 1.0}


def _conn(c: dict[str, Any], joint: str, band_factor: dict[str, float], source: str) -> Conn:
    kind = str(c["type"])
    keys = [k for k in ("stiffness", "damping", "loss_factor", "mass", "k0", "k_inf", "tau", "alpha") if k in c]
    warnings = tuple(str(w) for w in c.get("warnings", []))
    reasons = tuple(str(r) for r in c.get("reasons", []))
    params = {k: _param(c, k, kind, source) for k in keys}
    bands = None
    if c.get("bands") is not None and band_factor:
        bands = tuple(_band(b, band_factor) for b in c["bands"])
    return Conn(str(c["name"]), kind, tuple(parse_dof(d) for d in c["dofs"]), params,
                bool(c.get("interval_reliable", True)), warnings, reasons, joint, bands)


def _param(c: dict[str, Any], key: str, kind: str, source: str) -> Param:
    from frfid.report import warnings_for

    est = c[key]
    label = str(c.get("units", {}).get(key, "1"))
    m = parse_unit(label)
    if m is None:
        raise InputError(f"connection {c['name']}: its {key} unit {label!r} is not one frfid converts (re-run "
                         "identify with --units si)", None if source == "<report>" else source)
    value = est.get("value")
    se = est.get("std_error")
    ci = est.get("ci")
    notes = tuple(warnings_for(c, key)) + tuple(est.get("reasons", c.get("reasons", [])))
    status = _status(key, kind, value, se, ci, notes)
    si_ci = (ci[0] * m.si, ci[1] * m.si) if ci and ci[0] is not None and ci[1] is not None else None
    return Param(key, math.nan if value is None else float(value) * m.si, si_ci,
                 math.inf if se is None else float(se) * m.si, m.dims, label, status,
                 bool(est.get("interval_reliable", c.get("interval_reliable", True))), notes)


def _status(key: str, kind: str, value: Any, se: Any, ci: Any, notes: tuple[str, ...]) -> str:
    if (value is None or se is None or not math.isfinite(float(se)) or not ci or None in ci
            or any(n.startswith("not determined") or f"{key} not determined" in n or
                   (f"{key}," in n and "not determined" in n) for n in notes)):
        return "undetermined"
    if any(f"{key} is consistent with 0" in n for n in notes):
        return "zero"
    if kind in DIAGONAL_KINDS and key in ("stiffness", "damping", "loss_factor", "k0", "k_inf") and value <= 0:
        return "negative"
    if any(f"{key} is weakly determined" in n for n in notes):
        return "weak"
    return "ok"


def _band(b: dict[str, Any], factor: dict[str, float]) -> BandPoint:
    values: dict[str, tuple[float, tuple[float, float]] | None] = {}
    for key, f in factor.items():
        est = b.get(key)
        values[key] = None if est is None else (float(est["value"]) * f, (float(est["ci"][0]) * f,
                                                                         float(est["ci"][1]) * f))
    return BandPoint(float(b["f_centre"]), float(b["f_lo"]), float(b["f_hi"]), str(b["status"]),
                     str(b.get("reason", "")), values)
