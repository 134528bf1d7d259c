"""Noise models of the measured FRFs, and the smoothing that keeps the weights independent of the noise.

Both states are symmetrised, ``H ← (H + Hᵀ)/2`` (reciprocity), before inversion. The noise of the symmetrised
matrix has independent upper-triangle entries with variances ``U_ij`` (per line, per state):

- relative model: ``E|δH_ij|² = ε² |H_ij|²`` with ``ε`` unknown (``U`` is computed for ``ε = 1``; the scale is
  estimated from the fit residuals);
- coherence model: ``E|δH_ij|² = (1 − γ_ij²) / (γ_ij² n_avg) |H_ij|²`` (Bendat & Piersol).

An off-diagonal entry measured both ways averages two independent estimates (``U = (s_ij + s_ji)/4``); one filled
by reciprocity is a single estimate (``U = s_ij``).
"""

from __future__ import annotations

import numpy as np

COHERENCE_MIN = 1e-6
"""Coherence below this is treated as this (the entry is then essentially noise)."""
RELATIVE_FLOOR = 1e-12
"""Smallest relative variance an entry is given under the coherence model (coherence exactly 1)."""


def symmetrisation_factor(direct: np.ndarray) -> np.ndarray:
    """Factor ``α`` with ``U = α (s + sᵀ)``: 1/4 where both ``ij`` and ``ji`` were measured, else 1/2.

    Parameters
    ----------
    direct
        Boolean ``(m, m)``: entry measured directly (not filled by reciprocity).
    """
    both = direct & direct.T
    alpha = np.where(both, 0.25, 0.5)
    np.fill_diagonal(alpha, 0.5)
    return alpha


def entry_variances(H: np.ndarray, alpha: np.ndarray, coherence: np.ndarray | None = None,
                    n_avg: float = 1.0) -> np.ndarray:
    """Unit-scale noise variances ``U`` of the symmetrised FRF matrix.

    Parameters
    ----------
    H
        Measured receptance, m/N, shape ``(n, m, m)`` (before symmetrisation).
    alpha
        From :func:`symmetrisation_factor`, shape ``(m, m)``.
    coherence
        Ordinary coherence, same shape as ``H``, or None for the relative model (``ε = 1``).
    n_avg
        Number of averages behind the FRF estimates (coherence model).

    Returns
    -------
    U
        Variances, (m/N)², shape ``(n, m, m)``, symmetric; 0 where ``H`` is exactly 0 (separately measured
        substructures).
    """
    s = np.abs(H) ** 2
    if coherence is not None:
        g = np.clip(np.nan_to_num(coherence, nan=1.0), COHERENCE_MIN, 1.0)
        s *= np.maximum((1.0 - g) / (g * n_avg), RELATIVE_FLOOR)
    return alpha * (s + np.swapaxes(s, -1, -2))


def loo_smooth(v: np.ndarray, half_width: int = 2) -> np.ndarray:
    """Mean over the ``half_width`` neighbours on each side, the line itself left out (axis 0).

    The weights of the fit come from this: a line's own noise must not decide its weight (METHOD.md §4).

    Parameters
    ----------
    v
        Per-line values, shape ``(n, ...)``, ``n ≥ 2``.
    half_width
        Neighbours on each side (fewer at the ends).
    """
    n = v.shape[0]
    if n < 2:
        return v.copy()
    total = np.zeros_like(v, dtype=np.float64)
    count = np.zeros(n)
    for shift in range(1, half_width + 1):  # shifted sums, not a cumulative sum: v spans many decades
        if shift >= n:
            break
        total[shift:] += v[:-shift]
        total[:-shift] += v[shift:]
        count[shift:] += 1
        count[:-shift] += 1
    return total / count.reshape((n,) + (1,) * (v.ndim - 1))
