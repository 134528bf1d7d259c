"""A trend for people and for spreadsheets: the terminal table (rich on a terminal, tab-separated lines in a
pipe, as ``frfid identify`` prints), the violation lines, and the CSV of one row per run and parameter."""

from __future__ import annotations

import collections
import csv
import io
import math
import sys
from typing import Any

from frfid.trend.chart import FINDINGS, Chart
from frfid.trend.result import TrendResult, first_failing

MAX_LINES = 40
"""At most this many violation lines on the terminal (the CSV and JSON hold every one)."""
SUMMARY_HEADER = ("parameter", "unit", "runs", "centre", "sigma_within", "lcl", "ucl", "spec", "cp", "cpk", "pp",
                  "ppk", "u/sigma", "first_failing", "step_at", "violations")
WIDE_TABLE = 150
"""Terminals at least this wide get one table with a row per parameter; narrower ones a small table each."""
TABLE_HEADER = ("parameter", "unit", "runs", "centre", "σ_within", "LCL", "UCL", "spec", "Cpk", "Ppk", "u/σ",
                "first failing", "step at", "violations")
TABLE_COLUMNS = (0, 1, 2, 3, 4, 5, 6, 7, 9, 11, 12, 13, 14, 15)
"""The terminal table: :data:`SUMMARY_HEADER`'s columns but Cp and Pp (in the plain lines, CSV and JSON)."""
CSV_COLUMNS = ("run", "run_name", "source", "parameter", "connection", "quantity", "band_hz", "unit", "value",
               "ci_low", "ci_high", "std_error", "interval_reliable", "baseline", "centre", "sigma_within", "lcl",
               "ucl", "spec_low", "spec_high", "violations", "failing", "findings")
"""``violations``: the rules and findings that fired at the run (``we1;spec``); ``failing``: those of them in
``--fail-on``; ``findings``: every flag of the run (also ``unreliable`` and a band's status)."""


def _g(x: float | None, digits: int = 6) -> str:
    return "" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def _spec_text(c: Chart, fmt: Any = _g) -> str:
    if not c.has_spec:
        return ""
    return f"{fmt(c.spec_low) or '-∞'} … {fmt(c.spec_high) or '∞'}"


def summary_rows(result: TrendResult, scaled: bool = False) -> list[list[str]]:
    """One row per parameter (:data:`SUMMARY_HEADER`); ``scaled``: values in a display unit (kN/m) with 5
    significant digits, else full-precision numbers in the parameter's unit."""
    from frfid.numfmt import choose_scale

    fail_on = set(result.settings["fail_on"])
    rows = []
    for c in result.charts:
        unit, f = c.series.unit, 1.0
        if scaled:
            sc = choose_scale(unit, [c.centre, c.ucl, c.lcl])
            unit, f = sc.unit, sc.factor

        def v(x: float | None, f: float = f) -> str:
            return _g(None if x is None else x / f, 5 if scaled else 10)

        cap = c.capability
        counts = collections.Counter(sorted((x.rule for x in c.violations), key=list(FINDINGS).index))
        viol = ", ".join(f"{r}×{n}" if n > 1 else r for r, n in counts.items())
        failing = sum(n for r, n in counts.items() if r in fail_on)
        rows.append([c.name, unit, f"{len(c.available())}/{len(c.series.points)}", v(c.centre), v(c.sigma_within),
                     v(c.lcl), v(c.ucl), _spec_text(c, v), _g(cap.get("cp"), 3), _g(cap.get("cpk"), 3),
                     _g(cap.get("pp"), 3), _g(cap.get("ppk"), 3), _g(c.u_ratio, 2),
                     _run_text(first_failing(c, fail_on), result), _step_text(c),
                     (f"{viol} ({failing} failing)" if failing else viol) if viol else "none"])
    return rows


def _run_text(run: int | None, result: TrendResult) -> str:
    return "" if run is None else f"{run} ({result.runs[run - 1].name})"


def _step_text(c: Chart) -> str:
    """``21 (+4.9σ)``: the first run after the most likely step, and its size in σ_within."""
    if c.step is None:
        return ""
    return f"{c.step['run']} ({c.step['shift_sigma']:+.1f}σ)"


def violation_lines(result: TrendResult) -> list[tuple[bool, str]]:
    """``(failing, text)`` per parameter and run where something fired — ``PARAM: run N (NAME): we1, we2:
    VALUE UNIT, +Zσ …`` (the rules' full wording is in the CSV and JSON) — then per capability failure."""
    fail_on = set(result.settings["fail_on"])
    groups: dict[tuple[str, int], list[Any]] = {}
    for v in result.violations:
        groups.setdefault((v.parameter, v.run), []).append(v)
    out = []
    unit = {c.name: c.series.unit for c in result.charts}
    for (param, run), vs in groups.items():
        v0 = vs[0]
        z = next((v.z for v in vs if v.z is not None), None)
        where = "" if z is None or not math.isfinite(z) else f", {z:+.2f}σ from the centre line"
        extra = "".join(f"; {v.message.split(': ', 1)[0]}" for v in vs if v.rule in ("spec", "unmeasurable"))
        text = (f"{param}: run {run} ({v0.run_name}): {', '.join(v.rule for v in vs)}: {v0.value:.6g} "
                f"{unit.get(param, '')}{where}{extra}")
        out.append((any(v.rule in fail_on for v in vs), text))
    out += [(True, f"{p}: capability: {m}") for p, m in result.capability_failures]
    return out


def summary_line(result: TrendResult) -> str:
    """``N runs, M parameters: …, PASS|FAIL``."""
    counts = collections.Counter(sorted((v.rule for v in result.failing), key=list(FINDINGS).index))
    what = ", ".join(f"{r} ×{n}" for r, n in counts.items())
    cap = len(result.capability_failures)
    parts = [p for p in (f"{len(result.failing)} failing violation(s) ({what})" if counts else "",
                         f"{cap} parameter(s) below --min-cpk" if cap else "") if p]
    return (f"{len(result.runs)} runs, {len(result.charts)} parameters: "
            + ("; ".join(parts) + ": FAIL" if parts else "no failing rule: PASS"))


def print_result(result: TrendResult, fmt: str = "auto") -> None:
    """Print the trend on stdout: a rich table on a terminal (``fmt`` auto or table), tab-separated lines
    otherwise (plain); the notices go to stderr."""
    from frfid.display import printable

    for n in result.notices:
        print(f"notice: {printable(n)}", file=sys.stderr)
    lines = violation_lines(result)
    shown, more = lines[:MAX_LINES], len(lines) - MAX_LINES
    if fmt == "plain" or (fmt == "auto" and not sys.stdout.isatty()):
        print("\t".join(SUMMARY_HEADER))
        for r in summary_rows(result):
            print("\t".join(printable(x) for x in r))
        for failing, text in shown:
            print(f"{'FAIL' if failing else 'note'}: {printable(text)}")
        if more > 0:
            print(f"… {more} more (every one in --csv and --json)")
        print(summary_line(result))
        return
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console()
    rows = summary_rows(result, scaled=True)
    if console.width >= WIDE_TABLE:
        table = Table(title=f"frfid trend: {len(result.runs)} runs", pad_edge=False)
        for h in TABLE_HEADER:
            table.add_column(h, justify="left" if h in ("parameter", "unit", "spec", "violations") else "right")
        for r in rows:
            table.add_row(*(escape(printable(r[i])) for i in TABLE_COLUMNS),
                          style="bold red" if "failing" in r[-1] else None)
        console.print(table)
    else:  # a narrow terminal: one small key–value table per parameter
        console.print(f"frfid trend: {len(result.runs)} runs", style="bold")
        for r in rows:
            table = Table(title=escape(f"{printable(r[0])} [{printable(r[1])}]"), show_header=False, box=None,
                          title_justify="left", title_style="bold red" if "failing" in r[-1] else "bold")
            table.add_column(style="dim")
            table.add_column()
            for i in TABLE_COLUMNS[2:]:
                if r[i]:
                    table.add_row(TABLE_HEADER[TABLE_COLUMNS.index(i)], escape(printable(r[i])))
            console.print(table)
    for failing, text in shown:
        console.print(escape(printable(text)), style="red" if failing else "dim", highlight=False)
    if more > 0:
        console.print(f"… {more} more (every one in --csv and --json)", style="dim")
    console.print(summary_line(result), style="bold", highlight=False)


def csv_text(result: TrendResult) -> str:
    """The CSV (``--csv``): one row per run and parameter, columns :data:`CSV_COLUMNS`; a gap (the run lacks the
    parameter) has an empty value; values in the parameter's unit (the ``unit`` column), full precision."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    fail_on = set(result.settings["fail_on"])
    for c in result.charts:
        s = c.series
        by_run: dict[int, list[str]] = collections.defaultdict(list)
        for v in c.violations:
            by_run[v.run].append(v.rule)
        for run, p in zip(result.runs, s.points, strict=True):
            fired = by_run.get(run.index, [])
            cells = [str(run.index), run.name, run.source, s.name, s.connection, s.quantity, _g(s.band_hz, 10),
                     s.unit]
            if p is None:
                cells += ["", "", "", "", ""]
            else:
                lo, hi = p.ci if p.ci else (None, None)
                cells += [_g(p.value, 10), _g(lo, 10), _g(hi, 10), _g(p.std_error, 10), "yes" if p.reliable else "no"]
            cells += ["yes" if run.index <= c.baseline_runs else "no", _g(c.centre, 10), _g(c.sigma_within, 10),
                      _g(c.lcl, 10), _g(c.ucl, 10), _g(c.spec_low, 10), _g(c.spec_high, 10), ";".join(fired),
                      ";".join(r for r in fired if r in fail_on), ";".join(c.findings.get(run.index, []))]
            w.writerow(cells)
    return out.getvalue()


def json_text(result: TrendResult) -> str:
    """The JSON (``--json``), indented, no NaN (null where not defined)."""
    from frfid.report import dumps

    return dumps(result.to_dict())
