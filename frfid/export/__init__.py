"""Exports of an identification for FE and multibody models: a Nastran bulk-data deck and a joint table.

From Python, with the JSON report (``Run.to_dict()``, or a file written by ``frfid identify -o``)::

    from frfid.export import load_report, nastran_deck, joint_table_csv
    deck = nastran_deck(load_report("r.json"), units="mm-t-s")
    table = joint_table_csv(run.to_dict(), units="SI")

``frfid export r.json --to nastran|csv|json -o PATH`` calls the same functions (:func:`export_text`). The
modules: :mod:`~frfid.export.report_input` (the report read back in SI, with each value's status),
:mod:`~frfid.export.curves` (k(f) from bands, the fractional model or the constant model),
:mod:`~frfid.export.nastran` (CBUSH/PBUSH/PBUSHT/TABLED1), :mod:`~frfid.export.dmig` (full joint matrices),
:mod:`~frfid.export.bulkdata` (fixed-format fields), :mod:`~frfid.export.jointtable` (CSV/JSON). See
docs/exports.md.
"""

from __future__ import annotations

from typing import Any

from frfid.export.jointtable import joint_table_csv, joint_table_json
from frfid.export.nastran import nastran_deck
from frfid.export.report_input import ReportInput, load_report, read_report

__all__ = ["TARGETS", "ReportInput", "export_text", "joint_table_csv", "joint_table_json", "load_report",
           "nastran_deck", "read_report"]

TARGETS = ("nastran", "csv", "json")
"""What ``frfid export --to`` writes."""
TABLE_OPTIONS = ("source", "units", "frequencies", "points_per_octave")


def export_text(report: dict[str, Any] | ReportInput, to: str, **options: Any) -> str:
    """The export of a report as text: ``to`` is ``nastran``, ``csv`` or ``json``; ``options`` those of
    :func:`nastran_deck` (a table takes only ``source``, ``units``, ``frequencies``, ``points_per_octave``)."""
    if to == "nastran":
        return nastran_deck(report, **options)
    table = {k: v for k, v in options.items() if k in TABLE_OPTIONS}
    if to == "csv":
        return joint_table_csv(report, **table)
    if to == "json":
        return joint_table_json(report, **table)
    raise ValueError(f"unknown export target {to!r} (expected {', '.join(TARGETS)})")
