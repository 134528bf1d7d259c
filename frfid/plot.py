"""The picture an engineer checks before trusting a number: per-line k(ω) and d(ω), their weights, the
excluded lines, and the estimate with its interval band. Needs matplotlib (the ``plot`` extra).

Reading it: each used line is a dot whose colour and size give its weight on a log scale (three decades below the
heaviest line); used lines beyond the y-limits are drawn as triangles on the edge (the peaks near FRF zeros);
excluded lines are grey dots on a light stripe coloured by why they were left out.
"""

from __future__ import annotations

import os
from typing import Any

from frfid.errors import InputError

WEIGHT_DECADES = 3.0
"""Weights are shown on a log scale down to this many decades below the largest."""
MIN_HALF_SPAN = 0.05
"""The y-axis shows at least ±5 % of the estimate around it."""
REASON_COLOURS = {"band": "0.6", "exclude": "0.45", "singular": "k", "sensitive": "C1", "outlier": "C3"}


INSTALL_HINT = "pip install '.[plot]' in the frfid folder, or pip install matplotlib"
"""How to get matplotlib, for messages (frfid is installed from its source folder, not from an index)."""


def has_matplotlib() -> bool:
    """Whether matplotlib can be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def require_matplotlib(what: str = "--plot") -> None:
    """Raise :class:`InputError` with install advice when matplotlib is missing."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise InputError(f"{what} needs matplotlib: {INSTALL_HINT}") from None


def plot_run(run: Any, path: str | os.PathLike[str], fmt: str = "png", *,
             frequency_range: tuple[float, float] | None = None, log_x: bool | None = None, raster: bool = False,
             dpi: float = 110, max_connections: int | None = None) -> None:
    """Plot a :class:`frfid.pipeline.Run` to ``path`` (``fmt`` png, svg or pdf).

    ``frequency_range`` ``(fmin, fmax)`` Hz shows only those lines (a zoom; the estimate is the run's);
    ``log_x``: logarithmic frequency axis (None: linear for per-line results, logarithmic for bands); y axes are
    in the unit their title names (:func:`frfid.numfmt.choose_scale`: ``kN/m``, never N/m with a ×10⁶ offset);
    ``raster``: in SVG or PDF, the per-line markers and stripes as one
    image per panel (:func:`rasterize`); ``dpi``: of the PNG, or of those images; ``max_connections``: draw
    only the first that many connections (the title says so). A run with per-band estimates is drawn by
    :func:`plot_bands`.
    """
    if run.result.bands is not None:
        plot_bands(run, path, fmt, log_x=log_x, raster=raster, dpi=dpi, max_connections=max_connections)
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from frfid.numfmt import choose_scale, column_label, format_estimate

    res, units = run.result, run.units
    pl = res.per_line
    f = pl.frequency
    used = pl.used
    reason = np.asarray(pl.reason).astype(str)
    shown = np.ones(f.size, bool)
    if frequency_range is not None:
        shown = (f >= frequency_range[0]) & (f <= frequency_range[1])
    drawn = res.connections[:max_connections]
    n = len(drawn)
    extra = _frf_rows(res, 2)
    fig, axes = plt.subplots(n + extra, 2, figsize=(11, 3.2 * (n + extra) + 0.7), squeeze=False, sharex=True,
                             layout="constrained")
    mappable = None
    legend: dict[str, Any] = {}
    for j, cr in enumerate(drawn):
        w = pl.weight[:, j]
        wmax = float(np.nanmax(w)) if np.any(w > 0) else 1.0
        per = units.for_connection(cr.connection)
        for col, (key, label, unit) in enumerate((("stiffness", "stiffness", per["stiffness"][0]),
                                                  ("damping", "damping", per["damping"][0]))):
            ax = axes[j, col]
            factor = per[key][1]
            y = getattr(pl, key)[:, j] / factor
            ok = used & np.isfinite(y) & shown
            bad = ~used & np.isfinite(y) & shown
            est = cr.parameters.get(key)
            v = lo = hi = None
            title = f"{cr.connection.name}: {label}"
            if est is not None:
                v, lo, hi = (est.value / factor, est.ci[0] / factor, est.ci[1] / factor)
                half = (hi - lo) / 2 if np.isfinite(hi - lo) else None
                title += f" = {format_estimate(v, half, unit)}"  # rounded as in the terminal table
                scale = choose_scale(unit, [v, half])  # the axis in the title's unit (kN/m, not N/m ×10⁶)
            else:
                scale = choose_scale(unit, [float(np.nanmedian(np.abs(y)))] if np.isfinite(y).any() else [])
            y = y / scale.factor
            if v is not None:
                v, lo, hi = v / scale.factor, lo / scale.factor, hi / scale.factor
            unit = scale.unit
            if ok.any():
                span = _limits(y[ok], w[ok], v, lo, hi)
            else:  # no used line in view (a zoom on excluded lines): show the bulk of what is there
                span = _limits(y[bad], np.ones(int(bad.sum())), v, lo, hi, quantiles=(0.1, 0.9))
            _excluded(ax, f, y, reason, shown, bad, span, legend)
            lw = np.log10(np.clip(w[ok] / wmax, 10.0 ** -WEIGHT_DECADES, 1.0))  # -3 … 0
            order = np.argsort(lw)  # heavy lines on top
            fo, yo, lo_w = f[ok][order], y[ok][order], lw[order]
            inside = np.ones(yo.size, bool) if span is None else (yo >= span[0]) & (yo <= span[1])
            sizes = 2 + 16 * (lo_w + WEIGHT_DECADES) / WEIGHT_DECADES
            kw = {"cmap": "viridis", "vmin": -WEIGHT_DECADES, "vmax": 0.0}
            mappable = ax.scatter(fo[inside], yo[inside], s=sizes[inside], c=lo_w[inside], zorder=2, **kw)
            if inside.any():
                legend["used lines (weight: colour, size)"] = mappable
            if span is not None:
                for side, marker, edge in (("above", "^", span[1]), ("below", "v", span[0])):
                    out = yo > span[1] if side == "above" else yo < span[0]
                    if out.any():
                        legend[f"used lines {side} the axis"] = ax.scatter(
                            fo[out], np.full(out.sum(), edge), s=10, marker=marker, c=lo_w[out], alpha=0.7,
                            clip_on=False, zorder=4, **kw)
            if v is not None:
                legend["estimate"] = ax.axhline(v, color="C3", lw=1.5, zorder=3)
                legend[f"{res.confidence * 100:g}% interval"] = ax.axhspan(lo, hi, color="C3", alpha=0.25, zorder=0)
            if span is not None:
                ax.set_ylim(*span)
            if frequency_range is not None:
                ax.set_xlim(*frequency_range)
            ax.set_ylabel(column_label(label, unit))
            ax.ticklabel_format(axis="y", useOffset=False)
            ax.set_title(title, fontsize=9)
            ax.grid(alpha=0.3)
    _frf_overlay(axes[n:].ravel(), res, legend, frequency_range)
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    if log_x:
        for ax in axes.ravel():
            ax.set_xscale("log")
    if mappable is not None:
        cb = fig.colorbar(mappable, ax=axes.ravel().tolist(), fraction=0.025, pad=0.01)
        cb.set_label("line weight, log₁₀ of the largest", fontsize=8)
        cb.ax.tick_params(labelsize=7)
    if legend:
        fig.legend(list(legend.values()), list(legend), loc="outside lower center", ncol=min(len(legend), 5),
                   fontsize=7, frameon=False, markerscale=1.5)
    excluded = ", ".join(f"{v} {k}" for k, v in res.lines.get("excluded", {}).items() if v) or "none"
    fig.suptitle(f"{res.lines['used']}/{res.lines['total']} lines used; excluded: {excluded}"
                 + _shown(n, len(res.connections)), fontsize=9)
    if raster:
        rasterize(fig)
    fig.savefig(path, format=fmt, dpi=dpi)
    plt.close(fig)


def _excluded(ax: Any, f: Any, y: Any, reason: Any, shown: Any, bad: Any, span: tuple[float, float] | None,
              legend: dict[str, Any]) -> None:
    """Excluded lines in a panel: a light stripe over the whole height coloured by the reason (one collection per
    reason, not a patch per run of lines), their values in grey, and markers at the axis for those beyond it."""
    import numpy as np
    from matplotlib.collections import PolyCollection

    for why, colour in REASON_COLOURS.items():
        stripes = []
        for a, b in _runs((reason == why) & shown):
            lo_f = 0.5 * (f[a - 1] + f[a]) if a > 0 else f[a]
            hi_f = 0.5 * (f[b - 1] + f[b]) if b < f.size else f[b - 1]
            hi_f = max(hi_f, lo_f + 2e-3 * (f[-1] - f[0]))  # a single line stays visible
            stripes.append([(lo_f, 0.0), (lo_f, 1.0), (hi_f, 1.0), (hi_f, 0.0)])
        if stripes:
            legend[f"excluded: {why}"] = ax.add_collection(PolyCollection(
                stripes, transform=ax.get_xaxis_transform(), facecolor=colour, alpha=0.22, lw=0, zorder=0),
                autolim=False)
    if not bad.any():
        return
    yb, fb = y[bad], f[bad]
    inb = np.ones(yb.size, bool) if span is None else (yb >= span[0]) & (yb <= span[1])
    legend["excluded lines' values"] = ax.scatter(fb[inb], yb[inb], s=4, color="0.6", zorder=1)
    if span is not None:
        for marker, out, edge in (("^", yb > span[1], span[1]), ("v", yb < span[0], span[0])):
            if out.any():
                legend["excluded lines beyond the axis"] = ax.scatter(
                    fb[out], np.full(out.sum(), edge), s=10, marker=marker, color="0.5", alpha=0.7, clip_on=False,
                    zorder=3)


def _frf_rows(res: Any, per_row: int) -> int:
    """Rows of the FRF-level check's overlay (one panel per driving point kept, ``per_row`` to a row)."""
    check = getattr(res, "frf_check", None)
    k = len(check.measured) if check is not None else 0
    return -(-k // per_row)


def _frf_overlay(axes: Any, res: Any, legend: dict[str, Any], frequency_range: tuple[float, float] | None) -> None:
    """The FRF-level check (:mod:`frfid.engine.frfcheck`): per driving point, |H| of the measured connected
    state, of its prediction from the free state coupled with the identified connections, and of the free
    state (receptance, m/N), on the lines the check read."""
    import numpy as np

    check = getattr(res, "frf_check", None)
    panels = list(check.measured) if check is not None else []
    entries = {(e["response"], e["reference"]): e for e in (check.entries if check is not None else [])}
    for ax, name in zip(axes, panels + [None] * (len(axes) - len(panels)), strict=True):
        if name is None:
            ax.set_visible(False)
            continue
        f = check.frequency
        for key, arr, style in (("measured, connected", check.measured[name], {"color": "C0", "lw": 1.0}),
                                ("predicted: free + identified connections", check.predicted[name],
                                 {"color": "C3", "lw": 1.0, "ls": "--"}),
                                ("measured, free", check.free[name], {"color": "0.55", "lw": 0.8})):
            (legend[key],) = ax.plot(f, np.abs(arr), **style)
        ax.set_yscale("log")
        e = entries.get((name, name))
        extra = (f": relative error {100 * e['relative_error']:.2g} %, FRAC {e['frac']:.4f}, "
                 f"{e['noise_ratio']:.2g}× noise") if e else ""
        ax.set_title(f"FRF check {name}/{name}{extra}", fontsize=9)
        ax.set_ylabel("|H| [m/N]")
        ax.grid(alpha=0.3, which="both")
        if frequency_range is not None:
            ax.set_xlim(*frequency_range)


def _weighted_quantiles(y: Any, w: Any, qs: tuple[float, ...]) -> list[float]:
    import numpy as np

    order = np.argsort(y)
    ys, ws = y[order], np.clip(w[order], 0.0, None)
    if ws.sum() <= 0:
        return [float(np.quantile(ys, q)) for q in qs]
    c = np.cumsum(ws) / ws.sum()
    return [float(ys[min(np.searchsorted(c, q), ys.size - 1)]) for q in qs]


def _limits(y: Any, w: Any, v: float | None, lo: float | None, hi: float | None,
            quantiles: tuple[float, float] = (0.01, 0.99)) -> tuple[float, float] | None:
    """Y limits that show the lines carrying the estimate (weighted 1–99 % quantiles) and the interval, at least
    ±5 % of the estimate, not the spikes near FRF zeros."""
    import numpy as np

    if y.size == 0:
        return None
    q1, q99 = _weighted_quantiles(y, w, quantiles)
    pts = [q1, q99] + [x for x in (v, lo, hi) if x is not None and np.isfinite(x)]
    a, b = min(pts), max(pts)
    if v is not None and np.isfinite(v):
        a, b = min(a, v - MIN_HALF_SPAN * abs(v)), max(b, v + MIN_HALF_SPAN * abs(v))
    if b <= a:
        scale = max(abs(a), float(np.max(np.abs(y))))
        half = 0.1 * scale if scale > 0 else 1.0
        return a - half, b + half
    pad = 0.08 * (b - a)
    return a - pad, b + pad


def _runs(mask: Any) -> list[tuple[int, int]]:
    """``(start, stop)`` index ranges of the runs of True in ``mask``."""
    import numpy as np

    m = np.concatenate([[False], np.asarray(mask, bool), [False]]).astype(int)
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist(), strict=True))


HTML_PLOT_BYTES = 320_000
"""The most the plot of an HTML report of one or two connections may take: the page, with its tables, stays under
400 kB (a test lab mails it and files it). Each further connection drawn adds :data:`HTML_PLOT_BYTES_MORE`."""
HTML_PLOT_BYTES_MORE = 150_000
"""Plot bytes allowed per connection drawn beyond two (8 connections: 1.2 MB)."""
HTML_CONNECTIONS = 8
"""The most connections the plot of an HTML report draws (16 or 24 panels); every number is in its tables."""
PANEL_BYTES = (16_000, 15.6)
"""One panel of the SVG: fixed bytes (axes, ticks and text as paths) and bytes per dpi² of its image (base64
PNG). Measured: 8 DOFs × 4,096 noisy lines at 110 dpi 205 kB a panel; 24 DOFs × 8,192 lines 56 kB at 46 dpi,
33 kB at 30 dpi."""


def svg_text(run: Any, max_bytes: int | None = None) -> str:
    """The plot of :func:`plot_run` as SVG text, deterministic (fixed ids, no date) and with text as paths (no
    fonts needed to show it), bounded for a web page: what grows with the lines is drawn as one image per panel
    (:func:`rasterize`), at most :data:`HTML_CONNECTIONS` connections, at a resolution that keeps the whole under
    ``max_bytes`` (default: :data:`HTML_PLOT_BYTES`, more for more connections).

    Notes
    -----
    As paths, one per marker, 8 DOFs × 4,096 lines made a 31 MB page in 18 s, 24 DOFs × 8,192 lines 216 MB in
    152 s (2.1 GB peak); a browser took 43 s to show 83 MB. The resolution follows :data:`PANEL_BYTES` (110 dpi,
    the PNG's, up to 4 panels; 16 panels 77 dpi); if the SVG still comes out larger than ``max_bytes``
    (unusually dense images), it is drawn once more at the resolution that scales it to fit.
    """
    import io

    import matplotlib

    n = min(max(1, len(run.result.connections)), HTML_CONNECTIONS)
    if max_bytes is None:
        max_bytes = HTML_PLOT_BYTES + HTML_PLOT_BYTES_MORE * max(0, n - 2)
    panels = n * (3 if run.result.bands is not None else 2)
    fixed, per_dpi2 = PANEL_BYTES
    dpi = min(110.0, max((max_bytes / panels - fixed) / per_dpi2, 400.0) ** 0.5)
    for _ in range(2):
        out = io.BytesIO()
        with matplotlib.rc_context({"svg.hashsalt": "frfid", "svg.fonttype": "path"}):
            plot_run(run, out, fmt="svg", raster=True, dpi=dpi, max_connections=HTML_CONNECTIONS)
        if out.tell() <= max_bytes or dpi <= 20.0:
            break
        dpi = max(20.0, dpi * 0.9 * max_bytes / out.tell())  # bytes grow a little more slowly than dpi²
    return out.getvalue().decode("utf-8")


RASTER_BELOW = 2.5
"""Artists under this z-order (stripes, intervals, per-line markers, grid) go into one image per panel."""


def rasterize(fig: Any) -> None:
    """Draw what grows with the lines as images in a vector figure: every panel's artists below
    :data:`RASTER_BELOW` as one image, and every marker collection (also the ones at the axis edges) as one.

    Notes
    -----
    As vector paths, one per marker and per stripe, an HTML report of 8 DOFs × 4,096 lines was 31 MB and took
    18 s (1.2 s without --html); a browser needs tens of seconds to show 80 MB. As images the page no longer
    grows with the lines: a panel is the same image for 100 lines or 10⁵ (measured in docs/bad-input.md).
    Axes, ticks, titles, estimate lines and text stay vector.
    """
    for ax in fig.axes:
        ax.set_rasterization_zorder(RASTER_BELOW)
        for coll in ax.collections:
            coll.set_rasterized(True)


def _shown(n: int, total: int) -> str:
    """The title's note when only the first ``n`` of ``total`` connections are drawn."""
    return f"\nthe first {n} of {total} connections are drawn (--plot draws all)" if n < total else ""


BAND_STATUS_COLOURS = {"ok": "C0", "misfit": "C1", "weakly_determined": "C7"}


def plot_bands(run: Any, path: str | os.PathLike[str], fmt: str = "png", *, log_x: bool | None = None,
               raster: bool = False, dpi: float = 110, max_connections: int | None = None) -> None:
    """Per-band estimates, one row per connection: storage stiffness Re k over the per-line estimates, the level
    L_k = 20 log10(|k| / 1 N/m) dB, and the loss factor η over the per-line values. Each band is a box spanning
    its edges and its interval (orange: misfit), with the estimate as a line across it; bands with too few lines
    are marked at the bottom. With ``--model fractional`` the fitted curve is drawn too.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.patches import Rectangle

    from frfid.numfmt import choose_scale, column_label

    res, units = run.result, run.units
    pl = res.per_line
    f = pl.frequency
    used = np.zeros(f.size, bool)  # the lines the band fit used (its own screening)
    bs = res.bands
    if bs._line_index is not None and bs._h is not None:
        used[bs._line_index[bs._h > 0]] = True
    else:
        used = pl.used
    drawn = res.connections[:max_connections]
    n = len(drawn)
    extra = _frf_rows(res, 3)
    fig, axes = plt.subplots(n + extra, 3, figsize=(14, 3.3 * (n + extra) + 0.8), squeeze=False, sharex=True,
                             layout="constrained")
    level = f"{res.confidence * 100:g}%"
    legend: dict[str, Any] = {}
    for j, cr in enumerate(drawn):
        rows = res.bands.estimates[cr.name]
        est = [b for b in rows if b.parameters]
        k_scale = choose_scale(units.stiffness, [abs(b.parameters["stiffness"].value) / units.factor for b in est])
        k_fac = units.factor * k_scale.factor  # SI → the axis's unit (kN/m rather than N/m ×10⁶)
        k_line = pl.stiffness[:, j] / k_fac
        with np.errstate(divide="ignore", invalid="ignore"):
            eta_line = 2 * np.pi * f * pl.damping[:, j] / pl.stiffness[:, j]
        panels = (("stiffness", column_label("Re k", k_scale.unit), k_line, k_fac),
                  ("level", "L_k [dB re 1 N/m]", None, 1.0),
                  ("loss_factor", "loss factor η", eta_line, 1.0))
        for col, (key, label, line_vals, fac) in enumerate(panels):
            ax = axes[j, col]
            vals = [b.parameters[key] for b in est]
            centre = np.array([b.parameters[key].value / fac for b in est])
            if line_vals is not None:
                ok = used & np.isfinite(line_vals)
                legend["per-line estimates (lines the band fit used)"] = ax.scatter(
                    f[ok], line_vals[ok], s=4, color="0.45", alpha=0.45, lw=0, zorder=1)
            for b, e in zip(est, vals, strict=True):
                lo, hi = e.ci[0] / fac, e.ci[1] / fac
                colour = BAND_STATUS_COLOURS.get(b.status, "C0")
                if np.isfinite(lo) and np.isfinite(hi):
                    box = ax.add_patch(Rectangle((b.band.lo, lo), b.band.hi - b.band.lo, hi - lo, color=colour,
                                                 alpha=0.35, lw=0, zorder=2))
                    legend[f"band value, {level} interval" + (" (misfit)" if b.status == "misfit" else "")] = box
                legend["band estimate"] = ax.hlines(e.value / fac, b.band.lo, b.band.hi, color="C3", lw=1.6,
                                                    zorder=3)
            if res.model == "fractional" and key in ("stiffness", "loss_factor", "level"):
                from frfid.engine.fractional import zener

                p = cr.parameters
                fg = np.geomspace(max(f[used].min(), 1e-3), f[used].max(), 300)
                kg = zener(2 * np.pi * fg, p["k0"].value, p["k_inf"].value, p["tau"].value, p["alpha"].value)
                yg = {"stiffness": kg.real / k_fac, "loss_factor": kg.imag / kg.real,
                      "level": 20 * np.log10(np.abs(kg))}[key]
                (legend["fractional model"],) = ax.plot(fg, yg, color="k", lw=1.2, zorder=4)
            finite = centre[np.isfinite(centre)]
            if finite.size:
                his = np.array([e.ci[1] / fac for e in vals])
                los = np.array([e.ci[0] / fac for e in vals])
                spread = max(float(finite.max() - finite.min()), 0.05 * float(np.abs(finite).max()))
                top = float(np.nanmax(np.where(np.isfinite(his), np.minimum(his, finite.max() + spread), np.nan)))
                bot = float(np.nanmin(np.where(np.isfinite(los), np.maximum(los, finite.min() - spread), np.nan)))
                pad = 0.08 * (top - bot if top > bot else abs(top) + 1.0)
                ax.set_ylim(bot - pad, top + pad)
            few = [b for b in rows if not b.parameters]
            if few:
                y0 = ax.get_ylim()[0]
                legend["band not estimated (too few lines)"] = ax.scatter(
                    [b.band.centre for b in few], [y0] * len(few), marker="x", color="0.3", s=14, clip_on=False,
                    zorder=5)
            ax.set_ylabel(label)
            ax.ticklabel_format(axis="y", useOffset=False)
            ax.set_title(f"{cr.connection.name}: {label.split(' [')[0]} per {res.bands.kind} band", fontsize=9)
            ax.grid(alpha=0.3, which="both")
            if log_x is not False:  # bands are spaced in proportion: a log axis by default
                ax.set_xscale("log")
    _frf_overlay(axes[n:].ravel(), res, legend, None)
    if log_x is not False:
        for ax in axes[n:].ravel():
            ax.set_xscale("log")
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    if legend:
        fig.legend(list(legend.values()), list(legend), loc="outside lower center", ncol=min(len(legend), 4),
                   fontsize=7, frameon=False, markerscale=1.5)
    fig.suptitle(f"{res.bands.kind} bands, model {res.model}, {level} intervals; pooled noise scale "
                 f"{res.bands.noise_scale[0]:.3g} / {res.bands.noise_scale[1]:.3g}" + _shown(n, len(res.connections)),
                 fontsize=9)
    if raster:
        rasterize(fig)
    fig.savefig(path, format=fmt, dpi=dpi)
    plt.close(fig)
