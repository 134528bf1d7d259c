"""A simulated random shaker test: FRFs estimated the way a laboratory gets them (H1 from averaged frames).

:func:`frfid.simulate.add_noise` contaminates exact FRFs with noise proportional to |H|; a real H1 estimate does
not behave like that. Here each column of the FRF matrix is measured as in a roving-shaker test: a random force
at one reference DOF, ``averages`` frames, and per frame

    X_i = G_ij F + N_i          (response channel i, additive sensor noise N_i)
    F_meas = F + N_f            (force channel, additive sensor noise N_f)

The estimates are

    H1_ij = Σ X_i conj(F_meas) / Σ |F_meas|²,     γ²_ij = |Σ X_i conj(F_meas)|² / (Σ |X_i|² Σ |F_meas|²)

so that the errors behave like real H1: additive response noise (large relative error where |G| is small:
antiresonances, DOFs held by stiff connections), a bias low by the force noise-to-signal ratio, leakage near
lightly damped resonances, correlation between neighbouring lines, and coherence that is itself an estimate from
a finite number of averages. Two kinds of excitation:

- ``"periodic"`` (default; burst or periodic random): every frame holds whole periods, each line is an independent
  Gaussian, and the window acts as its line-domain kernel on the frame spectra (Hann ``[−1/4, 1/2, −1/4]``): no
  leakage without a window, the kernel's smoothing with one.
- ``"random"`` (continuous random noise): one long record of a stationary random force and its responses, cut
  into frames. The frames do not hold whole periods: a window's true (continuous) kernel leaks, and a rectangular
  window leaks without bound, as on a real analyser. The record is built in the frequency domain on lines
  ``averages`` times finer than the analysis lines (the exact FRFs are needed there, :meth:`ShakerTest.grid`).

The force spectrum is white or pink (power ∝ 1/f, normalised to unit mean power over the band); the sensors'
noise is white in either case, so with pink excitation the force noise-to-signal ratio grows with frequency.
Everything is vectorised over frames, lines and channels.

Example
-------
>>> from frfid.simulate import Structure, steel_bar
>>> s = Structure([steel_bar()]).ground("3Z+", 2e5, 40.0)
>>> test = ShakerTest(averages=29, response_noise=0.03)
>>> conn, free = test.measure_pair(s, ["3Z+", "11Z+"], np.linspace(5, 800, 1024), np.random.default_rng(1))
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from frfid.dof import DOF
from frfid.frf import FRFData
from frfid.simulate import Structure, to_frfdata
from frfid.windows import COSINE_SUMS, canonical, kernel, noise_gain, samples

HANN_KERNEL = kernel("hann")
"""A periodic Hann window in time is this three-point convolution of the frame's line spectrum."""
RANDOM_PAD = 24
"""Analysis lines simulated beyond each end of the band for continuous random excitation (a Hann window's
leakage from 24 lines away is below 1e-9 of a line's power)."""
EXCITATIONS = ("periodic", "random")
SPECTRA = ("white", "pink")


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
        Standard deviation of the force channel's (white) noise relative to the force's per line, averaged over
        the band: H1 comes out low by about its square (``10**(dB / 20)`` for a noise ``dB`` below the force).
    window
        ``"hann"``, ``"flattop"`` or ``"rect"`` (no window).
    quantity
        What the response sensors measure (``"receptance"``, ``"mobility"``, ``"accelerance"``): their noise is
        white in that quantity. The FRFs are returned as that quantity.
    coherence
        Attach the estimated coherence to the returned data (a file with function type 6 records); ``False``
        gives data as most UFF exports hold it.
    excitation
        ``"periodic"`` or ``"random"`` (see the module notes).
    spectrum
        ``"white"`` or ``"pink"`` force.
    states_window
        Write the window into the returned data (``FRFData.window``), as a file with dataset 1858 does; False
        leaves it unknown.
    """

    averages: int = 29
    response_noise: float = 0.03
    force_noise: float = 0.01
    window: str = "hann"
    quantity: str = "accelerance"
    coherence: bool = True
    excitation: str = "periodic"
    spectrum: str = "white"
    states_window: bool = True

    def __post_init__(self) -> None:
        if self.averages < 1:
            raise ValueError("averages must be at least 1")
        object.__setattr__(self, "window", canonical(self.window))
        if self.window not in COSINE_SUMS:
            raise ValueError(f"unknown window {self.window!r}")
        if self.quantity not in ("receptance", "mobility", "accelerance"):
            raise ValueError(f"unknown quantity {self.quantity!r}")
        if self.excitation not in EXCITATIONS:
            raise ValueError(f"unknown excitation {self.excitation!r}")
        if self.spectrum not in SPECTRA:
            raise ValueError(f"unknown force spectrum {self.spectrum!r}")

    @property
    def pad(self) -> int:
        """Analysis lines beyond each end of the band the exact FRFs are needed on."""
        return RANDOM_PAD if self.excitation == "random" else (kernel(self.window).size - 1) // 2

    def grid(self, frequency: np.ndarray) -> np.ndarray:
        """Where the exact FRFs are needed, Hz: the band's lines and :attr:`pad` more at each end (periodic), or
        ``averages`` lines per analysis line over the same span (random)."""
        f = np.asarray(frequency, dtype=float)
        if self.excitation == "periodic":
            return extended_grid(f, self.pad)
        df = _step(f)
        k0 = f[0] / df
        p = np.arange(-self.pad * self.averages, (f.size - 1 + self.pad) * self.averages + 1)
        return df * (k0 + p / self.averages)

    # ------------------------------------------------------------------ the measurement
    def estimate(self, G: np.ndarray, floor: float, rng: np.random.Generator,
                 frequency: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """H1 estimate and coherence of exact FRFs ``G`` given on :meth:`grid` of the band.

        Parameters
        ----------
        G
            Exact FRFs of the sensors' quantity on :meth:`grid`, ``(n_grid, m, m)`` (response, reference).
        floor
            Absolute standard deviation of the response channels' noise per line and frame (units of ``G`` for a
            unit-power force).
        rng
            Random generator.
        frequency
            The band's lines, Hz (needed for a pink force; default: white).

        Returns
        -------
        H1, coherence
            ``(n, m, m)`` each.
        """
        n = G.shape[0] - 2 * self.pad if self.excitation == "periodic" else \
            (G.shape[0] - 1) // self.averages + 1 - 2 * self.pad
        shape = self._force_shape(frequency, n)
        if self.excitation == "periodic":
            X, Fm = self._frames_periodic(G, floor, rng, shape)
        else:
            X, Fm = self._frames_random(G, floor, rng, shape, n)
        Sxf = np.einsum("rfli,rfl->lir", X, Fm.conj())
        Sff = np.sum(np.abs(Fm) ** 2, axis=1).T[:, None, :]  # (line, 1, reference)
        Sxx = np.sum(np.abs(X) ** 2, axis=1).transpose(1, 2, 0)  # (line, response, reference)
        H1 = Sxf / Sff
        coh = np.abs(Sxf) ** 2 / np.maximum(Sxx * Sff, 1e-300)
        return H1, np.clip(coh, 0.0, 1.0)

    def _force_shape(self, frequency: np.ndarray | None, n: int):
        """Force power per line over the band (mean 1) as a function of the line position, or None (white)."""
        if self.spectrum == "white":
            return None
        if frequency is None:
            raise ValueError("a pink force needs the band's frequencies")
        f = np.asarray(frequency, dtype=float)
        df = _step(f)
        mean = float(np.mean(1.0 / f))

        def power(line: np.ndarray) -> np.ndarray:  # line: position in analysis lines from the band's first
            return (1.0 / np.maximum(f[0] + line * df, f[0])) / mean  # flat below the band

        return power

    def _frames_periodic(self, G: np.ndarray, floor: float, rng: np.random.Generator,
                         shape) -> tuple[np.ndarray, np.ndarray]:
        """Windowed frame spectra of responses and measured force, ``(ref, frame, line, resp)`` and
        ``(ref, frame, line)``: every line independent, the window's kernel applied along lines."""
        n2, m, _ = G.shape
        dims = (m, self.averages, n2)  # (reference, frame, line)
        F = _cgauss(rng, dims)
        if shape is not None:
            F *= np.sqrt(shape(np.arange(n2) - self.pad))
        Nf = self.force_noise * _cgauss(rng, dims)
        X = np.einsum("lir,rfl->rfli", G, F) + floor * _cgauss(rng, (m, self.averages, n2, m))
        c = kernel(self.window) * noise_gain(self.window)  # unit noise power after the window
        return _convolve(X, c, axis=2), _convolve(F + Nf, c, axis=2)

    def _frames_random(self, G: np.ndarray, floor: float, rng: np.random.Generator, shape,
                       n: int) -> tuple[np.ndarray, np.ndarray]:
        """Windowed frame spectra of one long record of continuous random excitation cut into frames.

        The record is complex (positive frequencies only) and shifted to base band: its fine lines ``p``
        (``averages`` per analysis line) hold ``G F``; frame ``k``'s DFT line ``j`` is analysis line
        ``j − pad``. White sensor noise is added in time, with the power per analysis line of the periodic case.
        """
        M = self.averages
        n_fine, m, _ = G.shape
        span = n + 2 * self.pad
        N = _fft_size(span + 2 * self.pad)  # frame length: the band and a guard against wrap-around
        L = M * N
        F = np.zeros((m, L), complex)
        F[:, :n_fine] = _cgauss(rng, (m, n_fine))
        if shape is not None:
            F[:, :n_fine] *= np.sqrt(shape(np.arange(n_fine) / M - self.pad))[None, :]
        X = np.zeros((m, m, L), complex)  # (reference, response, fine line)
        X[:, :, :n_fine] = np.transpose(G, (2, 1, 0)) * F[:, None, :n_fine]
        scale = np.sqrt(L)  # unit force power per analysis line (Parseval over the record)
        f_t = np.fft.ifft(F, axis=-1) * scale
        x_t = np.fft.ifft(X, axis=-1) * scale
        f_t += self.force_noise * _cgauss(rng, f_t.shape)
        x_t += floor * _cgauss(rng, x_t.shape)
        w = samples(self.window, N) / np.sqrt(np.mean(samples(self.window, N) ** 2))
        fr = np.fft.fft(f_t.reshape(m, M, N) * w, axis=-1) / np.sqrt(N)
        xr = np.fft.fft(x_t.reshape(m, m, M, N) * w, axis=-1) / np.sqrt(N)
        sel = slice(self.pad, self.pad + n)
        return np.transpose(xr[..., sel], (0, 2, 3, 1)), fr[..., sel]

    def exact(self, structure: Structure, frequency: np.ndarray, dofs: Sequence[str | DOF]) -> np.ndarray:
        """The exact receptance of ``structure`` on :meth:`grid` of ``frequency`` (0 at grid points at or below
        0 Hz, where a complex base-band record has no content)."""
        g = self.grid(frequency)
        H = np.zeros((g.size, len(dofs), len(dofs)), complex)
        pos = g > 0
        H[pos] = structure.receptance(g[pos], dofs)
        return H

    def measure(self, structure: Structure, dofs: Sequence[str | DOF], frequency: np.ndarray,
                rng: np.random.Generator, floor: float, source: str = "<shaker>") -> FRFData:
        """Measure ``structure`` at ``dofs`` on ``frequency`` (Hz, evenly spaced) with an absolute noise floor.

        ``floor`` is in the sensors' quantity per unit force (SI); see :meth:`floor_for`.
        """
        f = np.asarray(frequency, dtype=float)
        return self.measure_receptance(self.exact(structure, f, dofs), f, dofs, rng, floor, source)

    def measure_receptance(self, H: np.ndarray, frequency: np.ndarray, dofs: Sequence[str | DOF],
                           rng: np.random.Generator, floor: float, source: str = "<shaker>",
                           repeats: int = 1) -> FRFData:
        """Like :meth:`measure`, from the exact receptance ``H`` (m/N) on :meth:`grid` of ``frequency`` (compute it
        once, draw many tests). ``repeats > 1``: that many independent tests of the same set-up, their mean as
        the FRFs and each test kept in ``FRFData.records`` (repeated runs of one file)."""
        f = np.asarray(frequency, dtype=float)
        g = self.grid(f)
        G = np.where((g > 0)[:, None, None], _as_quantity(H, np.abs(g), self.quantity), 0.0)
        runs = [self.estimate(G, floor, rng, f) for _ in range(max(int(repeats), 1))]
        H1 = np.mean([r[0] for r in runs], axis=0)
        coh = runs[0][1] if len(runs) == 1 else None  # the coherence of one run's frames
        Hr = _as_quantity(H1, f, self.quantity, inverse=True)  # back to receptance for to_frfdata
        out = to_frfdata(f, Hr, dofs, quantity=self.quantity, coherence=coh if self.coherence else None,
                         source=source, averages=self.averages if self.coherence or self.states_window else None,
                         window=self.window if self.states_window else None)
        if len(runs) > 1:
            recs = np.stack([_as_quantity(r[0], f, self.quantity, inverse=True) for r in runs])
            out = replace(out, records=_records(recs, f, dofs, self.quantity))
        return out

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


def _records(recs: np.ndarray, f: np.ndarray, dofs: Sequence[str | DOF], quantity: str) -> np.ndarray:
    """Each run's FRFs in SI ``quantity``, ``(runs, n, m, m)``, from receptances ``(runs, n, m, m)``."""
    return np.stack([to_frfdata(f, r, dofs, quantity=quantity).values for r in recs])


def _cgauss(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Circular complex Gaussian, unit variance."""
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) * np.sqrt(0.5)


def _convolve(X: np.ndarray, c: np.ndarray, axis: int) -> np.ndarray:
    """The kernel ``c`` (``2J + 1`` taps) along ``axis`` (lines), dropping the ``J`` end lines at each side that
    only feed it."""
    X = np.moveaxis(X, axis, -1)
    J = (c.size - 1) // 2
    n = X.shape[-1] - 2 * J
    out = sum(c[j] * X[..., j:j + n] for j in range(c.size))
    return np.moveaxis(out, -1, axis)


def _hann(X: np.ndarray, axis: int) -> np.ndarray:
    """The Hann kernel along ``axis`` (lines), dropping the two end lines that only feed it."""
    return _convolve(X, HANN_KERNEL * noise_gain("hann"), axis)


def _fft_size(n: int) -> int:
    """The smallest ``2^a 3^b`` not below ``n``."""
    best = 1 << max(int(np.ceil(np.log2(max(n, 1)))), 0)
    p3 = 1
    while p3 < best:
        p2 = p3
        while p2 < n:
            p2 *= 2
        best = min(best, p2)
        p3 *= 3
    return best


def _step(f: np.ndarray) -> float:
    if f.size < 2:
        raise ValueError("a shaker test needs at least two lines")
    df = float(f[1] - f[0])
    if df <= 0 or not np.allclose(np.diff(f), df, rtol=1e-6, atol=0.0):
        raise ValueError("a shaker test needs evenly spaced lines")
    return df


def extended_grid(f: np.ndarray, pad: int = 1) -> np.ndarray:
    """The lines ``f`` (Hz, evenly spaced) plus ``pad`` more at each end (the window's neighbours; a line below
    0 Hz is replaced by one at a fraction of the first line)."""
    f = np.asarray(f, dtype=float)
    df = _step(f)
    lo = f[0] - df * np.arange(pad, 0, -1)
    lo = np.where(lo > 0, lo, f[0] * 0.5 ** np.arange(pad, 0, -1))
    return np.concatenate([lo, f, f[-1] + df * np.arange(1, pad + 1)])


def _as_quantity(H: np.ndarray, f: np.ndarray, quantity: str, inverse: bool = False) -> np.ndarray:
    w = 2.0 * np.pi * f[:, None, None]
    factor = {"receptance": 1.0, "mobility": 1j * w, "accelerance": -(w**2)}[quantity]
    return H / factor if inverse else H * factor
