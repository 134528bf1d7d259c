"""Running a check file: identify every dataset, collect verdicts, print them, write JUnit XML and JSON."""

from __future__ import annotations

import math
import sys
from typing import Any

from frfid.batch import EXIT_CHECKS, EXIT_INPUT, EXIT_OK, Entry, progress_bar, run_entries


def run_checks(checkfile: str, *, jobs: int = 1, junit_path: str | None = None, json_path: str | None = None,
               emit: Any = None, html_path: str | None = None, datasets: Any = None) -> int:
    """Run a check file; returns the exit status (0 all hold, 1 any fails, 2 invalid check file or dataset).
    ``datasets``: the check file already loaded (:func:`frfid.checkfile.load`), so it is not read twice.

    Raises
    ------
    InputError
        The check file itself is invalid (unknown key, malformed range, bad TOML).
    """
    from frfid import atomic
    from frfid.checkfile import load
    from frfid.junit import junit_xml
    from frfid.report import dumps

    if datasets is None:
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
    writers = []
    if junit_path:
        xml = junit_xml(outcomes)
        writers.append((junit_path, atomic.text_writer(xml)))
    if json_path:
        text = dumps({"schema": "frfid.check/1", "check_file": checkfile, "passed": status == EXIT_OK,
                      "datasets": outcomes})
        writers.append((json_path, atomic.text_writer(text)))
    if html_path:
        from frfid import __version__
        from frfid.htmlreport import render_check

        page = render_check(checkfile, outcomes, verdict_rows(outcomes), status == EXIT_OK, __version__)
        writers.append((html_path, atomic.text_writer(page)))
    atomic.write_all(writers)  # all or none; '-' is stdout, and then the verdict table is not printed
    print_verdicts(outcomes, show=atomic.STDOUT not in (junit_path, json_path, html_path))
    return status


def verdict_rows(outcomes: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    """Rows ``(dataset, connection, parameter, value [interval], range, verdict)``; values and ranges with the
    results table's rounding (:mod:`frfid.numfmt`), the interval the one decided on."""
    from frfid.checks import VERDICT_LABEL, range_text, shown

    rows = []
    for out in outcomes:
        if out["error"]:
            rows.append((out["name"], "", "", "", "", f"ERROR {out['error']}"))
            continue
        rep = out["report"]
        if not rep["checks"]["items"]:
            rows.append((out["name"], "", "", "", "", "ran (no expectations)"))
        for item in rep["checks"]["items"]:
            dec = item.get("decision") or {}
            lo, hi = (item.get("expected") or [None, None])[:2]
            lo = -math.inf if lo is None else lo
            hi = math.inf if hi is None else hi
            if item["check"] in ("range", "master_curve") and "unit" in item:
                iv = dec.get("interval") if dec.get("rule", "guarded") == "guarded" else \
                    (dec.get("total") or dec.get("statistical"))
                value, scale = shown(item.get("value"), tuple(iv) if iv else None, item["unit"])
                rng = range_text(lo, hi, scale)
            elif item["check"] == "max_rel_ci":
                value = f"rel. half-width {_fmt(item['value'])}"
                rng = f"<= {_fmt(item['expected'][1])}"
            else:
                value, rng = "—", "—"
            verdict = item.get("verdict", "pass" if item["passed"] else "fail")
            rows.append((out["name"], item["connection"] or "", item["parameter"], value, rng,
                         "PASS" if item["passed"] else f"{VERDICT_LABEL.get(verdict, 'FAIL')} {item['message']}"))
    return rows


def _fmt(x: float | None) -> str:
    return "—" if x is None else f"{x:.5g}"



def summary_line(outcomes: list[dict[str, Any]]) -> str:
    """``N passed, M failed, K errors`` over the check items (and datasets that could not be identified)."""
    items = [i for o in outcomes if not o["error"] for i in o["report"]["checks"]["items"]]
    passed = sum(1 for i in items if i["passed"])
    failed = len(items) - passed
    errors = sum(1 for o in outcomes if o["error"])
    extra = {v: sum(1 for i in items if i.get("verdict") == v)
             for v in ("inconclusive", "not determined", "unreliable")}
    detail = ", ".join(f"{n} {v}" for v, n in extra.items() if n)
    return (f"{passed} passed, {failed} failed{f' ({detail})' if detail else ''}, {errors} error"
            f"{'' if errors == 1 else 's'} ({len(outcomes)} dataset{'' if len(outcomes) == 1 else 's'})")


def message_lines(outcomes: list[dict[str, Any]]) -> list[tuple[str, str]]:
    """Each dataset's warnings and notices (each distinct message once per dataset, its diagnosis first) as
    ``(kind, "dataset: text")``."""
    from frfid.terminal import messages

    out = []
    for o in outcomes:
        if o["error"]:
            continue
        out += [(kind, f"{o['name']}: {text}") for kind, text in messages(o["report"])]
    return out


def print_verdicts(outcomes: list[dict[str, Any]], show: bool = True) -> None:
    """The verdicts on stdout (a rich table on a terminal, tab-separated lines otherwise) and the summary line;
    the datasets' warnings and notices on stderr, as ``identify`` prints them (under the table instead when
    stdout and stderr are the same terminal). ``show=False``: only the messages (a target went to stdout)."""
    from frfid.display import printable
    from frfid.terminal import MessageSink

    notes = [(kind, printable(text)) for kind, text in message_lines(outcomes)]
    under_table = show and sys.stdout.isatty() and sys.stderr.isatty()
    if not under_table:
        MessageSink().emit_messages(notes)
    if not show:
        return
    rows = [tuple(printable(x) for x in r) for r in verdict_rows(outcomes)]  # names from files: no raw escapes
    header = ("dataset", "connection", "parameter", "value [interval]", "range", "verdict")
    if not sys.stdout.isatty():
        print("\t".join(header))
        for r in rows:
            print("\t".join(r))
        print(summary_line(outcomes))
        return
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="frfid check")
    for h in header:
        table.add_column(h)
    for r in rows:
        style = "green" if r[-1] == "PASS" else "bold red" if r[-1].startswith(
            ("FAIL", "ERROR", "NOT DETERMINED", "UNRELIABLE", "INCONCLUSIVE")) else None
        table.add_row(*(escape(x) for x in r), style=style)
    console = Console()
    console.print(table)
    if under_table:
        for kind, n in notes:
            console.print(escape(f"{kind}: {n}"), style="yellow" if kind == "warning" else "dim", highlight=False)
    console.print(summary_line(outcomes), style="bold", highlight=False)
