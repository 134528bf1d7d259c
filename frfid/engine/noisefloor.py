"""Noise model for FRFs without coherence records: relative noise plus an additive floor, per measured entry.

An H1 estimate's error is not proportional to |H|. Noise on a response channel is additive: it sets a floor
below which the FRF's relative error grows (antiresonances, DOFs held by stiff connections), and noise on the
force channel adds a part proportional to |H|. Per entry ``(i, j)`` of each state the model is

    E|δH_ij(ω)|² = a_ij |H_ij(ω)|² + b_ij          (a_ij, b_ij ≥ 0)

and both coefficients are estimated from the FRFs themselves: the second difference along frequency,
``Δ²H_n = H_{n+1} − 2 H_n + H_{n−1}``, is nearly all noise where the FRF is smooth over three lines, with

    E|Δ²H_n|² ∝ a (|H_{n−1}|² + 4 |H_n|² + |H_{n+1}|²) + 6 b = a (S_n + 6 c),      c = b / a.

For each entry the ratio ``c`` is chosen on a logarithmic grid (``0`` = purely relative, the largest = purely
additive) by a robust fit of ``log |Δ²H_n|²`` to ``log a (S_n + 6c)``: the residuals are compared with their
median and clipped, so that lines where the FRF itself curves sharply between lines (lightly damped resonances)
do not decide it. Correlation between neighbouring lines (windowing) scales both terms alike and is absorbed in
the overall noise scale, which the fit still estimates from its residuals: only the *shape* of the variances
over lines, entries and states has to be right, and the coefficients are normalised so that the unit scale is
the typical relative variance (the fit's noise scale then reads like the relative model's ε).

At most :data:`MAX_TRIPLES` triples of consecutive lines are used per state (evenly spread), so the cost stays
a small fraction of the identification's.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from frfid.dof import DOF

MAX_TRIPLES = 384
"""Most triples of consecutive lines one state's fit reads (evenly spread over the band)."""
PREPASS_BYTES = 2e6
"""Size of one complex ``(lines, m, m)`` array the pre-pass loads at once."""
MIN_TRIPLES = 8
"""Fewer triples than this: no fit, the relative model (``c = 0``) is used."""
CIRCULARITY_MIN = 0.3
"""Roughness out of phase with the FRF below this fraction of the in-phase part: magnitude-only errors."""
GRID_DECADES = (-6.0, 3.0)
"""Range of ``6c`` on the grid, in decades relative to the entry's median ``S``."""
GRID_POINTS = 25
"""Points of the grid on ``c`` (plus ``c = 0``)."""
CLIP = 3.0
"""Residuals of the log fit beyond this (log units; a log-exponential variable has sd 1.28) count as this."""
LEAKAGE_EXCESS = 3.0
"""The leakage term counts only the part of ``|Δ²Ĝ|²`` beyond this many times its noise expectation (noise alone
exceeds 3× its mean on 5 % of lines): where the roughness is noise, the noise model already holds it."""
ROUGH_FACTOR = 10.0
"""A triple whose ``|Δ²H|²`` exceeds the fitted noise expectation this many times is the FRF's own shape (noise
alone does so with probability e⁻¹⁰)."""
COARSE_FRACTION = 0.2
"""When the FRFs change shape between neighbouring lines on more than this fraction of the triples (median over
entries), the line spacing is too coarse for their roughness to show the noise: the relative model is used
(measured: 0.01–0.06 on 1024-line shaker tests, 0.02–0.18 on the 300–4000-line validation cases, 0.22–0.29 on
a 60–200-line bar with five modes in band)."""
VARIANCE_FLOOR = 1e-12
"""Smallest unit-scale variance of an entry relative to its |H|² (never exactly 0)."""
LN_MEDIAN_EXP = float(np.log(np.log(2.0)))
"""Median of ``log X`` for a unit exponential ``X`` (``|δ|²`` of circular complex Gaussian noise)."""


def triple_centres(n: int, max_triples: int = MAX_TRIPLES) -> np.ndarray:
    """Centre lines (1 … n−2) of the triples read, evenly spread, at most ``max_triples``."""
    if n < 3:
        return np.zeros(0, dtype=np.intp)
    if n - 2 <= max_triples:
        return np.arange(1, n - 1)
    return np.unique(np.linspace(1, n - 2, max_triples).round().astype(np.intp))


def roughness(Hm: np.ndarray, H0: np.ndarray, Hp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``|Δ²H|²`` and ``S = |H₋|² + 4|H₀|² + |H₊|²`` per triple and entry, ``(K, m·m)`` each."""
    K = H0.shape[0]
    d = (np.abs(Hp - 2.0 * H0 + Hm) ** 2).reshape(K, -1)
    S = (np.abs(Hm) ** 2 + 4.0 * np.abs(H0) ** 2 + np.abs(Hp) ** 2).reshape(K, -1)
    return d, S


def fit_entries(Hm: np.ndarray, H0: np.ndarray, Hp: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Coefficients ``(a, b)`` of ``E|δH|² = a |H|² + b`` per entry from triples of consecutive lines.

    Parameters
    ----------
    Hm, H0, Hp
        FRFs at the lines before, at and after each centre, ``(K, m, m)``.

    Returns
    -------
    a, b, rough
        ``(m, m)`` each, ≥ 0 (``(0, 0)`` for an entry that is identically 0); the fraction of triples (median
        over entries) on which the FRF's own change between lines exceeds :data:`ROUGH_FACTOR` × the noise.
    """
    d, S = roughness(Hm, H0, Hp)
    return fit_roughness(d, S, H0.shape[1])


def fit_roughness(d: np.ndarray, S: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`fit_entries` from the :func:`roughness` arrays."""
    K = d.shape[0]
    a = np.zeros(m * m)
    b = np.zeros(m * m)
    live = (S > 0).any(axis=0)
    if K < MIN_TRIPLES or not live.any():
        if live.any():  # the relative model: a from the median ratio
            with np.errstate(divide="ignore", invalid="ignore"):
                a[live] = np.nanmedian(d[:, live] / S[:, live], axis=0) / np.log(2.0)
        return a.reshape(m, m), b.reshape(m, m), 1.0
    d, S = d[:, live], S[:, live]
    med_s = np.median(S, axis=0)
    med_s = np.where(med_s > 0, med_s, S.max(axis=0))
    tiny = 1e-300
    logd = np.log(np.maximum(d, tiny + 1e-30 * S))
    g = np.concatenate([[0.0], 10.0 ** np.linspace(*GRID_DECADES, GRID_POINTS)])  # 6c / median S
    best = np.full(d.shape[1], np.inf)
    best_c = np.zeros(d.shape[1])
    for gi in g:  # a short loop over the grid, vectorised over triples and entries
        six_c = gi * med_s
        r = logd - np.log(np.maximum(S + six_c, tiny))
        mu = np.mean(r, axis=0)  # the level; the median (robust, dearer) is taken once c is chosen
        mu = np.mean(np.clip(r, mu - CLIP, mu + CLIP), axis=0)
        obj = np.mean(np.minimum((r - mu) ** 2, CLIP**2), axis=0)
        better = obj < best - 1e-12
        best = np.where(better, obj, best)
        best_c = np.where(better, six_c / 6.0, best_c)
    r = logd - np.log(np.maximum(S + 6.0 * best_c, tiny))
    best_a = np.exp(np.median(r, axis=0) - LN_MEDIAN_EXP)
    # white noise of variance a |H|² + a c per line gives E|Δ²δH|² = a (S + 6c)
    a[live] = best_a
    b[live] = best_a * best_c
    rough = d > ROUGH_FACTOR * best_a[None, :] * (S + 6.0 * best_c[None, :])  # the FRF changes between lines
    return a.reshape(m, m), b.reshape(m, m), float(np.median(rough.mean(axis=0)))


def sensor_power(state, sel: slice | np.ndarray) -> np.ndarray:
    """``|G/H|²`` on lines ``sel`` of a state: 1, ω² or ω⁴ for receptance, mobility or accelerance files.

    A response sensor's noise is white in the quantity it measures (what the file holds), not in receptance: the
    additive floor is constant there, and falls as 1/ω² (mobility) or 1/ω⁴ (accelerance) once in receptance.
    """
    ds = state.datasets[0]
    w = 2.0 * np.pi * ds.frequency[state.index[0][sel]]
    return {"receptance": np.ones_like(w), "mobility": w**2, "accelerance": w**4}[ds.quantity]


def state_coefficients(state, dofs: Sequence[DOF]) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Fit :func:`fit_entries` on one state (an aligned :class:`frfid.engine.inputs.State`), in the quantity
    its files hold (where the sensors' noise floor is flat).

    Returns
    -------
    a, b, rough, circularity
        ``(m, m)``: ``E|δH|² = a |H|² + b / P(ω)`` in receptance, with ``P`` from :func:`sensor_power`; the
        rough fraction of :func:`fit_entries`; the median power of the roughness out of phase with the FRF over
        that in phase (≈ 1 for circular noise, as an analyser's H1 has; ≈ 0 for magnitude-only errors).
    """
    n = state.index[0].size
    c = triple_centres(n)
    m = len(dofs)
    if c.size == 0:
        return np.zeros((m, m)), np.zeros((m, m)), 1.0, 1.0  # no triple: all rough, circularity unknown (1)
    ds, Ss, par, perp = [], [], [], []
    step = max(16, int(PREPASS_BYTES // (48 * m * m)))  # triples per load: bounded memory
    for k in range(0, c.size, step):
        cc = c[k:k + step]
        lines = np.unique(np.concatenate([cc - 1, cc, cc + 1]))
        G = state.load(lines, dofs, False)[0]
        G *= np.sqrt(sensor_power(state, lines))[:, None, None]  # |G| = |H| sqrt(P): only magnitudes matter
        pos = np.searchsorted(lines, cc)
        d, S = roughness(G[pos - 1], G[pos], G[pos + 1])
        ds.append(d)
        Ss.append(S)
        ph = G[pos] / np.where(np.abs(G[pos]) > 0, np.abs(G[pos]), 1.0)
        proj = ((G[pos + 1] - 2.0 * G[pos] + G[pos - 1]) * ph.conj()).reshape(len(cc), -1)
        par.append(proj.real**2)
        perp.append(proj.imag**2)
        del G
    a, b, rough = fit_roughness(np.concatenate(ds), np.concatenate(Ss), m)
    pa, pe = np.concatenate(par), np.concatenate(perp)
    live = (pa + pe).any(axis=0)
    mp = float(np.median(pa[:, live])) if live.any() else 0.0
    circ = float(np.median(pe[:, live])) / mp if mp > 0 else 1.0
    return a, b, rough, circ


def normalise(coefs: Sequence[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Divide every state's ``(a, b)`` by the median relative coefficient over all live entries (unit scale ≈
    the typical relative variance: the fit's noise scale then reads like a relative noise level)."""
    a_all = np.concatenate([a[a > 0].ravel() for a, _ in coefs]) if coefs else np.zeros(0)
    ref = float(np.median(a_all)) if a_all.size else 1.0
    ref = ref if ref > 0 else 1.0
    return [(a / ref, b / ref, ref) for a, b in coefs]


def entry_variances_floor(H: np.ndarray, alpha: np.ndarray, a: np.ndarray, b: np.ndarray,
                          power: np.ndarray, leakage: np.ndarray | None = None) -> np.ndarray:
    """Unit-scale variances ``U`` of the symmetrised FRF matrix under the floor model.

    Parameters
    ----------
    H
        Measured receptance ``(n, m, m)`` (before symmetrisation), m/N.
    alpha
        :func:`frfid.engine.noise.symmetrisation_factor`.
    a, b
        Per-entry coefficients ``(m, m)`` from :func:`state_coefficients` (normalised).
    power
        :func:`sensor_power` of the lines, ``(n,)``.
    leakage
        Unit-scale variance of the leakage term per entry and line, ``(n, m, m)`` (:func:`floor_chunk`), or None.

    Returns
    -------
    U
        ``(n, m, m)``, symmetric, (m/N)²; 0 where ``H`` is exactly 0 (separately measured substructures).
    """
    p = np.abs(H) ** 2
    s = a * p + b / power[:, None, None]
    if leakage is not None:
        s = s + leakage
    s = np.where(p > 0, np.maximum(s, VARIANCE_FLOOR * p), 0.0)
    return alpha * (s + np.swapaxes(s, -1, -2))


def floor_chunk(state, sl: slice, dofs: Sequence[DOF], alpha: np.ndarray, a: np.ndarray, b: np.ndarray,
                ref: float) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Receptance of lines ``sl`` of a state and their unit-scale variances under the floor model.

    Besides ``a |H|² + b / P``, each line carries a leakage term: a window mixes each line with its neighbours
    (Hann: ``Ĥ_n ≈ H_n + Δ²H_n / 6``), an error that noise statistics do not see and that dominates at
    lightly damped resonances the line spacing does not resolve. Its size is taken from the measured second
    difference, ``|Δ²Ĥ_n|² / 36``, counting only what exceeds :data:`LEAKAGE_EXCESS` times
    the noise model's expectation of it (at an unresolved resonance it keeps the line from being trusted; over a
    smooth stretch it is 0).

    Parameters
    ----------
    state
        Aligned :class:`frfid.engine.inputs.State`.
    sl
        Lines (a slice of the aligned lines).
    dofs
        DOFs of the matrices.
    alpha
        Symmetrisation factor.
    a, b, ref
        Normalised coefficients and the normalisation (:func:`floor_coefficients`).

    Returns
    -------
    H, U, notices
    """
    n = state.index[0].size
    lo, hi = max(0, sl.start - 1), min(n, sl.stop + 1)
    He, _, notices = state.load(slice(lo, hi), dofs, False)
    Pe = sensor_power(state, slice(lo, hi))
    inner = slice(sl.start - lo, sl.start - lo + (sl.stop - sl.start))
    leak = np.zeros(He.shape)
    if He.shape[0] >= 3:  # in receptance (the sensors' power P varies little over three lines)
        p = np.abs(He) ** 2
        excess = np.abs(He[2:] - 2.0 * He[1:-1] + He[:-2]) ** 2
        excess -= (LEAKAGE_EXCESS * ref) * (a * (p[2:] + 4.0 * p[1:-1] + p[:-2]) + (6.0 * b) / Pe[1:-1, None, None])
        np.maximum(excess, 0.0, out=excess)
        excess *= 1.0 / 36.0
        leak[1:-1] = excess
        leak[0], leak[-1] = leak[1], leak[-2]
    H = He[inner]
    leak = leak[inner]
    leak /= ref
    return H, entry_variances_floor(H, alpha, a, b, Pe[inner], leak), notices


def floor_coefficients(states: dict, dofs: Sequence[DOF]
                       ) -> tuple[dict[str, tuple[np.ndarray, np.ndarray, float]] | None, float]:
    """Normalised ``(a, b)`` and the normalisation per state name (``{"connected": State, "free": State}``) over
    ``dofs`` — None when a state's line spacing is too coarse (:data:`COARSE_FRACTION`) — and the smaller
    circularity of the two states (:func:`state_coefficients`)."""
    keys = list(states)
    raw = [state_coefficients(states[k], dofs) for k in keys]
    circ = min(r[3] for r in raw)
    if max(r[2] for r in raw) > COARSE_FRACTION:
        return None, circ
    return dict(zip(keys, normalise([r[:2] for r in raw]), strict=True)), circ
