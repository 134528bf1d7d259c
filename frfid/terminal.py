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
        *_dof_unit_rows(desc),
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


def _dof_unit_rows(desc: dict[str, Any]) -> list[tuple[str, str]]:
    """One row per DOF kind present: its DOFs and their response / excitation units."""
    groups: dict[tuple[str, str, str], list[str]] = {}
    for d in desc.get("dof_units", []):
        groups.setdefault((d["kind"], d["response"], d["excitation"]), []).append(d["dof"])
    return [(f"{kind} DOFs", f"{' '.join(names)} (response {resp}, excitation {exc})")
            for (kind, resp, exc), names in groups.items()]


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
    params = [p for p in ("stiffness", "damping", "mass", "loss_factor")
              if any(p in c for c in report["connections"])]
    mixed = {p for p in params if len({c.get("units", {}).get(p, units[p]) for c in report["connections"]}) > 1}
    for p in params:  # units in the header, or in each cell when connections differ (N/m, N·m/rad, N/rad)
        head = p.replace('_', ' ') if p in mixed else f"{p.replace('_', ' ')} [{units[p]}]"
        table.add_column(escape(head), justify="right")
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
            unit = f" {c.get('units', {}).get(p, units[p])}" if p in mixed else ""
            cells.append(escape(f"{_fmt(est['value'])} ± {_fmt(half)}{unit}"))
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
