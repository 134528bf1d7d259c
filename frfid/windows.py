"""Analysis windows of an FFT analyser: their line-domain kernels and the smoothing they apply to an FRF.

A window ``w(t)`` multiplies every frame in time; in frequency it convolves the frame's spectrum with the
window's transform. The cosine-sum windows used for FRFs, ``w(t) = Σ_j (−1)^j a_j cos(2πjt/T)``, are on the
analyser's lines the short kernel ``c_0 = a_0``, ``c_±j = (−1)^j a_j / 2``: Hann ``[−1/4, 1/2, −1/4]``. An H1
estimate averages ``|kernel|²``-weighted neighbours of each line, so its expectation is the true FRF smoothed by
the *power* kernel ``p_j = c_j² / Σ c²``; to second order the smoothing is ``½ σ² H''`` (lines²) with

    σ² = Σ_j j² c_j² / Σ_j c_j²  =  ∫|w′|² dt / (4π² ∫ w² dt)     (Parseval; T = 1)

— 1/3 for Hann, 1.55 for the flat-top window, 0 for a rectangular window on periodic signals (burst random,
periodic chirp, an impact that dies out in the frame). The two forms agree for windows that vanish at the frame
ends (Hann, flat-top): the continuous kernel of a random test then has the same second and fourth moments as the
line-domain kernel of a periodic one (both 1/3 for Hann), so one correction serves both.

A rectangular window on a *random* (non-periodic) signal leaks without bound (its power kernel ``sinc²`` has no
finite second moment): no second-order estimate exists, and frfid assumes leakage-free excitation when a file
says ``rect``/``none``. The exponential window of impact tests acts differently: it multiplies a transient by
``e^{−t/τ}``, so the measured FRF is the true transfer function at ``s = iω + 1/τ`` (:mod:`frfid.engine.leakage`).
"""

from __future__ import annotations

import math

import numpy as np

from frfid.errors import InputError

COSINE_SUMS: dict[str, tuple[float, ...]] = {
    "rect": (1.0,),
    "hann": (0.5, 0.5),
    "flattop": (0.21557895, 0.41663158, 0.277263158, 0.083578947, 0.006947368),
}
"""Cosine-sum coefficients ``a_j`` of the windows (the flat-top is the five-term one of IEC/HP analysers)."""
WINDOW_NAMES = ("hann", "flattop", "rect", "none", "exponential")
"""What a file or ``--window`` may say: ``none`` is ``rect``; ``exponential`` takes a time constant."""


def canonical(name: str) -> str:
    """``"rect"`` for ``"none"``/``"rectangular"``/``"uniform"``/``"boxcar"``, ``"hann"`` for ``"hanning"``;
    other names lower-cased."""
    n = str(name).strip().lower()
    return {"none": "rect", "rectangular": "rect", "uniform": "rect", "boxcar": "rect", "hanning": "hann",
            "flat-top": "flattop", "flat_top": "flattop"}.get(n, n)


def kernel(name: str) -> np.ndarray:
    """Line-domain kernel ``c_j``, ``j = −J … J``, of a cosine-sum window (``(2J + 1,)``)."""
    a = COSINE_SUMS[canonical(name)]
    half = [(-1) ** j * a[j] / 2.0 for j in range(len(a) - 1, 0, -1)]
    return np.array([*half, a[0], *half[::-1]])


def power_kernel(name: str) -> np.ndarray:
    """``c_j² / Σ c²``: the weights an H1 estimate gives each neighbouring line's true FRF (sums to 1)."""
    c = kernel(name) ** 2
    return c / c.sum()


def second_moment(name: str) -> float:
    """``σ² = Σ j² p_j`` of the power kernel, lines² (Hann 1/3, flat-top 1.555, rect 0)."""
    p = power_kernel(name)
    j = np.arange(p.size) - p.size // 2
    return float(np.sum(j**2 * p))


def noise_gain(name: str) -> float:
    """``1 / sqrt(Σ c²)``: scales a windowed frame so that white noise keeps unit power per line."""
    return 1.0 / math.sqrt(float(np.sum(kernel(name) ** 2)))


def correlation_lags(name: str | None) -> int:
    """Lags over which a window correlates the errors of an H1 estimate's lines: the power kernel's own extent,
    ``2J`` for a kernel of ``2J + 1`` lines (Hann 2: ρ₁ = 4/9, ρ₂ = 1/36; flat-top 8; none 0). Unknown (None):
    Hann's."""
    name = canonical(name) if name is not None else "hann"
    return kernel(name).size - 1 if name in COSINE_SUMS else 0


def samples(name: str, n: int) -> np.ndarray:
    """The periodic (DFT-even) window of ``n`` samples."""
    a = COSINE_SUMS[canonical(name)]
    t = np.arange(n) / n
    return sum((-1) ** j * a[j] * np.cos(2.0 * np.pi * j * t) for j in range(len(a)))


def parse_window(text: str) -> tuple[str, float | None]:
    """``"hann"``, ``"flattop"``, ``"rect"``/``"none"`` or ``"exponential:τ"`` (τ in s) as ``(name, τ)``.

    Raises
    ------
    InputError
        Another name, or an exponential window without a positive time constant.
    """
    name, _, arg = str(text).partition(":")
    name = canonical(name)
    if name not in WINDOW_NAMES:
        raise InputError(f"unknown window {text!r} (expected hann, flattop, rect, none or exponential:TAU)")
    if name != "exponential":
        if arg:
            raise InputError(f"window {name} takes no parameter (got {text!r})")
        return name, None
    try:
        tau = float(arg)
    except ValueError:
        tau = math.nan
    if not (math.isfinite(tau) and tau > 0):
        raise InputError(f"an exponential window needs its time constant in s, e.g. exponential:0.25 (got {text!r})")
    return name, tau
