"""The FRF data model: a frequency axis in Hz, DOFs, and stacked complex FRFs ``[n_lines, n_resp, n_ref]``.

Every reader returns an :class:`FRFData` in SI units; everything downstream works on it. Unmeasured
response/reference pairs are NaN.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from frfid.dof import DOF, parse_dof
from frfid.errors import InputError
from frfid.units import SI_RECEPTANCE, Units
from frfid.windows import WINDOW_NAMES, canonical

Quantity = Literal["receptance", "mobility", "accelerance"]
QUANTITIES: tuple[str, ...] = ("receptance", "mobility", "accelerance")

GRID_RTOL = 2e-5
"""Relative tolerance for frequency grids: UFF stores abscissa start and step with 6 significant digits."""
MAX_FREQUENCY_HZ = 1e9
"""Highest frequency line accepted: structural FRFs end far below; beyond it a file is corrupt (or not in Hz)."""
FRF_MAGNITUDE_RANGE = (1e-30, 1e20)
"""Accepted non-zero |FRF| in SI units: some 15 orders of magnitude beyond any measured receptance, mobility or
accelerance on each side, and narrow enough that inverting and squaring FRFs (the engine does both) cannot
overflow."""
CHECK_CHUNK = 1 << 18
"""Complex values (4 MiB) :class:`FRFData` checks at a time (its checks' temporaries stay this small)."""
COHERENCE_TOL = 1e-6
"""Coherence may exceed [0, 1] by this much (round-off in the file); it is then clipped."""



def receptance_factor(quantity: str, frequency: np.ndarray) -> np.ndarray:
    """Per line, the factor that turns ``quantity`` into receptance: 1, ``1/(jω)`` (mobility) or ``−1/ω²``
    (accelerance), complex ``(n_lines,)``; ``frequency`` in Hz (inf/nan at 0 Hz for the latter two)."""
    w = 2.0 * np.pi * np.asarray(frequency, dtype=float)
    if quantity == "receptance":
        return np.ones(w.shape, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (-1.0 / w**2 if quantity == "accelerance" else 1.0 / (1j * w)).astype(complex)

@dataclass
class FRFData:
    """Measured FRFs of one structure state.

    Attributes
    ----------
    frequency
        Frequency lines, Hz, float64, strictly increasing, shape ``(n_lines,)``.
    values
        Complex FRFs in SI units, shape ``(n_lines, n_resp, n_ref)``; NaN where a pair was not measured.
    responses, references
        Response and reference DOFs (positive directions), one per row / column of ``values``.
    quantity
        ``"receptance"`` (m/N), ``"mobility"`` (m/s/N) or ``"accelerance"`` (m/s^2/N).
    units
        The file's units (``values`` are already converted to SI).
    coherence
        Optional ordinary coherence, real in [0, 1], same shape as ``values``; NaN where absent.
    source
        File the data came from (for messages).
    format
        Format name (``"uff58"``, ``"uff58b"``, ``"frfid-hdf5"``, ``"matlab-v7.3"``, ``"hdf5"``, ``"memory"``).
    notices
        Things the reader or a conversion did that a user should know.
    averages
        Number of averages behind the FRF estimate, when the file says.
    function_types
        Counts of the UFF function types the reader found.
    variance
        Optional noise variance of each entry, ``E|δH_ij|²``, real ≥ 0, same shape as ``values`` and in the
        same SI units squared (e.g. (m/N)², (rad/(N·m))²); NaN where not known. Entries are taken as
        independent of one another: this is the diagonal of the covariance of ``vec(values)`` per line. Set by
        transformations that know it (:func:`frfid.vpt.transformation` propagates the measured channels' noise
        into the virtual-point FRFs); readers leave it None.
    window
        Analysis window of the FRF estimate when the file says (``"hann"``, ``"flattop"``, ``"rect"`` — none, or a
        leakage-free excitation —, ``"exponential"``); None: not stated (:mod:`frfid.windows`).
    window_tau
        Time constant of an exponential window, s (``w(t) = e^{−t/τ}``).
    records
        Repeated measurements of the same pairs (repeated runs or impacts): every record's FRFs in SI units and the
        same quantity, ``(R, n_lines, n_resp, n_ref)``, NaN where ``values`` is; ``values`` holds their mean. None:
        one measurement.
    metadata
        What the file says about the test, as text (key → value): a UFF file's header (dataset 151: model,
        description, program, dates) and the ID lines its FRF records share, an HDF5 file's root attributes
        (:mod:`frfid.io.uff.meta`, :mod:`frfid.io.h5meta`). Reports carry it under ``inputs`` for
        traceability; nothing is computed from it.

    Notes
    -----
    ``variance`` follows ``values`` through every operation here: :meth:`select_lines` takes the same lines,
    :meth:`to_receptance` multiplies it by ``|factor|²`` (``1/ω²`` for mobility, ``1/ω⁴`` for accelerance),
    :func:`block_diagonal` puts 0 in the cross terms between substructures (exact zeros have no noise) and NaN
    for a dataset that carries none when another does.
    """

    frequency: np.ndarray
    values: np.ndarray
    responses: tuple[DOF, ...]
    references: tuple[DOF, ...]
    quantity: str = "receptance"
    units: Units = SI_RECEPTANCE
    coherence: np.ndarray | None = None
    source: str = "<memory>"
    format: str = "memory"
    notices: list[str] = field(default_factory=list)
    averages: int | None = None
    function_types: dict[str, int] = field(default_factory=dict)
    variance: np.ndarray | None = None
    window: str | None = None
    window_tau: float | None = None
    records: np.ndarray | None = None
    metadata: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.frequency = np.asarray(self.frequency, dtype=np.float64)
        self.values = np.asarray(self.values, dtype=np.complex128)
        self.responses = tuple(parse_dof(d) for d in self.responses)
        self.references = tuple(parse_dof(d) for d in self.references)
        f, v = self.frequency, self.values
        if f.ndim != 1 or f.size == 0:
            raise InputError("frequency axis must be a non-empty 1-D array", self.source)
        if not np.all(np.isfinite(f)):
            raise InputError("frequency axis has non-finite values", self.source)
        if f.size > 1 and not np.all(np.diff(f) > 0):
            raise InputError("frequency axis is not strictly increasing", self.source)
        if f[0] < 0:
            raise InputError(f"frequency axis starts below 0 Hz ({f[0]:g} Hz)", self.source)
        if v.ndim != 3 or v.shape != (f.size, len(self.responses), len(self.references)):
            raise InputError(
                f"FRF array has shape {v.shape}, expected ({f.size}, {len(self.responses)}, "
                f"{len(self.references)}) for the frequency lines, responses and references", self.source)
        check_quantity(self.quantity, self.source)
        if len(set(self.responses)) != len(self.responses) or len(set(self.references)) != len(self.references):
            raise InputError("a response or reference DOF appears twice", self.source)
        if f[-1] > MAX_FREQUENCY_HZ:
            raise InputError(f"frequency axis reaches {f[-1]:.6g} Hz, above {MAX_FREQUENCY_HZ:g} Hz: not the "
                             "frequency axis of a structural FRF (corrupt data or wrong units)", self.source)
        nan = self._check_values_chunked(v, f.size)
        if self.coherence is not None:
            self.coherence = np.asarray(self.coherence, dtype=np.float64)
            if self.coherence.shape != v.shape:
                raise InputError(f"coherence has shape {self.coherence.shape}, FRFs {v.shape}", self.source)
            c = self.coherence
            if np.isinf(c).any():
                raise InputError("coherence values contain infinities", self.source)
            self.coherence = checked_coherence(c, self.source)
        if self.variance is not None:
            self._check_variance()
        self._check_window()
        if self.records is not None:
            self._check_records(nan)

    def _check_values_chunked(self, v: np.ndarray, n: int) -> np.ndarray:
        """Infinities, all-NaN, partly-NaN pairs and magnitudes, checked :data:`CHECK_CHUNK` values at a time.

        Returns the ``(n_resp, n_ref)`` mask of pairs NaN on every line (:meth:`_check_records` uses it).

        Notes
        -----
        Checked on the whole array at once, the temporaries (the NaN mask, the measured values copied out, their
        magnitudes) took 2.5 times the FRF array again: 2.3 GB on top of a 0.92 GB array at 24 DOFs x 100,000
        lines. By chunks of lines they take a few MB, and the checks and their messages are the same.
        """
        pairs = max(1, v.shape[1] * v.shape[2])
        step = max(1, CHECK_CHUNK // pairs)
        any_nan = np.zeros(v.shape[1:], dtype=bool)
        all_nan = np.ones(v.shape[1:], dtype=bool)
        lo_hi = [np.inf, 0.0]
        for a in range(0, n, step):
            part = v[a:a + step]
            nan = np.isnan(part)
            if (~np.isfinite(part) & ~nan).any():
                raise InputError("FRF values contain infinities", self.source)
            any_nan |= nan.any(axis=0)
            all_nan &= nan.all(axis=0)
            mag = np.abs(part[~nan])
            mag = mag[mag > 0]  # exact zeros are legitimate (cross terms between separate substructures)
            if mag.size:
                lo_hi = [min(lo_hi[0], float(mag.min())), max(lo_hi[1], float(mag.max()))]
        if all_nan.all():
            raise InputError("every FRF value is NaN: no response/reference pair was measured", self.source)
        partial = any_nan & ~all_nan
        if partial.any():
            i, j = (int(k) for k in np.argwhere(partial)[0])
            raise InputError(f"response/reference pair {self.responses[i].name}/{self.references[j].name} is NaN on "
                             f"{int(np.isnan(v[:, i, j]).sum())} of {n} lines only: NaN marks a pair that was not "
                             "measured at all", self.source)
        self._check_magnitudes(np.asarray([lo_hi[0], lo_hi[1]]) if lo_hi[1] > 0 else np.empty(0))
        return all_nan

    def _check_window(self) -> None:
        """A window frfid knows, and an exponential window's time constant (positive, finite, seconds)."""
        if self.window is None:
            return
        self.window = canonical(self.window)
        if self.window not in WINDOW_NAMES:
            raise InputError(f"unknown analysis window {self.window!r} (expected one of {', '.join(WINDOW_NAMES)})",
                             self.source)
        if self.window == "exponential":
            tau = self.window_tau
            if tau is None or not (np.isfinite(tau) and tau > 0):
                raise InputError("an exponential window needs its time constant (a positive number of seconds)",
                                 self.source)

    def _check_records(self, nan: np.ndarray) -> None:
        """Repeated records: one more axis than ``values``, the same pairs measured, finite, at least two."""
        r = np.asarray(self.records, dtype=np.complex128)
        if r.ndim != 4 or r.shape[1:] != self.values.shape or r.shape[0] < 2:
            want = ", ".join(map(str, self.values.shape))
            raise InputError(f"repeated records have shape {r.shape}, expected (runs >= 2, {want})", self.source)
        if (np.isnan(r) != nan[None, None]).any() or (~np.isfinite(r[:, :, ~nan])).any():
            raise InputError("repeated records are not finite on every measured pair, or measure other pairs",
                             self.source)
        self.records = r

    @property
    def n_records(self) -> int:
        """Number of repeated measurements behind ``values`` (1 without ``records``)."""
        return 1 if self.records is None else int(self.records.shape[0])

    def _check_variance(self) -> None:
        var = np.asarray(self.variance, dtype=np.float64)
        if var.shape != self.values.shape:
            raise InputError(f"variance has shape {var.shape}, FRFs {self.values.shape}", self.source)
        fin = var[~np.isnan(var)]
        if np.isinf(fin).any() or (fin.size and fin.min() < 0.0):
            raise InputError("variance values must be finite and ≥ 0 (NaN where not known)", self.source)
        self.variance = var

    def _check_magnitudes(self, measured: np.ndarray) -> None:
        """Refuse FRF magnitudes no structure has: they come from corrupt data (e.g. byte-swapped doubles)."""
        mag = np.abs(measured)
        mag = mag[mag > 0]  # exact zeros are legitimate (cross terms between separate substructures)
        if not mag.size:
            return
        lo, hi = FRF_MAGNITUDE_RANGE
        small, large = float(mag.min()), float(mag.max())
        if small < lo or large > hi:
            worst = large if large > hi else small
            raise InputError(f"FRF magnitude {worst:.3g} is outside {lo:g} … {hi:g} (SI): not a physical FRF "
                             "(corrupt data or wrong units)", self.source)

    # ------------------------------------------------------------------ description
    @property
    def n_lines(self) -> int:
        return int(self.frequency.size)

    @property
    def dofs(self) -> tuple[DOF, ...]:
        """All DOFs that appear as response or reference, in order of first appearance."""
        seen: dict[DOF, None] = {}
        for d in (*self.responses, *self.references):
            seen.setdefault(d, None)
        return tuple(seen)

    @property
    def measured(self) -> np.ndarray:
        """Boolean ``(n_resp, n_ref)``: which pairs were measured (not NaN on any line)."""
        return ~np.isnan(self.values).any(axis=0)

    @property
    def omega(self) -> np.ndarray:
        """Angular frequency, rad/s."""
        return 2.0 * np.pi * self.frequency

    def describe_grid(self) -> str:
        f = self.frequency
        if f.size > 1:
            return f"{f[0]:.6g}–{f[-1]:.6g} Hz, {f.size} lines, step {np.median(np.diff(f)):.6g} Hz"
        return f"{f[0]:.6g} Hz, 1 line"

    # ------------------------------------------------------------------ conversions
    def to_receptance(self) -> FRFData:
        """Receptance (m/N) from accelerance (÷ −ω²) or mobility (÷ jω); 0 Hz lines are dropped with a notice."""
        if self.quantity == "receptance":
            return self
        data = self
        notices = list(self.notices)
        if self.frequency[0] <= 0.0:
            keep = self.frequency > 0.0
            notices.append(f"dropped {int((~keep).sum())} line(s) at 0 Hz: {self.quantity} cannot be converted "
                           "to receptance there")
            data = self.select_lines(keep)
            if data.n_lines == 0:
                raise InputError("no line left after dropping 0 Hz", self.source)
        factor = receptance_factor(self.quantity, data.frequency)[:, None, None]
        var = None if data.variance is None else data.variance * np.abs(factor) ** 2
        recs = None if data.records is None else data.records * factor[None]
        return replace(data, values=data.values * factor, quantity="receptance", notices=notices, variance=var,
                       records=recs)

    def select_lines(self, mask_or_index: np.ndarray) -> FRFData:
        """A copy restricted to some frequency lines (boolean mask or index array)."""
        idx = np.asarray(mask_or_index)
        coh = None if self.coherence is None else self.coherence[idx]
        var = None if self.variance is None else self.variance[idx]
        recs = None if self.records is None else self.records[:, idx]
        return replace(self, frequency=self.frequency[idx], values=self.values[idx], coherence=coh,
                       notices=list(self.notices), variance=var, records=recs)

    def select_dofs(self, dofs: Sequence[DOF | str]) -> FRFData:
        """A copy restricted to the responses and references among ``dofs`` (file order kept; DOFs of ``dofs``
        the data do not hold are passed over): what a reader that reads only these DOFs' datasets returns
        (:func:`frfid.io.read`'s ``dofs``).

        Raises
        ------
        InputError
            No response or no reference left.
        """
        keep = {parse_dof(d) for d in dofs}
        rows = [i for i, d in enumerate(self.responses) if d in keep]
        cols = [j for j, d in enumerate(self.references) if d in keep]
        if not rows or not cols:
            raise InputError(no_dof_message(keep, self.dofs), self.source)
        ix = np.ix_(range(self.n_lines), rows, cols)

        def take(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[ix]

        recs = None if self.records is None else self.records[:, ix[0], ix[1], ix[2]]
        return replace(self, values=self.values[ix], responses=tuple(self.responses[i] for i in rows),
                       references=tuple(self.references[j] for j in cols), coherence=take(self.coherence),
                       variance=take(self.variance), records=recs, notices=list(self.notices))

    def header(self) -> FRFHeader:
        """What a header-only scan of the file reports (:class:`FRFHeader`), from the data themselves."""
        return FRFHeader(self.frequency, self.responses, self.references, self.measured, self.quantity, self.units,
                         self.coherence is not None and bool(np.isfinite(self.coherence).any()), self.source,
                         self.format, list(self.notices), self.averages, dict(self.function_types), self.window,
                         self.window_tau, self.n_records, metadata=dict(self.metadata))

    def select_band(self, fmin: float, fmax: float) -> FRFData:
        """A copy with the lines in ``[fmin, fmax]`` Hz."""
        return self.select_lines((self.frequency >= fmin) & (self.frequency <= fmax))

    # ------------------------------------------------------------------ matrices
    def matrix(self, dofs: Sequence[DOF | str], *, coherence: bool = False,
               variance: bool = False) -> tuple[np.ndarray, list[str]]:
        """Square FRF matrix over ``dofs``, shape ``(n_lines, m, m)``.

        Where only one of H_ij and H_ji was measured, the other is filled by reciprocity and a notice is
        returned.

        Parameters
        ----------
        dofs
            The DOF set (rows and columns, in order).
        coherence
            Return the coherence matrix instead of the FRFs (NaN where the file has none).
        variance
            Return the entries' noise variances instead of the FRFs (NaN where not known); an entry filled by
            reciprocity takes the variance of the entry it was filled from.

        Returns
        -------
        matrix, notices

        Raises
        ------
        InputError
            Naming the response/reference pairs that were measured neither way.
        """
        src = self.coherence if coherence else self.variance if variance else self.values
        if src is None:
            src = np.full(self.values.shape, np.nan)
        rows, cols, filled = self.matrix_index(dofs)
        notices = []
        if filled and not coherence and not variance:
            notices.append(f"{self.source}: filled {', '.join(filled)} by reciprocity (H_ij = H_ji)")
        flat = rows * src.shape[2] + cols
        return np.take(src.reshape(src.shape[0], -1), flat, axis=1), notices  # C-contiguous, as the engine expects

    def matrix_index(self, dofs: Sequence[DOF | str]) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """Where :meth:`matrix` takes each entry from: ``values[:, rows, cols]`` is the matrix over ``dofs``.

        Returns
        -------
        rows, cols, filled
            Integer ``(m, m)`` response and reference indices, and the ``resp/ref`` names of the entries filled
            by reciprocity (H_ij = H_ji).

        Raises
        ------
        InputError
            Naming the response/reference pairs that were measured neither way.
        """
        dofs = [parse_dof(d) for d in dofs]
        resp = {d: i for i, d in enumerate(self.responses)}
        ref = {d: j for j, d in enumerate(self.references)}
        measured = self.measured
        m = len(dofs)
        rows = np.zeros((m, m), dtype=np.intp)
        cols = np.zeros((m, m), dtype=np.intp)
        missing: list[str] = []
        filled: list[str] = []
        for a, da in enumerate(dofs):
            for b, db in enumerate(dofs):
                i, j = resp.get(da), ref.get(db)
                if i is not None and j is not None and measured[i, j]:
                    rows[a, b], cols[a, b] = i, j
                    continue
                i, j = resp.get(db), ref.get(da)
                if i is not None and j is not None and measured[i, j]:
                    rows[a, b], cols[a, b] = i, j
                    filled.append(f"{da.name}/{db.name}")
                    continue
                missing.append(f"{da.name}/{db.name}")
        if missing:
            raise InputError(
                f"cannot complete the FRF matrix over {', '.join(d.name for d in dofs)}: response/reference "
                f"pair(s) {', '.join(missing)} measured neither way", self.source)
        return rows, cols, filled


# ---------------------------------------------------------------------- grids and assembly
@dataclass
class FRFHeader:
    """What a file says about its FRFs without their values: the metadata of an :class:`FRFData`, from a
    header-only scan (:func:`frfid.io.read_header`) or from the data (:meth:`FRFData.header`).

    Attributes
    ----------
    frequency
        Frequency lines, Hz (from the headers' start and step; from the first dataset's abscissa when spacing is
        uneven).
    responses, references
        As in :class:`FRFData`.
    measured
        Boolean ``(n_resp, n_ref)``: the pairs the file holds.
    quantity, units, source, format, notices, averages, function_types, window, window_tau
        As in :class:`FRFData` (``notices``: the ones the headers give; reading the values may add some).
    coherence
        True when the file holds coherence for at least one measured pair.
    n_records
        Repeated runs of every pair (1: one measurement).
    datasets
        Per dataset read (UFF: 1-based position ``number``, ``response``, ``reference``, ``function_type``,
        ``id_lines``: records 1-5 as written, the date line among them), for the report's metadata; empty when
        the format has no per-dataset headers.
    """

    frequency: np.ndarray
    responses: tuple[DOF, ...]
    references: tuple[DOF, ...]
    measured: np.ndarray
    quantity: str
    units: Units
    coherence: bool
    source: str
    format: str
    notices: list[str] = field(default_factory=list)
    averages: int | None = None
    function_types: dict[str, int] = field(default_factory=dict)
    window: str | None = None
    window_tau: float | None = None
    n_records: int = 1
    datasets: list[dict] = field(default_factory=list)
    metadata: dict[str, str] = field(default_factory=dict)
    """The file's test metadata, as :attr:`FRFData.metadata` (UFF: dataset 151, the ID lines the records share)."""

    @property
    def n_lines(self) -> int:
        return int(self.frequency.size)

    @property
    def dofs(self) -> tuple[DOF, ...]:
        """All DOFs that appear as response or reference, in order of first appearance."""
        return tuple(dict.fromkeys((*self.responses, *self.references)))


def no_dof_message(keep: set[DOF], held: Sequence[DOF]) -> str:
    """The error of a DOF selection that leaves no response or no reference of a file."""
    return (f"none of the DOFs selected ({', '.join(sorted(d.name for d in keep))}) is measured here as a response "
            f"and a reference (the file holds {', '.join(d.name for d in held)})")


def same_grid(a: FRFData, b: FRFData) -> bool:
    """True when two datasets share a frequency grid within UFF's abscissa precision."""
    if a.n_lines != b.n_lines:
        return False
    fa, fb = a.frequency, b.frequency
    step = float(np.median(np.diff(fa))) if fa.size > 1 else max(abs(fa[0]), 1.0)
    return bool(np.allclose(fa, fb, rtol=GRID_RTOL, atol=GRID_RTOL * step))


def check_same_grid(a: FRFData, b: FRFData) -> None:
    """Raise :class:`InputError` naming both grids if they differ."""
    if not same_grid(a, b):
        shared = common_lines(a, b)[0].size
        if shared >= 3:  # enough for an estimate (pipeline.MIN_SHARED_LINES)
            hint = f"use --common-lines to keep the {shared} lines both share"
        elif a.frequency[0] <= b.frequency[-1] and b.frequency[0] <= a.frequency[-1]:
            hint = (f"they share only {shared} line(s), too few to identify on: export both states on one "
                    "frequency grid")
        else:
            hint = "their frequency ranges do not overlap: are these two states of the same test?"
        raise InputError(f"frequency grid differs from {b.source}: {a.describe_grid()} here, "
                         f"{b.describe_grid()} there ({hint})", a.source)


def common_lines(a: FRFData, b: FRFData) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the lines two datasets share (within grid tolerance), as ``(index_a, index_b)``."""
    fa, fb = a.frequency, b.frequency
    step = min(np.median(np.diff(fa)) if fa.size > 1 else 1.0, np.median(np.diff(fb)) if fb.size > 1 else 1.0)
    j = np.clip(np.searchsorted(fb, fa), 0, fb.size - 1)
    jm = np.clip(j - 1, 0, fb.size - 1)
    pick = np.where(np.abs(fb[jm] - fa) < np.abs(fb[j] - fa), jm, j)
    ok = np.abs(fb[pick] - fa) <= GRID_RTOL * np.maximum(np.abs(fa), step)
    return np.nonzero(ok)[0], pick[ok]


def block_diagonal(datasets: Sequence[FRFData]) -> FRFData:
    """Join separately measured substructures into one dataset; cross terms between them are exactly 0.

    All datasets must share a frequency grid and quantity and have disjoint DOFs.
    """
    if len(datasets) == 1:
        return datasets[0]
    first = datasets[0]
    seen: dict[DOF, str] = {}
    for ds in datasets:
        if ds.quantity != first.quantity:
            raise InputError(f"quantity is {ds.quantity}, but {first.source} holds {first.quantity}", ds.source)
        check_same_grid(ds, first)
        for d in ds.dofs:
            if d in seen:
                raise InputError(f"DOF {d.name} is also in {seen[d]}: substructures measured separately must "
                                 "have distinct DOFs", ds.source)
            seen[d] = ds.source
    responses = tuple(d for ds in datasets for d in ds.responses)
    references = tuple(d for ds in datasets for d in ds.references)
    n = first.n_lines
    values = np.zeros((n, len(responses), len(references)), dtype=np.complex128)
    any_coh = any(ds.coherence is not None for ds in datasets)
    coh = np.full(values.shape, np.nan) if any_coh else None
    var = np.zeros(values.shape) if any(ds.variance is not None for ds in datasets) else None
    r0 = c0 = 0
    for ds in datasets:
        nr, nc = len(ds.responses), len(ds.references)
        values[:, r0:r0 + nr, c0:c0 + nc] = ds.values
        if coh is not None and ds.coherence is not None:
            coh[:, r0:r0 + nr, c0:c0 + nc] = ds.coherence
        if var is not None:
            var[:, r0:r0 + nr, c0:c0 + nc] = np.nan if ds.variance is None else ds.variance
        r0, c0 = r0 + nr, c0 + nc
    notices = [n_ for ds in datasets for n_ in ds.notices]
    runs = {ds.n_records for ds in datasets}
    records = None
    if len(runs) == 1 and first.records is not None:  # every substructure repeated as often: join the records
        records = np.zeros((first.n_records, *values.shape), dtype=np.complex128)
        r0 = c0 = 0
        for ds in datasets:
            nr, nc = len(ds.responses), len(ds.references)
            records[:, :, r0:r0 + nr, c0:c0 + nc] = ds.records
            r0, c0 = r0 + nr, c0 + nc
    windows = {(ds.window, ds.window_tau) for ds in datasets}
    window, tau = windows.pop() if len(windows) == 1 else (None, None)
    return FRFData(first.frequency, values, responses, references, first.quantity, first.units, coh,
                   " + ".join(ds.source for ds in datasets), first.format, notices,
                   min((ds.averages for ds in datasets if ds.averages), default=None), variance=var, window=window,
                   window_tau=tau, records=records)


# ---------------------------------------------------------------------- what every reader checks the same way
QUANTITY_SYNONYMS: dict[str, str] = {"inertance": "accelerance", "compliance": "receptance",
                                     "dynamic compliance": "receptance"}
"""Other names for the quantities that mean exactly the same thing."""


def check_quantity(quantity: str, source: str | None) -> str:
    """``quantity`` when it is one of :data:`QUANTITIES` (exactly as spelt there), else :class:`InputError`."""
    if quantity not in QUANTITIES:
        raise InputError(f"unknown quantity {quantity!r} (expected one of {', '.join(QUANTITIES)})", source)
    return quantity


def normalize_quantity(text: str, path: str | None, where: str = "") -> str:
    """``"receptance"``, ``"mobility"`` or ``"accelerance"`` from a name a file or a user gives.

    Parameters
    ----------
    text
        The name: case and runs of blanks do not matter, :data:`QUANTITY_SYNONYMS` are allowed.
    path
        The file concerned (for the message).
    where
        What gave the name, as the start of the message (e.g. ``"--quantity: "``).

    Raises
    ------
    InputError
        When the name is none of these.
    """
    q = " ".join(str(text).strip().lower().split())
    q = QUANTITY_SYNONYMS.get(q, q)
    if q not in QUANTITIES:
        raise InputError(f"{where}unknown quantity {text!r} (expected receptance, mobility or accelerance)", path)
    return q


def checked_coherence(values: np.ndarray, source: str | None, where: str = "") -> np.ndarray:
    """Coherence values (float64, NaN where absent) within [0, 1], round-off beyond clipped.

    Parameters
    ----------
    values
        Real coherence, any shape.
    source
        The file concerned (for the message).
    where
        Which record of the file, as the start of the message (e.g. ``"dataset 7: "``).

    Returns
    -------
    numpy.ndarray
        ``values`` themselves when every finite one is in [0, 1]; else a copy with the values beyond the range
        by at most :data:`COHERENCE_TOL` clipped to it (NaN kept).

    Raises
    ------
    InputError
        When a value lies further outside [0, 1]: not a coherence (the message gives the smallest and largest).
    """
    c = np.asarray(values, dtype=np.float64)
    fin = c[~np.isnan(c)]
    if fin.size and (fin.min() < -COHERENCE_TOL or fin.max() > 1.0 + COHERENCE_TOL):
        raise InputError(f"{where}coherence outside [0, 1] ({fin.min():g} … {fin.max():g})", source)
    if fin.size and (fin.min() < 0.0 or fin.max() > 1.0):
        return np.where(np.isnan(c), c, np.clip(c, 0.0, 1.0))
    return c


def with_repeats(base: FRFData, others: Sequence[FRFData]) -> FRFData:
    """``base`` with further runs of the same measurement joined as its records (``FRFData.records``): the FRFs
    become the runs' mean. Every run must hold the same pairs on the same lines, in the same quantity.

    Raises
    ------
    InputError
        A run with other DOFs, pairs, lines or quantity than ``base`` (naming that run's file).
    """
    runs = [base.records[r] for r in range(base.n_records)] if base.records is not None else [base.values]
    for o in others:
        if o.quantity != base.quantity:
            raise InputError(f"a repeated run holds {o.quantity}, {base.source} {base.quantity}", o.source)
        check_same_grid(o, base)
        if set(o.responses) != set(base.responses) or set(o.references) != set(base.references):
            raise InputError(f"a repeated run must measure the DOFs of {base.source} "
                             f"({', '.join(d.name for d in base.dofs)})", o.source)
        rows = [o.responses.index(d) for d in base.responses]
        cols = [o.references.index(d) for d in base.references]
        recs = o.records if o.records is not None else o.values[None]
        for r in recs:
            v = r[:, rows][:, :, cols]
            if not np.array_equal(np.isnan(v), np.isnan(base.values)):
                raise InputError(f"a repeated run must measure the same response/reference pairs as {base.source}",
                                 o.source)
            runs.append(v)
    records = np.stack(runs)
    notices = [*base.notices, f"{base.source}: {records.shape[0]} runs of the measurement: their mean is used, their "
                              "scatter gives the noise"]
    return replace(base, values=records.mean(axis=0), records=records, notices=notices)
