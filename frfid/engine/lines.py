"""Stage 5: the weights — from the neighbouring lines' propagated variances, the line itself left out — and
the per-line quantities every fit starts from (:class:`Lines`)."""

from __future__ import annotations

from dataclasses import dataclass, field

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
    _rows: dict[str, np.ndarray] = field(default_factory=dict, init=False, repr=False)

    def rows(self, name: str) -> np.ndarray:
        """The per-line array ``name`` over :attr:`ok` — the weights ``"w"``, ``"vs"`` or one of the scan's (``"z"``,
        ``"var"``, ``"cov"``, ``"zc"``, ``"entry_nl"``, …) — formed once and shared by every fit (read-only).

        Notes
        -----
        Every :class:`~frfid.engine.fit.LineStats` used to index the scan's arrays anew: at 24 DOFs the screening's
        ladder holds three of them at once, each with its own copy of ``z``, ``var`` and ``cov`` over ``ok`` —
        0.09× the input arrays of the 0.70× peak of ``tests/test_engine_perf.py``. With no singular line (the
        usual case) :attr:`ok` is every line and these are the scan's own arrays, not copies.
        """
        if name not in self._rows:
            a = getattr(self, name) if name in ("w", "vs") else getattr(self.scan, name)
            ok = self.ok
            full = ok.size == a.shape[0] and (ok.size == 0 or (ok[0] == 0 and ok[-1] == ok.size - 1))
            view = a[:] if full else a[ok]
            view.flags.writeable = False
            self._rows[name] = view
        return self._rows[name]

    def stats(self, w_ok: np.ndarray) -> LineStats:
        """Reduced per-line quantities over the non-singular lines with weights ``w_ok``."""
        ok, p = self.ok, self.patterns
        return LineStats.build(self.omega[ok], self.rows("z"), w_ok, self.rows("var"), self.rows("cov"), p.B,
                               p.cov_pairs, p.groups)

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
