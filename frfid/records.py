"""Tidy tables of a run for notebooks: one flat dict per row, numbers as numbers, units in their own column.

``Run.to_records(table)`` returns them; ``Run.to_dataframe(table)`` makes a pandas DataFrame of them when
pandas is installed (it is never required). Tables:

- ``"parameters"``: one row per connection and parameter (``value``, ``ci_low``, ``ci_high``, ``std_error``,
  ``unit``, ``interval_reliable``, ``warnings``) — the summary CSV's rows;
- ``"bands"``: one row per connection, band and band quantity (``stiffness``, ``loss_factor``, ``level`` …;
  ``f_lo``/``f_centre``/``f_hi`` Hz, ``status``) — present with ``bands``;
- ``"lines"``: one row per frequency line and connection (``frequency`` Hz, ``stiffness``, ``damping`` in the
  report's units with their standard errors, ``weight``, ``used``, ``reason``).

Every row also carries the run's metadata as ``meta.KEY`` (the report's ``meta``), so rows of many runs
concatenated stay attributable.
"""

from __future__ import annotations

from typing import Any

TABLES = ("parameters", "bands", "lines")
"""The tables :func:`records` builds."""

PARAMETERS = ("stiffness", "damping", "mass", "loss_factor", "k0", "k_inf", "tau", "alpha")
BAND_QUANTITIES = ("stiffness", "imag", "damping", "loss_factor", "magnitude", "level")


def _meta(report: dict[str, Any]) -> dict[str, str]:
    return {f"meta.{k}": v for k, v in (report.get("meta") or {}).items()}


def parameter_rows(report: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per connection and parameter of a report (values in its units)."""
    from frfid.report import warnings_for

    meta = _meta(report)
    rows = []
    for c in report["connections"]:
        for key in PARAMETERS:
            est = c.get(key)
            if not isinstance(est, dict):
                continue
            lo, hi = est.get("ci") or [None, None]
            rows.append({"connection": c["name"], "type": c["type"], "parameter": key, "value": est.get("value"),
                         "ci_low": lo, "ci_high": hi, "std_error": est.get("std_error"),
                         "unit": c.get("units", {}).get(key, report["units"].get(key)),
                         "interval_reliable": est.get("interval_reliable", True),
                         "warnings": " | ".join(warnings_for(c, key)), **meta})
    return rows


def band_rows(report: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per connection, band and band quantity (empty without per-band estimates)."""
    meta = _meta(report)
    units = (report.get("bands") or {}).get("units") or {}
    rows = []
    for c in report["connections"]:
        for b in c.get("bands") or []:
            for key in BAND_QUANTITIES:
                est = b.get(key)
                lo, hi = (est or {}).get("ci") or [None, None]
                if est is None and b.get("status") not in ("too_few_lines", "not_determined"):
                    continue
                rows.append({"connection": c["name"], "f_lo": b["f_lo"], "f_centre": b["f_centre"],
                             "f_hi": b["f_hi"], "f_nominal": b.get("f_nominal"), "quantity": key,
                             "value": (est or {}).get("value"), "ci_low": lo, "ci_high": hi,
                             "std_error": (est or {}).get("std_error"), "unit": units.get(key),
                             "status": b.get("status"), "lines_used": b.get("lines_used"), **meta})
    return rows


def line_rows(run: Any) -> list[dict[str, Any]]:
    """One row per frequency line and connection of a :class:`frfid.pipeline.Run` (report units)."""
    meta = _meta(run.report)
    pl = run.result.per_line
    rows = []
    for j, cr in enumerate(run.result.connections):
        per = run.units.for_connection(cr.connection)
        fk, fd = per["stiffness"][1], per["damping"][1]
        k, d = (pl.stiffness[:, j] / fk).tolist(), (pl.damping[:, j] / fd).tolist()
        ks, ds = (pl.stiffness_std[:, j] / fk).tolist(), (pl.damping_std[:, j] / fd).tolist()
        w, used, reason = pl.weight[:, j].tolist(), pl.used.tolist(), [str(r) for r in pl.reason]
        for i, f in enumerate(pl.frequency.tolist()):
            rows.append({"frequency": f, "connection": cr.connection.name, "stiffness": k[i],
                         "stiffness_std": ks[i], "stiffness_unit": per["stiffness"][0], "damping": d[i],
                         "damping_std": ds[i], "damping_unit": per["damping"][0], "weight": w[i],
                         "used": bool(used[i]), "reason": reason[i], **meta})
    return rows


def records(run: Any, table: str = "parameters") -> list[dict[str, Any]]:
    """The rows of one of :data:`TABLES` for a run.

    Raises
    ------
    InputError
        ``table`` is not one of :data:`TABLES`.
    """
    from frfid.errors import InputError

    if table == "parameters":
        return parameter_rows(run.report)
    if table == "bands":
        return band_rows(run.report)
    if table == "lines":
        return line_rows(run)
    raise InputError(f"unknown table {table!r} (expected {', '.join(TABLES)})")


def dataframe(run: Any, table: str = "parameters") -> Any:
    """:func:`records` as a pandas DataFrame.

    Raises
    ------
    InputError
        pandas is not installed (``pip install pandas``), or ``table`` is unknown.
    """
    from frfid.errors import InputError

    rows = records(run, table)
    try:
        import pandas as pd
    except ImportError:
        raise InputError("to_dataframe needs pandas (pip install pandas); to_records() gives the same rows as "
                         "dicts") from None
    return pd.DataFrame.from_records(rows)
