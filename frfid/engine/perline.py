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
    k, d, ks, ds, wt = (np.zeros((n, E)) for _ in range(5))
    k[ok], d[ok], ks[ok], ds[ok] = c.real, c.imag / w, sd_re, sd_im / w
    info = fit.h[:, None] * f.stats.diag_F
    tot = info.sum(axis=0)
    wt[ok] = info / np.where(tot > 0, tot, 1.0)
    return PerLine(freq.copy(), k, d, ks, ds, wt, f.used, np.array([str(r) for r in f.reason]))
