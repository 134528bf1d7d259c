"""Joint weighted least squares over lines and touched entries, the robust step, intervals and the bootstrap.

Per line ``n`` the touched entries obey ``z_n = B c_n + δz_n`` with ``c_n`` the connections' dynamic stiffnesses.
The parameter models are linear in real parameters and split into a real part (stiffness, mass) and an
imaginary part (damping, or ``h = kη``): ``Re c_e = Σ_a φ_a(ω) θ_re[a, e]``, ``Im c_e = Σ_b ψ_b(ω) θ_im[b, e]``.
``B`` and the weights are real, so the two parts are separate least-squares problems, each with its own noise
scale (the real and imaginary residuals need not be equally noisy, e.g. magnitude-only noise).

The estimator uses diagonal weights ``w_t = 1 / ṽ_t`` with ``ṽ`` the *smoothed* variances; its covariance is the
sandwich ``N⁻¹ M N⁻¹`` with ``M`` built from each line's own full propagated covariance — exact under the
first-order noise model whatever the weights, so lines whose smoothed weight misjudges them are charged honestly.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from frfid.engine.quantiles import chi2_isf, chi2_ppf
from frfid.resources import available_memory

HUBER_QUANTILE = 0.99
"""Lines whose normalised residual power exceeds this χ² quantile are down-weighted (Huber)."""
OUTLIER_PVALUE = 1e-6
SCALE_FLOOR = 1e-9
"""Smallest noise scale (relative to the unit-scale model) the robust step assumes: below is round-off."""
"""Lines whose normalised residual power has a χ² tail probability below this are rejected as outliers."""


@dataclass(frozen=True)
class Model:
    """A connection parameter model: names and basis functions of the real and imaginary parts."""

    name: str
    re_names: tuple[str, ...]
    im_names: tuple[str, ...]
    re_basis: Callable[[np.ndarray], np.ndarray]
    im_basis: Callable[[np.ndarray], np.ndarray]


MODELS: dict[str, Model] = {
    "kd": Model("kd", ("stiffness",), ("damping",),
                lambda w: np.ones((w.size, 1)), lambda w: w[:, None]),
    "kdm": Model("kdm", ("stiffness", "mass"), ("damping",),
                 lambda w: np.column_stack([np.ones(w.size), -(w**2)]), lambda w: w[:, None]),
    "hysteretic": Model("hysteretic", ("stiffness",), ("h",),
                        lambda w: np.ones((w.size, 1)), lambda w: np.ones((w.size, 1))),
}
"""``kd``: k + jωd; ``kdm``: k − ω²m + jωd; ``hysteretic``: k + jh with h = kη."""


@dataclass
class LineStats:
    """Per-line reduced quantities of the fit (``n`` lines, ``T`` touched entries, ``E`` connections).

    Matrices over connections are kept only where they can be non-zero: for the ``G`` ordered pairs
    ``(e, f)`` of connections in the same group (connections that share entries), ``pairs``.

    Attributes
    ----------
    omega
        rad/s, ``(n,)``.
    z
        Touched entries of ``Zc``, complex ``(n, T)``.
    w
        Weights ``1 / ṽ`` (0: entry not used on that line), ``(n, T)``.
    var
        Each line's own unit-scale variances, ``(n, T)``.
    F
        ``Bᵀ W B`` at ``pairs``, ``(n, G)``.
    y
        ``Bᵀ W z``, complex ``(n, E)``.
    Q
        ``Bᵀ W C W B`` at ``pairs``, with ``C`` the line's own propagated covariance (unit scale),
        complex ``(n, G)``; real (its imaginary part 0, half the memory) when no two touched entries are
        correlated (no ``cov_pairs``): read it through ``.real`` and ``.imag``.
    pairs
        ``(G, 2)`` connection index pairs.
    groups
        The groups of connections.
    """

    omega: np.ndarray
    z: np.ndarray
    w: np.ndarray
    var: np.ndarray
    F: np.ndarray
    y: np.ndarray
    Q: np.ndarray
    pairs: np.ndarray
    groups: tuple[tuple[int, ...], ...]

    @classmethod
    def build(cls, omega: np.ndarray, z: np.ndarray, w: np.ndarray, var: np.ndarray, cov: np.ndarray,
              B: np.ndarray, cov_pairs: np.ndarray, groups: tuple[tuple[int, ...], ...]) -> LineStats:
        pairs = np.array([(e, f) for g in groups for e in g for f in g], dtype=np.intp)
        Be, Bf = B[:, pairs[:, 0]], B[:, pairs[:, 1]]
        F = w @ (Be * Bf)
        wz = w * z
        y = wz.real @ B + 1j * (wz.imag @ B)
        if len(cov_pairs) * len(pairs) > DENSE_Q_WORK:
            Q = _q_dense(w, var, cov, B, cov_pairs, groups, pairs)
        else:
            Q = (w * w * var) @ (Be * Bf)  # real without covariances between entries (its imaginary part 0)
            if len(cov_pairs):
                t, u = cov_pairs[:, 0], cov_pairs[:, 1]
                X = w[:, t] * w[:, u] * cov
                K1, K2 = Be[t] * Bf[u], Be[u] * Bf[t]
                Q = Q.astype(np.complex128)
                Q += _cmatmul(X, K1) + _cmatmul(X.conj(), K2)
        return cls(omega, z, w, var, F, y, Q, pairs, groups)

    @property
    def n_conn(self) -> int:
        return self.y.shape[1]

    @property
    def diag_F(self) -> np.ndarray:
        """``(n, E)``: the diagonal of ``Bᵀ W B``."""
        return self.F[:, self._diag_index()]

    def _diag_index(self) -> np.ndarray:
        idx = np.zeros(self.n_conn, dtype=np.intp)
        same = self.pairs[:, 0] == self.pairs[:, 1]
        idx[self.pairs[same, 0]] = np.nonzero(same)[0]
        return idx

    def group_block(self, X: np.ndarray, g: tuple[int, ...]) -> np.ndarray:
        """Dense ``(n, k, k)`` block of a pair-indexed array ``X`` for group ``g``."""
        pos = {(int(e), int(f)): i for i, (e, f) in enumerate(self.pairs)}
        ix = np.array([[pos[(e, f)] for f in g] for e in g], dtype=np.intp)
        return X[:, ix]


DENSE_Q_WORK = 20_000
"""Entry-pair covariances × connection pairs above which :meth:`LineStats.build` forms each line's ``Bᵀ W C W B``
as a product of dense per-line matrices (:func:`_q_dense`) instead of one sum per entry pair and connection pair
(a full 6 × 6 joint: 3,003 entry pairs × 441 connection pairs)."""
DENSE_Q_LINES = 256
"""Lines per block of :func:`_q_dense` (its per-line covariance matrices stay a few tens of MB)."""


def _q_dense(w: np.ndarray, var: np.ndarray, cov: np.ndarray, B: np.ndarray, cov_pairs: np.ndarray,
             groups: tuple[tuple[int, ...], ...], pairs: np.ndarray) -> np.ndarray:
    """``Q = Bᵀ W C W B`` at ``pairs`` per line, ``C`` each line's Hermitian covariance of the touched entries
    (``var`` on its diagonal, ``cov`` at ``cov_pairs`` and their conjugates below), group by group and in blocks of
    lines."""
    n = w.shape[0]
    Q = np.zeros((n, len(pairs)), dtype=np.complex128)
    pos = {(int(e), int(f)): i for i, (e, f) in enumerate(pairs)}
    for g in groups:
        gi = list(g)
        ent = np.nonzero((np.abs(B[:, gi]) > 0).any(axis=1))[0]
        k = ent.size
        local = np.full(B.shape[0], -1, dtype=np.intp)
        local[ent] = np.arange(k)
        inside = np.nonzero((local[cov_pairs[:, 0]] >= 0) & (local[cov_pairs[:, 1]] >= 0))[0] if len(cov_pairs) \
            else np.zeros(0, np.intp)
        ti, ui = local[cov_pairs[inside, 0]], local[cov_pairs[inside, 1]]
        # each of the k × k positions of C takes a column of [var | cov | conj(cov) | 0]
        src_of = np.full((k, k), k + 2 * inside.size, dtype=np.intp)
        src_of[np.arange(k), np.arange(k)] = np.arange(k)
        src_of[ti, ui] = k + np.arange(inside.size)
        src_of[ui, ti] = k + inside.size + np.arange(inside.size)
        Bg = B[np.ix_(ent, gi)]
        cols = np.array([[pos[(e, f)] for f in gi] for e in gi], dtype=np.intp).reshape(-1)
        for lo in range(0, n, DENSE_Q_LINES):
            sl = slice(lo, min(n, lo + DENSE_Q_LINES))
            L = sl.stop - lo
            cv = cov[sl][:, inside]
            zero = np.zeros((L, 1))
            we = w[sl][:, ent]
            ww = (we[:, :, None] * we[:, None, :]).reshape(L * k, k)
            parts = []
            for src in (np.concatenate([var[sl][:, ent], cv.real, cv.real, zero], axis=1),
                        np.concatenate([np.zeros((L, k)), cv.imag, -cv.imag, zero], axis=1)):
                Cw = np.take(src, src_of.reshape(-1), axis=1).reshape(L * k, k) * ww  # W C W, real or imaginary part
                X = (Cw @ Bg).reshape(L, k, -1)  # W C W B: one product over all lines
                parts.append((np.swapaxes(X, 1, 2).reshape(-1, k) @ Bg).reshape(L, len(gi), len(gi)))  # its Bᵀ, ᵀ
            Q[sl, cols] = np.swapaxes(parts[0] + 1j * parts[1], 1, 2).reshape(L, -1)
    return Q


def _cmatmul(X: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``X @ K`` for complex ``X`` and real ``K``."""
    return X.real @ K + 1j * (X.imag @ K)


def _kron_sum(h: np.ndarray, phi: np.ndarray, psi: np.ndarray, X: np.ndarray, pairs: np.ndarray,
              E: int) -> np.ndarray:
    """``Σ_n h_n (φ_nᵀ ψ_n) ⊗ X_n`` as a dense ``(na·E, nb·E)`` matrix (parameter index ``a·E + e``)."""
    n, na, nb = phi.shape[0], phi.shape[1], psi.shape[1]
    Xr = X.real if not np.iscomplexobj(X) else X
    if na * nb > 16 and n:
        sa, sb = sparse_structure(phi), sparse_structure(psi)
        if sa is not None and sb is not None:
            return _kron_sum_sparse(h, phi, psi, sa, sb, Xr, pairs, E)
    coef = (h[:, None, None] * phi[:, :, None] * psi[:, None, :]).reshape(n, na * nb)
    return _kron_place(coef.T @ Xr, na, nb, pairs, E)


def _kron_place(S: np.ndarray, na: int, nb: int, pairs: np.ndarray, E: int) -> np.ndarray:
    """The ``(na·E, nb·E)`` matrix with ``S[a·nb + b, g]`` at rows ``a·E + e``, columns ``b·E + f``, ``(e, f)`` the
    ``g``-th of ``pairs``: scattered straight into that layout (no ``(na, nb, E, E)`` array beside its transpose;
    a band fit's is (nb E)², 8 MB at 24 DOFs)."""
    out = np.zeros((na, E, nb, E), dtype=S.dtype)
    out[:, pairs[:, 0], :, pairs[:, 1]] = S.reshape(na, nb, -1).transpose(2, 0, 1)
    return out.reshape(na * E, nb * E)


_STRUCTURES: list[tuple[weakref.ref, tuple[np.ndarray, np.ndarray] | None]] = []
"""The last few bases' :func:`sparse_structure` (a robust fit passes the same basis arrays to every iteration;
the engine never changes a basis in place)."""


def sparse_structure(basis: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Each line's nonzero basis columns and values, ``(n, k)`` each (padded with column 0, value 0), when no
    line has more than :data:`SPARSE_PER_LINE` nonzero basis functions (per-band models, within-band
    polynomials); ``None`` otherwise. Remembered for the last few bases."""
    for ref, out in _STRUCTURES:
        if ref() is basis:
            return out
    nz = basis != 0
    k = int(np.count_nonzero(nz, axis=1).max()) if basis.size else 0
    out = _nonzeros(basis, nz, k) if k <= SPARSE_PER_LINE else None
    _STRUCTURES.insert(0, (weakref.ref(basis), out))
    del _STRUCTURES[4:]
    return out


def _nonzeros(basis: np.ndarray, nz: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Columns and values of each line's (at most ``k``) nonzero basis functions, ``(n, k)`` each."""
    flat = np.flatnonzero(nz)  # row-major: sorted by line
    r, c = np.divmod(flat, nz.shape[1])
    pos = np.arange(flat.size) - np.searchsorted(r, r, side="left")  # rank within its line
    ix = np.zeros((nz.shape[0], k), dtype=np.intp)
    ix[r, pos] = c
    val = np.zeros((nz.shape[0], k), dtype=basis.dtype)
    val[r, pos] = basis.reshape(-1)[flat]
    return ix, val


_LAYOUTS: list[tuple[weakref.ref, weakref.ref, tuple[np.ndarray, np.ndarray]]] = []
"""The last few basis pairs' :func:`_pair_layout`."""


def _pair_layout(phi: np.ndarray, psi: np.ndarray, ia: np.ndarray, ib: np.ndarray,
                 nb: int) -> tuple[np.ndarray, np.ndarray]:
    """The basis pairs ``a·nb + b`` that share a line (sorted), and for each line's products its position in a
    ``(lines, pairs)`` matrix (flat). Remembered for the last few basis pairs."""
    for ra, rb, out in _LAYOUTS:
        if ra() is phi and rb() is psi:
            return out
    n = ia.shape[0]
    code = (ia[:, :, None] * nb + ib[:, None, :]).reshape(n, -1)
    u, inv = np.unique(code, return_inverse=True)
    out = (u, (np.arange(n)[:, None] * u.size + inv.reshape(code.shape)).ravel())
    _LAYOUTS.insert(0, (weakref.ref(phi), weakref.ref(psi), out))
    del _LAYOUTS[4:]
    return out


def _kron_sum_sparse(h: np.ndarray, phi: np.ndarray, psi: np.ndarray, sa: tuple[np.ndarray, np.ndarray],
                     sb: tuple[np.ndarray, np.ndarray], X: np.ndarray, pairs: np.ndarray, E: int) -> np.ndarray:
    """:func:`_kron_sum` for sparse bases (:func:`sparse_structure`): only the basis pairs that share a line,
    each line's own products scattered into their columns, then one product with ``X``."""
    (ia, va), (ib, vb) = sa, sb
    n, na, nb = h.size, phi.shape[1], psi.shape[1]
    u, flat = _pair_layout(phi, psi, ia, ib, nb)
    w = (h[:, None, None] * va[:, :, None] * vb[:, None, :]).ravel()
    coef = np.bincount(flat, weights=w, minlength=n * u.size).reshape(n, u.size)  # pads add 0
    S = coef.T @ X
    del coef
    full = np.zeros((na * nb, X.shape[1]), dtype=S.dtype)
    full[u] = S
    return _kron_place(full, na, nb, pairs, E)


SPARSE_PER_LINE = 4
"""Nonzero basis functions per line up to which :func:`_kron_sum` sums only the basis pairs that share a line."""

SCALED_RCOND = 1e-12
"""Reciprocal condition number of the column-scaled normal matrix below which its null directions are dropped
(a parameter with a component along them is not determined by the data)."""
NULL_SHARE = 1e-3
"""A parameter whose squared component on the dropped directions exceeds this is reported as not determined."""


def _solve_spd(N: np.ndarray) -> tuple[np.ndarray, bool, np.ndarray]:
    """Inverse of a normal matrix, with its columns scaled first; parameters the data cannot determine flagged.

    The basis functions differ by many orders of magnitude (1 and ω² in the ``kdm`` model: ω⁴ reaches 10¹⁵), so
    the normal matrix is scaled to unit diagonal, ``S = D⁻¹ N D⁻¹`` with ``D = sqrt(diag N)``, before its
    conditioning is judged and it is inverted; that makes the test scale-free (it asks whether the *columns* are
    nearly collinear, not whether their units differ). When ``S`` is nearly singular the pseudo-inverse over its
    well-determined directions is used, and every parameter with a share of the dropped directions is returned
    as undetermined (the caller reports it with no interval instead of the minimum-norm value, which is a tight
    wrong number, e.g. k = 0).

    Parameters without any information (a zero row: a connection left out of the fit, or one whose every line
    the screening and the robust step removed) get zero rows and columns; they are returned as undetermined (an
    estimate of 0 from no data is not a result) but do not count as ill-posed.

    Returns
    -------
    Ninv, well_posed, undetermined
        ``N⁻¹`` (or the pseudo-inverse), whether every live parameter is determined, and a bool mask of the
        parameters that are not.
    """
    live = np.diagonal(N) > 0
    undetermined = ~live
    sub = N[np.ix_(live, live)]
    if sub.size == 0:
        return np.zeros_like(N), True, undetermined
    # in place where the numbers allow, each (P, P) intermediate freed once used: a band fit's N is (nb E)², 8 MB
    # at 24 DOFs
    d = np.sqrt(np.diagonal(sub))
    np.divide(sub, np.outer(d, d), out=sub)  # sub is a copy of N's live block
    S = sub + sub.T
    del sub
    S *= 0.5
    try:
        lam, V = np.linalg.eigh(S)
    except np.linalg.LinAlgError:
        undetermined[live] = True
        return np.zeros_like(N), False, undetermined
    del S
    top = float(lam.max()) if lam.size else 0.0
    keep = lam > SCALED_RCOND * top if top > 0 else np.zeros(lam.shape, dtype=bool)
    V0 = V[:, keep]
    if keep.all():
        del V  # only the kept directions are needed from here on
    Vk = V0 / lam[keep]
    Sinv = Vk @ V0.T
    del Vk, V0
    Sinv /= np.outer(d, d)
    out = np.zeros_like(N)
    out[np.ix_(live, live)] = Sinv
    del Sinv
    if keep.all():
        return out, True, undetermined
    share = np.sum(V[:, ~keep] ** 2, axis=1)
    undetermined[np.nonzero(live)[0][share > NULL_SHARE]] = True
    return out, False, undetermined


@dataclass
class PartFit:
    """One part (real or imaginary) of the fit."""

    theta: np.ndarray  # (nb, E)
    Ninv: np.ndarray
    M: np.ndarray
    well_posed: bool
    undetermined: np.ndarray  # (nb, E) bool: not determined by the lines used


def fit_part(ls: LineStats, h: np.ndarray, basis: np.ndarray, part: str, with_m: bool = True) -> PartFit:
    """Weighted least squares of one part with line factors ``h`` (0 drops a line); ``with_m=False`` leaves out
    the covariance's middle ``M`` (an iteration that needs only the estimate)."""
    E = ls.n_conn
    N = _kron_sum(h, basis, basis, ls.F, ls.pairs, E)
    yp = ls.y.real if part == "re" else ls.y.imag
    rhs = ((h[:, None] * basis).T @ yp).reshape(-1)
    Ninv, ok, und = _solve_spd(N)
    del N
    theta = (Ninv @ rhs).reshape(basis.shape[1], E)
    M = _kron_sum(h * h, basis, basis, ls.Q.real / 2.0, ls.pairs, E) if with_m else np.zeros((0, 0))
    return PartFit(theta, Ninv, M, ok, und.reshape(basis.shape[1], E))


def model_c(basis_re: np.ndarray, basis_im: np.ndarray, theta_re: np.ndarray, theta_im: np.ndarray) -> np.ndarray:
    """Per-line connection dynamic stiffness of the model, complex ``(n, E)``."""
    return basis_re @ theta_re + 1j * (basis_im @ theta_im)


def residual_chi2(ls: LineStats, B: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-line weighted residual powers of the real and imaginary parts, and their unit-scale expectations.

    Returns
    -------
    chi2_re, chi2_im, expected
        ``Σ_t w_t (Re r_t)²``, ``Σ_t w_t (Im r_t)²`` and ``Σ_t w_t v_t / 2``, each ``(n,)``.
    """
    r = residuals(ls, B, c)
    return (np.sum(ls.w * r.real**2, axis=1), np.sum(ls.w * r.imag**2, axis=1),
            np.sum(ls.w * ls.var, axis=1) / 2.0)


def residuals(ls: LineStats, B: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Residuals ``z_n − B c_n`` of the touched entries, N/m, complex ``(n, T)`` (``c`` complex ``(n, E)``).

    Notes
    -----
    Formed part by part in place (one complex and one real ``(n, T)`` temporary, not a complex ``B c`` beside
    its parts): the same numbers as ``z − (Re c Bᵀ + i Im c Bᵀ)``.
    """
    r = ls.z - c.real @ B.T
    r.imag -= c.imag @ B.T
    return r


def normalised(r: np.ndarray, w: np.ndarray, s_re: float, s_im: float) -> np.ndarray:
    """Residuals ``r`` (lines × entries) weighted by ``√w`` and divided by their part's noise scale, real parts
    then imaginary parts side by side (lines × components); a part whose scale is 0 is left out.

    With the right weights and scales the components have unit variance: their lag-1 correlation over adjacent
    lines (:func:`lag1`) measures how correlated neighbouring lines' errors are. Each part is formed in its place
    in the output (no part arrays beside their concatenation)."""
    sw = np.sqrt(w)
    parts = [(x, s) for x, s in ((r.real, s_re), (r.imag, s_im)) if s > 0]
    T = r.shape[1]
    out = np.empty((r.shape[0], T * len(parts)))
    for i, (x, s) in enumerate(parts):
        part = out[:, i * T:(i + 1) * T]
        np.multiply(x, sw, out=part)
        part /= s
    return out


RHO_MAX = 0.98
"""Largest adjacent-line correlation an AR(1) inflation is computed for (it diverges as ρ → 1)."""


def ar1_inflation(rho: float) -> tuple[float, float]:
    """``ρ`` clipped to ``[0, RHO_MAX]`` and the AR(1) variance inflation ``(1 + ρ)/(1 − ρ)`` of a mean over
    lines whose errors correlate by ``ρ`` between neighbours (the effective number of lines is ``n`` over it)."""
    rho_c = float(np.clip(rho, 0.0, RHO_MAX))
    return rho_c, (1.0 + rho_c) / (1.0 - rho_c)


@dataclass
class FitResult:
    """Outcome of :func:`robust_fit` on the lines given."""

    theta_re: np.ndarray
    theta_im: np.ndarray
    cov_re: np.ndarray
    cov_im: np.ndarray
    cov_x: np.ndarray
    s_re: float
    s_im: float
    h: np.ndarray
    outlier: np.ndarray
    rho: float
    n_eff: float
    iterations: int
    well_posed: bool
    inflation: float
    robust_s2: float
    """Median-based noise scale² (mean of the two parts): what the fit's lines typically show."""
    undetermined_re: np.ndarray | None = None
    """``(nb_re, E)`` bool: real-part parameters the lines cannot determine (no interval is given for them)."""
    undetermined_im: np.ndarray | None = None
    """``(nb_im, E)`` bool: the same for the imaginary part."""
    dof_re: np.ndarray | None = None
    """Per-parameter degrees of freedom of the real part's variances (``nb_re·E``), when the covariance is the
    residual-based one (:mod:`frfid.engine.hac`); ``None``: one ``n_eff`` for all."""
    dof_im: np.ndarray | None = None
    """The same for the imaginary part."""
    lags: int = -1
    """Lags summed by the residual-based covariance (−1: the model-based covariance)."""


def fitted_share(part: PartFit) -> np.floating:
    """The fitted parameters' share of one part's unit-scale residual power, ``tr(N⁻¹ M)``
    (:func:`noise_scale2`)."""
    return np.trace(part.Ninv @ part.M)


def noise_scale2(chi2: np.ndarray, expected: np.ndarray, h: np.ndarray, share: np.floating | float) -> float:
    """Noise scale² of one part: weighted residual power ``Σ h χ²`` over its unit-scale expectation with the
    fitted parameters' share removed, ``Σ h·expected − tr(N⁻¹ M)`` (``share``, :func:`fitted_share`; when the
    parameters leave no residual degrees of freedom, the expectation without that correction: a scale biased low
    rather than none)."""
    denom = float(np.sum(h * expected) - share)
    num = float(np.sum(h * chi2))
    if denom <= 0.0:
        denom = float(np.sum(h * expected))
    return num / denom if denom > 0 else 0.0


def _line_q(chi_re: np.ndarray, chi_im: np.ndarray, expected: np.ndarray, s2re: float,
            s2im: float) -> tuple[np.ndarray, int]:
    """Normalised residual power per line (≈ 1 on average) and the number of parts that carry noise."""
    top = max(s2re, s2im)
    q = np.zeros_like(chi_re)
    parts = 0
    for chi, s2 in ((chi_re, s2re), (chi_im, s2im)):
        if top > 0 and s2 > 1e-20 * top:
            q += chi / s2
            parts += 1
    ex = np.where(expected > 0, expected, np.inf)
    return q / (max(parts, 1) * ex), parts


def _robust_scales(chi_re: np.ndarray, chi_im: np.ndarray, expected: np.ndarray, active: np.ndarray,
                   nu: int) -> tuple[float, float]:
    """Median-based noise scales² (insensitive to outlier lines)."""
    ref = chi2_ppf(0.5, nu) / nu
    ex = np.where(expected > 0, expected, np.inf)
    a = active & (expected > 0)
    if not a.any():
        return 0.0, 0.0
    s2re, s2im = float(np.median(chi_re[a] / ex[a]) / ref), float(np.median(chi_im[a] / ex[a]) / ref)
    floor = SCALE_FLOOR**2 * max(1.0, s2re, s2im)  # round-off, not noise: never call exact lines outliers
    return max(s2re, floor), max(s2im, floor) if s2im > 0 else 0.0


def _spread(nu: float) -> float:
    """χ²_ν's 90 % point over its median (falls from ∞ towards 1 as ν grows)."""
    return chi2_ppf(0.9, nu) / chi2_ppf(0.5, nu)


def _nu_for_spread(ratio: float, lo: float, hi: float) -> float:
    """The ν in ``[lo, hi]`` whose :func:`_spread` is ``ratio`` (clamped to the ends), to ~1e-12 relative.

    Regula falsi with the Illinois step on log ν: about ten quantile pairs where bisection took forty.
    """
    if _spread(hi) >= ratio:
        return hi
    a, b = math.log(lo), math.log(hi)
    fa, fb = _spread(lo) - ratio, _spread(hi) - ratio
    if fa <= 0:
        return lo
    for _ in range(100):
        c = b - fb * (b - a) / (fb - fa)
        fc = _spread(math.exp(c)) - ratio
        if fc == 0 or abs(c - b) <= 1e-13 * max(1.0, abs(c)):
            return math.exp(c)
        if (fc > 0) == (fb > 0):
            fa *= 0.5  # Illinois: keep the stale end from stalling the bracket
        else:
            a, fa = b, fb
        b, fb = c, fc
    return math.exp(b)


def _calibrate(q: np.ndarray, live: np.ndarray, nu_max: int) -> tuple[np.ndarray, float]:
    """Rescale the per-line statistic to ``χ²_ν/ν`` with ``ν`` matched to its spread (median and 90 % point).

    A line's entries are correlated and unequally noisy, so its normalised residual power spreads more than
    ``χ²`` with one degree of freedom per equation would; taking the spread from the data keeps the robust step
    from calling ordinary lines outliers (and, with skewed errors, from biasing the estimate by trimming them).
    """
    x = q[live]
    if x.size < 10:
        return q, float(nu_max)
    med = float(np.median(x))
    if med <= 0:
        return q, float(nu_max)
    ratio = float(np.quantile(x, 0.9)) / med
    nu = _nu_for_spread(ratio, 0.5, float(nu_max))
    return q * (chi2_ppf(0.5, nu) / nu) / med, float(nu)


def lag1(u: np.ndarray, line_index: np.ndarray) -> float:
    """Lag-1 autocorrelation of normalised residuals ``u`` (lines × components) over adjacent used lines."""
    if u.shape[0] < 3:
        return 0.0
    adjacent = np.diff(line_index) == 1
    # views when every used line has its neighbour (the usual case): no copies of u beside its products
    a, b = (u[:-1], u[1:]) if adjacent.all() else (u[:-1][adjacent], u[1:][adjacent])
    num = float(np.sum(a * b))
    den = 0.5 * float(np.sum(a**2) + np.sum(b**2))
    return num / den if den > 0 else 0.0


def _standing_still(c: np.ndarray, previous: np.ndarray, rtol: float = 1e-12) -> bool:
    """True when no connection's modelled dynamic stiffness moved by more than ``rtol`` of its own size (each
    connection on its own scale, so a soft connection next to a stiff one still counts; a damping change counts
    once it reaches ``rtol`` of the connection's |k + jωd|, far below any statistical error)."""
    return bool(np.all(np.max(np.abs(c - previous), axis=0) <= rtol * np.max(np.abs(c), axis=0)))


def robust_fit(ls: LineStats, B: np.ndarray, model: Model, active: np.ndarray, line_index: np.ndarray, *,
               robust: bool = True, max_iter: int = 50) -> FitResult:
    """Weighted least squares with an optional Huber IRLS step and outlier rejection, and its covariance.

    Parameters
    ----------
    ls
        Per-line statistics.
    B
        Pattern matrix ``(T, E)``.
    model
        Parameter model.
    active
        ``(n,)`` lines that take part.
    line_index
        Position of each line in the full grid (for the lag-1 autocorrelation over adjacent lines).
    robust
        Down-weight lines with large normalised residuals (Huber) and reject gross outliers.
    """
    phi, psi = model.re_basis(ls.omega), model.im_basis(ls.omega)
    T = B.shape[0]
    h = active.astype(float)
    outlier = np.zeros(active.shape, dtype=bool)
    it = 0
    c_previous = None
    for it in range(1, max_iter + 1):  # noqa: B007 - `it` is reported
        fr, fi = fit_part(ls, h, phi, "re", with_m=False), fit_part(ls, h, psi, "im", with_m=False)
        c = model_c(phi, psi, fr.theta, fi.theta)
        if not robust:
            break
        if c_previous is not None and _standing_still(c, c_previous):
            break  # exact data: weights dithering in round-off move nothing
        c_previous = c
        chi_re, chi_im, expected = residual_chi2(ls, B, c)
        live = h > 0
        s2re, s2im = _robust_scales(chi_re, chi_im, expected, live, T)
        q, parts = _line_q(chi_re, chi_im, expected, s2re, s2im)
        q, nu = _calibrate(q, live & (expected > 0), T * max(parts, 1))
        cut = chi2_isf(OUTLIER_PVALUE, nu) / nu
        new_out = live & (q > cut)
        outlier |= new_out
        c2 = chi2_ppf(HUBER_QUANTILE, nu) / nu
        with np.errstate(divide="ignore", invalid="ignore"):
            hub = np.where(q > c2, np.sqrt(c2 / q), 1.0)
        h_new = np.where(active & ~outlier, hub, 0.0)
        if np.max(np.abs(h_new - h)) < 1e-6:
            h = h_new
            break
        h = h_new
    del c_previous  # a complex (n, E) array: not held through the final fit
    fr, fi = fit_part(ls, h, phi, "re"), fit_part(ls, h, psi, "im")
    c = model_c(phi, psi, fr.theta, fi.theta)
    chi_re, chi_im, expected = residual_chi2(ls, B, c)
    rs_re, rs_im = _robust_scales(chi_re, chi_im, expected, h > 0, T)
    s2re = noise_scale2(chi_re, expected, h, fitted_share(fr))
    s2im = noise_scale2(chi_im, expected, h, fitted_share(fi))
    used = h > 0
    # lag-1 autocorrelation of normalised residuals over adjacent used lines
    u = normalised(residuals(ls, B, c)[used], ls.w[used] * h[used, None], np.sqrt(max(s2re, 0.0)),
                   np.sqrt(max(s2im, 0.0)))
    rho = lag1(u, line_index[used]) if u.shape[1] else 0.0
    _, inflation = ar1_inflation(rho)
    n_used = int(used.sum())
    n_eff = n_used / inflation
    Mx = _kron_sum(h * h, phi, psi, -ls.Q.imag / 2.0, ls.pairs, ls.n_conn)
    cov_re = s2re * inflation * (fr.Ninv @ fr.M @ fr.Ninv)
    cov_im = s2im * inflation * (fi.Ninv @ fi.M @ fi.Ninv)
    cov_x = np.sqrt(s2re * s2im) * inflation * (fr.Ninv @ Mx @ fi.Ninv)
    return FitResult(fr.theta, fi.theta, cov_re, cov_im, cov_x, float(np.sqrt(max(s2re, 0.0))),
                     float(np.sqrt(max(s2im, 0.0))), h, outlier, rho, n_eff, it, fr.well_posed and fi.well_posed,
                     inflation, 0.5 * (rs_re + rs_im), fr.undetermined, fi.undetermined)


def per_line_estimates(ls: LineStats, s_re: float, s_im: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-line connection dynamic stiffness and the standard errors of its real and imaginary parts.

    A connection with no entry left on a line gets 0 there.

    Returns
    -------
    c, std_re, std_im
        Complex ``(n, E)`` N/m; ``(n, E)`` N/m each.
    """
    n, E = ls.y.shape
    c = np.zeros((n, E), dtype=np.complex128)
    d = np.zeros((n, E))
    for g in ls.groups:
        gi = list(g)
        Fg = ls.group_block(ls.F, g)
        Qg = ls.group_block(ls.Q.real, g) / 2.0
        empty = np.diagonal(Fg, axis1=1, axis2=2) <= 0
        Finv = np.linalg.inv(Fg + empty[:, :, None] * np.eye(len(g)))
        c[:, gi] = np.einsum("nef,nf->ne", Finv, ls.y[:, gi])
        V = np.einsum("nef,nfg,ngh->neh", Finv, Qg, Finv)
        d[:, gi] = np.sqrt(np.clip(np.diagonal(V, axis1=1, axis2=2), 0.0, None))
    return c, s_re * d, s_im * d


MAX_BOOTSTRAP = 100_000
"""Most bootstrap replicates a run takes: the Monte Carlo error of a percentile interval from this many is a few
tenths of a percent of its width (2000 are usual); more only costs time."""


def usable_memory() -> int:
    """Bytes of memory available (:func:`frfid.resources.available_memory`; 1 GiB when nothing says)."""
    found = available_memory()
    return (1 << 30) if found is None else found


def bootstrap_limit(n_lines: int, n_conn: int, n_basis: int, memory: int | None = None) -> tuple[int, int]:
    """The most replicates :func:`bootstrap` may take for this problem, and the bytes each needs.

    Each replicate holds its block counts (at most one per line) and, per real/imaginary part, a dense normal
    matrix ``(n_basis·E)²`` with its copies in the solve; the replicates may use half the available memory, and
    never more than :data:`MAX_BOOTSTRAP` are taken.
    """
    per = 8 * (n_lines + 2 * (4 * (n_basis * n_conn) ** 2 + 4 * n_basis * n_conn))
    memory = usable_memory() if memory is None else memory
    return int(min(MAX_BOOTSTRAP, memory // 2 // per)), per


def bootstrap(ls: LineStats, h: np.ndarray, model: Model, line_index: np.ndarray, replicates: int, seed: int,
              rho: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Non-overlapping block bootstrap over the used lines, with the fit's weights held fixed.

    Returns
    -------
    theta_re, theta_im, block_length
        Replicates ``(B, nb_re, E)`` and ``(B, nb_im, E)``; the block length in lines.
    """
    used = np.nonzero(h > 0)[0]
    n = used.size
    phi, psi = model.re_basis(ls.omega[used]), model.im_basis(ls.omega[used])
    hu = h[used]
    F = ls.F[used]
    rc = max(0.0, min(rho, 0.95))
    L = int(max(np.ceil(n ** (1.0 / 3.0)), np.ceil(2.0 * (1.0 + rc) / (1.0 - rc)), 1))
    L = min(L, max(n // 4, 1))
    nblocks = n // L
    block = np.minimum(np.arange(n) // L, nblocks - 1)  # the remainder joins the last block
    E = ls.n_conn

    def sums(basis: np.ndarray, yp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        coef = hu[:, None, None] * basis[:, :, None] * basis[:, None, :]
        G = (coef.reshape(n, -1, 1) * F[:, None, :]).reshape(n, -1)
        g = ((hu[:, None] * basis)[:, :, None] * yp[:, None, :]).reshape(n, -1)
        SG = np.zeros((nblocks, G.shape[1]))
        Sg = np.zeros((nblocks, g.shape[1]))
        np.add.at(SG, block, G)
        np.add.at(Sg, block, g)
        return SG, Sg

    rng = np.random.default_rng(seed)
    counts = np.stack([np.bincount(rng.integers(0, nblocks, nblocks), minlength=nblocks)
                       for _ in range(replicates)]).astype(float)
    out = []
    for basis, yp in ((phi, ls.y.real[used]), (psi, ls.y.imag[used])):
        SG, Sg = sums(basis, yp)
        nb = basis.shape[1]
        dense = np.zeros((replicates, nb, nb, E, E))
        dense[:, :, :, ls.pairs[:, 0], ls.pairs[:, 1]] = (counts @ SG).reshape(replicates, nb, nb, -1)
        Nb = dense.transpose(0, 1, 3, 2, 4).reshape(replicates, nb * E, nb * E)
        bb = counts @ Sg
        dg = np.sqrt(np.clip(np.diagonal(Nb, axis1=1, axis2=2), 0.0, None))
        dg = np.where(dg > 0, dg, 1.0)  # columns scaled to unit diagonal, as in _solve_spd
        Ns = Nb / (dg[:, :, None] * dg[:, None, :])
        try:
            sol = np.linalg.solve(Ns, (bb / dg)[..., None])[..., 0] / dg
        except np.linalg.LinAlgError:
            sol = np.stack([np.linalg.lstsq(Ns[i], bb[i] / dg[i], rcond=1e-12)[0] / dg[i]
                            for i in range(replicates)])
        out.append(sol.reshape(replicates, basis.shape[1], E))
    return out[0], out[1], L
