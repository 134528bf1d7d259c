"""The identified connections' dynamic stiffness as a law of frequency, with its parameters' covariance: what the
FRF-level check (:mod:`frfid.engine.frfcheck`) couples to the free state. The whole-band fit gives one
(:func:`frfid.engine.frfcheck.whole_band_law`), the fractional model another (:mod:`frfid.engine.fractional`), the
per-band values a third (:func:`band_law`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Law:
    """The identified connections' dynamic stiffness as the check couples it, and its parameters' scatter.

    Attributes
    ----------
    name
        The parameter model (``diagnostics.frf_check.model``).
    c
        ``ω`` (rad/s, ``(n,)``) → the connections' dynamic stiffness, complex ``(n, E)``, N/m.
    jacobian
        ``ω`` → ``∂c/∂x``, complex ``(n, E, K)``, for the ``K`` real parameters ``x`` the covariance is over.
    cov
        ``(K, K)`` covariance of ``x``, at the fit's residual scale.
    scale
        That scale (relative to the noise model): the covariance is taken down to the FRFs' own noise from it.
    """

    name: str
    c: Callable[[np.ndarray], np.ndarray]
    jacobian: Callable[[np.ndarray], np.ndarray]
    cov: np.ndarray
    scale: float


USABLE_BANDS = ("ok", "weakly_determined")
"""Band statuses whose values :func:`band_law` interpolates."""


def band_law(band_set: Any, names: Sequence[str]) -> Law | None:
    """Per-band values as a law of frequency: each connection's ``Re k`` and ``Im k`` of its estimated bands
    (:data:`USABLE_BANDS`, finite standard errors), linear in ``log f`` between the bands' exact centres and
    constant beyond the first and the last; their variances on the covariance's diagonal (the bands' estimates
    are disjoint; a band's ``Re``–``Im`` covariance is left out). None when a connection has no usable band.

    A band value averages ``k(f)`` over the band, which for a smooth law is its value at the centre to second
    order; joining the centres keeps the steps of a piecewise-constant law (a few per cent per third-octave on a
    mount whose stiffness doubles over the decade) out of the comparison.
    """
    points = []
    for name in names:
        pts = [(math.log(b.band.centre), b.parameters["stiffness"], b.parameters["imag"])
               for b in band_set.estimates.get(name, []) if b.status in USABLE_BANDS and "stiffness" in b.parameters
               and math.isfinite(b.parameters["stiffness"].std_error) and math.isfinite(b.parameters["imag"].std_error)]
        if not pts:
            return None
        points.append(pts)
    sizes = [2 * len(p) for p in points]
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    var = np.concatenate([[e.std_error**2 for _, e, _ in p] + [h.std_error**2 for _, _, h in p] for p in points])
    E = len(names)

    def weights(w: np.ndarray, e: int) -> np.ndarray:
        xs = np.array([x for x, _, _ in points[e]])
        lf = np.log(np.asarray(w, dtype=float) / (2 * math.pi))
        eye = np.eye(xs.size)
        return np.column_stack([np.interp(lf, xs, eye[j]) for j in range(xs.size)])  # (n, m)

    def c(w: np.ndarray) -> np.ndarray:
        out = np.empty((np.size(w), E), complex)
        for e, p in enumerate(points):
            out[:, e] = weights(w, e) @ np.array([k.value + 1j * h.value for _, k, h in p])
        return out

    def jacobian(w: np.ndarray) -> np.ndarray:
        J = np.zeros((np.size(w), E, int(offsets[-1])), complex)
        for e, p in enumerate(points):
            W, o, m = weights(w, e), int(offsets[e]), len(p)
            J[:, e, o:o + m] = W
            J[:, e, o + m:o + 2 * m] = 1j * W
        return J

    s_re, s_im = band_set.noise_scale
    return Law("bands", c, jacobian, np.diag(var), math.sqrt(0.5 * (s_re**2 + s_im**2)))
