"""Noise models of the measured FRFs, and the smoothing that keeps the weights independent of the noise.

Both states are symmetrised, ``H ← (H + Hᵀ)/2`` (reciprocity), before inversion. The noise of the symmetrised
matrix has independent upper-triangle entries with variances ``U_ij`` (per line, per state):

- relative model: ``E|δH_ij|² = ε² |H_ij|²`` with ``ε`` unknown (``U`` is computed for ``ε = 1``; the scale is
  estimated from the fit residuals);
- coherence model: ``E|δH_ij|² = (1 − γ_ij²) / (γ_ij² n_avg) |H_ij|²`` (Bendat & Piersol);
- carried variances: ``E|δH_ij|² = V_ij`` as the data say (:func:`carried_variances`; a virtual-point
  transformation propagates its channels' noise into them).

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


def carried_variances(V: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Variances ``U`` of the symmetrised FRF matrix from the entries' own noise variances ``V`` (the data's
    ``FRFData.variance``, (m/N)², an entry filled by reciprocity carrying its source's): ``U = α (V + Vᵀ)`` as
    for the other models (:func:`symmetrisation_factor`). Entries between separately measured substructures
    (exact zeros) and unknown ones (NaN) get 0.

    Parameters
    ----------
    V
        ``(n, m, m)`` variances.
    alpha
        From :func:`symmetrisation_factor`, ``(m, m)``.
    """
    V = np.nan_to_num(np.asarray(V, dtype=float), nan=0.0)
    return alpha * (V + np.swapaxes(V, 1, 2))


def loo_smooth(v: np.ndarray, half_width: int = 2) -> np.ndarray:
    """Mean over the ``half_width`` neighbours on each side, the line itself left out (axis 0).

    The weights of the fit come from this: a line's own noise must not decide its weight
    (docs/method.md, "Weights and noise propagation").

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


def second_difference_ratio(H: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, int]:
    """Noise seen in the FRFs themselves: ``|Δ²H|²`` over its unit-scale expectation, per line.

    ``Δ²H_n = H_{n+1} − 2 H_n + H_{n−1}`` is nearly all noise where the FRF is smooth over three lines, with
    ``E|Δ²δH_n|² = U_{n−1} + 4 U_n + U_{n+1}``. The median over lines of the returned ratio estimates the noise
    scale² without any model of the connections (it errs high where the FRF curves sharply).

    Parameters
    ----------
    H
        Symmetrised FRFs ``(n, m, m)`` of consecutive lines.
    U
        Their unit-scale entry variances ``(n, m, m)``.

    Returns
    -------
    ratio, k
        ``(n,)`` mean over the ``k`` upper-triangle entries with noise of ``|Δ²H|² / E|Δ²H|²`` (NaN on the first
        and last line); ``k``.
    """
    n, m, _ = H.shape
    iu = np.triu_indices(m)
    out = np.full(n, np.nan)
    if n < 3:
        return out, 0
    h, u = H[:, iu[0], iu[1]], U[:, iu[0], iu[1]]
    noisy = (u > 0).all(axis=0)
    if not noisy.any():
        return out, 0
    h, u = h[:, noisy], u[:, noisy]
    d2 = np.abs(h[2:] - 2.0 * h[1:-1] + h[:-2]) ** 2
    ex = u[2:] + 4.0 * u[1:-1] + u[:-2]
    out[1:-1] = np.mean(d2 / ex, axis=1)
    return out, int(noisy.sum())


def repeat_variances(H: np.ndarray, V: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Variances ``U`` of the symmetrised FRF matrix under the repeats model: the measured variance of the mean of
    the repeated records, ``V`` (m/N)² ``(n, m, m)``, symmetrised like the others (:func:`entry_variances`),
    never below :data:`RELATIVE_FLOOR` of ``|H|²``."""
    s = np.maximum(V, RELATIVE_FLOOR * np.abs(H) ** 2)
    return alpha * (s + np.swapaxes(s, -1, -2))
