"""Stage 8: per-line estimates ``k(ω)``, ``d(ω)`` with their predicted standard errors, and each line's share of
the fit's information (for the per-line CSV and the plots)."""

from __future__ import annotations

import numpy as np

from frfid.engine.fit import per_line_estimates
from frfid.engine.result import PerLine
from frfid.engine.wholeband import Fitted


def per_line(f: Fitted) -> PerLine:
    """Per-line estimates over every aligned line (0 on singular lines), SI.

    ``k(ω) = Re c(ω)``, ``d(ω) = Im c(ω) / ω`` from each line's own least-squares ``c`` with every entry
    (also those the screening drops from the fit), standard errors on the fit's noise scales; the weight of a
    line is its share of the fit's information on each connection (robust factor × diagonal of ``Bᵀ W B``).
    """
    freq, ok, fit = f.problem.frequency, f.ok, f.fit
    c, sd_re, sd_im = per_line_estimates(f.screened.stats_display, fit.s_re, fit.s_im)
    n, E = freq.size, len(f.problem.connections)
    w = 2.0 * np.pi * freq[ok][:, None]
    # one result array at a time, each source freed once copied: fewer (n, E) arrays alive at once
    k, d = _on_grid(c.real, ok, n), _on_grid(c.imag / w, ok, n)
    del c
    ks = _on_grid(sd_re, ok, n)
    del sd_re
    ds = _on_grid(sd_im / w, ok, n)
    del sd_im
    wt = np.zeros((n, E))
    info = fit.h[:, None] * f.stats.diag_F
    tot = info.sum(axis=0)
    wt[ok] = info / np.where(tot > 0, tot, 1.0)
    return PerLine(freq.copy(), k, d, ks, ds, wt, f.used, np.array([str(r) for r in f.reason]))


def _on_grid(x: np.ndarray, ok: np.ndarray, n: int) -> np.ndarray:
    """``x`` ``(len(ok), E)`` on the ``n`` aligned lines (0 on the others)."""
    out = np.zeros((n, x.shape[1]))
    out[ok] = x
    return out
