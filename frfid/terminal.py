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
            verdict = item.get("verdict", "fail")
            print(f"check failed{'' if verdict == 'fail' else f' ({verdict})'}: {item['connection']}."
                  f"{item['parameter']}: {item['message']}")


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
    for p in params:
        table.add_column(escape(f"{p.replace('_', ' ')} [{units[p]}]"), justify="right")
    table.add_column("lines used", justify="right")
    boot = (report.get("diagnostics") or {}).get("bootstrap")
    if boot:
        table.add_column("bootstrap std / analytic", justify="right")
    lines = report["lines"]
    for c in report["connections"]:
        cells = [escape(c["name"])]
        for p in params:
            est = c.get(p)
            if est is None:
                cells.append("—")
                continue
            half = (est["ci"][1] - est["ci"][0]) / 2 if None not in est["ci"] else None
            cell = f"{_fmt(est['value'])} ± {_fmt(half)}" if half is not None else \
                f"{_fmt(est['value'])} (not determined)"
            total = est.get("total")
            if total and None not in total["ci"]:
                cell += f"\n(total ± {_fmt((total['ci'][1] - total['ci'][0]) / 2)})"
            cells.append(cell)
        cells.append(f"{lines['used']}/{lines['total']}")
        if boot:
            ratios = boot["connections"].get(c["name"], {})
            cells.append(" ".join(f"{_SHORT.get(p, p)} ×{b['std_ratio']:.2f}" for p, b in ratios.items()
                                  if b.get("std_ratio") is not None) or "—")
        if not c.get("interval_reliable", True):
            cells[0] += " [bold red]✗[/]"  # why: in the lines under the table
        elif c["warnings"]:
            cells[0] += " [yellow]⚠[/]"
        table.add_row(*cells)
    console.print(table)
    excluded = ", ".join(f"{v} {k}" for k, v in lines.get("excluded", {}).items() if v)
    if excluded:
        console.print(f"excluded lines: {excluded}", style="dim")
    for line in bootstrap_lines(report):
        console.print(escape(line), style="dim", highlight=False)
    for kind, text in messages(report):
        if kind == "warning":
            console.print(f"⚠ {escape(text)}", style="yellow", highlight=False)
        else:
            console.print(f"notice: {escape(text)}", style="dim", highlight=False)
    for item in report["checks"]["items"]:
        style = "green" if item["passed"] else "bold red"
        label = "PASS" if item["passed"] else str(item.get("verdict", "fail")).upper()
        console.print(f"{label} {item['connection']}.{item['parameter']}: {escape(item['message'])}", style=style,
                      highlight=False)


_SHORT = {"stiffness": "k", "damping": "d", "mass": "m", "loss_factor": "η"}


def messages(report: dict[str, Any]) -> list[tuple[str, str]]:
    """The report's warnings and notices as ``(kind, text)``, each distinct message once, most serious first.

    Kinds: ``"warning"`` (report-level and per-connection warnings, and why a connection's interval is
    unreliable) and ``"notice"`` (readers, unit choices, the engine's remarks).
    """
    out: list[tuple[str, str]] = []
    for c in report.get("connections", []):
        for r in c.get("reasons", []):
            out.append(("warning", f"{c['name']}: interval not reliable: {r}"))
    for w in report.get("warnings", []):
        out.append(("warning", w))
    for c in report.get("connections", []):
        for w in c.get("warnings", []):
            out.append(("warning", f"{c['name']}: {w}"))
    for n in report.get("notices", []):
        out.append(("notice", n))
    return list(dict.fromkeys(out))


class MessageSink:
    """Prints warnings and notices on stderr, each distinct text once however many datasets repeat it."""

    def __init__(self, stream: Any = None) -> None:
        self.stream = stream
        self.seen: set[tuple[str, str]] = set()

    def emit(self, report: dict[str, Any], where: str = "") -> None:
        """Print the report's messages not printed before (``where`` prefixes them, e.g. a dataset name)."""
        stream = self.stream or sys.stderr
        for kind, text in messages(report):
            if (kind, text) in self.seen:
                continue
            self.seen.add((kind, text))
            stream.write(f"{kind}: {where + ': ' if where else ''}{text}\n")
        stream.flush()


def print_messages(report: dict[str, Any], fmt: str = "auto", quiet: bool = False) -> None:
    """Warnings and notices of one report on stderr, in every output format.

    Skipped only when the table already showed them on the same terminal (stdout and stderr both a terminal,
    table format, not quiet): the user would read them twice.
    """
    shown_in_table = not quiet and fmt in ("auto", "table") and sys.stdout.isatty() and sys.stderr.isatty()
    if not shown_in_table:
        MessageSink().emit(report)


def bootstrap_lines(report: dict[str, Any]) -> list[str]:
    """One line per connection with the bootstrap's standard errors beside the analytic ones (none if not run)."""
    boot = (report.get("diagnostics") or {}).get("bootstrap")
    if not boot:
        return []
    out = []
    for name, params in boot["connections"].items():
        cells = []
        for p, b in params.items():
            ratio = b.get("std_ratio")
            cells.append(f"{p.replace('_', ' ')} std {_fmt(b['std'])}"
                         + (f" ({ratio:.2f}× the analytic)" if ratio is not None else ""))
        out.append(f"bootstrap ({boot['replicates']} replicates, blocks of {boot['block_length']} lines) "
                   f"{name}: " + ", ".join(cells))
    return out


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
