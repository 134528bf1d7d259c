"""Stage 3: one chunked pass over the lines — load, convert, invert and propagate — keeping per line only what
the fit and the diagnostics need."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from frfid.engine.leakage import Leakage, chunk_bias, chunk_ratio
from frfid.engine.noise import carried_variances, entry_variances, repeat_variances, symmetrisation_factor
from frfid.engine.noisefloor import floor_chunk
from frfid.engine.noisemodel import NoiseChoice
from frfid.engine.prepare import Problem

CHUNK_LINES = 4096
"""Most lines processed at once."""
CHUNK_BYTES = 4e6
"""Target size of one complex ``(lines, m, m)`` array in a chunk (fewer lines for large DOF sets, and at most a
sixteenth of the lines)."""


@dataclass
class Scan:
    """What the pass over the lines keeps: per line (``n`` aligned lines, ``T`` touched entries), only what the
    fit and the diagnostics need (:class:`frfid.engine.stiffness.LineQuantities` has each quantity's meaning)."""

    z: np.ndarray
    """Touched entries of ``Zc``, N/m, complex ``(n, T)``."""
    var: np.ndarray
    """Their unit-scale propagated variances ``(n, T)``."""
    cov: np.ndarray
    """Covariances between touched entries that share a line ``(n, P)``."""
    singular: np.ndarray
    cond: np.ndarray
    nonlin: np.ndarray
    entry_nl: np.ndarray
    curv: np.ndarray
    curv_k: int
    tpow: np.ndarray
    upow: np.ndarray
    uvar: np.ndarray
    uz: np.ndarray
    uv: np.ndarray
    zc: np.ndarray | None
    """Touched entries of the connected state's own inverse (for the per-state calibration terms), or None."""
    notices: list[str]
    zbias: np.ndarray | None = None
    """Change of the touched entries by the window smoothing carried for files that do not state their window
    (:func:`frfid.engine.leakage.chunk_bias`), complex ``(n, T)``, or None."""
    leak_ratio: np.ndarray | None = None
    """Per line, the size of the smoothing correction against the FRFs (:func:`frfid.engine.leakage.chunk_ratio`),
    or None when nothing is corrected."""


def scan(problem: Problem, noise: NoiseChoice, progress: Callable[[int, int], None] | None,
         keep_conn: bool = False, leak: Leakage | None = None) -> Scan:
    """Load, convert, invert and propagate chunk by chunk (no loop over single lines).

    Parameters
    ----------
    problem
        The states, DOF sets and patterns.
    noise
        The noise model (its per-entry variances are formed here, chunk by chunk).
    progress
        Called as ``progress(lines_done, lines_total)``.
    keep_conn
        Keep the connected state's inverse on the touched entries (:attr:`Scan.zc`).
    leak
        The window treatment (:mod:`frfid.engine.leakage`): the carried smoothing's change of ``Zc``
        (:attr:`Scan.zbias`) and the size of the corrections (:attr:`Scan.leak_ratio`) are formed chunk by chunk.
    """
    conn, fr, check_dofs = problem.conn, problem.fr, problem.check_dofs
    patterns, check = problem.patterns, problem.check
    n = conn.index[0].size
    mc = len(check_dofs)
    est = np.arange(len(problem.dofs))  # the estimation DOFs lead the check set
    alpha_c = symmetrisation_factor(conn.direct_mask(check_dofs))
    alpha_f = symmetrisation_factor(fr.direct_mask(check_dofs))
    # a chunk's temporaries (~a dozen complex (lines, m, m) arrays) stay a fraction of the input arrays
    chunk = int(max(64, min(CHUNK_LINES, CHUNK_BYTES // (16 * mc * mc), n // 16)))
    T, P = patterns.B.shape[0], len(patterns.cov_pairs)
    nu = int(check.untouched.sum())
    out = Scan(np.zeros((n, T), complex), np.zeros((n, T)), np.zeros((n, P), complex), np.zeros(n, bool),
               np.zeros(n), np.zeros(n), np.zeros((n, T)), np.full(n, np.nan), 0, np.zeros(n), np.zeros(n),
               np.zeros(n), np.zeros((n, nu), np.complex64), np.zeros((n, nu), np.float32),  # a test statistic only
               np.zeros((n, T), complex) if keep_conn else None, [])
    if leak is not None and leak.carry:
        out.zbias = np.zeros((n, T), complex)
    if leak is not None and leak.corrected:
        out.leak_ratio = np.zeros(n)
    floor = noise.floor_coefs
    for start in range(0, n, chunk):
        sl = slice(start, min(n, start + chunk))
        if floor is not None:  # relative + additive floor + leakage, per entry (engine/noisefloor.py)
            Hc, Uc, nc = floor_chunk(conn, sl, check_dofs, alpha_c, *floor["connected"])
            Hf, Uf, nf = floor_chunk(fr, sl, check_dofs, alpha_f, *floor["free"])
        elif noise.variance:  # the variances the data carry (e.g. propagated through a virtual-point transformation)
            Hc, vc, nc = conn.load(sl, check_dofs, False, variance=True)
            Hf, vf, nf = fr.load(sl, check_dofs, False, variance=True)
            Uc, Uf = carried_variances(vc, alpha_c), carried_variances(vf, alpha_f)
        elif noise.repeats:  # the scatter of repeated records, per entry and line
            Hc, _, nc = conn.load(sl, check_dofs, False)
            Hf, _, nf = fr.load(sl, check_dofs, False)
            Uc = repeat_variances(Hc, conn.load_variance(sl, check_dofs), alpha_c)
            Uf = repeat_variances(Hf, fr.load_variance(sl, check_dofs), alpha_f)
        else:
            Hc, cc, nc = conn.load(sl, check_dofs, noise.coherence)
            Hf, cf, nf = fr.load(sl, check_dofs, noise.coherence)
            Uc = entry_variances(Hc, alpha_c, cc, noise.averages["connected"])
            Uf = entry_variances(Hf, alpha_f, cf, noise.averages["free"])
        if start == 0:
            out.notices += nc + nf
        Hcs, Hfs = _sym(Hc), _sym(Hf)
        q = problem.identity.lines(Hcs, Hfs, Uc, Uf, patterns, check, est, problem.inverse)
        if out.zbias is not None:
            out.zbias[sl] = chunk_bias(problem, leak, sl, Hcs, Hfs, est)  # type: ignore[arg-type]
        if out.leak_ratio is not None:
            out.leak_ratio[sl] = chunk_ratio(problem, sl, Hc, Hf)
        out.z[sl], out.var[sl], out.cov[sl], out.singular[sl], out.cond[sl] = q.z, q.var, q.cov, q.singular, q.cond
        out.nonlin[sl], out.entry_nl[sl], out.curv[sl] = q.nonlinearity, q.entry_nonlinearity, q.curvature
        out.curv_k = max(out.curv_k, q.curvature_entries)  # 0 from a chunk too short for second differences
        out.tpow[sl], out.upow[sl], out.uvar[sl] = q.touched_power, q.untouched_power, q.untouched_var
        out.uz[sl], out.uv[sl] = q.untouched_z, q.untouched_entry_var
        if out.zc is not None:
            out.zc[sl] = q.z_conn
        if progress is not None:
            progress(sl.stop, n)
    return out


def _sym(H: np.ndarray) -> np.ndarray:
    """``(H + Hᵀ)/2`` per line (reciprocity)."""
    return 0.5 * (H + np.swapaxes(H, 1, 2))
