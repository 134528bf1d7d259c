"""Inputs of an identification: the states aligned on common lines, the DOF sets chosen."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from frfid.dof import DOF
from frfid.engine.connections import Connection
from frfid.errors import InputError
from frfid.frf import FRFData, block_diagonal, check_same_grid, common_lines


@dataclass
class State:
    """One measured state, aligned to the common lines."""

    datasets: list[FRFData]
    index: list[np.ndarray]  # line indices into each dataset, aligned
    source: str
    gains: list[np.ndarray | None] | None = None
    """Per dataset, a factor on each line and reference column, ``(n_lines, n_ref)`` (the H1 force-noise
    correction, :mod:`frfid.engine.h1bias`), or None."""
    smoothing: list[float] | None = None
    """Per dataset, the coefficient ``s`` of the window's smoothing undone on loading, ``G ← G − s Δ²G``
    (:mod:`frfid.engine.leakage`), or None."""

    def __post_init__(self) -> None:
        self._measured = [ds.measured for ds in self.datasets]  # one scan of each dataset
        self._home = {d: k for k, ds in enumerate(self.datasets) for d in ds.dofs}
        self._indices: dict[tuple, tuple[np.ndarray, np.ndarray, list[str]]] = {}

    @property
    def dofs(self) -> list[DOF]:
        return list(self._home)

    def load(self, sel: slice | np.ndarray, dofs: Sequence[DOF], coherence: bool,
             variance: bool = False) -> tuple[np.ndarray, np.ndarray | None, list[str]]:
        """Receptance matrices over ``dofs`` for some of the aligned lines, with the state's corrections
        (:attr:`gains`, :attr:`smoothing`) applied, and the coherence or (``variance``) the entries' carried noise
        variances ((m/N)²) beside them (None when neither is asked for).

        Notes
        -----
        The carried variances are not scaled by the H1 correction's gains: ``|1 + ε|²`` with ``ε`` of order
        1 % changes the weights by about 2 %, which moves neither the estimate nor its residual-based interval.
        """
        return self._matrices(sel, dofs, coherence, self._raw, variance)

    def smoothing_bias(self, sel: slice | np.ndarray, dofs: Sequence[DOF], coefs: Sequence[float]) -> np.ndarray:
        """``coefs[k] Δ²G`` of each dataset ``k`` on some aligned lines, as receptance matrices over ``dofs``: the
        change a window's smoothing ``coefs[k]`` made to the FRFs (:mod:`frfid.engine.leakage`)."""
        def values(k: int, lines: np.ndarray) -> np.ndarray:
            return coefs[k] * self._second_difference(k, lines) if coefs[k] else \
                np.zeros((lines.size, *self.datasets[k].values.shape[1:]), complex)

        return self._matrices(sel, dofs, False, values)[0]

    def _matrices(self, sel: slice | np.ndarray, dofs: Sequence[DOF], coherence: bool,
                  values, variance: bool = False) -> tuple[np.ndarray, np.ndarray | None, list[str]]:
        ds, lines = self.datasets[0], self.index[0][sel]
        if len(self.datasets) == 1 and ds.quantity == "receptance" and lines.size:
            # lines of a receptance dataset as they are: nothing to convert, and a subset of data checked on
            # reading cannot fail FRFData's checks, so gather the matrix without building a dataset per chunk
            rows, cols, filled = self._index(ds, dofs)
            notices = [f"{ds.source}: filled {', '.join(filled)} by reciprocity (H_ij = H_ji)"] if filled else []
            flat = rows * ds.values.shape[2] + cols
            H = np.take(values(0, lines).reshape(lines.size, -1), flat, axis=1)
            aux = None
            extra = ds.variance if variance else ds.coherence if coherence else None
            if coherence or variance:
                src = extra[lines] if extra is not None else np.full((lines.size, *ds.values.shape[1:]), np.nan)
                aux = np.take(src.reshape(lines.size, -1), flat, axis=1)
            return H, aux, notices
        parts = [replace(ds.select_lines(ix[sel]), values=values(k, ix[sel]), records=None).to_receptance()
                 for k, (ds, ix) in enumerate(zip(self.datasets, self.index, strict=True))]
        data = block_diagonal(parts) if len(parts) > 1 else parts[0]
        H, notices = data.matrix(dofs)
        aux = data.matrix(dofs, coherence=coherence and not variance, variance=variance)[0] \
            if (coherence or variance) else None
        return H, aux, notices

    def load_variance(self, sel: slice | np.ndarray, dofs: Sequence[DOF]) -> np.ndarray:
        """The variance of the mean of repeated records, ``Σ_r |G_r − Ḡ|² / (R (R − 1))``, in receptance², as
        matrices over ``dofs`` on some aligned lines (the records corrected as the FRFs are); 0 for a dataset
        without records."""
        def root(k: int, lines: np.ndarray) -> np.ndarray:  # sqrt of the variance: converts as a value would
            ds = self.datasets[k]
            if ds.records is None:
                return np.zeros((lines.size, *ds.values.shape[1:]), complex)
            recs = np.stack([self._raw(k, lines, ds.records[r]) for r in range(ds.n_records)])
            dev = recs - recs.mean(axis=0)
            R = ds.n_records
            return np.sqrt(np.sum(np.abs(dev) ** 2, axis=0) / (R * (R - 1))).astype(complex)

        return np.abs(self._matrices(sel, dofs, False, root)[0]) ** 2

    @property
    def runs(self) -> int:
        """Fewest repeated records of any dataset (1: a dataset without records)."""
        return min(ds.n_records for ds in self.datasets)

    def _raw(self, k: int, lines: np.ndarray, values: np.ndarray | None = None) -> np.ndarray:
        """Dataset ``k``'s values (or ``values``, one of its records) on its lines ``lines`` (file quantity),
        smoothing undone and gains applied."""
        V = self.datasets[k].values if values is None else values
        out = V[lines]
        s = self.smoothing[k] if self.smoothing is not None else 0.0
        if s:
            out = out - s * self._second_difference(k, lines, V)
        gain = None if self.gains is None else self.gains[k]
        if gain is not None:
            out = out * gain[lines][:, None, :]
        return out

    def _second_difference(self, k: int, lines: np.ndarray, values: np.ndarray | None = None) -> np.ndarray:
        V = self.datasets[k].values if values is None else values
        n = V.shape[0]
        if n < 3:
            return np.zeros((lines.size, *V.shape[1:]), dtype=V.dtype)
        c = np.clip(lines, 1, n - 2)
        return V[c + 1] - 2.0 * V[c] + V[c - 1]

    def _index(self, ds: FRFData, dofs: Sequence[DOF]) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """:meth:`FRFData.matrix_index` of a dataset over ``dofs``, worked out once per DOF set."""
        key = (id(ds), tuple(dofs))
        if key not in self._indices:
            self._indices[key] = ds.matrix_index(dofs)
        return self._indices[key]

    def direct(self, a: DOF, b: DOF) -> bool:
        """Response ``a`` / reference ``b`` was measured (within one dataset)."""
        k = self._home.get(a)
        if k is None or self._home.get(b) != k:
            return False
        ds = self.datasets[k]
        try:
            i, j = ds.responses.index(a), ds.references.index(b)
        except ValueError:
            return False
        return bool(self._measured[k][i, j])

    def either(self, a: DOF, b: DOF) -> bool:
        """Entry ``(a, b)`` is known: measured either way, or 0 between separately measured substructures."""
        ka, kb = self._home.get(a), self._home.get(b)
        if ka is None or kb is None:
            return False
        return ka != kb or self.direct(a, b) or self.direct(b, a)

    def direct_mask(self, dofs: Sequence[DOF]) -> np.ndarray:
        """``(m, m)``: measured directly, or 0 between substructures (True), or filled by reciprocity (False)."""
        return np.array([[self._home[a] != self._home[b] or self.direct(a, b) for b in dofs] for a in dofs])

    def has_coherence(self, dofs: Sequence[DOF]) -> bool:
        """Every dataset carries coherence for every directly measured pair over ``dofs``."""
        return self._carries("coherence", dofs)

    def has_variance(self, dofs: Sequence[DOF]) -> bool:
        """Every dataset carries noise variances (``FRFData.variance``) for every directly measured pair over
        ``dofs`` (a virtual-point transformation propagates them)."""
        return self._carries("variance", dofs)

    def _carries(self, what: str, dofs: Sequence[DOF]) -> bool:
        for k, ds in enumerate(self.datasets):
            arr = getattr(ds, what)
            if arr is None:
                return False
            rows = {d: i for i, d in enumerate(ds.responses)}
            cols = {d: j for j, d in enumerate(ds.references)}
            for a in dofs:
                for b in dofs:
                    i, j = rows.get(a), cols.get(b)
                    if i is not None and j is not None and self._measured[k][i, j] and np.isnan(arr[:, i, j]).all():
                        return False
        return True

    def averages(self) -> int | None:
        vals = [ds.averages for ds in self.datasets if ds.averages]
        return min(vals) if vals else None


def align(connected: FRFData, frees: list[FRFData], use_common: bool) -> tuple[State, State, list[str]]:
    """Line indices of the lines the states share (all lines when the grids match)."""
    notices: list[str] = []
    idx_c = np.arange(connected.n_lines)
    idx_f = [np.arange(f.n_lines) for f in frees]
    if not use_common:
        for f in frees:
            check_same_grid(connected, f)
        for f in frees[1:]:
            check_same_grid(f, frees[0])
    else:
        keep = np.ones(connected.n_lines, dtype=bool)
        maps = []
        for f in frees:
            ia, ib = common_lines(connected, f)
            m = np.full(connected.n_lines, -1)
            m[ia] = ib
            keep &= m >= 0
            maps.append(m)
        idx_c = np.nonzero(keep)[0]
        idx_f = [m[idx_c] for m in maps]
        if idx_c.size == 0:
            raise InputError("no frequency line is shared with " + ", ".join(f.source for f in frees) +
                             f" ({connected.describe_grid()} here)", connected.source)
        if idx_c.size < connected.n_lines or any(f.n_lines != idx_c.size for f in frees):
            notices.append(f"using the {idx_c.size} frequency lines common to both states (connected has "
                           f"{connected.n_lines}, free {', '.join(str(f.n_lines) for f in frees)})")
    f0 = connected.frequency[idx_c]
    pos = f0 > 0.0
    if not pos.all():
        notices.append(f"dropped {int((~pos).sum())} line(s) at 0 Hz: never used (a free structure's receptance is "
                       "unbounded there)")
        idx_c = idx_c[pos]
        idx_f = [ix[pos] for ix in idx_f]
        if idx_c.size == 0:
            raise InputError("no line left after dropping 0 Hz", connected.source)
    conn = State([connected], [idx_c], connected.source)
    free = State(frees, idx_f, " + ".join(f.source for f in frees))
    return conn, free, notices


def dof_sets(conn: State, free: State, connections: list[Connection]) -> tuple[list[DOF], list[DOF]]:
    """The connection DOFs, and those followed by every other DOF whose matrix is complete in both states."""
    dofs: list[DOF] = []
    for c in connections:
        for d in c.dofs:
            if d not in conn.dofs:
                raise InputError(f"connection {c.name}: DOF {d.name} is not measured in the connected state "
                                 f"(measured: {names(conn.dofs)})", conn.source)
            if d not in free.dofs:
                raise InputError(f"connection {c.name}: DOF {d.name} is not measured in the free state "
                                 f"(measured: {names(free.dofs)})", free.source)
            if d not in dofs:
                dofs.append(d)
    for state in (conn, free):  # complete over the connection DOFs? (the reader's message names the pairs)
        state.load(np.arange(1), dofs, coherence=False)
    free_set = set(free.dofs)
    full = list(dofs)
    for d in conn.dofs:
        if d in full or d not in free_set:
            continue
        if all(s.either(d, x) for s in (conn, free) for x in [*full, d]):
            full.append(d)
    return dofs, full


def names(dofs: Sequence[DOF]) -> str:
    """Comma-separated DOF names (``"none"`` when empty)."""
    return ", ".join(d.name for d in dofs) if dofs else "none"
