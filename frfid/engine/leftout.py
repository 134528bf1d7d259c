"""Entries of the dynamic stiffness that the model leaves out but should be noise: their power against their
predicted noise, gathered chunk by chunk during the pass over the lines and judged after the fit.

Used by the joints' coupling check (entries between a diagonal joint's DOFs, :mod:`frfid.engine.joints`) and the
in-situ condition (A–B entries away from the joint, :mod:`frfid.engine.insitu`).
"""

from __future__ import annotations

import numpy as np


class LeftOut:
    """Per line, the summed power ``Σ |Z_kl|²`` of a set of entries and its unit-scale predicted noise variance."""

    def __init__(self) -> None:
        self.store: list[tuple[np.ndarray, np.ndarray]] = []

    def add(self, power: np.ndarray, variance: np.ndarray, bad: np.ndarray) -> None:
        """One chunk's per-line power and variance (N²/m²); lines ``bad`` (singular) count as 0."""
        power, variance = power.copy(), variance.copy()
        power[bad], variance[bad] = 0.0, 0.0
        self.store.append((power, variance))

    def statistic(self, used: np.ndarray, tpow: float, s2: float) -> tuple[float, float] | None:
        """Median over the used lines of the entries' power over their predicted noise (× ``s2``, the noise
        scale²), and their RMS relative to the modelled entries' (``tpow``: those entries' median power on the
        same footing); None without such entries or lines with a predicted noise.

        The median keeps lines near FRF zeros, where the predicted noise is huge, from drowning the test."""
        if not self.store:
            return None
        pw = np.concatenate([a for a, _ in self.store])[used]
        vr = np.concatenate([b for _, b in self.store])[used]
        ok = vr > 0
        if not ok.any():
            return None
        chi = float(np.median(pw[ok] / vr[ok])) / max(s2, 1e-300)
        return chi, float(np.sqrt(np.median(pw) / tpow)) if tpow > 0 else float("inf")
