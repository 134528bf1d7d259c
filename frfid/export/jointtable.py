"""A generic joint table for FE and multibody tools: one row per frequency, columns per matrix entry, CSV or JSON.

Rows are the report's frequency axis (:mod:`frfid.export.curves`): the bands' exact centres, the fractional
model's logarithmic grid, or the constant model on a grid the caller names. Columns, for every connection
(matrix entry) ``E`` — named from its DOFs, ``k_3Z`` to ground, ``k_11Z_101Z`` between two DOFs,
``k_21Z_21RY_101Z_101RY`` for a joint's coupling entry (its (Z, RY) term) —:

=========================== =================================================== ==============================
column                      meaning                                             unit (SI; or the units system)
=========================== =================================================== ==============================
``E_storage``               storage stiffness k' = Re k                         N/m, N·m/rad or N/rad
``E_storage_ci_low/high``   its interval (the report's confidence level)        same
``E_loss``                  loss stiffness k'' = Im k                           same
``E_loss_ci_low/high``      its interval                                        same
``E_damping``               viscous equivalent d = k'' / (2πf)                  N·s/m, N·m·s/rad or N·s/rad
``E_loss_factor``           η = k'' / k'                                        1
``E_status``                ``ok``, ``weakly_determined``, ``unreliable``, ``excluded (why)``
=========================== =================================================== ==============================

and per row ``frequency`` (Hz) and ``status``, the worst of its entries' (ok < weakly_determined < unreliable <
excluded). An excluded entry's cells are empty (CSV) or null (JSON). In CSV each header names its unit in
brackets (``k_3Z_storage [N/m]``: one header row, read as it is by pandas and spreadsheets); in JSON a
``units`` map gives each column's.

Notes
-----
Storage and loss stiffness are the primary parts (what a frequency-domain FE or multibody bushing takes:
``K(f)`` and ``K''(f)`` or ``η(f)``); the viscous equivalent is derived for tools that want ``B(f)`` and is
exact at each row's frequency only.
"""

from __future__ import annotations

import io
import json
from typing import Any

from frfid import __version__
from frfid.errors import InputError
from frfid.export.common import damping_dims
from frfid.export.curves import POINTS_PER_OCTAVE, Curve, curves
from frfid.export.report_input import Conn, ReportInput, read_report
from frfid.units import UnitSystem, unit_system

SCHEMA = "frfid.jointtable/1"
STATUS_ORDER = ("ok", "weakly_determined", "unreliable", "excluded")
PARTS = ("storage", "storage_ci_low", "storage_ci_high", "loss", "loss_ci_low", "loss_ci_high", "damping",
         "loss_factor", "status")


def entry_name(conn: Conn) -> str:
    """The column stem of a connection: ``k_`` and its DOFs without signs (``k_11Z_101Z``)."""
    return "k_" + "_".join(f"{d.node}{d.direction}" for d in conn.dofs)


def _rank(status: str) -> int:
    for i, s in enumerate(STATUS_ORDER):
        if status.startswith(s):
            return i
    return len(STATUS_ORDER)


def _columns(cvs: list[Curve], system: UnitSystem) -> tuple[list[str], dict[str, str]]:
    cols = ["frequency", "status"]
    units = {"frequency": "Hz", "status": ""}
    for cv in cvs:
        stem = entry_name(cv.conn)
        p = cv.conn.params
        k_dims = (p["stiffness"] if "stiffness" in p else p["k0"]).dims
        for part in PARTS:
            col = f"{stem}_{part}"
            cols.append(col)
            units[col] = ("" if part == "status" else "1" if part == "loss_factor"
                          else system.label(damping_dims(k_dims)) if part == "damping" else system.label(k_dims))
    return cols, units


def table_rows(rep: ReportInput, source: str = "auto", units: str = "SI",
               frequencies: tuple[float, float] | None = None,
               points_per_octave: int = POINTS_PER_OCTAVE) -> tuple[list[str], dict[str, str], list[dict[str, Any]],
                                                                    str]:
    """The table as columns, their units, rows (dicts; None where empty) and the source used.

    Raises
    ------
    InputError
        Unknown units system, a source the report lacks, or no usable value.
    """
    import numpy as np

    try:
        system = unit_system(units)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    cvs = curves(rep, source, frequencies, points_per_octave)
    if not cvs or not any(cv.usable.any() for cv in cvs):
        raise InputError("leaves nothing to tabulate: no connection has a usable value",
                         None if rep.source == "<report>" else rep.source)
    cols, col_units = _columns(cvs, system)
    freqs = sorted({float(f) for cv in cvs for f in cv.frequency})
    rows: list[dict[str, Any]] = []
    for f in freqs:
        row: dict[str, Any] = {"frequency": f}
        worst = "ok"
        for cv in cvs:
            stem = entry_name(cv.conn)
            idx = np.nonzero(cv.frequency == f)[0]
            status = cv.status[idx[0]] if idx.size else "excluded (no value at this frequency)"
            if status.startswith("excluded: "):
                status = "excluded (" + status[len("excluded: "):].split(":")[0] + ")"
            if _rank(status) > _rank(worst):
                worst = status
            p = cv.conn.params
            k_dims = (p["stiffness"] if "stiffness" in p else p["k0"]).dims
            fk, fd = system.factor(k_dims), system.factor(damping_dims(k_dims))
            vals = _values(cv, int(idx[0]) if idx.size and not status.startswith("excluded") else None, fk, fd)
            row.update({f"{stem}_{part}": v for part, v in vals.items()})
            row[f"{stem}_status"] = status
        row["status"] = worst.split(" (")[0]
        rows.append(row)
    return cols, col_units, rows, cvs[0].source


def _values(cv: Curve, i: int | None, fk: float, fd: float) -> dict[str, float | None]:
    """One entry's cells at point ``i`` (None: excluded) in the target units (``fk`` stiffness, ``fd`` damping)."""
    import numpy as np

    def val(x: Any, f: float) -> float | None:
        return None if i is None or x is None or not np.isfinite(x[i]) else float(x[i]) * f

    sci = cv.storage_ci or (None, None)
    lci = cv.loss_ci or (None, None)
    return {"storage": val(cv.storage, fk), "storage_ci_low": val(sci[0], fk), "storage_ci_high": val(sci[1], fk),
            "loss": val(cv.loss, fk), "loss_ci_low": val(lci[0], fk), "loss_ci_high": val(lci[1], fk),
            "damping": val(cv.damping, fd), "loss_factor": val(cv.loss_factor, 1.0)}


def joint_table_csv(report: dict[str, Any] | ReportInput, **options: Any) -> str:
    """The joint table as CSV (one header row with units in brackets; see the module docstring).

    Parameters
    ----------
    report
        A report dictionary or :func:`~frfid.export.load_report`'s result.
    **options
        ``source``, ``units``, ``frequencies``, ``points_per_octave`` (:func:`table_rows`).
    """
    import csv

    rep = report if isinstance(report, ReportInput) else read_report(report)
    cols, units, rows, _ = table_rows(rep, **options)
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow([f"{c} [{units[c]}]" if units[c] else c for c in cols])
    for r in rows:
        w.writerow(["" if r.get(c) is None else r[c] if isinstance(r[c], str) else f"{r[c]:.12g}" for c in cols])
    return out.getvalue()


def joint_table_json(report: dict[str, Any] | ReportInput, **options: Any) -> str:
    """The joint table as JSON: ``schema``, provenance, ``source``, ``columns``, ``units`` and ``rows`` (objects
    keyed by column; null where empty), and the entries (connection, kind, DOFs) the column stems stand for."""
    rep = report if isinstance(report, ReportInput) else read_report(report)
    cols, units, rows, source = table_rows(rep, **options)
    doc = {"schema": SCHEMA, "frfid_version": __version__,
           "report": {"path": rep.source, "sha256": rep.sha256, "schema": rep.schema, "frfid_version": rep.version,
                      "model": rep.model, "inputs": [{"role": r, "path": p, "sha256": s} for r, p, s in rep.inputs]},
           "source": source, "units_system": options.get("units", "SI"), "columns": cols, "units": units,
           "entries": [{"column": entry_name(c), "connection": c.name, "kind": c.kind, "joint": c.joint,
                        "dofs": [d.name for d in c.dofs]} for c in rep.conns],
           "run_warnings": list(rep.run_warnings), "rows": rows}
    return json.dumps(doc, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
