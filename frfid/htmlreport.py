"""A self-contained HTML test report a lab can file: one page, readable offline, printable.

Input is the report dictionary (schema ``frfid.report/1``) and, optionally, the plot as SVG text; output is one
HTML string with everything inline — styles, the plot, no scripts, no fonts, images or links fetched from
anywhere. Sections: inputs (with sha256), settings, results (rounded as in the terminal, see
:mod:`frfid.numfmt`, then full precision), checks, warnings and notices, lines used, band tables when the
report has ``connections[].bands``, the data-quality summary (:mod:`frfid.quality`), the plot.

The page carries no date or time, so the same inputs and options give the same bytes (like every frfid
output); the inputs' sha256 and the frfid version identify what was run.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from html import escape
from typing import Any

STYLE = """
:root { color-scheme: light; }
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif; color: #111;
       margin: 2em auto; max-width: 1100px; padding: 0 1em; line-height: 1.4; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; } h2 { font-size: 1.15em; border-bottom: 1px solid #bbb;
     margin-top: 1.6em; } h3 { font-size: 1em; }
.meta { color: #555; margin-top: 0; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.mono, span.mono { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace; font-size: 0.9em;
                     overflow-wrap: anywhere; }
td:first-child { white-space: nowrap; }
.warn { color: #8a5a00; } .pass { color: #116611; font-weight: bold; } .fail { color: #b00020; font-weight: bold; }
ul.warnings li { margin: 0.2em 0; }
.verdict { font-size: 1.1em; padding: 0.4em 0.8em; border: 2px solid; display: inline-block; }
figure { margin: 1em 0; } figure svg { max-width: 100%; height: auto; }
.note { color: #555; font-style: italic; }
@media print {
  body { margin: 0; max-width: none; font-size: 10pt; }
  h2 { break-after: avoid; } table, figure { break-inside: avoid; }
  th { background: #eee !important; -webkit-print-color-adjust: exact; print-color-adjust: exact; }
}
"""

PARAMETERS = ("stiffness", "damping", "mass", "loss_factor")
_NUMERIC = re.compile(r"^[-<]?[\d.]+(e[-+]?\d+)?( %)?$")


def _num(x: Any) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return "—" if not math.isfinite(x) else f"{x:.6g}"
    return str(x)


def _cell(x: Any) -> str:
    """A value of any JSON type as table-cell HTML (numbers right-aligned)."""
    if (isinstance(x, int | float) and not isinstance(x, bool)) or (isinstance(x, str) and _NUMERIC.match(x)):
        return f'<td class="num">{escape(_num(x))}</td>'
    if isinstance(x, list):
        return f"<td>{escape(', '.join(_num(v) for v in x) or '—')}</td>"
    if isinstance(x, dict):
        return f"<td>{escape('; '.join(f'{k} = {_num(v)}' for k, v in x.items()))}</td>"
    return f"<td>{escape(_num(x))}</td>"


def table(header: Sequence[str], rows: Iterable[Sequence[Any]], *, raw: bool = False) -> str:
    """An HTML table; cells are escaped values (or ready HTML ``<td>`` strings with ``raw``)."""
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(c if raw else _cell(c) for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def dict_table(items: Sequence[dict[str, Any]]) -> str:
    """Any list of dicts as a table: columns are the keys, in order of first appearance."""
    keys: dict[str, None] = {}
    for it in items:
        for k in it:
            keys.setdefault(k, None)
    return table(list(keys), [[it.get(k) for k in keys] for it in items])


def _inputs(report: dict[str, Any]) -> str:
    inp = report["inputs"]
    rows = []
    for role, d in [("connected", inp["connected"]), *(("free", f) for f in inp.get("free", []))]:
        units = d.get("units") or {}
        rows.append([f"<td>{escape(role)}</td>", f'<td class="mono">{escape(str(d.get("path", "")))}</td>',
                     f'<td class="mono">{escape(str(d.get("sha256", "")))}</td>', _cell(d.get("format")),
                     _cell(d.get("quantity")), _cell(f"{units.get('response', '?')}/{units.get('force', '?')}"),
                     _cell(d.get("lines")), _cell(d.get("dofs"))])
    return "<h2>Inputs</h2>" + table(["state", "file", "sha256", "format", "quantity", "units", "lines", "DOFs"],
                                     rows, raw=True)


SETTING_LABELS = {
    "connections_requested": "connections requested", "joints_requested": "joints requested",
    "joint_matrix": "joint matrix", "in_situ": "in situ (no free state)", "side_a": "in-situ side A nodes",
    "side_b": "in-situ side B nodes", "model": "parameter model", "band_hz": "frequency band [Hz]",
    "exclude_hz": "excluded bands [Hz]", "bands": "per-band estimates", "confidence": "confidence level",
    "noise_requested": "noise model requested", "noise_model": "noise model used", "averages": "averages (given)",
    "repeat": "repeated runs, connected", "repeat_free": "repeated runs, free",
    "covariance": "interval covariance", "robust": "robust fit (Huber)", "bootstrap": "bootstrap replicates",
    "force_noise": "force-noise ratio (given)", "window": "analysis window (given)",
    "uncertainty_budget": "declared uncertainty budget", "decision_rule": "decision rule",
    "quantity_override": "quantity (given)", "units": "report units", "common_lines": "common lines only",
    "dofs": "DOFs used", "geometry": "geometry files", "virtual_points": "virtual points",
    "length_unit": "length unit (given)", "noise.scale": "noise scale (fit / model)",
    "noise.n_eff": "effective independent lines",
}
"""Human labels of the report's ``settings`` keys (and of ``noise``'s) for the HTML settings table; a key not
listed is shown with its underscores as spaces."""


def _setting_value(v: Any) -> Any:
    if v is None:
        return "not given"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, list) and not v:
        return "none"
    return v


def _settings(report: dict[str, Any]) -> str:
    """The run's settings with human labels, each once (the noise model in use is in the settings already)."""
    settings = report.get("settings", {})
    rows = [[SETTING_LABELS.get(k, k.replace("_", " ")), _setting_value(v)] for k, v in settings.items()]
    noise = {k: v for k, v in (report.get("noise") or {}).items() if k != "model" or "noise_model" not in settings}
    rows += [[SETTING_LABELS.get(f"noise.{k}", f"noise {k.replace('_', ' ')}"), _setting_value(v)]
             for k, v in noise.items()]
    return "<h2>Settings</h2>" + table(["setting", "value"], rows)


def _test(report: dict[str, Any]) -> str:
    """What the test is (:func:`frfid.meta.trace_items`): the user's metadata, then what the files say; the
    hashes are in the inputs table."""
    from frfid.meta import trace_items

    items = [(k, v) for k, v in trace_items(report) if not k.startswith("input.") and k != "frfid.version"]
    if not items:
        return ""
    rows = [[k.removeprefix("meta."), v] for k, v in items]
    return "<h2>Test</h2>" + table(["item", "value"], rows)


def _joints(report: dict[str, Any]) -> str:
    """Each joint's stiffness and damping matrices (rows and columns its directions), values with their interval
    half-width, units per entry."""
    from frfid.numfmt import format_estimate

    out = []
    for j in report.get("joints") or []:
        dirs = j.get("directions") or []
        cells = {(e["row"], e["col"]): e for e in j.get("entries", [])}
        for key, title in (("stiffness", "K (stiffness)"), ("damping", "C (damping)")):
            rows = []
            for r in dirs:
                row = [f"<th>{escape(r)}</th>"]
                for c in dirs:
                    e = cells.get((r, c)) or cells.get((c, r))
                    p = (e or {}).get(key)
                    if not p or p.get("value") is None:
                        row.append("<td>—</td>")
                        continue
                    lo, hi = p.get("ci") or [None, None]
                    half = (hi - lo) / 2 if lo is not None and hi is not None else None
                    row.append(f'<td class="num">{escape(format_estimate(p["value"], half, p.get("unit", "")))}</td>')
                rows.append(row)
            out.append(f"<h3>Joint {escape(j['name'])}: {title}, {escape(j.get('matrix', ''))} matrix</h3>"
                       + table(["", *dirs], rows, raw=True))
    return ("<h2>Joints</h2>" + "".join(out)) if out else ""


def _results(report: dict[str, Any]) -> str:
    from frfid.numfmt import column_label
    from frfid.report import summary_rows, warnings_for
    from frfid.terminal import result_columns

    names, columns = result_columns(report)
    conns = report["connections"]
    lines = report["lines"]
    level = f"{report['settings']['confidence'] * 100:g}"
    header = ["connection", "type", *(column_label(p.replace('_', ' '), u) for p, u, _ in columns), "lines used"]
    rows = []
    for i, c in enumerate(conns):
        cls = ' class="warn"' if c["warnings"] else ""
        rows.append([f"<td{cls}>{escape(names[i])}</td>", _cell(c.get("type")),
                     *(f'<td class="num">{escape(col[2][i])}</td>' for col in columns),
                     f'<td class="num">{lines["used"]}/{lines["total"]}</td>'])
    out = [f"<h2>Results ({escape(level)} % intervals, ± half-width)</h2>", table(header, rows, raw=True)]
    excluded = ", ".join(f"{v} {k}" for k, v in lines.get("excluded", {}).items() if v) or "none"
    out.append(f"<p>Lines used: {lines['used']} of {lines['total']}; excluded: {escape(excluded)}.</p>")
    from frfid.terminal import frf_check_line, systematic_lines

    for text in [*systematic_lines(report),
                 *filter(None, [frf_check_line(report), frf_check_line(report, "frf_check_bands")])]:
        out.append(f"<p>{escape(text)}</p>")
    own = {(c["name"], p): " | ".join(warnings_for(c, p)) for c in conns for p in c if isinstance(c[p], dict)}
    full = [[r[1], r[4], r[5], r[6], r[7], r[8], r[9], r[13], own.get((r[1], r[4]), "")]
            for r in summary_rows(report)]  # each row its own warnings; the run's are listed once, below
    out.append("<h3>Full precision</h3>")
    out.append(table(["connection", "parameter", "value", "interval low", "interval high", "standard error",
                      "unit", "interval reliable", "warnings"],
                     [[a, b, _f(c), _f(d), _f(e), _f(g), "–" if h == "1" else h, rel, w]
                      for a, b, c, d, e, g, h, rel, w in full]))
    return "".join(out)


def _f(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text


def _checks(report: dict[str, Any]) -> str:
    items = report.get("checks", {}).get("items", [])
    if not items:
        return ""
    from frfid.checks import VERDICT_LABEL

    rows = []
    for it in items:
        ok = it["passed"]
        label = VERDICT_LABEL.get(it.get("verdict", "pass" if ok else "fail"), "FAIL")
        rows.append([_cell(it.get("connection") or "every"), _cell(it.get("parameter")), _cell(it.get("check")),
                     _cell(it.get("expected")), _cell(it.get("value")),
                     f'<td class="{"pass" if ok else "fail"}">{label}</td>', _cell(it.get("message"))])
    passed = report["checks"].get("passed")
    rule = report["checks"].get("decision_rule")
    verdict = (f'<p class="verdict {"pass" if passed else "fail"}">'
               f'{"every expectation met" if passed else "an expectation is not met"}</p>'
               + (f"<p>Decision rule: {escape(rule)} (docs/checks.md).</p>" if rule else ""))
    return "<h2>Checks</h2>" + verdict + table(["connection", "parameter", "check", "expected", "value",
                                               "verdict", "message"], rows, raw=True)


def _corridors(report: dict[str, Any]) -> str:
    """The master-curve checks as charts: band values against the corridor (:mod:`frfid.corridor`)."""
    from frfid.corridor import CAPTION, corridor_items, corridor_svg

    groups = corridor_items(report.get("checks", {}).get("items", []))
    if not groups:
        return ""
    units = (report.get("bands") or {}).get("units") or {}
    charts = [f"<figure>{corridor_svg(g, f'{conn}: {param.replace(chr(95), chr(32))}', units.get(param, ''))}"
              f"<figcaption>{escape(CAPTION)}</figcaption></figure>" for (conn, param), g in groups.items()]
    return "<h3>Master curve</h3>" + "".join(charts)


def _warnings(report: dict[str, Any]) -> str:
    from frfid.terminal import messages

    msgs = messages(report)  # as on the terminal: why an interval is unreliable first, each message once
    items = [text for kind, text in msgs if kind == "warning"]
    out = ["<h2>Warnings</h2>"]
    if items:
        out.append('<ul class="warnings">' + "".join(f'<li class="warn">⚠ {escape(w)}</li>' for w in items)
                   + "</ul>")
    else:
        out.append("<p>None.</p>")
    notices = [text for kind, text in msgs if kind == "notice"]
    if notices:
        out.append("<h3>Notices</h3><ul>" + "".join(f"<li>{escape(n)}</li>" for n in notices) + "</ul>")
    return "".join(out)


def _bands(report: dict[str, Any]) -> str:
    """Per-band tables: frfid's own bands (``--bands``) as the terminal shows them, any other list of dicts as is."""
    from frfid.numfmt import column_label
    from frfid.terminal import band_columns

    own = isinstance(report.get("bands"), dict) and "units" in report["bands"]
    out = []
    for c in report["connections"]:
        bands = c.get("bands")
        if not (isinstance(bands, list) and bands and all(isinstance(b, dict) for b in bands)):
            continue
        if not own:
            out.append(f"<h3>{escape(c['name'])}</h3>" + dict_table(bands))
            continue
        cols, notes = band_columns(report, c)
        rows = [[f'<td class="num">{escape(col[2][i])}</td>' if col[0] not in ("band", "status")
                 else _cell(col[2][i]) for col in cols] for i in range(len(bands))]
        out.append(f"<h3>{escape(c['name'])}</h3>" + table([column_label(n, u) for n, u, _ in cols], rows, raw=True)
                   + "".join(f"<p>{escape(n)}</p>" for n in notes))
    return ("<h2>Bands</h2>" + "".join(out)) if out else ""


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.2g} %" if 100 * x < 10 else f"{100 * x:.0f} %"


def quality_section(q: dict[str, Any]) -> str:
    """One file's data-quality summary (:func:`frfid.quality.assess`) as tables."""
    from frfid.quality import COHERENCE_LIMIT, FLOOR_MARGIN, summary_lines

    out = []
    if q.get("coherence"):
        out.append(table(["FRF (response/reference)", "coherence min", "median", f"lines below {COHERENCE_LIMIT}"],
                         [[c["pair"], f"{c['min']:.3f}", f"{c['median']:.3f}", _pct(c["below_limit"])]
                          for c in q["coherence"]]))
    if q.get("reciprocity"):
        out.append(table(["DOF pair", "|Hij − Hji| / |H| median", "95th percentile"],
                         [[r["pair"], _pct(r["median"]), _pct(r["p95"])] for r in q["reciprocity"]]))
    if q.get("noise_floor"):
        out.append(table(["channel", f"noise floor [{q.get('noise_floor_unit', '')}]", "of the median |H|",
                          f"values within {FLOOR_MARGIN:g}× the floor"],
                         [[n["channel"], f"{n['floor']:.2g}", _pct(n["relative"]), _pct(n["near_floor"])]
                          for n in q["noise_floor"]]))
    rest = [(k, v) for k, v in summary_lines(q)
            if not k.startswith(("coherence ", "reciprocity ", "noise floor "))]
    out.append(table(["item", "summary"], rest))
    return "".join(out)


def _quality(report: dict[str, Any]) -> str:
    q = report.get("quality")
    if not q:
        return ""
    inp = report["inputs"]
    states = [("connected", inp["connected"].get("path", ""), q.get("connected"))]
    states += [("free", f.get("path", ""), fq) for f, fq in zip(inp.get("free", []), q.get("free", []), strict=False)]
    out = ["<h2>Data quality</h2>"]
    for role, path, sq in states:
        if not sq:
            continue
        out.append(f'<h3>{escape(role)}: <span class="mono">{escape(str(path))}</span></h3>')
        out.append(quality_section(sq))
    return "".join(out)


_SVG_STRIP = [re.compile(r"<\?xml[^>]*\?>\s*"), re.compile(r"<!DOCTYPE[^>]*>\s*", re.S),
              re.compile(r"<metadata>.*?</metadata>\s*", re.S), re.compile(r'\s+xmlns(:\w+)?="[^"]*"')]


def inline_svg(svg: str) -> str:
    """An SVG document made ready to inline in HTML: no XML prolog, DOCTYPE, metadata or namespace URLs."""
    for rx in _SVG_STRIP:
        svg = rx.sub("", svg)
    return svg.strip()


def _plot(svg: str | None, plot_note: str | None) -> str:
    if svg:
        return ('<h2>Per-line estimates</h2><figure>' + inline_svg(svg) + "<figcaption>k(ω) and d(ω) line by "
                "line, coloured and sized by weight; excluded lines in grey; the estimate and its interval band."
                "</figcaption></figure>" + (f'<p class="note">{escape(plot_note)}</p>' if plot_note else ""))
    if plot_note:
        return f'<h2>Per-line estimates</h2><p class="note">{escape(plot_note)}</p>'
    return ""


def _page(title: str, subtitle: str, body: str) -> str:
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            "<meta name=\"generator\" content=\"frfid\">"
            f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>"
            f"<h1>{escape(title)}</h1><p class=\"meta\">{escape(subtitle)}</p>{body}</body></html>\n")


def report_sections(report: dict[str, Any], svg: str | None = None, plot_note: str | None = None) -> str:
    """The body sections of one identification (without the page around them)."""
    bands = _bands(report)
    lead = [bands, _results(report)] if bands else [_results(report)]  # band values answer the constant's trend
    return "".join([_test(report), _diagnosis(report), *lead, _joints(report), _checks(report), _corridors(report),
                    _warnings(report),
                    _inputs(report), _settings(report), _quality(report), _plot(svg, plot_note)])


def _diagnosis(report: dict[str, Any]) -> str:
    """The one cause the set-up checks found, first on the page (nothing when there is none)."""
    d = report.get("diagnosis")
    if not d:
        return ""
    explains = d.get("explains") or []
    listed = ('<p>The run-wide warnings it explains:</p><ul class="warnings">'
              + "".join(f'<li class="warn">{escape(w)}</li>' for w in explains) + "</ul>") if explains else ""
    return (f'<h2>Diagnosis</h2><p class="verdict fail">{escape(d["headline"])}</p><p>{escape(d["action"])}.</p>'
            + listed)


def render_report(report: dict[str, Any], svg: str | None = None, plot_note: str | None = None) -> str:
    """The HTML page of one ``frfid identify`` run.

    Parameters
    ----------
    report
        The ``frfid.report/1`` dictionary.
    svg
        The plot as SVG text (inlined), or None.
    plot_note
        Said in place of the plot when there is none (e.g. matplotlib is not installed), or below it.
    """
    conn = report["inputs"]["connected"].get("path", "")
    sub = (f"frfid {report.get('frfid_version', '')} · model {report['settings'].get('model', '')} · "
           f"report schema {report.get('schema', '')}")
    return _page(f"frfid test report: {conn}", sub, report_sections(report, svg, plot_note))


def report_html(run: Any) -> str:
    """The self-contained HTML test report of a :class:`frfid.pipeline.Run` (what ``frfid identify --html``
    writes), with the plot inline when matplotlib is installed (a note says why not, when not).

    Parameters
    ----------
    run
        The outcome of :func:`frfid.pipeline.identify_files`.

    Returns
    -------
    str
        The page (UTF-8 text; write it with ``open(path, "w", encoding="utf-8")``).
    """
    from frfid.plot import HTML_CONNECTIONS, INSTALL_HINT, has_matplotlib, svg_text

    if has_matplotlib():
        total = len(run.result.connections)
        note = (f"The plot draws the first {HTML_CONNECTIONS} of the {total} connections (a page stays small and "
                "quick to show); the tables give every one, --plot draws them all." if total > HTML_CONNECTIONS
                else None)
        return render_report(run.report, svg_text(run), note)
    return render_report(run.report, None, f"No plot: matplotlib is not installed ({INSTALL_HINT}).")


def render_check(check_file: str, outcomes: Sequence[dict[str, Any]], verdicts: Sequence[Sequence[str]],
                 passed: bool, version: str) -> str:
    """The HTML page of a ``frfid check`` run: the verdict table, then one section per dataset.

    Parameters
    ----------
    check_file
        Path of the check file.
    outcomes
        ``{"name", "report", "error"}`` per dataset.
    verdicts
        Rows ``(dataset, connection, parameter, value [interval], range, verdict)``.
    passed
        Whether every expectation held and every dataset ran.
    version
        frfid's version.
    """
    rows = []
    for r in verdicts:
        v = r[-1]
        cls = "pass" if v == "PASS" else "fail" if v.startswith(("FAIL", "ERROR", "INCONCLUSIVE", "UNRELIABLE",
                                                                 "NOT DETERMINED")) else ""
        rows.append([*(_cell(x) for x in r[:-1]), f'<td class="{cls}">{escape(v)}</td>'])
    body = [f'<p class="verdict {"pass" if passed else "fail"}">'
            f'{"every expectation met" if passed else "not every expectation met"}</p>',
            "<h2>Verdicts</h2>", table(["dataset", "connection", "parameter", "value [interval]", "range",
                                         "verdict"], rows, raw=True)]
    for out in outcomes:
        body.append(f"<h2>Dataset: {escape(out['name'])}</h2>")
        if out.get("error"):
            body.append(f'<p class="fail">error: {escape(out["error"])}</p>')
            continue
        sections = report_sections(out["report"], None, None)
        for a, b in (("h3", "h4"), ("h2", "h3")):  # one level down under the dataset's heading
            sections = sections.replace(f"<{a}>", f"<{b}>").replace(f"</{a}>", f"</{b}>")
        body.append(sections)
    body.append('<p class="note">Per-line plots are in the reports of frfid identify --html.</p>')
    return _page(f"frfid check: {check_file}", f"frfid {version}", "".join(body))
