"""Output for people at a terminal (rich tables, progress on stderr) and plain lines for pipes."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from typing import Any

INFO_QUALITY_ROWS = 16
"""At most this many coherence, reciprocity and noise-floor lines each in ``frfid info`` (the worst ones)."""
INFO_MIN_WIDTH = 60
"""Narrower terminals (or an unknown width) get ``frfid info`` as plain ``key: value`` lines."""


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
    rows.extend((f"test {k}", v) for k, v in (desc.get("metadata") or {}).items())
    for n in desc["notices"]:
        rows.append(("notice", n))
    if desc.get("quality") is None:
        rows.append(("quality", "values not read (header scan); --quality reads them and summarises"))
    else:
        from frfid.quality import summary_lines

        rows.extend(summary_lines(desc["quality"], limit=INFO_QUALITY_ROWS))
    if desc.get("geometry"):
        from frfid.describe import geometry_lines

        rows.extend(geometry_lines(desc))
    from frfid.display import printable

    rows = [(k, printable(v)) for k, v in rows]  # labels and names from the file: no raw escape sequences
    if not sys.stdout.isatty() or _width() < INFO_MIN_WIDTH:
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
            verdict = item.get("verdict", "fail")
            print(f"check failed{'' if verdict == 'fail' else f' ({verdict})'}: {item_label(item)}: "
                  f"{item['message']}")


PARAMETERS = ("stiffness", "damping", "mass", "loss_factor", "k0", "k_inf", "tau", "alpha")


def item_label(item: dict[str, Any]) -> str:
    """``CONN.PARAM`` of a check item (the parameter alone for a run-wide item such as the set-up check)."""
    return f"{item['connection']}.{item['parameter']}" if item.get("connection") else str(item["parameter"])


def result_columns(report: dict[str, Any]) -> tuple[list[str], list[tuple[str, str, list[str]]]]:
    """The results table as text: connection labels and, per parameter, (name, display unit, cells).

    Cells follow :mod:`frfid.numfmt` (interval half-width to 2 significant digits, value to the same place, one
    scale per column). Shared by the terminal table and the HTML report.
    """
    from frfid.numfmt import format_column

    conns = report["connections"]
    names = [c["name"] + (" ✗" if not c.get("interval_reliable", True) else " ⚠" if c["warnings"] else "")
             for c in conns]
    columns = []
    for p in PARAMETERS:
        if not any(p in c for c in conns):
            continue
        cells = []
        for c in conns:
            est = c.get(p)
            if est is None:
                cells.append(None)
                continue
            lo, hi = est["ci"]
            half = (hi - lo) / 2 if lo is not None and hi is not None else None
            cells.append((est["value"], half) if est["value"] is not None else None)
        own = [c.get("units", {}).get(p, report["units"][p]) for c in conns]  # N/m, N·m/rad, N/rad per connection
        if len(set(own)) == 1:
            unit, text = format_column(own[0], cells)
        else:  # connections in different units: each cell says its own
            unit, text = "", []
            for u, cell in zip(own, cells, strict=True):
                cu, ct = format_column(u, [cell])
                text.append(f"{ct[0]} {cu}".rstrip() if cell is not None else ct[0])
            width = max(len(t) for t in text)
            text = [t.rjust(width) for t in text]
        columns.append((p, unit, text))
    return names, columns


def _width() -> int:
    """The terminal's width in columns (0 when unknown or nonsense, e.g. COLUMNS=0)."""
    from rich.console import Console

    try:
        return max(int(Console().width), 0)
    except (TypeError, ValueError):
        return 0


def _print_table(report: dict[str, Any]) -> None:
    from rich import box
    from rich.console import Console
    from rich.markup import escape
    from rich.measure import Measurement
    from rich.table import Table

    from frfid.numfmt import column_label

    level = f"{report['settings']['confidence'] * 100:g}"
    title = (f"frfid · {report['inputs']['connected']['path']} · model {report['settings']['model']} "
             f"· {level}% intervals")
    names, columns = result_columns(report)
    lines = report["lines"]
    used = f"{lines['used']}/{lines['total']}"
    table = Table(box=box.SIMPLE_HEAD, pad_edge=False)
    table.add_column("connection", style="bold", no_wrap=True)
    for p, unit, _ in columns:
        table.add_column(escape(column_label(p.replace('_', ' '), unit)), justify="right", no_wrap=True)
    table.add_column("lines", justify="right", no_wrap=True)
    for i, name in enumerate(names):
        table.add_row(escape(name).replace("⚠", "[yellow]⚠[/]").replace("✗", "[bold red]✗[/]"),
                      *(col[2][i] for col in columns), used)
    console = Console()
    width = _width()
    natural = Measurement.get(console, console.options.update_width(10_000), table).maximum  # unconstrained
    if width <= 0 or natural > width:
        _print_vertical(report, title, names, columns, used)
        return
    console.print(escape(title), style="bold", highlight=False)
    console.print(table)
    excluded = _excluded_text(lines)
    if excluded:
        console.print(f"excluded lines: {excluded}", style="dim", highlight=False)
    for text, style in _messages(report):
        console.print(escape(text), style=style, highlight=False)


def _excluded_text(lines: dict[str, Any]) -> str:
    return ", ".join(f"{v} {k}" for k, v in lines.get("excluded", {}).items() if v)


def _messages(report: dict[str, Any]) -> list[tuple[str, str]]:
    """Totals, bootstrap lines, warnings, notices and check verdicts as (text, rich style), in printed order."""
    out = [(t, "dim") for t in systematic_lines(report)]
    for check in filter(None, (frf_check_line(report), frf_check_line(report, "frf_check_bands"))):
        out.append((check, "dim"))
    out += [(t, "dim") for t in total_lines(report)]
    out += [(t, "dim") for t in bootstrap_lines(report)]
    for kind, text in messages(report):
        out.append((f"⚠ {text}", "yellow") if kind == "warning" else (f"notice: {text}", "dim"))
    for item in report["checks"]["items"]:
        label = "PASS" if item["passed"] else str(item.get("verdict", "fail")).upper()
        out.append((f"{label} {item_label(item)}: {item['message']}",
                    "green" if item["passed"] else "bold red"))
    return out


SYSTEMATIC_SHARE = 0.05
"""Estimated systematic terms are named under the table when together they make this share of a variance."""


def systematic_lines(report: dict[str, Any]) -> list[str]:
    """One line per parameter whose interval owes at least :data:`SYSTEMATIC_SHARE` of its variance to estimated
    systematic terms: each term's share, and the statistical interval alone."""
    out = []
    for c in report["connections"]:
        for p in PARAMETERS:
            est = c.get(p) or {}
            sy = est.get("systematic_terms")
            if not sy or 1.0 - sy["shares"].get("statistical", 1.0) < SYSTEMATIC_SHARE:
                continue
            terms = ", ".join(f"{k.replace('_', ' ')} {100 * v:.0f} %" for k, v in sy["shares"].items()
                              if k != "statistical" and v >= 0.005)
            st = est["statistical"]
            half = (st["ci"][1] - st["ci"][0]) / 2 if None not in st["ci"] else None
            unit = "" if report["units"][p] == "1" else report["units"][p]
            out.append(f"{c['name']} {p.replace('_', ' ')}: interval holds systematic terms ({terms} of its "
                       f"variance); statistical alone ± {_fmt(half) if half is not None else '—'} {unit}".rstrip())
    return out


def frf_check_line(report: dict[str, Any], key: str = "frf_check") -> str | None:
    """The FRF-level check in one line (:mod:`frfid.engine.frfcheck`; ``key``: ``frf_check_bands`` for the
    per-band values'), or None when it did not run."""
    check = (report.get("diagnostics") or {}).get(key) or {}
    if check.get("skipped"):
        return f"FRF check: not run — {check['skipped']}"
    worst = check.get("worst")
    if not worst:
        return None
    verdict = "within the noise" if check.get("passed") else "NOT within the noise"
    what = "the per-band values" if key == "frf_check_bands" else "identified connections"
    return (f"FRF check: free state + {what} reproduce the measured connected FRFs {verdict} "
            f"(worst {worst['response']}/{worst['reference']}: {100 * worst['relative_error']:.2g} % error, "
            f"FRAC {worst['frac']:.4f}, {worst['noise_ratio']:.2g}× the noise)")


def total_lines(report: dict[str, Any]) -> list[str]:
    """One line per parameter with a declared uncertainty budget: the total interval beside the statistical one."""
    out = []
    for c in report["connections"]:
        for p in PARAMETERS:
            total = (c.get(p) or {}).get("total")
            if total and None not in total["ci"]:
                half = (total["ci"][1] - total["ci"][0]) / 2
                out.append(f"{c['name']} {p.replace('_', ' ')}: total interval (statistical and declared terms) "
                           f"± {_fmt(half)} {'' if report['units'][p] == '1' else report['units'][p]}".rstrip())
    return out


def _print_vertical(report: dict[str, Any], title: str, names: list[str],
                    columns: list[tuple[str, str, list[str]]], used: str) -> None:
    """The table one value per line, for terminals too narrow for it: plain print, nothing cut or wrapped."""
    print(title)
    label = max([len(p) for p, _, _ in columns] + [len("lines used")])
    for i, name in enumerate(names):
        print(name)
        for p, unit, cells in columns:
            print(f"  {p.replace('_', ' '):<{label}}  {' '.join(cells[i].split())} {unit}".rstrip())
        print(f"  {'lines used':<{label}}  {used}")
    excluded = _excluded_text(report["lines"])
    if excluded:
        print(f"excluded lines: {excluded}")
    for text, _ in _messages(report):
        print(text)



BAND_ANSWERED = ("depends on frequency; see --bands", "the fit's residuals are", "adjacent lines' residuals are "
                 "strongly correlated", "systematic misfit", "the model does not describe the data",
                 "the identified connections do not reproduce the measured connected FRFs")
"""Markers of the constant model's trend and misfit messages that per-band estimates answer (folded into one line
when the report has them). The FRF-level check of the constant model is one of them; the band values' own check
(``bands: the per-band values … do not reproduce …``) is not, and says a connection missing beside the others."""


def messages(report: dict[str, Any]) -> list[tuple[str, str]]:
    """The report's warnings and notices as ``(kind, text)``, each distinct message once, most serious first.

    Kinds: ``"warning"`` (report-level and per-connection warnings, and why a connection's interval is
    unreliable) and ``"notice"`` (readers, unit choices, the engine's remarks). A diagnosis (one cause that
    explains the checks' findings) comes first, as ``DIAGNOSIS: …``, and the messages it explains are folded into
    one line after it; with per-band estimates, the constant model's trend and misfit messages the bands answer
    are folded into one line too. The report keeps every message.
    """
    raw: list[tuple[str, str]] = []
    for c in report.get("connections", []):
        for r in c.get("reasons", []):
            raw.append(("warning", f"{c['name']}: interval not reliable: {r}"))
    for w in report.get("warnings", []):
        raw.append(("warning", w))
    for c in report.get("connections", []):
        for w in c.get("warnings", []):
            raw.append(("warning", f"{c['name']}: {w}"))
    d = report.get("diagnosis")
    markers = [*(d.get("folds") or []), d["headline"]] if d else []
    bands = any(c.get("bands") for c in report.get("connections", []))
    head: list[tuple[str, str]] = []
    kept: list[tuple[str, str]] = []
    by_diag, by_bands = list(d.get("explains") or []) if d else [], []
    for kind, text in raw:
        if markers and any(m in text for m in markers):
            by_diag.append(text)
        elif bands and any(m in text for m in BAND_ANSWERED):
            by_bands.append(text)
        else:
            kept.append((kind, text))
    if d:
        head.append(("warning", f"DIAGNOSIS: {d['headline']}; {d['action']}"))
        n = len(dict.fromkeys(by_diag))
        if n:
            head.append(("warning", f"({n} further warning{'s' if n > 1 else ''} this explains: in the report)"))
    if by_bands:
        n = len(dict.fromkeys(by_bands))
        kept.insert(0, ("warning", f"the whole-band (constant) model does not describe every connection — its "
                                   f"values depend on frequency or misfit; the band values answer it ({n} "
                                   f"warning{'s' if n > 1 else ''} folded: in the report)"))
    out = [*head, *kept, *(("notice", n) for n in report.get("notices", []))]
    from frfid.display import printable

    return list(dict.fromkeys((kind, printable(text)) for kind, text in out))  # text from files: no raw escapes


ONCE_PER_ITEM = ("error", "check failed")
"""Message kinds a sink prints for every dataset that has them (never folded into an earlier dataset's)."""


ONE_LINE = {ord(c): repr(c)[1:-1] for c in "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"}
"""Characters ``str.splitlines`` breaks a line at, as their escapes: a stderr message stays one line."""


class MessageSink:
    """Prints warnings and notices on stderr, each distinct text once however many datasets repeat it."""

    def __init__(self, stream: Any = None) -> None:
        self.stream = stream
        self.seen: set[tuple[str, str]] = set()

    def emit(self, report: dict[str, Any], where: str = "") -> None:
        """Print the report's messages not printed before (``where`` prefixes them, e.g. a dataset name)."""
        self.emit_messages(messages(report), where)

    def emit_messages(self, msgs: list[tuple[str, str]], where: str = "") -> None:
        """Print ``(kind, text)`` messages (from :func:`messages`) not printed before, each on one line (a line
        break inside one — a file name holding one — escaped)."""
        stream = self.stream or sys.stderr
        where = where.translate(ONE_LINE)
        for kind, text in ((k, t.translate(ONE_LINE)) for k, t in msgs):
            if kind in ONCE_PER_ITEM:  # why this item failed: said for every item
                stream.write(f"{kind}: {where + ': ' if where else ''}{text}\n")
                continue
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


def _edge(x: float) -> str:
    """A band edge in Hz to 4 significant digits, fixed-point, without trailing zeros (``8.913``, ``1122``)."""
    import math

    d = max(3 - math.floor(math.log10(abs(x))), 0) if x else 0
    text = f"{x:.{d}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


BandColumn = tuple[str, str, list[str]]
"""A column of the band table: (name, display unit, cells)."""

BAND_VALUES = (("Re k", "stiffness"), ("η", "loss_factor"), ("|k|", "magnitude"), ("L_k", "level"))
"""The estimate columns of the band table: (label, key of ``connections[].bands[]`` and ``bands.units``)."""


def band_columns(report: dict[str, Any], conn: dict[str, Any]) -> tuple[list[BandColumn], list[str]]:
    """One connection's per-band table as text columns, and the notes printed under it.

    Columns: nominal centre, band edges (``*``: a partial band), lines used/total, Re k, η, |k|, L_k (each
    ``value ± half-width`` by the :mod:`frfid.numfmt` rule, one scale per column) and the status code. Why a band
    is not ``ok`` (or is ``ok`` but weakly determined) is a note, one per band, never a table cell.
    """
    from frfid.numfmt import format_column

    units = report["bands"]["units"]
    bands = conn.get("bands", [])
    cols: list[BandColumn] = [
        ("centre", "Hz", [f"{b['f_nominal']:g}" for b in bands]),
        ("band", "Hz", [f"{_edge(b['f_lo'])}–{_edge(b['f_hi'])}" + ("*" if b["partial"] else "") for b in bands]),
        ("lines", "", [f"{b['lines_used']}/{b['lines_total']}" for b in bands]),
    ]
    for label, key in BAND_VALUES:
        cells = []
        for b in bands:
            est = b.get(key)
            if est is None or est.get("value") is None:
                cells.append(None)
                continue
            lo, hi = est["ci"]
            cells.append((est["value"], (hi - lo) / 2 if lo is not None and hi is not None else None))
        shown, text = format_column(units[key], cells)  # a level ("dB re 1 N/m") takes no prefix
        cols.append((label, shown, text))
    cols.append(("status", "", [b["status"] for b in bands]))
    notes = [f"{b['f_nominal']:g} Hz: {b['status']}: {b['reason']}" if b["status"] != "ok"
             else f"{b['f_nominal']:g} Hz: {b['reason']}" for b in bands if b.get("reason")]
    if any(b["partial"] for b in bands):
        notes.append("* partial band: the data cover only part of it")
    return cols, notes


def print_bands(report: dict[str, Any], fmt: str = "auto") -> None:
    """Print the per-band estimates, one table per connection (tab-separated lines in a pipe).

    On a terminal: a table when it fits the width (nothing is ever cut or wrapped), else one value per line, as
    :func:`_print_vertical` does for the results.
    """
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

    console = Console()
    width = _width()
    for c in report["connections"]:
        title = f"{c['name']} · {report['bands']['kind']} bands · {level}% intervals"
        cols, notes = band_columns(report, c)
        groups = _band_groups(console, cols, width)
        if not groups:
            _print_bands_vertical(title, cols, notes)
            continue
        console.print(escape(title), style="bold", highlight=False)
        for g in groups:
            console.print(_band_table(g, cols[-1][2]))
        for n in notes:
            console.print(escape(n), style="dim", highlight=False)


def _band_table(cols: list[BandColumn], status: list[str]) -> Any:
    """A rich table of these band columns (never wrapped: its width is measured before it is printed)."""
    from rich import box
    from rich.markup import escape
    from rich.table import Table

    table = Table(box=box.SIMPLE_HEAD, pad_edge=False)
    for name, unit, _ in cols:
        table.add_column(escape(f"{name}\n[{unit}]" if unit else name),
                         justify="left" if name in ("band", "status") else "right", no_wrap=True)
    for i, st in enumerate(status):
        style = None if st == "ok" else "dim" if st == "too_few_lines" else "yellow"
        table.add_row(*(escape(col[2][i]) for col in cols), style=style)
    return table


def _band_groups(console: Any, cols: list[BandColumn], width: int) -> list[list[BandColumn]]:
    """The band columns split into tables that fit ``width``, each led by the centre column; [] if none can.

    One table when it fits; else as many as needed, columns kept in order (a wide table wrapped like a
    pandas frame); empty when the centre and one column do not fit (the caller prints one value per line).
    """
    from rich.measure import Measurement

    def fits(group: list[BandColumn]) -> bool:
        table = _band_table(group, cols[-1][2])
        return Measurement.get(console, console.options.update_width(10_000), table).maximum <= width

    if width <= 0:
        return []
    groups: list[list[BandColumn]] = []
    current = [cols[0]]
    for col in cols[1:]:
        if fits([*current, col]):
            current.append(col)
        elif len(current) > 1 and fits([cols[0], col]):
            groups.append(current)
            current = [cols[0], col]
        else:
            return []
    groups.append(current)
    return groups


def _print_bands_vertical(title: str, cols: list[BandColumn], notes: list[str]) -> None:
    """The band table one value per line (a block per band), for terminals too narrow for it."""
    print(title)
    label = max(len(name) for name, _, _ in cols[1:])
    for i, centre in enumerate(cols[0][2]):
        print(f"{centre} Hz")
        for name, unit, cells in cols[1:]:
            if cells[i] != "—":
                print(f"  {name:<{label}}  {' '.join(cells[i].split())} {unit}".rstrip())
    for n in notes:
        print(n)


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
