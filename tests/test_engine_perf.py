"""Speed and memory of the engine: batched over lines, processed in chunks."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from frfid.engine import identify
from frfid.frf import FRFData
from frfid.simulate import Structure, add_noise, to_frfdata
from tests.engine_cases import steel_bar


def grounded_bar(n_lines: int, m: int, noise: float = 0.005, seed: int = 0) -> tuple[FRFData, FRFData, np.ndarray]:
    """A bar on ``m`` grounded spring–dampers (2e5 … 5e7 N/m) at every other node, measured there."""
    s = Structure([steel_bar(n_elements=2 * m)])
    dofs = [f"{k}Z+" for k in range(1, 2 * m, 2)]
    ks = np.geomspace(2e5, 5e7, m)
    for d, k in zip(dofs, ks, strict=True):
        s.ground(d, k, 2e-4 * k)
    f = np.linspace(5, 805, n_lines)
    rng = np.random.default_rng(seed)
    return (to_frfdata(f, add_noise(s.receptance(f, dofs), noise, rng), dofs, source="conn"),
            to_frfdata(f, add_noise(s.without_connections().receptance(f, dofs), noise, rng), dofs, source="free"),
            ks)


def test_six_dofs_6400_lines_accurate() -> None:
    """The benchmark's size (its speed is measured by ``make bench``, never asserted here)."""
    conn, free, ks = grounded_bar(6400, 6)
    res = identify(conn, free)
    for cr, k in zip(res.connections, ks, strict=True):
        assert abs(cr["stiffness"].value - k) < 4 * cr["stiffness"].std_error


def test_peak_memory_stays_near_the_input() -> None:
    """Chunked pass: what identify allocates on top of its inputs stays well below the inputs' size."""
    conn, free, _ = grounded_bar(4096, 16)
    size = conn.values.nbytes + free.values.nbytes  # 34 MB, processed in chunks of ~1000 lines
    tracemalloc.start()
    try:
        identify(conn, free)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # measured: 0.76 x (1.01 x before the fits shared one copy of the scan's per-line arrays and freed their
    # temporaries early; 0.6 x before the scale-factor test and the leakage-bias arrays of issues 21-22): the
    # per-line arrays held (0.50 x after the fit, 0.60 x with the per-line results) plus the largest stage's
    # temporaries (the FRF-level check's blocks, 0.26 x: a fixed size, 1024 lines in blocks of 128, large beside
    # these small inputs); a stage holding a per-line matrix stack of the check DOFs adds 0.5 x or more
    assert peak < 1.2 * size


@pytest.mark.slow
def test_65536_lines_24_dofs_two_states() -> None:
    conn, free, ks = grounded_bar(65536, 24, noise=0.002)
    size = conn.values.nbytes + free.values.nbytes  # 1.2 GB
    tracemalloc.start()
    try:
        res = identify(conn, free)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # measured: 0.45 x (0.70 x before the fits shared one copy of the scan's per-line arrays and freed their
    # temporaries early): 0.37 x held after the fit (0.18 x of it the untouched entries and their variances, kept
    # in single precision for the topology check) plus the largest stage's temporaries (the screened fit and the
    # scale-factor refit, 0.09 x each)
    assert peak < 0.6 * size
    z = [(cr["stiffness"].value - k) / cr["stiffness"].std_error for cr, k in zip(res.connections, ks,
                                                                                    strict=True)]
    assert np.mean(np.abs(z) < 3) > 0.8



@pytest.mark.parametrize("per_line", [1, 3])
@pytest.mark.parametrize("complex_x", [False, True])
def test_sparse_sums_equal_dense(per_line: int, complex_x: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    """The per-band bases' sparse normal-matrix sum and leverage equal the dense ones (to round-off)."""
    import frfid.engine.fit as fit
    import frfid.engine.hac as hac

    rng = np.random.default_rng(3)
    n, nb, E = 400, 12, 2
    band = np.sort(rng.integers(0, nb, n))
    x = rng.standard_normal(n)
    basis = np.zeros((n, nb * per_line))
    for d in range(per_line):
        basis[np.arange(n), band * per_line + d] = x**d
    basis[::7] = 0.0  # lines without any basis function
    pairs = np.array([[0, 0], [0, 1], [1, 1]])
    X = rng.random((n, 3)) + (1j * rng.random((n, 3)) if complex_x else 0.0)
    h = rng.random(n)

    class LS:  # the fields _leverage reads
        n_conn, F = E, X.real

    LS.pairs = pairs
    Ninv = np.linalg.inv(fit._kron_sum(h, basis, basis, X.real, pairs, E) + np.eye(nb * per_line * E))
    sparse = fit._kron_sum(h, basis, basis, X, pairs, E), hac._leverage(LS, h, basis, Ninv)
    assert fit.sparse_structure(basis) is not None  # the sparse path was taken
    monkeypatch.setattr(fit, "SPARSE_PER_LINE", 0)
    monkeypatch.setattr(hac, "SPARSE_PER_LINE", 0)
    other = basis.copy()  # a new array: not in the structure cache
    assert fit.sparse_structure(other) is None
    dense = fit._kron_sum(h, other, other, X, pairs, E), hac._leverage(LS, h, other, Ninv)
    for s, d in zip(sparse, dense, strict=True):
        assert np.max(np.abs(s - d)) <= 1e-12 * np.max(np.abs(d))
    assert np.max(np.abs(dense[0])) > 0 and np.max(dense[1]) > 0
