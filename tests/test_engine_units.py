"""Unit tests of the engine's parts: connections, patterns, noise model, batched inversion and propagation."""

from __future__ import annotations

import numpy as np
import pytest

from frfid.dof import DOF
from frfid.engine import Connection
from frfid.engine.connections import build_patterns
from frfid.engine.noise import entry_variances, loo_smooth, second_difference_ratio, symmetrisation_factor
from frfid.engine.stiffness import invert, propagate
from frfid.errors import InputError


# ---------------------------------------------------------------------- connections
def test_connection_names_and_parse() -> None:
    g = Connection.ground("11Z+")
    assert (g.kind, g.dofs, g.name) == ("ground", (DOF(11, "Z"),), "11Z+")
    p = Connection.pair("21Z+", "101Z+")
    assert (p.kind, p.name) == ("pair", "21Z+:101Z+")
    assert Connection.parse("21Z+:101Z+") == p
    assert Connection.parse(" 11z ") == g
    assert Connection.parse("11Z-") == g  # the direction's sign does not change a spring
    assert Connection.parse("101:Z+") == Connection.ground("101Z+")  # node:direction is one DOF
    for bad in ("", "abc", "11Z+:xyz", "1Z+:2Z+:3Z+", "11Z+:11Z+"):
        with pytest.raises(ValueError):
            Connection.parse(bad)


def test_patterns_ground_and_pair() -> None:
    dofs = [DOF(1, "Z"), DOF(2, "Z"), DOF(3, "Z")]
    pat = build_patterns([Connection.ground("1Z+"), Connection.pair("2Z+", "3Z+")], dofs)
    entries = {tuple(t): i for i, t in enumerate(pat.touched)}
    assert set(entries) == {(0, 0), (1, 1), (2, 2), (1, 2)}
    assert pat.B[entries[(0, 0)]].tolist() == [1.0, 0.0]
    assert pat.B[entries[(1, 2)]].tolist() == [0.0, -1.0]
    assert pat.B[entries[(2, 2)]].tolist() == [0.0, 1.0]
    assert pat.untouched.sum() == 2  # (0, 1) and (0, 2)
    assert sorted(map(sorted, pat.groups)) == [[0], [1]]
    assert len(pat.cov_pairs) == 3  # the pair's three entries are correlated


def test_patterns_reject_inseparable_connections() -> None:
    dofs = [DOF(1, "Z"), DOF(2, "Z")]
    both = build_patterns([Connection.ground("1Z+"), Connection.ground("2Z+"), Connection.pair("1Z+", "2Z+")], dofs)
    assert both.B.shape == (3, 3)  # two grounds and the pair between them are separable (the off-diagonal entry)
    assert len(both.groups) == 1
    with pytest.raises(InputError, match="cannot be told apart"):
        build_patterns([Connection.ground("1Z+"), Connection.ground("1Z+")], dofs)


# ---------------------------------------------------------------------- noise
def test_loo_smooth_leaves_the_line_out_and_survives_many_decades() -> None:
    v = np.array([1.0, 1e20, 1.0, 1.0, 1.0, 1.0, 1.0])
    s = loo_smooth(v, 2)
    assert s[1] == pytest.approx(1.0)  # its own huge value is not used
    assert s[0] == pytest.approx((1e20 + 1.0) / 2)
    assert s[-1] == pytest.approx(1.0)  # no cancellation from a cumulative sum after 1e20
    assert loo_smooth(np.ones((5, 3)), 2).shape == (5, 3)


def test_entry_variances_relative_and_coherence() -> None:
    H = np.array([[[2.0, 1.0j], [1.0j, 4.0]]])
    alpha = symmetrisation_factor(np.array([[True, True], [True, True]]))
    U = entry_variances(H, alpha)
    assert U[0, 0, 0] == pytest.approx(4.0)  # |H|² on the diagonal
    assert U[0, 0, 1] == pytest.approx(0.5)  # mean of two independent estimates: (1 + 1)/4
    alpha_f = symmetrisation_factor(np.array([[True, True], [False, True]]))  # H_10 filled by reciprocity
    assert entry_variances(H, alpha_f)[0, 0, 1] == pytest.approx(1.0)
    coh = np.full(H.shape, 0.5)
    Uc = entry_variances(H, alpha, coh, n_avg=4)
    assert Uc[0, 1, 1] == pytest.approx(16.0 * (1 - 0.5) / (0.5 * 4))


def test_second_difference_ratio_sees_white_noise() -> None:
    rng = np.random.default_rng(3)
    n = 4000
    H = np.full((n, 2, 2), 1.0 + 0.5j)
    sigma2 = 1e-4
    noise = (rng.standard_normal((n, 2, 2)) + 1j * rng.standard_normal((n, 2, 2))) * np.sqrt(sigma2 / 2)
    noise = np.triu(noise) + np.swapaxes(np.triu(noise, 1), 1, 2)  # symmetric, independent upper triangle
    ratio, k = second_difference_ratio(H + noise, np.full((n, 2, 2), sigma2))
    assert k == 3
    assert np.nanmean(ratio) == pytest.approx(1.0, abs=0.05)
    assert np.isnan(ratio[0]) and np.isnan(ratio[-1])


# ---------------------------------------------------------------------- inversion and propagation
def test_invert_flags_singular_and_non_finite_lines() -> None:
    H = np.stack([np.eye(2), np.ones((2, 2)), np.full((2, 2), np.nan), 2 * np.eye(2), np.diag([1.0, 1e-14])])
    Z, bad, cond = invert(H.astype(complex))
    assert bad.tolist() == [False, True, True, False, True]
    assert np.isfinite(Z).all()
    assert Z[3] == pytest.approx(0.5 * np.eye(2))
    assert cond[0] == pytest.approx(2.0)  # Frobenius: ‖I‖‖I‖ = 2


def test_batched_inverse_difference_matches_a_reference_loop() -> None:
    rng = np.random.default_rng(0)
    A = rng.standard_normal((50, 3, 3)) + 1j * rng.standard_normal((50, 3, 3))
    Hc, Hf = A + np.swapaxes(A, 1, 2), A @ np.swapaxes(A, 1, 2) + np.eye(3)
    Zc, _, _ = invert(Hc)
    Zf, _, _ = invert(Hf)
    ref = np.array([np.linalg.inv(Hc[i]) - np.linalg.inv(Hf[i]) for i in range(50)])
    np.testing.assert_allclose(Zc - Zf, ref, rtol=1e-10, atol=1e-12)


def test_propagated_covariances_match_monte_carlo() -> None:
    rng = np.random.default_rng(0)
    m = 3
    A = rng.standard_normal((m, m)) + 1j * rng.standard_normal((m, m))
    H = A + A.T + 3 * np.eye(m)
    Z = np.linalg.inv(H)
    U = rng.uniform(0.5, 2.0, (m, m))
    U = (U + U.T) / 2 * 1e-8
    quads = np.array([[0, 0, 0, 0], [0, 1, 0, 1], [0, 1, 1, 1], [2, 2, 0, 0], [1, 2, 2, 1]])
    pred = propagate(Z[None], U[None], quads)[0]
    e = (rng.standard_normal((40000, m, m)) + 1j * rng.standard_normal((40000, m, m))) / np.sqrt(2)
    e = np.triu(e) + np.swapaxes(np.triu(e, 1), 1, 2)
    dZ = np.linalg.inv(H + e * np.sqrt(U)) - Z
    emp = np.array([np.mean(dZ[:, a, b] * np.conj(dZ[:, c, d])) for a, b, c, d in quads])
    np.testing.assert_allclose(emp, pred, atol=0.03 * np.abs(pred).max())
    assert np.all(pred[:2].real > 0) and np.allclose(pred[:2].imag, 0.0)
