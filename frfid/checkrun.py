"""Running a check file: identify every dataset, collect verdicts, print them, write JUnit XML and JSON."""

from __future__ import annotations

import sys
from typing import Any

from frfid.batch import EXIT_CHECKS, EXIT_INPUT, EXIT_OK, Entry, progress_bar, run_entries


def run_checks(checkfile: str, *, jobs: int = 1, junit_path: str | None = None, json_path: str | None = None,
               emit: Any = None) -> int:
    """Run a check file; returns the exit status (0 all hold, 1 any fails, 2 invalid check file or dataset).

    Raises
    ------
    InputError
        The check file itself is invalid (unknown key, malformed range, bad TOML).
    """
    from frfid import atomic
    from frfid.checkfile import load
    from frfid.junit import junit_xml
    from frfid.report import dumps

    datasets = load(checkfile)
    work = [(Entry(d.line, d.connected, d.free, d.problem), d.options) for d in datasets]
    outcomes: list[dict[str, Any]] = []
    statuses: list[int] = []
    progress = progress_bar(len(work), "datasets")
    try:
        for n, (ds, (report, status)) in enumerate(zip(datasets, run_entries(work, jobs), strict=True), start=1):
            err = report.get("error")
            outcomes.append({"name": ds.name, "report": None if err else report, "error": err})
            statuses.append(status)
            progress(n)
    finally:
        progress(-1)
    status = EXIT_INPUT if EXIT_INPUT in statuses else EXIT_CHECKS if EXIT_CHECKS in statuses else EXIT_OK
    if junit_path:
        atomic.write_text(junit_path, junit_xml(outcomes))
    if json_path:
        atomic.write_text(json_path, dumps({"schema": "frfid.check/1", "check_file": checkfile,
                                            "passed": status == EXIT_OK, "datasets": outcomes}))
    print_verdicts(outcomes)
    return status


def _fmt(x: float | None) -> str:
    return "—" if x is None else f"{x:.5g}"


def verdict_rows(outcomes: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    """Rows ``(dataset, connection, parameter, value ± interval, range, verdict)``."""
    rows = []
    for out in outcomes:
        if out["error"]:
            rows.append((out["name"], "", "", "", "", f"ERROR {out['error']}"))
            continue
        rep = out["report"]
        conns = {c["name"]: c for c in rep["connections"]}
        if not rep["checks"]["items"]:
            rows.append((out["name"], "", "", "", "", "ran (no expectations)"))
        for item in rep["checks"]["items"]:
            c = conns.get(item["connection"] or "", {})
            est = c.get(item["parameter"])
            unit = c.get("units", {}).get(item["parameter"]) or rep["units"].get(item["parameter"], "")
            if item["check"] == "range" and est:
                lo, hi = est["ci"]
                value = f"{_fmt(est['value'])} [{_fmt(lo)}, {_fmt(hi)}] {unit}"
                rng = f"[{_fmt(item['expected'][0])}, {_fmt(item['expected'][1])}]"
            elif item["check"] == "max_rel_ci":
                value = f"rel. half-width {_fmt(item['value'])}"
                rng = f"<= {_fmt(item['expected'][1])}"
            else:
                value, rng = "—", f"[{_fmt(item['expected'][0])}, {_fmt(item['expected'][1])}]"
            rows.append((out["name"], item["connection"] or "", item["parameter"], value, rng,
                         "PASS" if item["passed"] else f"FAIL {item['message']}"))
    return rows


def print_verdicts(outcomes: list[dict[str, Any]]) -> None:
    """A rich table on a terminal, tab-separated lines otherwise."""
    rows = verdict_rows(outcomes)
    header = ("dataset", "connection", "parameter", "value [interval]", "range", "verdict")
    if not sys.stdout.isatty():
        print("\t".join(header))
        for r in rows:
            print("\t".join(r))
        return
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="frfid check")
    for h in header:
        table.add_column(h)
    for r in rows:
        style = "green" if r[-1] == "PASS" else "bold red" if r[-1].startswith(("FAIL", "ERROR")) else None
        table.add_row(*(escape(x) for x in r), style=style)
    Console().print(table)
