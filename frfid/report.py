"""Reports: the JSON report (schema ``frfid.report/2``), the per-frequency CSV and the summary CSV.

All output is deterministic: the same inputs and options give byte-identical text (no timestamps, fixed
ordering, fixed number formatting).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from frfid import __version__

if TYPE_CHECKING:
    from frfid.engine import Result
    from frfid.units import Units

SCHEMA = "frfid.report/2"
"""Report schema: 2 adds the optional per-band estimates (``bands``, ``connections[].bands[]``; docs/bands.md), the
fractional model's parameters and ``diagnostics.frequency_trend``; nothing of 1 changed meaning."""

INTERVAL_KINDS = {
    "ci": "the headline interval, at the report's confidence level: statistical (type A, from the scatter of the "
          "fit) and every systematic term frfid estimates itself (the H1 force-noise correction's uncertainty, a "
          "window's smoothing carried when the files do not state the window) combined (GUM); std_error is its "
          "standard uncertainty, dof the effective degrees of freedom of its Student-t quantile",
    "statistical.ci": "the statistical (type A) interval alone; systematic_terms.components and .shares list "
                      "each term's standard uncertainty and share of the variance when there are any",
    "total.ci": "present when type-B terms were declared (settings.uncertainty_budget): the statistical and the "
                "declared terms combined (GUM; Welch-Satterthwaite effective dof, Student-t coverage factor); "
                "total.components lists each standard uncertainty",
    "interval_reliable": "false when a check found the interval understates the error (connection reasons; "
                         "the parameter's own in its reasons)",
    "systematic.bound": "present where a set-up check found systematic error it could bound from the data: a bound "
                        "on that error (the spread of the estimates from four parts of the band, a bias bound); "
                        "checks decide on the interval widened by it on both sides (docs/checks.md)",
}
"""What each interval of a parameter in the report is (the report's ``intervals`` section)."""

PARAMETER_UNITS = {"stiffness": "stiffness", "damping": "damping", "mass": "mass", "loss_factor": None,
                   "k0": "stiffness", "k_inf": "stiffness", "tau": None, "alpha": None}


@dataclass(frozen=True)
class ReportUnits:
    """Units results are reported in, and the factor that takes each from SI.

    Attributes
    ----------
    stiffness, damping, mass
        Unit names (e.g. ``N/m``, ``N s/m``, ``kg`` or ``lbf/in``, ``lbf s/in``, ``lbf s^2/in``).
    factor
        SI value = report value × factor (the same for stiffness, damping and mass: force/length × s^n).
    """

    stiffness: str = "N/m"
    damping: str = "N s/m"
    mass: str = "kg"
    factor: float = 1.0
    file_units: Units | None = None
    """The file units reported in (None: SI); parameters at rotational DOFs take their units from them."""

    @classmethod
    def choose(cls, system: str, file_units: Units) -> tuple[ReportUnits, str | None]:
        """SI units, or the file's own (``system="file"``); returns the units and a notice if SI was kept."""
        if system == "si":
            return cls(), None
        if file_units.known and file_units.length:
            return cls(file_units.stiffness, file_units.damping, f"{file_units.force} s^2/{file_units.length}",
                       file_units.stiffness_to_si, file_units), None
        return cls(), "results in SI units: the connected file's units have no length unit to report in"

    def for_connection(self, connection: Any) -> dict[str, tuple[str, float]]:
        """Each parameter's unit label and factor (SI = reported × factor) for one connection: translational
        entries in :attr:`stiffness` etc., rotational ones in N·m/rad (or file moment / angle), couplings
        between a translation and a rotation in N/rad (:mod:`frfid.dofunits`)."""
        from frfid.dofunits import parameter_units

        kind = connection.entry_kind
        if self.stiffness.startswith("unrecognised") and kind != "translation":  # values in the files' own units
            top = "moment" if kind == "rotation" else "force"
            return {"stiffness": (f"unrecognised file {top}/angle", 1.0),
                    "damping": (f"unrecognised file {top} s/angle", 1.0),
                    "mass": (f"unrecognised file {top} s^2/angle", 1.0), "loss_factor": ("1", 1.0)}
        fractional = {"k0": (self.stiffness, self.factor), "k_inf": (self.stiffness, self.factor), "tau": ("s", 1.0),
                      "alpha": ("1", 1.0)}  # the fractional model (a translational mount)
        if kind == "translation":
            return {"stiffness": (self.stiffness, self.factor), "damping": (self.damping, self.factor),
                    "mass": (self.mass, self.factor), "loss_factor": ("1", 1.0), **fractional}
        return {**fractional, **parameter_units(kind, self.file_units)}

    def as_dict(self) -> dict[str, str]:
        return {"stiffness": self.stiffness, "damping": self.damping, "mass": self.mass,
                "loss_factor": "1", "frequency": "Hz", "k0": self.stiffness, "k_inf": self.stiffness, "tau": "s",
                "alpha": "1"}

    def scale(self, parameter: str) -> float:
        """Divide an SI value of ``parameter`` by this to get report units."""
        return 1.0 if PARAMETER_UNITS.get(parameter) is None else self.factor


def sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 hex digest of a file's bytes (of the bytes read, for input from a pipe or stdin)."""
    from frfid.io import is_stream, read_bytes

    h = hashlib.sha256()
    if is_stream(path):
        h.update(read_bytes(path))
        return h.hexdigest()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _clean(x: Any) -> Any:
    """JSON-safe: numpy scalars to Python, non-finite floats to None, tuples to lists."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if hasattr(x, "tolist") and not isinstance(x, str):
        return _clean(x.tolist())
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    return x


def build_report(result: Result, inputs: dict[str, Any], settings: dict[str, Any], units: ReportUnits,
                 notices: list[str] | None = None, meta: dict[str, str] | None = None) -> dict[str, Any]:
    """Assemble the ``frfid.report/2`` dictionary from an engine result (values scaled to ``units``).

    Parameters
    ----------
    result
        The engine's :class:`frfid.engine.Result` (SI).
    inputs
        ``{"connected": {...}, "free": [{...}]}`` with path, sha256, format, quantity of each file.
    settings
        The options the run used (band, exclusions, model, confidence, …).
    units
        Units to report in.
    notices
        Extra notices (readers, unit choice).
    meta
        The test's metadata as the user gave it (``--meta``, a check file's ``[dataset.meta]``): the report's
        ``meta`` section, key → text; what the files say is in each input's ``meta``.
    """
    full = result.to_dict(per_line=False)
    conns = []
    for cr in result.connections:
        c: dict[str, Any] = {"name": cr.connection.name, "type": cr.connection.kind,
                             "dofs": [d.name for d in cr.connection.dofs]}
        per = units.for_connection(cr.connection)
        for key, est in cr.parameters.items():
            f = per[key][1]
            c[key] = {"value": est.value / f, "ci": [est.ci[0] / f, est.ci[1] / f], "std_error": est.std_error / f}
            if est.dof is not None and math.isfinite(est.std_error):
                c[key]["dof"] = est.dof
            c[key]["interval_reliable"] = key not in cr.unreliable
            c[key]["reasons"] = list(cr.parameter_reasons.get(key, []))
            st = cr.statistical.get(key, est)
            c[key]["statistical"] = {"ci": [st.ci[0] / f, st.ci[1] / f], "std_error": st.std_error / f,
                                     **({"dof": st.dof} if st.dof is not None and math.isfinite(st.std_error) else {})}
            if key in cr.systematic_terms:
                sy = cr.systematic_terms[key]
                c[key]["systematic_terms"] = {"components": {k: v / f for k, v in sy["components"].items()},
                                              "shares": dict(sy["shares"])}
            if key in cr.budget:
                c[key]["total"] = _scaled_budget(cr.budget[key], f)
            if key in cr.systematic:
                sysd = cr.systematic[key]
                c[key]["systematic"] = {"bound": sysd["bound"] / f,
                                        "components": {k: v / f for k, v in sysd["components"].items()},
                                        "covers": list(sysd["covers"])}
        c["units"] = {key: per[key][0] for key in cr.parameters}
        c["interval_reliable"] = cr.interval_reliable
        c["reasons"] = list(cr.reasons)
        c["warnings"] = list(cr.warnings)
        if result.bands is not None:
            c["bands"] = band_rows(result.bands.estimates[cr.connection.name], units)
        conns.append(c)
    settings = {**settings, "model": result.model, "confidence": result.confidence,
                "noise_model": result.noise_model, "dofs": [d.name for d in result.dofs]}
    report = {
        "schema": SCHEMA,
        "frfid_version": __version__,
        "meta": dict(meta or {}),
        "inputs": inputs,
        "settings": settings,
        "units": units.as_dict(),
        "connections": conns,
        "lines": result.lines,
        "noise": {"model": result.noise_model, "scale": result.noise_scale, "n_eff": result.n_eff},
        "intervals": INTERVAL_KINDS,
        "diagnostics": full.get("diagnostics", {}),
        "diagnosis": full.get("diagnosis"),
        "warnings": list(result.warnings),
        "notices": list(dict.fromkeys([*(notices or []), *result.notices])),  # each distinct notice once
        "dofs_ignored": dict(result.ignored_dofs),
        "checks": {"passed": True, "items": []},
    }
    if result.bands is not None:
        from frfid.engine.bands import MIN_BAND_LINES

        bs = result.bands
        report["bands"] = {"kind": bs.kind, "count": len(bs.bands), "noise_scale": list(bs.noise_scale),
                           "n_eff": bs.n_eff, "dof": bs.dof, "min_lines": MIN_BAND_LINES,
                           "units": band_units(units)}
    return _clean(report)


def _scaled_budget(b: dict[str, Any], f: float) -> dict[str, Any]:
    """A parameter's budget entry in report units (``f``: SI value = report value × f)."""
    return {**b, "std_uncertainty": b["std_uncertainty"] / f, "ci": [b["ci"][0] / f, b["ci"][1] / f],
            "components": {k: v / f for k, v in b["components"].items()}}
BAND_PARAMETERS = ("stiffness", "imag", "loss_factor", "magnitude", "level", "damping")
"""Per-band parameters in reports and the band CSV (see docs/bands.md)."""


def band_units(units: ReportUnits) -> dict[str, str]:
    """Units of the per-band parameters in a report."""
    return {"stiffness": units.stiffness, "imag": units.stiffness, "magnitude": units.stiffness,
            "damping": units.damping, "loss_factor": "1", "level": "dB re 1 N/m", "frequency": "Hz"}


def _band_scale(key: str, units: ReportUnits) -> float:
    return units.factor if key in ("stiffness", "imag", "magnitude", "damping") else 1.0


def band_rows(estimates: list[Any], units: ReportUnits) -> list[dict[str, Any]]:
    """``connections[].bands[]`` of the report: one dict per band (values scaled to ``units``; the level L_k is
    always re 1 N/m)."""
    out = []
    for be in estimates:
        b = be.band
        row: dict[str, Any] = {"f_lo": b.lo, "f_hi": b.hi, "f_centre": b.centre, "f_nominal": b.nominal,
                               "lines_used": be.lines_used, "lines_total": be.lines_total, "partial": be.partial,
                               "status": be.status, "reason": be.reason}
        for key in BAND_PARAMETERS:
            est = be.parameters.get(key)
            if est is None:
                row[key] = None
                continue
            f = _band_scale(key, units)
            row[key] = {"value": est.value / f, "ci": [est.ci[0] / f, est.ci[1] / f], "std_error": est.std_error / f}
        out.append(row)
    return out


BAND_COLUMNS = ("connection", "f_lo_hz", "f_hi_hz", "f_centre_hz", "f_nominal_hz", "lines_used", "lines_total",
                "status", *(f"{k}{s}" for k in BAND_PARAMETERS for s in ("", "_ci_low", "_ci_high", "_std_error")),
                "reason")


def bands_csv(report: dict[str, Any]) -> str:
    """Per-band table (``--bands-csv``): one row per connection and band, columns :data:`BAND_COLUMNS`, values
    in the report's units (``report["bands"]["units"]``); empty cells where a band is not estimated."""
    import csv

    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(BAND_COLUMNS)
    for c in report["connections"]:
        for row in c.get("bands", []):
            cells = [c["name"], _gj(row["f_lo"]), _gj(row["f_hi"]), _gj(row["f_centre"]), _gj(row["f_nominal"]),
                     str(row["lines_used"]), str(row["lines_total"]), row["status"]]
            for key in BAND_PARAMETERS:
                est = row[key]
                cells += (["", "", "", ""] if est is None else
                          [_gj(est["value"]), _gj(est["ci"][0]), _gj(est["ci"][1]), _gj(est["std_error"])])
            cells.append(row["reason"])
            w.writerow(cells)
    return out.getvalue()


def dumps(report: dict[str, Any]) -> str:
    """The report as JSON text (indented, stable key order, newline-terminated)."""
    from frfid.display import utf8_safe

    return utf8_safe(json.dumps(report, indent=2, ensure_ascii=False, allow_nan=False)) + "\n"


def _g(x: float) -> str:
    return "" if not math.isfinite(x) else f"{x:.10g}"


PER_LINE_COLUMNS = ("frequency [Hz]", "connection", "stiffness [{stiffness}]", "damping [{damping}]",
                    "stiffness_std [{stiffness}]", "damping_std [{damping}]", "weight [1]", "used", "excluded",
                    "connection_reliable")
"""Per-line CSV header; ``{stiffness}`` and ``{damping}`` are the report units (e.g. ``N/m``, ``lbf s/in``);
``connection_reliable`` is ``no`` on every row of a connection whose interval a set-up check marked unreliable."""


def per_line_csv(result: Result, units: ReportUnits) -> str:
    """Per-frequency table: one row per line per connection, columns :data:`PER_LINE_COLUMNS`.

    Values in report units, named in the header (``stiffness [N/m]``: one header row, so pandas and
    spreadsheets read the file as it is; ``N·m/rad`` when every connection is rotational). When the connections'
    units differ (rotational entries in N·m/rad beside translational ones in N/m, translation–rotation couplings
    in N/rad), the value columns carry no unit and two last columns,
    ``stiffness_unit`` and ``damping_unit``, give each row's. An empty cell where a per-line value is undefined
    (singular line). ``excluded`` says why a line was left out of the fit (``band``, ``exclude``, ``singular``,
    ``sensitive``, ``outlier``), empty for a used line. ``connection_reliable``: ``yes``, or ``no`` when a set-up
    check marked the connection's interval unreliable (the report's ``reasons`` say why).
    """
    import csv

    import numpy as np

    pl = result.per_line
    per_conn = [units.for_connection(cr.connection) for cr in result.connections]
    f = np.array([u["stiffness"][1] for u in per_conn])
    fd = np.array([u["damping"][1] for u in per_conn])
    labels = [(u["stiffness"][0], u["damping"][0]) for u in per_conn]
    mixed = len(set(labels)) > 1
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    if mixed:  # rotational or coupling entries beside translational ones: one unit per row, not per column
        w.writerow([c.replace(" [{stiffness}]", "").replace(" [{damping}]", "") for c in PER_LINE_COLUMNS]
                   + ["stiffness_unit", "damping_unit"])
    else:
        k_unit, d_unit = labels[0] if labels else (units.stiffness, units.damping)
        w.writerow([c.format(stiffness=k_unit, damping=d_unit) for c in PER_LINE_COLUMNS])
    names = [cr.connection.name for cr in result.connections]
    reliable = ["yes" if cr.interval_reliable else "no" for cr in result.connections]
    freq = pl.frequency.tolist()
    used = pl.used.tolist()
    reasons = [str(r) for r in pl.reason]
    singular = [r == "singular" for r in reasons]  # the engine stores 0 there: no value exists
    cols = [(pl.stiffness / f).tolist(), (pl.damping / fd).tolist(), (pl.stiffness_std / f).tolist(),
            (pl.damping_std / fd).tolist(), pl.weight.tolist()]
    for i, fr in enumerate(freq):
        for j, name in enumerate(names):
            k, d, ks, ds = ("", "", "", "") if singular[i] else (_g(cols[0][i][j]), _g(cols[1][i][j]),
                                                                 _g(cols[2][i][j]), _g(cols[3][i][j]))
            w.writerow([f"{fr:.10g}", name, k, d, ks, ds, _g(cols[4][i][j]), int(bool(used[i])),
                        "" if used[i] else reasons[i], reliable[j], *(labels[j] if mixed else ())])
    return out.getvalue()


SUMMARY_COLUMNS = ("dataset", "connection", "type", "dofs", "parameter", "value", "ci_low", "ci_high", "std_error",
                   "unit", "lines_used", "lines_total", "warnings", "interval_reliable", "reasons", "total_ci_low",
                   "total_ci_high", "total_std_uncertainty", "run_warnings")
"""``ci_low``/``ci_high``/``std_error``: the statistical (type A) interval; ``total_*``: the interval of the
uncertainty budget (statistical and declared type-B terms), empty when no budget was declared;
``interval_reliable``: ``no`` when a check found the interval understates the error (``reasons`` says why, for
that parameter); ``warnings``: the connection's warnings that concern the parameter; ``run_warnings``: the run's
own warnings (its diagnosis first), on the dataset's first row only."""


PARAMETER_WORDS = {"stiffness": ("stiffness",), "damping": ("damping",), "mass": ("mass",),
                   "loss_factor": ("loss_factor", "loss factor")}


def warnings_for(connection: dict[str, Any], parameter: str) -> list[str]:
    """The connection's warnings that concern ``parameter``: those naming it, and those naming no parameter."""
    out = []
    for w in connection["warnings"]:
        named = {p for p, words in PARAMETER_WORDS.items() if any(word in w for word in words)}
        if not named or parameter in named:
            out.append(w)
    return out


def summary_rows(report: dict[str, Any], dataset: str | None = None) -> list[list[str]]:
    """Rows of the summary table (one per connection and parameter), as strings.

    ``dataset`` defaults to the connected file's path. Each row's ``warnings`` are the connection's warnings
    that concern that parameter (see :func:`warnings_for`), joined by `` | ``; the run's own warnings (which
    concern every estimate; the diagnosis first) are the last column of the first row only, not repeated.
    """
    if dataset is None:
        dataset = str(report.get("inputs", {}).get("connected", {}).get("path", ""))
    rows = []
    units = report["units"]
    for c in report["connections"]:
        for key in ("stiffness", "damping", "mass", "loss_factor", "k0", "k_inf", "tau", "alpha"):
            if key not in c:
                continue
            est = c[key]
            run = run_warnings(report) if not rows else []
            rows.append([dataset, c["name"], c["type"], " ".join(c["dofs"]), key, _gj(est["value"]),
                         _gj(est["ci"][0]), _gj(est["ci"][1]), _gj(est["std_error"]),
                         c.get("units", {}).get(key, units[key]),
                         str(report["lines"]["used"]), str(report["lines"]["total"]), " | ".join(warnings_for(c, key)),
                         "yes" if est.get("interval_reliable", True) else "no",
                         " | ".join(est.get("reasons", c.get("reasons", []))), *_total_cells(est.get("total")),
                         " | ".join(run)])
    return rows


def run_warnings(report: dict[str, Any]) -> list[str]:
    """The run's own warnings, its diagnosis (when there is one) first."""
    d = report.get("diagnosis")
    return [*([f"DIAGNOSIS: {d['headline']}"] if d else []), *report.get("warnings", [])]


def summary_csv(report: dict[str, Any], dataset: str | None = None) -> str:
    """Summary table as CSV: one row per connection and parameter, columns :data:`SUMMARY_COLUMNS`, then one
    column per traceability item (:func:`frfid.meta.trace_items`: ``meta.serial``…, ``frfid.version``,
    ``input.connected.sha256``…, ``file.connected.uff.description``…) repeated on every row, so that rows
    concatenated from many runs still say which test each came from."""
    import csv

    from frfid.meta import trace_items

    trace = trace_items(report)
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow([*SUMMARY_COLUMNS, *(name for name, _ in trace)])
    w.writerows([*row, *(value for _, value in trace)] for row in summary_rows(report, dataset))
    return out.getvalue()


def _total_cells(total: dict[str, Any] | None) -> list[str]:
    if not total:
        return ["", "", ""]
    return [_gj(total["ci"][0]), _gj(total["ci"][1]), _gj(total["std_uncertainty"])]


def _gj(x: float | None) -> str:
    return "" if x is None else f"{x:.10g}"


def _csv_name(name: str) -> str:
    return f'"{name}"' if ("," in name or '"' in name) else name


TABLE_COLUMNS = ("frequency_hz", "connection", "source", "status", "storage_stiffness", "loss_stiffness",
                 "magnitude", "loss_factor", "storage_stiffness_ci_low", "storage_stiffness_ci_high",
                 "loss_factor_ci_low", "loss_factor_ci_high", "stiffness_unit")
"""``stiffness_unit`` names the unit of the row's stiffness columns (storage, loss, magnitude and the storage
interval): N/m, N·m/rad or N/rad in SI (the report's units with ``--units file``); ``loss_factor`` is 1."""
TABLE_POINTS_PER_OCTAVE = 12
"""Frequency resolution of a fitted model's stiffness table (log-spaced points per octave)."""


def table_source(result: Result) -> str:
    """Where :func:`stiffness_table` takes its curves from: ``"fractional"``, ``"bands"`` or ``"constant"``
    (a fractional fit frfid calls a misfit gives way to the band values when they are there)."""
    if result.model == "fractional":
        misfit = bool(result.diagnostics.get("fractional", {}).get("misfit"))
        return "bands" if misfit and result.bands is not None else "fractional"
    return "bands" if result.bands is not None else "constant"


def stiffness_table(result: Result, units: ReportUnits) -> str:
    """A stiffness table ``k(f)``, ``η(f)`` for multibody and FE tools (``--stiffness-table``), CSV.

    One row per frequency and connection, columns :data:`TABLE_COLUMNS`: storage stiffness ``Re k`` and loss
    stiffness ``Im k`` and ``|k|`` in report stiffness units, loss factor ``η = Im k / Re k``, and their
    interval bounds (empty where not available). The source (:func:`table_source`), in order of preference: the
    fractional model (``--model fractional``) on a log grid of :data:`TABLE_POINTS_PER_OCTAVE` points per octave
    over the lines used — unless frfid finds it does not describe the data, and then the band values; the
    per-band values at the bands' exact centres (``--bands``; bands estimated, not misfit); else the constant
    model on the same log grid. ``status`` says what the checks found: ``ok``, or ``unreliable`` for a
    connection whose interval a set-up check (or a fractional parameter on its bound) marked unreliable; a band
    value's is the band's own (``ok``, ``weakly_determined``). The last column, ``stiffness_unit``, names each
    row's stiffness unit: a joint's rotational entries (N·m/rad) and couplings (N/rad) share the columns with
    translational ones (N/m), each in its own unit (frfid.export.jointtable writes one column per entry).
    """
    import numpy as np

    source = table_source(result)
    if source == "fractional":
        fmin, fmax = result.diagnostics["fractional"]["frequency_range_hz"]
    else:
        f_used = result.per_line.frequency[result.per_line.used]
        fmin, fmax = float(f_used.min()), float(f_used.max())
    n_pts = max(int(np.ceil(TABLE_POINTS_PER_OCTAVE * np.log2(fmax / fmin))) + 1, 2) if fmax > fmin else 1
    grid = np.geomspace(fmin, fmax, n_pts)
    w = 2 * np.pi * grid
    per = {cr.connection.name: units.for_connection(cr.connection)["stiffness"] for cr in result.connections}
    rows: list[list[str]] = []

    def emit(f: float, name: str, source: str, status: str, k: complex, ci_k: tuple[float, float] | None,
             ci_eta: tuple[float, float] | None) -> None:
        eta = k.imag / k.real if k.real != 0 else math.nan
        label, fac = per[name]  # each connection in its own unit (N/m, N·m/rad, N/rad), named in the row
        rows.append([_g(f), _csv_name(name), source, status, _g(k.real / fac), _g(k.imag / fac), _g(abs(k) / fac),
                     _g(eta), *((_g(ci_k[0] / fac), _g(ci_k[1] / fac)) if ci_k else ("", "")),
                     *((_g(ci_eta[0]), _g(ci_eta[1])) if ci_eta else ("", "")), _csv_name(label)])

    def status(cr: Any) -> str:
        return "ok" if cr.interval_reliable else "unreliable"

    if source == "fractional":
        from frfid.engine.fractional import curve
        from frfid.engine.quantiles import t_ppf

        fd = result.diagnostics["fractional"]
        tq = float(t_ppf(0.5 + result.confidence / 2.0, fd["dof"]))
        for cr in result.connections:
            p = cr.parameters
            cov = np.array(fd["covariance"][cr.name], dtype=float)
            k, se_k, se_eta = curve([p["k0"].value, p["k_inf"].value, p["tau"].value, p["alpha"].value], w,
                                    cov if np.isfinite(cov).all() else None)
            for i, f in enumerate(grid):
                eta = k[i].imag / k[i].real
                emit(float(f), cr.name, "fractional", status(cr), complex(k[i]),
                     None if se_k is None else (k[i].real - tq * se_k[i], k[i].real + tq * se_k[i]),
                     None if se_eta is None else (eta - tq * se_eta[i], eta + tq * se_eta[i]))
    elif source == "bands":
        for cr in result.connections:
            for be in result.bands.estimates[cr.name]:
                if be.status not in ("ok", "weakly_determined"):
                    continue
                p = be.parameters
                emit(be.band.centre, cr.name, f"band {be.band.nominal:g} Hz", be.status,
                     complex(p["stiffness"].value, p["imag"].value), p["stiffness"].ci, p["loss_factor"].ci)
    else:
        for cr in result.connections:
            p = cr.parameters
            k0 = p["stiffness"].value
            for f, om in zip(grid, w, strict=True):
                re = k0 - om**2 * p["mass"].value if "mass" in p else k0
                im = p["loss_factor"].value * k0 if "loss_factor" in p else om * p["damping"].value
                ci_k = p["stiffness"].ci if "mass" not in p else None
                emit(float(f), cr.name, result.model, status(cr), complex(re, im), ci_k,
                     p["loss_factor"].ci if "loss_factor" in p else None)
    out = io.StringIO()
    out.write(",".join(TABLE_COLUMNS) + "\n")
    for r in rows:
        out.write(",".join(r) + "\n")
    return out.getvalue()
