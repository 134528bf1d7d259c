"""Stage 5: the weights — from the neighbouring lines' propagated variances, the line itself left out — and
the per-line quantities every fit starts from (:class:`Lines`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frfid.engine.connections import Patterns
from frfid.engine.fit import LineStats
from frfid.engine.noise import loo_smooth
from frfid.engine.scan import Scan
from frfid.engine.screen import SMOOTH_HALF_WIDTH

WEIGHTING = "smoothed"
"""``"smoothed"``: weights from the neighbours' propagated variances (docs/method.md, "Weights and noise
propagation"; the default, chosen by Monte Carlo). ``"naive"``: from the line's own noisy data — biased and
over-confident, kept for the test that shows it."""


@dataclass
class Lines:
    """What the pass over the lines leaves for the fits: per-line quantities, weights and the patterns.

    Estimators beside the whole-band fit (:mod:`frfid.engine.bands`, :mod:`frfid.engine.fractional`) start
    from this, so that they see the same data, weights and screening.
    """

    omega: np.ndarray
    """rad/s, every line of the grid."""
    ok: np.ndarray
    """Indices of the non-singular lines (the rows of every per-line array of the fits)."""
    scan: Scan
    w: np.ndarray
    """Weights ``1 / ṽ`` from the neighbours' variances, ``(n, T)``."""
    vs: np.ndarray
    """The smoothed variances, ``(n, T)``."""
    patterns: Patterns

    def stats(self, w_ok: np.ndarray) -> LineStats:
        """Reduced per-line quantities over the non-singular lines with weights ``w_ok``."""
        ok, sc, p = self.ok, self.scan, self.patterns
        return LineStats.build(self.omega[ok], sc.z[ok], w_ok, sc.var[ok], sc.cov[ok], p.B, p.cov_pairs, p.groups)

    @property
    def weighting(self) -> str:
        """How the weights were formed, in words (``diagnostics.weighting``)."""
        return (f"propagated variances of the {2 * SMOOTH_HALF_WIDTH} neighbouring lines (the line itself left out)"
                if WEIGHTING == "smoothed" else "the line's own propagated variances")


def weigh(omega: np.ndarray, sc: Scan, patterns: Patterns) -> Lines:
    """Weights ``1 / ṽ`` over the non-singular lines, ``ṽ`` the leave-one-out mean of the neighbours'
    propagated variances (:func:`frfid.engine.noise.loo_smooth`; floored at 1e-6 of the smallest positive one).

    Notes
    -----
    Weights from the noisy line itself correlate with its noise (biased, over-confident: 61 % coverage for 95 %
    in tests/test_engine_coverage.py); the neighbours' values do not, and the sandwich covariance charges
    misjudged weights in efficiency, not in honesty.
    """
    var = sc.var
    ok = np.nonzero(~sc.singular)[0]
    vs = np.zeros_like(var)
    vs[ok] = loo_smooth(var[ok], SMOOTH_HALF_WIDTH) if WEIGHTING == "smoothed" else var[ok]
    pos = vs[ok][vs[ok] > 0]
    floor = (pos.min() if pos.size else 1.0) * 1e-6
    w = np.zeros_like(var)
    w[ok] = 1.0 / np.maximum(vs[ok], floor)
    return Lines(omega, ok, sc, w, vs, patterns)
