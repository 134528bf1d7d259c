"""The picture an engineer checks before trusting a number: per-line k(ω) and d(ω), their weights, the
excluded lines, and the estimate with its interval band. Needs matplotlib (the ``plot`` extra)."""

from __future__ import annotations

import os
from typing import Any

from frfid.errors import InputError


def require_matplotlib() -> None:
    """Raise :class:`InputError` with install advice when matplotlib is missing."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise InputError("--plot needs matplotlib: pip install 'frfid[plot]'") from None


def plot_run(run: Any, path: str | os.PathLike[str], fmt: str = "png") -> None:
    """Plot a :class:`frfid.pipeline.Run` to ``path`` (``fmt`` png, svg or pdf)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    res, units = run.result, run.units
    pl = res.per_line
    f = pl.frequency
    used = pl.used
    n = len(res.connections)
    fig, axes = plt.subplots(n, 2, figsize=(11, 3.2 * n + 0.6), squeeze=False, sharex=True)
    for j, cr in enumerate(res.connections):
        w = pl.weight[:, j]
        wmax = float(np.nanmax(w)) if np.any(w > 0) else 1.0
        for col, (key, label, unit) in enumerate((("stiffness", "stiffness", units.stiffness),
                                                  ("damping", "damping", units.damping))):
            ax = axes[j, col]
            y = getattr(pl, key)[:, j] / units.factor
            ok = used & np.isfinite(y)
            bad = ~used & np.isfinite(y)
            ax.scatter(f[bad], y[bad], s=4, color="0.75", label="excluded lines", zorder=1)
            sizes = 2 + 18 * np.clip(w[ok] / wmax, 0, 1)
            ax.scatter(f[ok], y[ok], s=sizes, c=w[ok] / wmax, cmap="viridis", vmin=0, vmax=1,
                       label="per-line (size, colour: weight)", zorder=2)
            est = cr.parameters.get(key)
            if est is not None:
                v, lo, hi = (est.value / units.factor, est.ci[0] / units.factor, est.ci[1] / units.factor)
                ax.axhline(v, color="C3", lw=1.5, label=f"estimate {v:.5g}", zorder=3)
                ax.axhspan(lo, hi, color="C3", alpha=0.2, label=f"{res.confidence * 100:g}% interval", zorder=0)
                span = _limits(y[ok], v, lo, hi)
                if span is not None:
                    ax.set_ylim(*span)
            ax.set_ylabel(f"{label} [{unit}]")
            ax.set_title(f"{cr.connection.name}: {label}", fontsize=10)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.legend(fontsize=7, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    excluded = ", ".join(f"{v} {k}" for k, v in res.lines.get("excluded", {}).items() if v) or "none"
    fig.suptitle(f"{res.lines['used']}/{res.lines['total']} lines used; excluded: {excluded}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, format=fmt, dpi=110)
    plt.close(fig)


def _limits(y: Any, v: float, lo: float, hi: float) -> tuple[float, float] | None:
    """Y limits that show the bulk of the per-line values and the interval, not the spikes near FRF zeros."""
    import numpy as np

    if y.size == 0:
        return None
    p5, p95 = np.percentile(y, [5, 95])
    a, b = min(p5, lo, v), max(p95, hi, v)
    pad = 0.15 * (b - a) if b > a else max(abs(v) * 0.1, 1e-12)
    return a - pad, b + pad
