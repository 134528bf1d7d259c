"""Reading the runs of a trend: frfid JSON reports, batch output (JSON Lines), ``frfid check --json`` files,
lists of report paths and folders, and putting the runs in order.

Each input is one of

- a JSON report (``frfid identify -o r.json``, schema ``frfid.report/N``): one run;
- JSON Lines, one report per line (``frfid batch … > reports.jsonl``): one run per line; a line holding an
  error record (``{"inputs": …, "error": …}``, a dataset the batch could not identify) is a run without values;
- a check result (``frfid check --json``, schema ``frfid.check/1``): one run per dataset, named by the dataset;
- a list of report paths, one per line (``#`` comments and blank lines skipped; relative paths are relative to
  the list's folder, as a check file's are);
- a folder: its ``*.json`` and ``*.jsonl`` files, in name order.

Anything else is bad input (:class:`frfid.errors.InputError`, naming the file and, for a list, the line).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from frfid.errors import InputError

ORDERS = ("given", "name", "date")
"""Orders of the runs besides ``meta:KEY``: as given, by run name (natural order: part2 before part10), by date."""
REPORT_SCHEMA = "frfid.report/"
CHECK_SCHEMA = "frfid.check/"
FRF_EXTENSIONS = (".uff", ".unv", ".h5", ".hdf5", ".mat")


@dataclass(frozen=True)
class TrendRun:
    """One run of a trend: a report (or the error record of a dataset that could not be identified).

    Attributes
    ----------
    name
        What the run is called in tables, charts and violations: the report file's name without ``.json``, the
        connected file of a batch line, the dataset of a check file (or ``meta[KEY]`` with ``label``).
    source
        Where it was read: the file, with ``:LINE`` for a line of JSON Lines or ``[DATASET]`` for a check file.
    report
        The ``frfid.report`` dictionary, or None for an error record.
    error
        The error record's message (None for a report).
    position
        1-based position in the order given (files, then lines / datasets within a file).
    mtime
        Modification time of the file it was read from, s since the epoch.
    index
        1-based position in the trend's order (set by :func:`order_runs`).
    """

    name: str
    source: str
    report: dict[str, Any] | None
    error: str | None = None
    position: int = 0
    mtime: float = 0.0
    index: int = 0
    meta: dict[str, Any] = field(default_factory=dict)
    path: str = ""
    """The file it was read from (a report, JSON Lines or check result; not the list naming it)."""


def _read_text(path: Path, where: str | None = None) -> str:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"file not found{where or ''}", path) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a report", path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", path) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text at byte {exc.start}: not a JSON report or a list of reports", path) from None


def _meta(report: dict[str, Any] | None) -> dict[str, Any]:
    meta = (report or {}).get("meta")
    return dict(meta) if isinstance(meta, dict) else {}


def _from_record(rec: Any, path: Path, where: str, name: str) -> TrendRun:
    """A report or an error record (as ``frfid batch`` writes it) as a run; anything else is bad input."""
    src = f"{path}{where}"
    if not isinstance(rec, dict):
        raise InputError(f"{where.lstrip(':') + ': ' if where else ''}not an frfid report (a JSON "
                         f"{type(rec).__name__}, not an object)", path)
    schema = rec.get("schema")
    if isinstance(schema, str) and schema.startswith(REPORT_SCHEMA):
        if not isinstance(rec.get("connections"), list):
            raise InputError(f"{where.lstrip(':') + ': ' if where else ''}a report without a 'connections' list",
                             path)
        return TrendRun(name, src, rec, meta=_meta(rec))
    if "error" in rec and isinstance(rec.get("inputs"), dict):
        return TrendRun(name, src, None, str(rec["error"]))
    what = f"schema {schema!r}" if schema else "no 'schema' key"
    raise InputError(f"{where.lstrip(':') + ': ' if where else ''}not an frfid report ({what}; expected "
                     f"{REPORT_SCHEMA}N, as frfid identify -o, frfid batch and frfid check --json write)", path)


def _batch_name(rec: Any, fallback: str) -> str:
    conn = rec.get("inputs", {}).get("connected", {}) if isinstance(rec, dict) else {}
    return str(conn.get("path") or fallback) if isinstance(conn, dict) else fallback


def read_file(path: str | os.PathLike[str], *, listed: bool = True) -> list[TrendRun]:
    """The runs one input file holds (a report, JSON Lines, a check result, or — with ``listed`` — a list of
    report paths).

    Raises
    ------
    InputError
        Unreadable file, invalid JSON, a record that is not an frfid report, a list naming a missing file.
    """
    p = Path(path)
    text = _read_text(p)
    lead = text.lstrip()
    if not lead:
        raise InputError("empty file: not a report or a list of reports", p)
    if not lead.startswith("{"):
        if lead.startswith("["):
            raise InputError("a JSON array, not an frfid report (one report per file, or JSON Lines)", p)
        if not listed:
            raise InputError("not a JSON report (a list of reports cannot name another list)", p)
        return read_list(p, text)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        if exc.msg != "Extra data":
            raise InputError(f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}", p) from None
        return _read_lines(p, text)
    stem = p.name[:-5] if p.name.lower().endswith(".json") else p.name
    if isinstance(doc, dict) and str(doc.get("schema", "")).startswith(CHECK_SCHEMA):
        return _read_check(p, doc)
    return [_from_record(doc, p, "", stem)]


def _read_lines(p: Path, text: str) -> list[TrendRun]:
    out = []
    for no, line in enumerate(text.split("\n"), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise InputError(f"line {no}: not valid JSON ({exc.msg} at column {exc.colno}); JSON Lines hold one "
                             "report per line", p) from None
        out.append(_from_record(rec, p, f":{no}", _batch_name(rec, f"{p.name}:{no}")))
    return out


def _read_check(p: Path, doc: dict[str, Any]) -> list[TrendRun]:
    datasets = doc.get("datasets")
    if not isinstance(datasets, list):
        raise InputError("a check result without a 'datasets' list", p)
    out = []
    for i, ds in enumerate(datasets, start=1):
        if not isinstance(ds, dict):
            raise InputError(f"dataset {i} is not an object", p)
        name = str(ds.get("name") or f"dataset-{i}")
        if ds.get("report") is None:
            out.append(TrendRun(name, f"{p}[{name}]", None, str(ds.get("error") or "no report")))
        else:
            out.append(_from_record(ds["report"], p, f"[{name}]", name))
    return out


def read_list(p: Path, text: str) -> list[TrendRun]:
    """The runs of the reports a list file names (one path a line; relative to the list's folder)."""
    out: list[TrendRun] = []
    for no, raw in enumerate(text.split("\n"), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        target = Path(line) if os.path.isabs(line) else p.parent / line
        if not target.is_file():
            fields = line.split()
            if len(fields) >= 2 and any(f.lower().endswith(FRF_EXTENSIONS) for f in fields):
                raise InputError(f"line {no}: looks like a frfid batch manifest of FRF files (CONN FREE …), not a "
                                 "list of reports: run frfid batch on it (> reports.jsonl) and trend that", p)
            raise InputError(f"line {no}: report {line!r} not found (paths in a list of reports are relative to "
                             "the list's folder)", p)
        out += [replace(r, path=str(target)) for r in read_file(target, listed=False)]
    if not out:
        raise InputError("the list names no report (only blank or comment lines)", p)
    return out


def read_inputs(paths: list[str | os.PathLike[str]]) -> list[TrendRun]:
    """Every run of every input (files, lists, folders), in the order given, with positions numbered 1, 2, ….

    Raises
    ------
    InputError
        No input, an empty folder, or any input :func:`read_file` refuses.
    """
    if not paths:
        raise InputError("no report given")
    runs: list[TrendRun] = []
    for path in paths:
        p = Path(path)
        files = [p]
        if p.is_dir():
            files = sorted((f for f in p.iterdir() if f.suffix.lower() in (".json", ".jsonl") and f.is_file()),
                           key=lambda f: natural_key(f.name))
            if not files:
                raise InputError("the folder holds no *.json or *.jsonl report", p)
        for f in files:
            try:
                mtime = f.stat().st_mtime
            except OSError:
                mtime = 0.0
            runs += [replace(r, mtime=mtime, path=r.path or str(f)) for r in read_file(f, listed=not p.is_dir())]
    return [replace(r, position=i) for i, r in enumerate(runs, start=1)]


def natural_key(text: str) -> tuple[Any, ...]:
    """Sort key putting ``part2`` before ``part10`` (digit runs compared as numbers)."""
    return tuple((0, int(t), "") if t.isdigit() else (1, 0, t.lower()) for t in re.split(r"(\d+)", text) if t)


def _date(value: Any, run: TrendRun) -> float:
    """An ISO 8601 date or date-time (naive: read as UTC), as seconds since the epoch."""
    try:
        d = _dt.datetime.fromisoformat(str(value).replace("Z", "+00:00"))
    except ValueError:
        raise InputError(f"meta date {value!r} is not an ISO 8601 date (2026-12-21 or 2026-12-21T14:03:00)",
                         run.source) from None
    if d.tzinfo is None:
        d = d.replace(tzinfo=_dt.UTC)
    return d.timestamp()


def _meta_key(value: Any) -> tuple[Any, ...]:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (0, float(value), ())
    return (1, 0.0, natural_key(str(value)))


def order_runs(runs: list[TrendRun], order_by: str = "given", label: str | None = None
               ) -> tuple[list[TrendRun], list[str]]:
    """The runs in the trend's order, numbered 1, 2, … (``index``), and notices about how they were ordered.

    Parameters
    ----------
    order_by
        ``given`` (the order of the inputs), ``name`` (natural order of run names), ``date`` (the reports'
        ``meta.date`` when every report carries one, else the files' modification times, with a notice) or
        ``meta:KEY`` (``report["meta"][KEY]``: numbers numerically, text in natural order). Ties keep the given
        order.
    label
        A ``meta`` key whose value names each run (runs without it keep their name).

    Raises
    ------
    InputError
        An unknown order, a run without the ``meta`` key ordered by, a date that is not ISO 8601.
    """
    notices: list[str] = []
    if label:
        runs = [replace(r, name=str(r.meta[label])) if label in r.meta else r for r in runs]
        missing = sum(label not in r.meta for r in runs)
        if missing:
            notices.append(f"{missing} of {len(runs)} runs carry no meta {label!r}: they keep their file names")
    if order_by == "given":
        ordered = list(runs)
    elif order_by == "name":
        ordered = sorted(runs, key=lambda r: natural_key(r.name))
    elif order_by == "date":
        if all("date" in r.meta for r in runs):
            ordered = sorted(runs, key=lambda r: _date(r.meta["date"], r))
        else:
            notices.append("not every report carries meta.date: runs ordered by their files' modification times "
                           "(runs of one file keep their order)")
            ordered = sorted(runs, key=lambda r: r.mtime)
    elif order_by.startswith("meta:") and order_by[5:]:
        key = order_by[5:]
        lacking = next((r for r in runs if key not in r.meta), None)
        if lacking is not None:
            why = "is an error record" if lacking.report is None else f"carries no meta {key!r}"
            raise InputError(f"--order-by {order_by}: this run {why}, so the runs cannot be put in that order",
                             lacking.source)
        ordered = sorted(runs, key=lambda r: _meta_key(r.meta[key]))
    else:
        raise InputError(f"--order-by {order_by!r}: use given, name, date or meta:KEY")
    return [replace(r, index=i) for i, r in enumerate(ordered, start=1)], notices
