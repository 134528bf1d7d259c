"""A trend as pictures: the run charts (PNG, needs matplotlib: the ``plot`` extra) and the self-contained HTML
page (the summary, the violations, the charts embedded as PNG when matplotlib is installed).

Reading a chart: one panel per parameter, runs along x in the trend's order; each run's estimate with its
confidence interval as an error bar (hollow: the report marks the interval unreliable); the centre line (solid),
the control limits centre ± 3σ_within (dashed) and the 1σ / 2σ zones (dotted) the rules read; the specification
limits (solid orange) when given; runs where a failing rule fired in red; the baseline runs on a grey band when
``--baseline`` chose them. The y-axis is linear (a run chart's values sit within a few per cent of each other),
in the parameter's unit with an SI prefix where it takes one (kN/m).
"""

from __future__ import annotations

import base64
import io
import math
import os
from html import escape
from typing import Any

from frfid.trend.chart import Chart
from frfid.trend.result import TrendResult

MAX_PANELS = 24
"""At most this many parameters in one figure (the title says how many were left out; pick with --param)."""
HTML_PANELS = 12
"""At most this many in the HTML page's figure (a page stays small)."""
HTML_VIOLATIONS = 200
"""At most this many violation lines (a run and parameter each) on the HTML page."""


def _panel(ax: Any, c: Chart, fail_on: set[str], baseline: int | None) -> None:
    from frfid.numfmt import choose_scale

    s = c.series
    sc = choose_scale(s.unit, [c.centre, c.ucl, c.lcl, *(p.value for p in s.points if p is not None)])
    f = sc.factor
    n = len(s.points)
    if baseline is not None:
        ax.axvspan(0.5, c.baseline_runs + 0.5, color="0.93", zorder=0, label="baseline")
    bad = {v.run for v in c.violations if v.rule in fail_on}
    for reliable in (True, False):
        for failing in (False, True):
            pts = [(i, p) for i, p in enumerate(s.points, start=1)
                   if p is not None and p.reliable == reliable and (i in bad) == failing]
            if not pts:
                continue
            x = [i for i, _ in pts]
            y = [p.value / f for _, p in pts]
            lo = [(p.value - p.ci[0]) / f if p.ci else 0.0 for _, p in pts]
            hi = [(p.ci[1] - p.value) / f if p.ci else 0.0 for _, p in pts]
            colour = "C3" if failing else "C0"
            ax.errorbar(x, y, yerr=[lo, hi], fmt="o", ms=4.5, color=colour, ecolor=colour, elinewidth=0.9,
                        capsize=2, mfc=colour if reliable else "white", zorder=3,
                        label=("failing rule" if failing else "estimate ± interval")
                        + ("" if reliable else " (interval unreliable)"))
    line = [(i, p.value / f) for i, p in enumerate(s.points, start=1) if p is not None]
    if line:
        ax.plot([a for a, _ in line], [b for _, b in line], color="C0", lw=0.7, alpha=0.6, zorder=2)
    if c.centre is not None and c.sigma_within is not None:
        cl, sw = c.centre / f, c.sigma_within / f
        ax.axhline(cl, color="C2", lw=1.2, label="centre line")
        for k in (3, -3):
            ax.axhline(cl + k * sw, color="C3", lw=1.0, ls="--", label="control limits ±3σ" if k > 0 else None)
        for k in (1, 2, -1, -2):
            ax.axhline(cl + k * sw, color="0.6", lw=0.6, ls=":", label="±1σ, ±2σ" if k == 1 else None)
    for lim, name in ((c.spec_low, "LSL"), (c.spec_high, "USL")):
        if lim is not None:
            ax.axhline(lim / f, color="C1", lw=1.4, label="specification" if name == "USL" or c.spec_high is None
                       else None)
    cap = c.capability
    extra = "" if not c.has_spec else (f"   Cpk {cap['cpk']:.2f}" if cap.get("cpk") is not None else "   Cpk —")
    ax.set_title(f"{s.name} [{sc.unit or '1'}]{extra}", fontsize=9.5)
    ax.set_ylabel(sc.unit or "1", fontsize=8.5)
    ax.set_xlim(0.5, n + 0.5)
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True, nbins=min(n, 15)))
    ax.tick_params(labelsize=8)
    ax.grid(True, axis="y", lw=0.3, alpha=0.5)


def draw(result: TrendResult, path: str | os.PathLike[str] | io.BytesIO, *, params: list[str] | None = None,
         max_panels: int = MAX_PANELS, dpi: float = 100) -> None:
    """The run charts as one PNG: a panel per parameter (``params``: these names only), at most ``max_panels``.

    Parameters
    ----------
    result
        The trend.
    path
        Where the PNG goes (a path or a binary buffer).
    params
        Parameter names to draw (default every chart of the result).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    charts = [c for c in result.charts if params is None or c.name in params]
    left_out = max(len(charts) - max_panels, 0)
    charts = charts[:max_panels]
    ncols = 1 if len(charts) <= 2 else 2
    nrows = math.ceil(len(charts) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(7.2 * ncols, 2.5 * nrows + 1.0), squeeze=False)
    fail_on = set(result.settings["fail_on"])
    baseline = result.settings.get("baseline")
    for ax, c in zip(axes.flat, charts, strict=False):
        _panel(ax, c, fail_on, baseline)
    for ax in list(axes.flat)[len(charts):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("run", fontsize=8.5)
    base = f"centre and σ from runs 1–{baseline}" if baseline else "centre and σ from every run"
    title = f"frfid trend: {len(result.runs)} runs; {base}; σ_within = MR̄/1.128"
    if left_out:
        title += f"  ({left_out} more parameters not drawn: pick with --param)"
    height = fig.get_size_inches()[1]
    fig.suptitle(title, fontsize=10, y=1 - 0.08 / height, va="top")
    handles: dict[str, Any] = {}
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=min(len(handles), 4), fontsize=8,
               frameon=False)
    fig.tight_layout(rect=(0, 0.5 / height, 1, 1 - 0.3 / height))  # 0.5 in for the legend, 0.3 in for the title
    fig.savefig(path, format="png", dpi=dpi, metadata={"Software": None})
    plt.close(fig)


def html_text(result: TrendResult, with_plot: bool | None = None) -> str:
    """The self-contained HTML page (``--html``): verdict, summary table, violations, the charts (PNG inline,
    at most :data:`HTML_PANELS`; a note when matplotlib is missing), runs, notices, settings."""
    from frfid.htmlreport import STYLE, table
    from frfid.plot import INSTALL_HINT, has_matplotlib
    from frfid.trend.text import SUMMARY_HEADER, summary_line, summary_rows, violation_lines

    body = [f'<p class="verdict {"pass" if result.passed else "fail"}">{escape(summary_line(result))}</p>',
            "<h2>Parameters</h2>", table(SUMMARY_HEADER, summary_rows(result, scaled=True))]
    lines = violation_lines(result)
    more = len(lines) - HTML_VIOLATIONS
    body.append("<h2>Violations</h2>" + ("<ul class=\"warnings\">" + "".join(
        f'<li class="{"fail" if bad else "warn"}">{escape(t)}</li>' for bad, t in lines[:HTML_VIOLATIONS])
        + "</ul>" if lines else "<p>none</p>")
        + (f'<p class="note">… {more} more runs with violations (every one in --csv and --json).</p>'
           if more > 0 else ""))
    if with_plot is None:
        with_plot = has_matplotlib()
    if with_plot:
        buf = io.BytesIO()
        draw(result, buf, max_panels=HTML_PANELS, dpi=80)
        data = base64.b64encode(buf.getvalue()).decode("ascii")
        more = len(result.charts) - HTML_PANELS
        note = f'<p class="note">The first {HTML_PANELS} of {len(result.charts)} parameters; --png draws more.</p>' \
            if more > 0 else ""
        body.append(f'<h2>Run charts</h2><figure><img alt="run charts" style="max-width:100%" '
                    f'src="data:image/png;base64,{data}"></figure>{note}')
    else:
        body.append(f'<h2>Run charts</h2><p class="note">No charts: matplotlib is not installed ({INSTALL_HINT}).'
                    "</p>")
    body.append("<h2>Runs</h2>" + table(["run", "name", "source", "error"],
                                        [[r.index, r.name, r.source, r.error or ""] for r in result.runs]))
    if result.notices:
        body.append("<h2>Notices</h2><ul>" + "".join(f"<li>{escape(n)}</li>" for n in result.notices) + "</ul>")
    body.append("<h2>Settings</h2>" + table(["setting", "value"], [[k, str(v)] for k, v in result.settings.items()]))
    from frfid import __version__

    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"generator\" "
            f"content=\"frfid\"><title>frfid trend</title><style>{STYLE}</style></head><body>"
            f"<h1>frfid trend: {len(result.runs)} runs</h1><p class=\"meta\">frfid {escape(__version__)} · "
            f"schema frfid.trend/1</p>{''.join(body)}</body></html>\n")
