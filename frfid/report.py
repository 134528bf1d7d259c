"""Reports: the JSON report (schema ``frfid.report/1``), the per-frequency CSV and the summary CSV.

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

SCHEMA = "frfid.report/1"

INTERVAL_KINDS = {
    "ci": "statistical (type A): from the scatter of the fit, at the report's confidence level; std_error is its "
          "standard error",
    "total.ci": "present when type-B terms were declared (settings.uncertainty_budget): the statistical and the "
                "declared terms combined (GUM; Welch-Satterthwaite effective dof, Student-t coverage factor); "
                "total.components lists each standard uncertainty",
    "interval_reliable": "false when a check found the interval understates the error (connection reasons)",
}
"""What each interval of a parameter in the report is (the report's ``intervals`` section)."""

PARAMETER_UNITS = {"stiffness": "stiffness", "damping": "damping", "mass": "mass", "loss_factor": None}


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

    @classmethod
    def choose(cls, system: str, file_units: Units) -> tuple[ReportUnits, str | None]:
        """SI units, or the file's own (``system="file"``); returns the units and a notice if SI was kept."""
        if system == "si":
            return cls(), None
        if file_units.known and file_units.length:
            return cls(file_units.stiffness, file_units.damping, f"{file_units.force} s^2/{file_units.length}",
                       file_units.stiffness_to_si), None
        return cls(), "results in SI units: the connected file's units have no length unit to report in"

    def as_dict(self) -> dict[str, str]:
        return {"stiffness": self.stiffness, "damping": self.damping, "mass": self.mass,
                "loss_factor": "1", "frequency": "Hz"}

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
                 notices: list[str] | None = None) -> dict[str, Any]:
    """Assemble the ``frfid.report/1`` dictionary from an engine result (values scaled to ``units``).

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
    """
    full = result.to_dict(per_line=False)
    conns = []
    for cr in result.connections:
        c: dict[str, Any] = {"name": cr.connection.name, "type": cr.connection.kind,
                             "dofs": [d.name for d in cr.connection.dofs]}
        for key, est in cr.parameters.items():
            f = units.scale(key)
            c[key] = {"value": est.value / f, "ci": [est.ci[0] / f, est.ci[1] / f], "std_error": est.std_error / f}
            c[key]["interval_reliable"] = key not in cr.unreliable
            if key in cr.budget:
                c[key]["total"] = _scaled_budget(cr.budget[key], f)
        c["interval_reliable"] = cr.interval_reliable
        c["reasons"] = list(cr.reasons)
        c["warnings"] = list(cr.warnings)
        conns.append(c)
    settings = {**settings, "model": result.model, "confidence": result.confidence,
                "noise_model": result.noise_model, "dofs": [d.name for d in result.dofs]}
    report = {
        "schema": SCHEMA,
        "frfid_version": __version__,
        "inputs": inputs,
        "settings": settings,
        "units": units.as_dict(),
        "connections": conns,
        "lines": result.lines,
        "noise": {"model": result.noise_model, "scale": result.noise_scale, "n_eff": result.n_eff},
        "intervals": INTERVAL_KINDS,
        "diagnostics": full.get("diagnostics", {}),
        "warnings": list(result.warnings),
        "notices": list(dict.fromkeys([*(notices or []), *result.notices])),  # each distinct notice once
        "checks": {"passed": True, "items": []},
    }
    return _clean(report)


def _scaled_budget(b: dict[str, Any], f: float) -> dict[str, Any]:
    """A parameter's budget entry in report units (``f``: SI value = report value × f)."""
    return {**b, "std_uncertainty": b["std_uncertainty"] / f, "ci": [b["ci"][0] / f, b["ci"][1] / f],
            "components": {k: v / f for k, v in b["components"].items()}}


def dumps(report: dict[str, Any]) -> str:
    """The report as JSON text (indented, stable key order, newline-terminated)."""
    return json.dumps(report, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def _g(x: float) -> str:
    return "" if not math.isfinite(x) else f"{x:.10g}"


PER_LINE_COLUMNS = ("frequency [Hz]", "connection", "stiffness [{stiffness}]", "damping [{damping}]",
                    "stiffness_std [{stiffness}]", "damping_std [{damping}]", "weight [1]", "used", "excluded")
"""Per-line CSV header; ``{stiffness}`` and ``{damping}`` are the report units (e.g. ``N/m``, ``lbf s/in``)."""


def per_line_header(units: ReportUnits) -> list[str]:
    """The per-line CSV's column names with the units filled in."""
    return [c.format(stiffness=units.stiffness, damping=units.damping) for c in PER_LINE_COLUMNS]


def per_line_csv(result: Result, units: ReportUnits) -> str:
    """Per-frequency table: one row per line per connection, columns :func:`per_line_header`.

    Values in report units, named in the header (``stiffness [N/m]``: one header row, so pandas and
    spreadsheets read the file as it is); an empty cell where a per-line value is undefined (singular line).
    ``excluded`` says why a line was left out of the fit (``band``, ``exclude``, ``singular``, ``sensitive``,
    ``outlier``), empty for a used line.
    """
    import csv

    pl = result.per_line
    f = units.factor
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(per_line_header(units))
    names = [cr.connection.name for cr in result.connections]
    freq = pl.frequency.tolist()
    used = pl.used.tolist()
    reasons = [str(r) for r in pl.reason]
    singular = [r == "singular" for r in reasons]  # the engine stores 0 there: no value exists
    cols = [(pl.stiffness / f).tolist(), (pl.damping / f).tolist(), (pl.stiffness_std / f).tolist(),
            (pl.damping_std / f).tolist(), pl.weight.tolist()]
    for i, fr in enumerate(freq):
        for j, name in enumerate(names):
            k, d, ks, ds = ("", "", "", "") if singular[i] else (_g(cols[0][i][j]), _g(cols[1][i][j]),
                                                                 _g(cols[2][i][j]), _g(cols[3][i][j]))
            w.writerow([f"{fr:.10g}", name, k, d, ks, ds, _g(cols[4][i][j]), int(bool(used[i])),
                        "" if used[i] else reasons[i]])
    return out.getvalue()


SUMMARY_COLUMNS = ("dataset", "connection", "type", "dofs", "parameter", "value", "ci_low", "ci_high", "std_error",
                   "unit", "lines_used", "lines_total", "warnings", "interval_reliable", "reasons", "total_ci_low",
                   "total_ci_high", "total_std_uncertainty")
"""``ci_low``/``ci_high``/``std_error``: the statistical (type A) interval; ``total_*``: the interval of the
uncertainty budget (statistical and declared type-B terms), empty when no budget was declared;
``interval_reliable``: ``no`` when a check found the interval understates the error (``reasons`` says why)."""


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
    that concern that parameter (see :func:`warnings_for`) followed by the run's own warnings (which concern
    every estimate), joined by `` | ``.
    """
    if dataset is None:
        dataset = str(report.get("inputs", {}).get("connected", {}).get("path", ""))
    rows = []
    units = report["units"]
    for c in report["connections"]:
        for key in ("stiffness", "damping", "mass", "loss_factor"):
            if key not in c:
                continue
            est = c[key]
            warns = [*warnings_for(c, key), *report.get("warnings", [])]
            rows.append([dataset, c["name"], c["type"], " ".join(c["dofs"]), key, _gj(est["value"]),
                         _gj(est["ci"][0]), _gj(est["ci"][1]), _gj(est["std_error"]), units[key],
                         str(report["lines"]["used"]), str(report["lines"]["total"]), " | ".join(warns),
                         "yes" if est.get("interval_reliable", True) else "no", " | ".join(c.get("reasons", [])),
                         *_total_cells(est.get("total"))])
    return rows


def summary_csv(report: dict[str, Any], dataset: str | None = None) -> str:
    """Summary table as CSV: one row per connection and parameter, columns :data:`SUMMARY_COLUMNS`."""
    import csv

    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS)
    w.writerows(summary_rows(report, dataset))
    return out.getvalue()


def _total_cells(total: dict[str, Any] | None) -> list[str]:
    if not total:
        return ["", "", ""]
    return [_gj(total["ci"][0]), _gj(total["ci"][1]), _gj(total["std_uncertainty"])]


def _gj(x: float | None) -> str:
    return "" if x is None else f"{x:.10g}"
