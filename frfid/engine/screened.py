"""A fit with its screening: entries where first-order propagation fails and sensitive lines left out, then the
robust fit (used by the whole-band fit, the bands and, through them, the fractional model)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frfid.engine.fit import FitResult, LineStats, Model, robust_fit
from frfid.engine.lines import Lines
from frfid.engine.screen import apply_thresholds, drop_nonlinear_entries, frf_noise_scale2, sensitive_lines


@dataclass
class Screened:
    """A fit with its screening (:func:`screened_fit`); per-line arrays over ``Lines.ok``."""

    fit0: FitResult
    fit: FitResult
    stats: LineStats
    """With the weights of entries where linearisation fails set to 0."""
    stats_display: LineStats
    """With every entry (for per-line estimates)."""
    w: np.ndarray
    undetermined: np.ndarray
    thresholds: np.ndarray
    sens: np.ndarray
    active: np.ndarray
    s2_frf: float
    screen_scale: dict[str, float]


def screened_fit(lines: Lines, mdl: Model, cand: np.ndarray, robust: bool, warnings: list[str],
                 thresholds: np.ndarray | None = None) -> Screened:
    """The fit of model ``mdl`` on candidate lines ``cand`` (over ``lines.ok``), with the screening.

    First robust fit; then entries and lines where linearisation fails; then the final robust fit. Warnings of
    the screening are appended to ``warnings``. ``thresholds`` (per connection): apply the linearity thresholds
    another fit of the same lines chose instead of choosing them again (:func:`screen.apply_thresholds`).
    """
    ok, sc, B = lines.ok, lines.scan, lines.patterns.B
    stats_all = lines.stats(lines.rows("w"))
    fit0 = robust_fit(stats_all, B, mdl, cand, ok, robust=robust)
    # the noise yardstick for linearity: median-based, and never below what the FRFs themselves show (where
    # propagation fails wholesale, the residuals understate the noise)
    s2_fit = fit0.robust_s2
    s2_frf = frf_noise_scale2(sc.curv[ok][cand], sc.curv_k)
    s2 = max(s2_fit, s2_frf)
    screen_scale = {"fit_median": float(np.sqrt(s2_fit)), "frf_second_difference": float(np.sqrt(s2_frf))}

    def fit_with(w_: np.ndarray) -> FitResult:
        return robust_fit(lines.stats(w_), B, mdl, cand & (w_.sum(axis=1) > 0), ok, robust=robust)

    if thresholds is None:
        w_ok, undetermined, thresholds = drop_nonlinear_entries(lines.rows("w"), lines.rows("entry_nl"), s2, cand,
                                                                lines.patterns, fit_with)
    else:
        w_ok, undetermined = apply_thresholds(lines.rows("w"), lines.rows("entry_nl"), s2, cand, lines.patterns,
                                              thresholds)
    stats_display = stats_all  # per-line estimates use every entry
    stats = lines.stats(w_ok)
    sens = cand & sensitive_lines(stats, mdl, fit0, s2, lines.rows("var"), lines.rows("vs"), cand,
                                  warnings)
    active = cand & ~sens
    fit = robust_fit(stats, B, mdl, active, ok, robust=robust)
    return Screened(fit0, fit, stats, stats_display, w_ok, undetermined, thresholds, sens, active, s2_frf,
                    screen_scale)
