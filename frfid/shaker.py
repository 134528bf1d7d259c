"""A simulated random shaker test: FRFs estimated the way a laboratory gets them (H1 from averaged frames).

:func:`frfid.simulate.add_noise` contaminates exact FRFs with noise proportional to |H|; a real H1 estimate does
not behave like that. Here each column of the FRF matrix is measured as in a roving-shaker test: a random force
at one reference DOF, ``averages`` frames, and per frame

    X_i = G_ij F + N_i          (response channel i, additive sensor noise N_i)
    F_meas = F + N_f            (force channel, additive sensor noise N_f)

with white Gaussian signals on every line. A Hann window multiplies every frame in time, which in frequency is
the kernel ``[−1/4, 1/2, −1/4]`` applied to the frame spectra (each windowed line mixes its neighbours: leakage,
and noise correlated between neighbouring lines). The estimates are

    H1_ij = Σ X_i conj(F_meas) / Σ |F_meas|²,     γ²_ij = |Σ X_i conj(F_meas)|² / (Σ |X_i|² Σ |F_meas|²)

so that the errors behave like real H1: additive response noise (large relative error where |G| is small:
antiresonances, DOFs held by stiff connections), a bias low by the force noise-to-signal ratio, leakage near
lightly damped resonances, correlation between neighbouring lines, and coherence that is itself an estimate from
a finite number of averages. Everything is vectorised over frames, lines and channels.

Example
-------
>>> from frfid.simulate import Structure, steel_bar
>>> s = Structure([steel_bar()]).ground("3Z+", 2e5, 40.0)
>>> test = ShakerTest(averages=29, response_noise=0.03)
>>> conn, free = test.measure_pair(s, ["3Z+", "11Z+"], np.linspace(5, 800, 1024), np.random.default_rng(1))
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from frfid.dof import DOF
from frfid.frf import FRFData
from frfid.simulate import Structure, to_frfdata

HANN_KERNEL = np.array([-0.25, 0.5, -0.25])
"""A periodic Hann window in time is this three-point convolution of the frame's line spectrum."""


@dataclass(frozen=True)
class ShakerTest:
    """How the test is run and how noisy its channels are.

    Attributes
    ----------
    averages
        Number of frames averaged per FRF column (independent frames, no overlap).
    response_noise
        Standard deviation of every response channel's noise per line and frame, relative to the median over
        lines of the *free* state's driving-point |G| (the same sensors measure both states, so the same
        absolute floor applies to both). 0.03 gives a median coherence of ≈ 0.999 (lab noise).
    force_noise
        Standard deviation of the force channel's noise relative to the force's (per line): H1 comes out low
        by about its square.
    window
        ``"hann"`` or ``"rect"`` (no window: independent lines, no leakage).
    quantity
        What the response sensors measure (``"receptance"``, ``"mobility"``, ``"accelerance"``): their noise is
        white in that quantity. The FRFs are returned as that quantity.
    coherence
        Attach the estimated coherence to the returned data (a file with function type 6 records); ``False``
        gives data as most UFF exports hold it.
    """

    averages: int = 29
    response_noise: float = 0.03
    force_noise: float = 0.01
    window: str = "hann"
    quantity: str = "accelerance"
    coherence: bool = True

    def __post_init__(self) -> None:
        if self.averages < 1:
            raise ValueError("averages must be at least 1")
        if self.window not in ("hann", "rect"):
            raise ValueError(f"unknown window {self.window!r}")
        if self.quantity not in ("receptance", "mobility", "accelerance"):
            raise ValueError(f"unknown quantity {self.quantity!r}")

    # ------------------------------------------------------------------ the measurement
    def estimate(self, G: np.ndarray, floor: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """H1 estimate and coherence of exact FRFs ``G`` given on the lines plus one extra line at each end.

        Parameters
        ----------
        G
            Exact FRFs of the sensors' quantity, ``(n + 2, m, m)`` (response, reference); lines 0 and n+1 only
            feed the window's leakage into the first and last line.
        floor
            Absolute standard deviation of the response channels' noise per line and frame (units of ``G`` for a
            unit-variance force).
        rng
            Random generator.

        Returns
        -------
        H1, coherence
            ``(n, m, m)`` each.
        """
        n2, m, _ = G.shape
        shape = (m, self.averages, n2)  # (reference, frame, line)
        F = _cgauss(rng, shape)
        Nf = self.force_noise * _cgauss(rng, shape)
        # responses of every channel to each reference's force: (reference, frame, line, response)
        X = np.einsum("lir,rfl->rfli", G, F) + floor * _cgauss(rng, (m, self.averages, n2, m))
        Fm = F + Nf
        if self.window == "hann":
            Fm = _hann(Fm, axis=2)
            X = _hann(X, axis=2)
        else:
            Fm, X = Fm[:, :, 1:-1], X[:, :, 1:-1]
        Sxf = np.einsum("rfli,rfl->lir", X, Fm.conj())
        Sff = np.sum(np.abs(Fm) ** 2, axis=1).T[:, None, :]  # (line, 1, reference)
        Sxx = np.sum(np.abs(X) ** 2, axis=1).transpose(1, 2, 0)  # (line, response, reference)
        H1 = Sxf / Sff
        coh = np.abs(Sxf) ** 2 / np.maximum(Sxx * Sff, 1e-300)
        return H1, np.clip(coh, 0.0, 1.0)

    def measure(self, structure: Structure, dofs: Sequence[str | DOF], frequency: np.ndarray,
                rng: np.random.Generator, floor: float, source: str = "<shaker>") -> FRFData:
        """Measure ``structure`` at ``dofs`` on ``frequency`` (Hz, evenly spaced) with an absolute noise floor.

        ``floor`` is in the sensors' quantity per unit force (SI); see :meth:`floor_for`.
        """
        f = np.asarray(frequency, dtype=float)
        return self.measure_receptance(structure.receptance(extended_grid(f), dofs), f, dofs, rng, floor, source)

    def measure_receptance(self, H: np.ndarray, frequency: np.ndarray, dofs: Sequence[str | DOF],
                           rng: np.random.Generator, floor: float, source: str = "<shaker>") -> FRFData:
        """Like :meth:`measure`, from the exact receptance ``H`` (m/N) on :func:`extended_grid` of ``frequency``
        (compute it once, draw many tests)."""
        f = np.asarray(frequency, dtype=float)
        G = _as_quantity(H, extended_grid(f), self.quantity)
        H1, coh = self.estimate(G, floor, rng)
        Hr = _as_quantity(H1, f, self.quantity, inverse=True)  # back to receptance for to_frfdata
        return to_frfdata(f, Hr, dofs, quantity=self.quantity, coherence=coh if self.coherence else None,
                          source=source, averages=self.averages if self.coherence else None)

    def floor_for(self, free: Structure | Sequence[Structure], dofs: Sequence[Sequence[str | DOF]],
                  frequency: np.ndarray) -> float:
        """The absolute response-noise floor: :attr:`response_noise` × the median driving-point |G| of the free
        state(s) over the lines (one structure and DOF list per separately measured substructure)."""
        frees = [free] if isinstance(free, Structure) else list(free)
        f = np.asarray(frequency, dtype=float)
        mags = []
        for st, d in zip(frees, dofs, strict=True):
            G = _as_quantity(st.receptance(f, d), f, self.quantity)
            mags.append(np.abs(np.diagonal(G, axis1=1, axis2=2)).ravel())
        return self.response_noise * float(np.median(np.concatenate(mags)))

    def measure_pair(self, structure: Structure, dofs: Sequence[str | DOF], frequency: np.ndarray,
                     rng: np.random.Generator) -> tuple[FRFData, FRFData]:
        """Connected and free state of one structure (grounded connections) measured with the same sensors."""
        free = structure.without_connections()
        floor = self.floor_for(free, [dofs], frequency)
        return (self.measure(structure, dofs, frequency, rng, floor, "shaker_conn"),
                self.measure(free, dofs, frequency, rng, floor, "shaker_free"))


def _cgauss(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Circular complex Gaussian, unit variance."""
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) * np.sqrt(0.5)


def _hann(X: np.ndarray, axis: int) -> np.ndarray:
    """The Hann kernel along ``axis`` (lines), dropping the two end lines that only feed it."""
    X = np.moveaxis(X, axis, -1)
    out = HANN_KERNEL[0] * X[..., :-2] + HANN_KERNEL[1] * X[..., 1:-1] + HANN_KERNEL[2] * X[..., 2:]
    return np.moveaxis(out, -1, axis) * np.sqrt(8.0 / 3.0)  # unit noise power after the window


def extended_grid(f: np.ndarray) -> np.ndarray:
    """The lines ``f`` (Hz, evenly spaced) plus one more at each end (the window's neighbours)."""
    if f.size < 2:
        raise ValueError("a shaker test needs at least two lines")
    df = float(f[1] - f[0])
    if df <= 0 or not np.allclose(np.diff(f), df, rtol=1e-6, atol=0.0):
        raise ValueError("a shaker test needs evenly spaced lines")
    lo = f[0] - df if f[0] - df > 0 else 0.5 * f[0]
    return np.concatenate([[lo], f, [f[-1] + df]])


def _as_quantity(H: np.ndarray, f: np.ndarray, quantity: str, inverse: bool = False) -> np.ndarray:
    w = 2.0 * np.pi * f[:, None, None]
    factor = {"receptance": 1.0, "mobility": 1j * w, "accelerance": -(w**2)}[quantity]
    return H / factor if inverse else H * factor
