"""Batched connection dynamic stiffness ``Zc = inv(H_conn) − inv(H_free)`` and its propagated noise, per chunk.

Everything here works on stacks of lines, shape ``(n, m, m)``, with no Python loop over lines. Only what the fit
needs is returned: the pattern-touched entries of ``Zc``, their unit-scale noise (co)variances, and a few
per-line summaries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frfid.engine.connections import Patterns
from frfid.engine.noise import second_difference_ratio

SINGULAR_COND = 1e12
"""Lines whose FRF matrix has a (Frobenius) condition number above this are treated as singular."""


@dataclass
class LineQuantities:
    """Per-line results of one chunk (``n`` lines, ``T`` touched entries, ``P`` covariance pairs).

    Attributes
    ----------
    z
        Touched entries of ``Zc``, N/m, complex ``(n, T)``.
    var
        Their unit-scale noise variances ``E|δz_t|²`` (both states), (N/m)², ``(n, T)``.
    cov
        Unit-scale covariances ``E[δz_t conj(δz_t')]`` for the pattern's covariance pairs, complex ``(n, P)``.
    singular
        ``(n,)`` bool: a state's FRF matrix is singular, ill-conditioned or not finite on this line.
    cond
        Larger of the two states' condition numbers ``‖H‖_F ‖H⁻¹‖_F``, ``(n,)``.
    nonlinearity
        Larger of the two states' unit-scale ``E‖H⁻¹ δH‖_F²``, ``(n,)``: the relative size of the
        perturbation that first-order propagation neglects, squared.
    entry_nonlinearity
        Per touched entry, the larger of the two states' :func:`second_order_ratio`, ``(n, T)``. Where its
        square root (times the noise scale) is not small, the inverse is biased (attenuated towards 0) and
        first-order propagation fails.
    curvature
        Per line, the two states' :func:`frfid.engine.noise.second_difference_ratio` summed, ``(n,)``, and the
        number of entries behind it (``curvature_entries``).
    touched_power, untouched_power, untouched_var
        Over the check DOF set: ``Σ |Zc_kl|²`` over the entries patterns reach, over those no pattern reaches,
        and the latter's unit-scale predicted noise variance (approximate), ``(n,)`` each; 0 where the check
        set's matrices are singular.
    untouched_z, untouched_entry_var
        The untouched entries themselves (N/m, complex) and their unit-scale predicted noise variances, ``(n, U)``
        in the order of ``np.nonzero(check.untouched)``; 0 where the check set's matrices are singular.
    """

    z: np.ndarray
    var: np.ndarray
    cov: np.ndarray
    singular: np.ndarray
    cond: np.ndarray
    nonlinearity: np.ndarray
    entry_nonlinearity: np.ndarray
    curvature: np.ndarray
    curvature_entries: int
    touched_power: np.ndarray
    untouched_power: np.ndarray
    untouched_var: np.ndarray
    untouched_z: np.ndarray
    untouched_entry_var: np.ndarray
    z_conn: np.ndarray
    """Touched entries of the connected state's inverse alone, N/m, complex ``(n, T)`` (the calibration
    sensitivity of the uncertainty budget)."""


@dataclass(frozen=True)
class Inverse:
    """How the states' FRF matrices are inverted: ``"exact"``; ``"tsvd"``, singular values below ``rel`` times
    the largest dropped; ``"tikhonov"``, ``s / (s² + (rel s_max)²)`` in place of ``1 / s``. The regularised ones
    are a diagnostic for ill-conditioned lines: they trade variance for a bias the intervals do not include."""

    kind: str = "exact"
    rel: float = 0.0

    @classmethod
    def parse(cls, text: str) -> Inverse:
        """``exact``, ``tsvd:REL`` or ``tikhonov:REL`` (``REL`` in (0, 1)); ``ValueError`` otherwise."""
        kind, _, arg = str(text).strip().lower().partition(":")
        if kind == "exact" and not arg:
            return cls()
        if kind in ("tsvd", "tikhonov"):
            try:
                rel = float(arg)
            except ValueError:
                rel = float("nan")
            if 0.0 < rel < 1.0:
                return cls(kind, rel)
        raise ValueError(f"inverse {text!r}: expected exact, tsvd:REL or tikhonov:REL with 0 < REL < 1 "
                         "(e.g. tsvd:1e-6)")

    @property
    def name(self) -> str:
        return "exact" if self.kind == "exact" else f"{self.kind}:{self.rel:g}"


EXACT = Inverse()


def invert(H: np.ndarray, inverse: Inverse = EXACT) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Batched inverse of a stack of square matrices, with singular lines detected instead of raised.

    Parameters
    ----------
    H
        ``(n, m, m)`` matrices.
    inverse
        The exact inverse (default) or a regularised one (:class:`Inverse`; condition numbers are then the
        exact ones, from the singular values).

    Returns
    -------
    Z, bad, cond
        Inverses (0 on bad lines), bad-line mask, Frobenius condition numbers (inf on bad lines).
    """
    if inverse.kind != "exact":
        return _regularised(H, inverse)
    n, m, _ = H.shape
    bad = ~np.isfinite(H).all(axis=(1, 2))
    work = H.copy() if bad.any() else H
    eye = np.eye(m, dtype=H.dtype)
    work[bad] = eye
    try:
        Z = np.linalg.inv(work)
    except np.linalg.LinAlgError:
        sv = np.linalg.svd(work, compute_uv=False)
        sing = sv[:, -1] <= sv[:, 0] * 1e-15
        if work is H:
            work = H.copy()
        work[sing] = eye
        bad |= sing
        Z = np.linalg.inv(work)
    with np.errstate(over="ignore", invalid="ignore"):
        cond = np.linalg.norm(H.reshape(n, -1), axis=1) * np.linalg.norm(Z.reshape(n, -1), axis=1)
    bad |= ~np.isfinite(cond) | (cond > SINGULAR_COND) | ~np.isfinite(Z).all(axis=(1, 2))
    Z[bad] = 0.0
    cond[bad] = np.inf
    return Z, bad, cond


def _regularised(H: np.ndarray, inverse: Inverse) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`invert` by the batched SVD with truncated or Tikhonov-damped singular values."""
    bad = ~np.isfinite(H).all(axis=(1, 2))
    work = np.where(bad[:, None, None], np.eye(H.shape[1]), H)
    U, sv, Vh = np.linalg.svd(work)
    top = sv[:, :1]
    floor = inverse.rel * top
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(sv > floor, 1.0 / sv, 0.0) if inverse.kind == "tsvd" else sv / (sv**2 + floor**2)
        cond = np.sqrt(np.sum(sv**2, axis=1) * np.sum(1.0 / sv**2, axis=1))  # Frobenius, of H itself
        # what the regularised inverse itself amplifies, judged like an exact inverse (SINGULAR_COND)
        effective = top[:, 0] * np.max(f, axis=1)
    Z = np.matmul(np.conj(np.swapaxes(Vh, 1, 2)) * f[:, None, :], np.conj(np.swapaxes(U, 1, 2)))
    bad |= ~(sv[:, 0] > 0) | ~np.isfinite(Z).all(axis=(1, 2)) | ~(effective <= SINGULAR_COND)
    if inverse.kind == "tsvd":  # where nothing is truncated, the exact inverse itself (to the last bit)
        whole = (sv > floor).all(axis=1) & ~bad
        if whole.any():
            Ze, be, ce = invert(H[whole])
            Z[whole], cond[whole] = Ze, ce
            bad[np.nonzero(whole)[0][be]] = True
    Z[bad] = 0.0
    cond[bad] = np.inf
    return Z, bad, cond


def _matmul_real(X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """``X @ U`` for complex ``X`` and real ``U`` without promoting ``U`` to complex."""
    if np.iscomplexobj(X):
        return np.matmul(X.real, U) + 1j * np.matmul(X.imag, U)
    return np.matmul(X, U)


def propagate(Z: np.ndarray, U: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """First-order noise covariances of entries of ``Z = H⁻¹`` for symmetric ``H`` with independent entries.

    With ``δZ = −Z δH Z`` and independent upper-triangle entries of the symmetric ``δH`` of variances ``U``,
    ``E[δZ_kl conj(δZ_k'l')] = (a∘ā')ᵀU₀(b∘b̄') + (a∘b̄')ᵀU₀(b∘ā') + Σ_i U_ii a_i b_i ā'_i b̄'_i`` with
    ``a, b, a', b'`` rows ``k, l, k', l'`` of ``Z`` and ``U₀`` = ``U`` without its diagonal.

    Parameters
    ----------
    Z
        Symmetric inverses, shape ``(n, m, m)``.
    U
        Entry variances, shape ``(n, m, m)``, symmetric.
    quads
        ``(Q, 4)`` integer rows ``(k, l, k', l')``.

    Returns
    -------
    Covariances, complex ``(n, Q)`` (real and ≥ 0 where ``(k, l) = (k', l')``).
    """
    n = Z.shape[0]
    out = np.zeros((n, len(quads)), dtype=np.complex128)
    if len(quads) == 0:
        return out
    if len(quads) > DENSE_QUADS_PER_DOF * Z.shape[1]:
        return _propagate_dense(Z, U, quads)
    Ud = np.diagonal(U, axis1=1, axis2=2)
    U0 = U.copy()
    U0[:, np.arange(U.shape[1]), np.arange(U.shape[1])] = 0.0
    r1, c1, r2, c2 = quads.T
    diag_self = (r1 == c1) & (r2 == r1) & (c2 == c1)
    if diag_self.any():  # grounded entries: everything is real, one matmul
        p = np.abs(Z[:, r1[diag_self], :]) ** 2
        out[:, diag_self] = 2.0 * np.sum(p * np.matmul(p, U0), axis=-1) + np.sum(Ud[:, None, :] * p * p, axis=-1)
    rest = ~diag_self
    if rest.any():
        a, b = Z[:, r1[rest], :], Z[:, c1[rest], :]
        a2, b2 = Z[:, r2[rest], :], Z[:, c2[rest], :]
        t1 = np.sum(a * a2.conj() * _matmul_real(b * b2.conj(), U0), axis=-1)
        t2 = np.sum(a * b2.conj() * _matmul_real(b * a2.conj(), U0), axis=-1)
        t3 = np.sum(Ud[:, None, :] * a * b * (a2 * b2).conj(), axis=-1)
        out[:, rest] = t1 + t2 + t3
    return out


DENSE_QUADS_PER_DOF = 16
"""More covariances than this many per DOF (a full multi-DOF joint: every pair of its 78 entries at 12 DOFs) are
formed as one product per line over the matrix's independent entries (:func:`_propagate_dense`), not entry pair by
entry pair: the same sums, in batched matrix products instead of large elementwise temporaries (a full 6 × 6 joint
at 1,600 lines: 50 s → s)."""


def _propagate_dense(Z: np.ndarray, U: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """:func:`propagate` through the sensitivities of the entries to the independent entries of ``δH``.

    ``δZ_kl = −Σ_{i≤j} G_kl,ij δH_ij`` with ``G_kl,ij = Z_ki Z_jl + Z_kj Z_il`` (``i < j``) and ``Z_ki Z_il``
    (``i = j``), so the covariance of the entries needed is ``G diag(U_ij) Gᴴ`` — a batched matrix product.
    """
    m = Z.shape[1]
    iu, ju = np.triu_indices(m)
    ends = np.concatenate([quads[:, :2], quads[:, 2:]])
    entries, inverse = np.unique(ends, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    q = len(quads)
    a, b = Z[:, entries[:, 0], :], Z[:, entries[:, 1], :]  # (n, K, m): rows k and l of Z for each entry needed
    G = a[:, :, iu] * b[:, :, ju] + a[:, :, ju] * b[:, :, iu]
    G[:, :, iu == ju] *= 0.5
    C = np.matmul(G * U[:, iu, ju][:, None, :], np.conj(np.swapaxes(G, 1, 2)))  # (n, K, K)
    return C[:, inverse[:q], inverse[q:]]


def untouched_variances(Z: np.ndarray, U: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Approximate unit-scale noise variances of the entries in ``mask`` (cross terms dropped), ``(n, U)``."""
    P = np.abs(Z) ** 2
    Ud = np.diagonal(U, axis1=1, axis2=2)
    U0 = U - Ud[:, :, None] * np.eye(U.shape[1])
    A = np.matmul(np.matmul(P, U0), P)
    D = np.matmul(P * Ud[:, None, :], P)
    V = A + D
    idx = np.arange(U.shape[1])
    V[:, idx, idx] += A[:, idx, idx]
    return V[:, mask]


def line_quantities(Hc: np.ndarray, Hf: np.ndarray, Uc: np.ndarray, Uf: np.ndarray, patterns: Patterns,
                    check: Patterns, est: np.ndarray, inverse: Inverse = EXACT) -> LineQuantities:
    """Touched entries of ``Zc`` and their propagated noise for one chunk of lines.

    Parameters
    ----------
    Hc, Hf
        Symmetrised receptance matrices of the connected and free states over the check DOF set, m/N,
        ``(n, M, M)``.
    Uc, Uf
        Their unit-scale entry variances, (m/N)², ``(n, M, M)`` (:func:`frfid.engine.noise.entry_variances`).
    patterns
        The connections' patterns over the estimation DOF set.
    check
        The connections' patterns over the check DOF set (untouched entries there test the topology).
    est
        Indices of the estimation DOFs within the check set.
    inverse
        How the states are inverted (:class:`Inverse`).
    """
    whole = len(est) == Hc.shape[1]
    Zc_all, bad_c_all, cond_c = invert(Hc, inverse)
    Zf_all, bad_f_all, cond_f = invert(Hf, inverse)
    if whole:
        Zc, Zf, Uc_e, Uf_e, Hc_e, Hf_e = Zc_all, Zf_all, Uc, Uf, Hc, Hf
        singular = bad_c_all | bad_f_all
    else:
        ix = np.ix_(est, est)
        Hc_e, Hf_e, Uc_e, Uf_e = Hc[:, ix[0], ix[1]], Hf[:, ix[0], ix[1]], Uc[:, ix[0], ix[1]], Uf[:, ix[0], ix[1]]
        Zc, bad_c, cond_c = invert(Hc_e, inverse)
        Zf, bad_f, cond_f = invert(Hf_e, inverse)
        singular = bad_c | bad_f
    tk, tl = patterns.touched[:, 0], patterns.touched[:, 1]
    z_conn = Zc[:, tk, tl]
    z = z_conn - Zf[:, tk, tl]
    self_quads = np.column_stack([tk, tl, tk, tl])
    pq = patterns.cov_pairs
    pair_quads = np.column_stack([tk[pq[:, 0]], tl[pq[:, 0]], tk[pq[:, 1]], tl[pq[:, 1]]]) if len(pq) else \
        np.zeros((0, 4), dtype=np.intp)
    quads = np.concatenate([self_quads, pair_quads])
    Cc, Cf = propagate(Zc, Uc_e, quads), propagate(Zf, Uf_e, quads)
    C = Cc + Cf
    T = len(tk)
    var = C[:, :T].real
    cov = C[:, T:]
    entry_nl = np.maximum(second_order_ratio(Zc, Uc_e, tk, tl), second_order_ratio(Zf, Uf_e, tk, tl))
    nonlin = np.maximum(np.einsum("nj,nji->n", (np.abs(Zc) ** 2).sum(axis=1), Uc_e),
                        np.einsum("nj,nji->n", (np.abs(Zf) ** 2).sum(axis=1), Uf_e))
    # consistency of the topology over the check set: entries no connection acts on should be noise
    ck, cl = check.touched[:, 0], check.touched[:, 1]
    dZ = Zc_all - Zf_all
    touched_power = np.sum(np.abs(dZ[:, ck, cl]) ** 2, axis=1)
    if check.untouched.any():
        uz = dZ[:, check.untouched]
        uv = untouched_variances(Zc_all, Uc, check.untouched) + untouched_variances(Zf_all, Uf, check.untouched)
    else:
        uz, uv = np.zeros((len(z), 0), complex), np.zeros((len(z), 0))
    bad_check = bad_c_all | bad_f_all | singular
    uz[bad_check] = 0.0
    uv[bad_check] = 0.0
    untouched_power = np.sum(np.abs(uz) ** 2, axis=1)
    untouched_var = uv.sum(axis=1)
    touched_power[bad_check] = 0.0
    for arr in (z, z_conn, var, cov, nonlin, entry_nl):
        arr[singular] = 0.0
    rc, kc = second_difference_ratio(Hc_e, Uc_e)
    rf, kf = second_difference_ratio(Hf_e, Uf_e)
    if kc + kf:
        curv = (np.nan_to_num(rc) * kc + np.nan_to_num(rf) * kf) / (kc + kf)
        curv[np.isnan(rc) | np.isnan(rf) | singular] = np.nan
    else:
        curv = np.full(len(z), np.nan)
    return LineQuantities(z, var, cov, singular, np.maximum(cond_c, cond_f), nonlin, entry_nl, curv, kc + kf,
                          touched_power, untouched_power, untouched_var, uz, uv, z_conn)


def second_order_ratio(Z: np.ndarray, U: np.ndarray, k: np.ndarray, l: np.ndarray) -> np.ndarray:  # noqa: E741
    """Unit-scale power of the second-order term of ``δ(H⁻¹)_kl`` over that of the first-order term.

    With ``P = |Z|²`` (element-wise) and ``U`` the entry variances, the leading Wick pairing gives
    ``E|(Z δH Z)_kl|² ≈ (P U P)_kl`` and ``E|(Z δH Z δH Z)_kl|² ≈ (P U P U P)_kl``; their ratio is the squared
    relative size of the term first-order propagation neglects, scale-free. It is ``1`` for a scalar (times
    ``ε²``), large at a DOF pinned by a stiff connection whose FRFs sit near the noise floor and everywhere when
    ``H`` is nearly singular, and not fooled by an entry passing through zero.

    Returns
    -------
    ``(n, T)``; ``inf`` where the first-order power is 0 but the second-order one is not; 0 where both are (an
    entry without noise, such as the free state's between two separately measured substructures).
    """
    P = np.abs(Z) ** 2
    rows = P[:, k, :]  # (n, T, m): row k of P for each entry
    cols = P[:, l, :]  # P is symmetric: column l is row l
    a = np.matmul(rows, U)  # p_k U
    first = np.sum(a * cols, axis=-1)
    second = np.sum(np.matmul(np.matmul(a, P), U) * cols, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = second / first
    out[~np.isfinite(out)] = np.inf
    out[(first == 0) & (second == 0)] = 0.0  # a noise-free entry (between separately measured substructures)
    return out
