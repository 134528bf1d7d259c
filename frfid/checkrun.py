"""Running a check file: identify every dataset, collect verdicts, print them, write JUnit XML and JSON."""

from __future__ import annotations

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
    if atomic.STDOUT not in (junit_path, json_path, html_path):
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
            elif item["check"] == "master_curve":
                ci = item.get("ci") or [None, None]
                value = "—" if item["value"] is None else f"{_fmt(item['value'])} [{_fmt(ci[0])}, {_fmt(ci[1])}]"
                rng = f"[{_fmt(item['expected'][0])}, {_fmt(item['expected'][1])}]"
            elif item["check"] == "max_rel_ci":
                value = f"rel. half-width {_fmt(item['value'])}"
                rng = f"<= {_fmt(item['expected'][1])}"
            else:
                value, rng = "—", f"[{_fmt(item['expected'][0])}, {_fmt(item['expected'][1])}]"
            rows.append((out["name"], item["connection"] or "", item["parameter"], value, rng,
                         "PASS" if item["passed"] else f"{_VERDICT_LABEL.get(item.get('verdict'), 'FAIL')} "
                                                       f"{item['message']}"))
    return rows


_VERDICT_LABEL = {"fail": "FAIL", "not determined": "NOT DETERMINED", "unreliable": "UNRELIABLE"}


def summary_line(outcomes: list[dict[str, Any]]) -> str:
    """``N passed, M failed, K errors`` over the check items (and datasets that could not be identified)."""
    items = [i for o in outcomes if not o["error"] for i in o["report"]["checks"]["items"]]
    passed = sum(1 for i in items if i["passed"])
    failed = len(items) - passed
    errors = sum(1 for o in outcomes if o["error"])
    extra = {v: sum(1 for i in items if i.get("verdict") == v) for v in ("not determined", "unreliable")}
    detail = ", ".join(f"{n} {v}" for v, n in extra.items() if n)
    return (f"{passed} passed, {failed} failed{f' ({detail})' if detail else ''}, {errors} error"
            f"{'' if errors == 1 else 's'} ({len(outcomes)} dataset{'' if len(outcomes) == 1 else 's'})")


def message_lines(outcomes: list[dict[str, Any]]) -> list[str]:
    """Each dataset's warnings and notices (each distinct message once per dataset), prefixed by its name."""
    from frfid.terminal import messages

    out = []
    for o in outcomes:
        if o["error"]:
            continue
        out += [f"{kind}: {o['name']}: {text}" for kind, text in messages(o["report"])]
    return out


def print_verdicts(outcomes: list[dict[str, Any]]) -> None:
    """A rich table on a terminal, tab-separated lines otherwise."""
    from frfid.display import printable

    rows = [tuple(printable(x) for x in r) for r in verdict_rows(outcomes)]  # names from files: no raw escapes
    header = ("dataset", "connection", "parameter", "value [interval]", "range", "verdict")
    notes = [printable(n) for n in message_lines(outcomes)]
    if not sys.stdout.isatty():
        print("\t".join(header))
        for r in rows:
            print("\t".join(r))
        for n in notes:
            print(n)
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
            ("FAIL", "ERROR", "NOT DETERMINED", "UNRELIABLE")) else None
        table.add_row(*(escape(x) for x in r), style=style)
    console = Console()
    console.print(table)
    for n in notes:
        console.print(escape(n), style="yellow" if n.startswith("warning") else "dim", highlight=False)
    console.print(summary_line(outcomes), style="bold", highlight=False)
