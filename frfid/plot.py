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


def require_matplotlib() -> None:
    """Raise :class:`InputError` with install advice when matplotlib is missing."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise InputError("--plot needs matplotlib: pip install 'frfid[plot]'") from None


def plot_run(run: Any, path: str | os.PathLike[str], fmt: str = "png", *,
             frequency_range: tuple[float, float] | None = None) -> None:
    """Plot a :class:`frfid.pipeline.Run` to ``path`` (``fmt`` png, svg or pdf).

    ``frequency_range`` ``(fmin, fmax)`` Hz shows only those lines (a zoom; the estimate is the run's).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    res, units = run.result, run.units
    pl = res.per_line
    f = pl.frequency
    used = pl.used
    reason = np.asarray(pl.reason).astype(str)
    shown = np.ones(f.size, bool)
    if frequency_range is not None:
        shown = (f >= frequency_range[0]) & (f <= frequency_range[1])
    n = len(res.connections)
    fig, axes = plt.subplots(n, 2, figsize=(11, 3.2 * n + 0.7), squeeze=False, sharex=True,
                             layout="constrained")
    mappable = None
    legend: dict[str, Any] = {}
    for j, cr in enumerate(res.connections):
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
                title += f" = {v:.5g} [{lo:.5g}, {hi:.5g}] {unit}"
            if ok.any():
                span = _limits(y[ok], w[ok], v, lo, hi)
            else:  # no used line in view (a zoom on excluded lines): show the bulk of what is there
                span = _limits(y[bad], np.ones(int(bad.sum())), v, lo, hi, quantiles=(0.1, 0.9))
            # excluded lines: a light stripe over the whole height, coloured by the reason
            for why, colour in REASON_COLOURS.items():
                for a, b in _runs((reason == why) & shown):
                    lo_f = 0.5 * (f[a - 1] + f[a]) if a > 0 else f[a]
                    hi_f = 0.5 * (f[b - 1] + f[b]) if b < f.size else f[b - 1]
                    hi_f = max(hi_f, lo_f + 2e-3 * (f[-1] - f[0]))  # a single line stays visible
                    legend[f"excluded: {why}"] = ax.axvspan(lo_f, hi_f, color=colour, alpha=0.22, lw=0, zorder=0)
            if bad.any():
                yb, fb = y[bad], f[bad]
                inb = np.ones(yb.size, bool) if span is None else (yb >= span[0]) & (yb <= span[1])
                legend["excluded lines' values"] = ax.scatter(fb[inb], yb[inb], s=4, color="0.6", zorder=1)
                if span is not None:
                    for marker, out, edge in (("^", yb > span[1], span[1]), ("v", yb < span[0], span[0])):
                        if out.any():
                            legend["excluded lines beyond the axis"] = ax.scatter(
                                fb[out], np.full(out.sum(), edge), s=10, marker=marker, color="0.5", alpha=0.7,
                                clip_on=False, zorder=3)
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
            ax.set_ylabel(f"{label} [{unit}]")
            ax.set_title(title, fontsize=9)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    if mappable is not None:
        cb = fig.colorbar(mappable, ax=axes.ravel().tolist(), fraction=0.025, pad=0.01)
        cb.set_label("line weight, log₁₀ of the largest", fontsize=8)
        cb.ax.tick_params(labelsize=7)
    if legend:
        fig.legend(list(legend.values()), list(legend), loc="outside lower center", ncol=min(len(legend), 5),
                   fontsize=7, frameon=False, markerscale=1.5)
    excluded = ", ".join(f"{v} {k}" for k, v in res.lines.get("excluded", {}).items() if v) or "none"
    fig.suptitle(f"{res.lines['used']}/{res.lines['total']} lines used; excluded: {excluded}", fontsize=9)
    fig.savefig(path, format=fmt, dpi=110)
    plt.close(fig)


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
