"""The identified connections' dynamic stiffness as a law of frequency, with its parameters' covariance: what the
FRF-level check (:mod:`frfid.engine.frfcheck`) couples to the free state. The whole-band fit gives one
(:func:`frfid.engine.frfcheck.whole_band_law`), the fractional model another (:mod:`frfid.engine.fractional`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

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
