"""Noise of the measured channels, and its propagation through the virtual-point transformation.

The measured entries' noise variances ``V_ij(ω) = E|δH_ij(ω)|²`` (independent entries) come from one of frfid's
noise models, evaluated on the rectangular channel matrix in the quantity the file holds:

- ``"coherence"``: ``(1 − γ²) / (γ² n_avg) |H|²`` (Bendat & Piersol; the same clipping as
  :func:`frfid.engine.noise.entry_variances`);
- ``"relative"``: ``ε² |H|²`` for a given level ``ε``;
- ``"floor"``: ``a |H|² + b`` per entry, both estimated from the FRF's line-to-line roughness by
  :func:`frfid.engine.noisefloor.fit_roughness` (absolute, not normalised: the level is the FRF's own).

The transformation is linear, ``vec H_vp = (T_f ⊗ T_u) vec H``, so
``cov(vec H_vp) = (T_f ⊗ T_u) diag(vec V) (T_f ⊗ T_u)ᵀ`` (``T`` real). Its diagonal is
``Var(H_vp) = (T_u ∘ T_u) V (T_f ∘ T_f)ᵀ`` (``∘`` element-wise), which :func:`frfid.vpt.transformation.apply`
computes for every line at once and stores as the output's ``FRFData.variance``; :func:`block_covariance` gives
the full covariance of one block per line (entries of a virtual point's block are correlated: they share
channels).

Notes
-----
What the rigid-mode residual says about noise is in :mod:`frfid.vpt.consistency` (χ² per channel): the
residual's expected power under the noise model alone is ``Σ_m |(I − F)_nm|² V_mc``; a χ² near 1 says the
residual is the noise the model predicts, so the propagated variance is the VP FRFs' noise; a χ² well above 1
says part of the residual is systematic (non-rigid interface motion, a geometry error) — not noise, and not
reduced by averaging.
"""

from __future__ import annotations

import numpy as np

from frfid.errors import InputError
from frfid.frf import FRFData

MODELS = ("coherence", "relative", "floor")


def coherence_variance(data: FRFData, averages: int | None = None) -> np.ndarray:
    """``(1 − γ²) / (γ² n_avg) |H|²`` per entry (SI², the data's quantity); NaN where coherence is absent."""
    from frfid.engine.noise import COHERENCE_MIN, RELATIVE_FLOOR

    if data.coherence is None:
        raise InputError("the coherence noise model needs coherence records, and the file has none", data.source)
    n_avg = averages or data.averages
    if not n_avg:
        raise InputError("the coherence noise model needs the number of averages (the file does not say; give "
                         "it)", data.source)
    g = np.clip(data.coherence, COHERENCE_MIN, 1.0)
    rel = np.maximum((1.0 - g) / (g * n_avg), RELATIVE_FLOOR)
    return np.where(np.isnan(data.coherence), np.nan, rel * np.abs(data.values) ** 2)


def relative_variance(data: FRFData, level: float) -> np.ndarray:
    """``level² |H|²`` per entry."""
    if not np.isfinite(level) or level <= 0:
        raise InputError(f"relative noise level {level} must be positive")
    return level**2 * np.abs(data.values) ** 2


def floor_variance(data: FRFData) -> np.ndarray:
    """``a |H|² + b`` per entry, ``a`` and ``b`` fitted on the entry's line-to-line roughness (all lines)."""
    from frfid.engine.noisefloor import fit_roughness, roughness, triple_centres

    H = data.values
    c = triple_centres(H.shape[0])
    if c.size == 0:
        raise InputError("the floor noise model needs at least 3 frequency lines", data.source)
    d, S = roughness(H[c - 1], H[c], H[c + 1])
    d, S = np.nan_to_num(d, nan=0.0), np.nan_to_num(S, nan=0.0)
    N = d.shape[1]
    m = int(np.ceil(np.sqrt(N)))
    pad = m * m - N  # fit_roughness works on square layouts; padded entries are dead (S = 0) and dropped
    a, b, _ = fit_roughness(np.pad(d, ((0, 0), (0, pad))), np.pad(S, ((0, 0), (0, pad))), m)
    a = a.reshape(-1)[:N].reshape(H.shape[1:])
    b = b.reshape(-1)[:N].reshape(H.shape[1:])
    V = a[None] * np.abs(H) ** 2 + b[None]
    return np.where(np.isnan(H), np.nan, V)


def measured_variance(data: FRFData, model: str = "relative", level: float | None = None,
                      averages: int | None = None) -> np.ndarray:
    """Per-entry noise variance of measured FRFs under a noise model (see the module docstring).

    Parameters
    ----------
    data
        Measured FRFs (any quantity; the variance is in the same quantity, SI²).
    model
        ``"coherence"``, ``"relative"`` or ``"floor"``.
    level
        Relative level ``ε`` of the relative model.
    averages
        Number of averages (coherence model; default the file's).
    """
    if model == "coherence":
        return coherence_variance(data, averages)
    if model == "relative":
        if level is None:
            raise InputError("the relative noise model needs a level (e.g. relative:0.02)")
        return relative_variance(data, level)
    if model == "floor":
        return floor_variance(data)
    raise InputError(f"unknown noise model {model!r} (expected {', '.join(MODELS)})")


def block_covariance(Tu: np.ndarray, Tf: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Full covariance of one VP block per line, ``C[l, a, b, c, d] = Cov(H_vp[a, b], H_vp[c, d])``.

    Parameters
    ----------
    Tu, Tf
        ``(ka, n)`` and ``(kb, m)`` transformations of the block's sides.
    V
        ``(n_lines, n, m)`` variances of the measured entries (independent).

    Returns
    -------
    ``(n_lines, ka, kb, ka, kb)``, real (circular complex noise: ``E[δ δ*]``).
    """
    return np.einsum("ai,bj,ci,dj,lij->labcd", Tu, Tf, Tu, Tf, V, optimize=True)


def parse_noise(text: str | None) -> tuple[str | None, float | None]:
    """``"relative:0.02"`` → ``("relative", 0.02)``; ``"coherence"``, ``"floor"``; ``None``/``"none"`` → no model."""
    if text is None or text.lower() == "none":
        return None, None
    name, _, arg = text.partition(":")
    name = name.strip().lower()
    if name not in MODELS:
        raise InputError(f"--noise {text}: unknown model (expected coherence, floor, relative:LEVEL or none)")
    if name == "relative":
        try:
            return name, float(arg)
        except ValueError:
            raise InputError(f"--noise {text}: expected relative:LEVEL, e.g. relative:0.02") from None
    if arg:
        raise InputError(f"--noise {text}: {name} takes no argument")
    return name, None
