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
        if kind == "translation":
            return {"stiffness": (self.stiffness, self.factor), "damping": (self.damping, self.factor),
                    "mass": (self.mass, self.factor), "loss_factor": ("1", 1.0)}
        return parameter_units(kind, self.file_units)

    def as_dict(self) -> dict[str, str]:
        return {"stiffness": self.stiffness, "damping": self.damping, "mass": self.mass,
                "loss_factor": "1", "frequency": "Hz"}

    def scale(self, parameter: str) -> float:
        """Divide an SI value of ``parameter`` by this to get report units."""
        return 1.0 if PARAMETER_UNITS.get(parameter) is None else self.factor


def sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 hex digest of a file's bytes."""
    h = hashlib.sha256()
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
        per = units.for_connection(cr.connection)
        for key, est in cr.parameters.items():
            f = per[key][1]
            c[key] = {"value": est.value / f, "ci": [est.ci[0] / f, est.ci[1] / f], "std_error": est.std_error / f}
        c["units"] = {key: per[key][0] for key in cr.parameters}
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
        "diagnostics": full.get("diagnostics", {}),
        "warnings": list(result.warnings),
        "notices": [*(notices or []), *result.notices],
        "checks": {"passed": True, "items": []},
    }
    return _clean(report)


def dumps(report: dict[str, Any]) -> str:
    """The report as JSON text (indented, stable key order, newline-terminated)."""
    return json.dumps(report, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def _g(x: float) -> str:
    return "" if not math.isfinite(x) else f"{x:.10g}"


PER_LINE_COLUMNS = ("frequency_hz", "connection", "stiffness", "damping", "stiffness_std", "damping_std",
                    "weight", "used")


def per_line_csv(result: Result, units: ReportUnits) -> str:
    """Per-frequency table: one row per line per connection, columns :data:`PER_LINE_COLUMNS`.

    Values in report units; an empty cell where a per-line value is undefined (singular line).
    """
    import numpy as np

    pl = result.per_line
    f = np.array([units.for_connection(cr.connection)["stiffness"][1] for cr in result.connections])
    out = io.StringIO()
    out.write(",".join(PER_LINE_COLUMNS) + "\n")
    names = [cr.connection.name for cr in result.connections]
    freq = pl.frequency.tolist()
    used = pl.used.tolist()
    singular = [str(r) == "singular" for r in pl.reason]  # the engine stores 0 there: no value exists
    cols = [(pl.stiffness / f).tolist(), (pl.damping / f).tolist(), (pl.stiffness_std / f).tolist(),
            (pl.damping_std / f).tolist(), pl.weight.tolist()]
    for i, fr in enumerate(freq):
        for j, name in enumerate(names):
            k, d, ks, ds = ("", "", "", "") if singular[i] else (_g(cols[0][i][j]), _g(cols[1][i][j]),
                                                                 _g(cols[2][i][j]), _g(cols[3][i][j]))
            out.write(f"{fr:.10g},{_csv_name(name)},{k},{d},{ks},{ds},{_g(cols[4][i][j])},{int(bool(used[i]))}\n")
    return out.getvalue()


SUMMARY_COLUMNS = ("dataset", "connection", "type", "dofs", "parameter", "value", "ci_low", "ci_high", "std_error",
                   "unit", "lines_used", "lines_total", "warnings")


def summary_rows(report: dict[str, Any], dataset: str = "") -> list[list[str]]:
    """Rows of the summary table (one per connection and parameter), as strings."""
    rows = []
    units = report["units"]
    for c in report["connections"]:
        for key in ("stiffness", "damping", "mass", "loss_factor"):
            if key not in c:
                continue
            est = c[key]
            rows.append([dataset, c["name"], c["type"], " ".join(c["dofs"]), key, _gj(est["value"]),
                         _gj(est["ci"][0]), _gj(est["ci"][1]), _gj(est["std_error"]),
                         c.get("units", {}).get(key, units[key]),
                         str(report["lines"]["used"]), str(report["lines"]["total"]), " | ".join(c["warnings"])])
    return rows


def summary_csv(report: dict[str, Any], dataset: str = "") -> str:
    """Summary table as CSV: one row per connection and parameter, columns :data:`SUMMARY_COLUMNS`."""
    import csv

    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS)
    w.writerows(summary_rows(report, dataset))
    return out.getvalue()


def _gj(x: float | None) -> str:
    return "" if x is None else f"{x:.10g}"


def _csv_name(name: str) -> str:
    return f'"{name}"' if ("," in name or '"' in name) else name
