"""Output for people at a terminal (rich tables, progress on stderr) and plain lines for pipes."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from typing import Any


def _fmt(x: float | None) -> str:
    return "—" if x is None else f"{x:.5g}"


def print_info(desc: dict[str, Any]) -> None:
    """Print a file description (see :func:`frfid.describe.describe`) as a rich table or plain lines."""
    rows = [
        ("file", desc["source"]),
        ("format", desc["format"]),
        ("quantity", desc["quantity"]),
        ("units", desc["units"]["frf"] + ("" if desc["units"]["known"] else " (not recognised; values as in file)")),
        ("DOFs", " ".join(desc["dofs"])),
        ("responses × references", f"{len(desc['responses'])} × {len(desc['references'])} "
                                   f"({desc['measured_pairs']} pairs measured)"),
        ("lines", str(desc["lines"])),
        ("frequency", f"{_fmt(desc['frequency_hz'][0])} – {_fmt(desc['frequency_hz'][1])} Hz"
                      + (f", step {_fmt(desc['frequency_step_hz'])} Hz" if desc["frequency_step_hz"] else "")),
        ("coherence", "yes" if desc["coherence"] else "no"),
        ("averages", str(desc["averages"]) if desc["averages"] else "not stated"),
    ]
    if desc["function_types"]:
        rows.append(("function types", ", ".join(f"{k}: {v}" for k, v in desc["function_types"].items())))
    for n in desc["notices"]:
        rows.append(("notice", n))
    if not sys.stdout.isatty():
        for k, v in rows:
            print(f"{k}: {v}")
        return
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(show_header=False, box=None, pad_edge=False)
    table.add_column(style="bold")
    table.add_column()
    for k, v in rows:
        table.add_row(k, escape(v))
    Console().print(table)


def print_report(report: dict[str, Any], fmt: str = "auto") -> None:
    """Print an identify report: a rich table on a terminal, tab-separated lines in a pipe, or JSON."""
    if fmt == "json":
        from frfid.report import dumps

        sys.stdout.write(dumps(report))
        return
    if fmt == "plain" or (fmt == "auto" and not sys.stdout.isatty()):
        _print_plain(report)
        return
    _print_table(report)


def _print_plain(report: dict[str, Any]) -> None:
    from frfid.report import SUMMARY_COLUMNS, summary_rows

    print("\t".join(SUMMARY_COLUMNS[1:]))
    for row in summary_rows(report):
        print("\t".join(row[1:]))
    for item in report["checks"]["items"]:
        if not item["passed"]:
            print(f"check failed: {item['connection']}.{item['parameter']}: {item['message']}")


def _print_table(report: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console()
    units = report["units"]
    level = f"{report['settings']['confidence'] * 100:g}"
    table = Table(title=escape(f"frfid · {report['inputs']['connected']['path']} · model {report['settings']['model']} "
                        f"· {level}% intervals"))
    table.add_column("connection", style="bold")
    params = [p for p in ("stiffness", "damping", "mass", "loss_factor", "k0", "k_inf", "tau", "alpha")
              if any(p in c for c in report["connections"])]
    for p in params:
        table.add_column(escape(f"{p.replace('_', ' ')} [{units[p]}]"), justify="right")
    table.add_column("lines used", justify="right")
    lines = report["lines"]
    for c in report["connections"]:
        cells = [escape(c["name"])]
        for p in params:
            est = c.get(p)
            if est is None:
                cells.append("—")
                continue
            half = (est["ci"][1] - est["ci"][0]) / 2 if None not in est["ci"] else None
            cells.append(f"{_fmt(est['value'])} ± {_fmt(half)}")
        cells.append(f"{lines['used']}/{lines['total']}")
        if c["warnings"]:
            cells[0] += " [yellow]⚠[/]"
        table.add_row(*cells)
    console.print(table)
    excluded = ", ".join(f"{v} {k}" for k, v in lines.get("excluded", {}).items() if v)
    if excluded:
        console.print(f"excluded lines: {excluded}", style="dim")
    for c in report["connections"]:
        for w in c["warnings"]:
            console.print(f"⚠ {c['name']}: {w}", style="yellow", highlight=False)
    for w in report["warnings"]:
        console.print(f"⚠ {w}", style="yellow", highlight=False)
    for item in report["checks"]["items"]:
        style = "green" if item["passed"] else "bold red"
        console.print(f"{'PASS' if item['passed'] else 'FAIL'} {item['connection']}.{item['parameter']}: "
                      f"{item['message']}", style=style)


def _pm(est: dict[str, Any] | None, digits: int = 4) -> str:
    """``value ± half-width`` of a report estimate (``—`` when absent)."""
    if est is None or est.get("value") is None:
        return "—"
    lo, hi = est["ci"]
    half = None if lo is None or hi is None else (hi - lo) / 2
    return f"{est['value']:.{digits}g} ± {'∞' if half is None else f'{half:.2g}'}"


def band_table_rows(conn: dict[str, Any]) -> list[tuple[str, ...]]:
    """Rows ``(centre, band, lines, k, η, |k|, L_k, status)`` of one connection's per-band table."""
    rows = []
    for b in conn.get("bands", []):
        status = b["status"] if not b["reason"] else f"{b['status']}: {b['reason']}"
        rows.append((f"{b['f_nominal']:g}", f"{b['f_lo']:.4g}–{b['f_hi']:.4g}" + (" (partial)" if b["partial"] else ""),
                     f"{b['lines_used']}/{b['lines_total']}", _pm(b["stiffness"]), _pm(b["loss_factor"], 3),
                     _pm(b["magnitude"]), _pm(b["level"], 4), status))
    return rows


BAND_HEADER = ("centre [Hz]", "band [Hz]", "lines", "k = Re k", "η", "|k|", "L_k [dB]", "status")


def print_bands(report: dict[str, Any], fmt: str = "auto") -> None:
    """Print the per-band estimates, one table per connection (tab-separated lines in a pipe)."""
    units = report["bands"]["units"]
    header = (*BAND_HEADER[:3], f"k [{units['stiffness']}]", "η", f"|k| [{units['magnitude']}]", *BAND_HEADER[6:])
    level = f"{report['settings']['confidence'] * 100:g}"
    if fmt == "plain" or (fmt == "auto" and not sys.stdout.isatty()):
        for c in report["connections"]:
            print(f"# bands ({report['bands']['kind']}) of {c['name']}, {level}% intervals")
            print("\t".join(header))
            for r in band_table_rows(c):
                print("\t".join(r))
        return
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console()
    for c in report["connections"]:
        table = Table(title=escape(f"{c['name']} · {report['bands']['kind']} bands · {level}% intervals"))
        for i, h in enumerate(header):
            table.add_column(escape(h), justify="left" if i in (1, 7) else "right")
        for r in band_table_rows(c):
            style = None if r[-1] == "ok" else "dim" if r[-1].startswith("too_few") else "yellow"
            table.add_row(*(escape(x) for x in r), style=style)
        console.print(table)


@contextlib.contextmanager
def engine_progress() -> Iterator[Callable[[int, int], None] | None]:
    """A progress callback drawing a bar on stderr when stderr is a terminal (None otherwise)."""
    if not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import Progress

    with Progress(console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task("identifying", total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update
