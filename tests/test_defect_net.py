"""A net under the engine: one test per class of plausible defect that the rest of the fast suite let through.

Each test asserts against a truth computed here, independently of the implementation (a weighted least-squares
HAC covariance written out in numpy, Student-t quantiles from scipy, finite differences of the estimate, the
exact matrices of a synthetic joint, SI unit factors from the unit constants), or against a decision the
implementation documents, on a case built to sit just either side of its threshold. docs/testing.md lists which
defect each test catches and how that was shown (the defect injected by hand, the test failing, reverted).

Only public entry points are used: :func:`frfid.engine.identify` and the public functions of the engine's stage
modules (``hac``, ``fit``, ``setup_checks``, ``budget``, ``joints``), never private names of ``frfid.engine.core``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from frfid.engine import Connection, identify
from frfid.engine.fit import MODELS, LineStats, robust_fit
from frfid.engine.hac import empirical_covariance
from tests.conftest import TRUTH, two_mounts

GROUNDS = [Connection.ground(d) for d in TRUTH]


# ---------------------------------------------------------------------------------------------- HAC covariance
def _ma_noise(rng: np.random.Generator, n: int, kernel: tuple[float, ...]) -> np.ndarray:
    """Unit-variance moving-average noise over ``n`` lines (correlated over ``len(kernel) − 1`` lags)."""
    k = np.asarray(kernel, float) / np.sqrt(np.sum(np.square(kernel)))
    e = rng.standard_normal(n + k.size - 1)
    return np.convolve(e, k, mode="valid")


def _hac_by_hand(x: np.ndarray, y: np.ndarray, w: np.ndarray, var: np.ndarray,
                 lags: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Weighted least squares of ``y`` on the columns of ``x`` (weights ``w``), with the HC2 + HAC sandwich.

    Returns ``theta``, the covariance, the scores (for the cross covariance), ``N⁻¹`` and the degrees of freedom
    (effective lines ``(Σc)²/Σc²`` over the model contributions ``c_t = (x_t N⁻¹)² w_t² var_t / 2``, divided by
    the lag inflation of the score variance).
    """
    N = (x * w[:, None]).T @ x
    Ni = np.linalg.inv(N)
    theta = Ni @ ((x * w[:, None]).T @ y)
    r = y - x @ theta
    lev = w * np.einsum("ti,ij,tj->t", x, Ni, x)
    g = x * (w * r / np.sqrt(1.0 - np.minimum(lev, 0.9)))[:, None]
    M0 = g.T @ g
    M = M0.copy()
    for k in range(1, lags + 1):
        M += g[:-k].T @ g[k:] + g[k:].T @ g[:-k]
    cov = Ni @ M @ Ni
    c = (x @ Ni) ** 2 * (w**2 * var / 2.0)[:, None]
    dof = c.sum(axis=0) ** 2 / np.sum(c**2, axis=0) / np.maximum(np.diagonal(M) / np.diagonal(M0), 1.0)
    return theta, cov, g, Ni, dof


def test_residual_covariance_is_the_hc2_hac_sandwich_of_a_small_regression() -> None:
    """One grounded connection on 60 lines, errors correlated over two lines (MA(2)), weights spread over two
    decades and two lines that carry much of the information (leverage up to the 0.9 cap): the residual-based
    covariance, its lag count and its degrees of freedom are those of the HC2 + HAC sandwich written out by hand.
    Catches a covariance without the leverage correction, one summed at lag 0 only, and degrees of freedom not
    divided by the lag inflation."""
    n = 60
    rng = np.random.default_rng(5)
    omega = 2 * np.pi * np.linspace(10.0, 300.0, n)
    w = np.exp(rng.normal(0.0, 1.0, n))
    w[[7, 41]] *= [60.0, 3000.0]  # line 41 alone nearly determines the stiffness: leverage above the cap
    var = 1.0 / w
    k_true, d_true = 2e5, 40.0
    sd = np.sqrt(var / 2.0)
    z = k_true + 1j * omega * d_true + sd * (_ma_noise(rng, n, (1, 1, 1)) + 1j * _ma_noise(rng, n, (1, 1, 1)))
    B = np.ones((1, 1))
    ls = LineStats.build(omega, z[:, None], w[:, None], var[:, None], np.zeros((n, 0), complex), B,
                         np.zeros((0, 2), dtype=np.intp), ((0,),))
    line = np.arange(n)
    fit = robust_fit(ls, B, MODELS["kd"], np.ones(n, bool), line, robust=False)
    emp = empirical_covariance(ls, B, MODELS["kd"], fit, line)
    assert emp.lags == 2  # the true correlation length of MA(2) errors
    lev_re = w / w.sum()
    assert lev_re.max() > 0.9  # the cap is reached (and the test depends on it)
    t_re, cov_re, g_re, ni_re, dof_re = _hac_by_hand(np.ones((n, 1)), z.real, w, var, 2)
    t_im, cov_im, g_im, ni_im, dof_im = _hac_by_hand(omega[:, None], z.imag, w, var, 2)
    np.testing.assert_allclose(emp.theta_re.ravel(), t_re, rtol=1e-12)
    np.testing.assert_allclose(emp.theta_im.ravel(), t_im, rtol=1e-12)
    np.testing.assert_allclose(emp.cov_re, cov_re, rtol=1e-6)
    np.testing.assert_allclose(emp.cov_im, cov_im, rtol=1e-6)
    Mx = g_re.T @ g_im
    for k in (1, 2):
        Mx += g_re[:-k].T @ g_im[k:] + g_re[k:].T @ g_im[:-k]
    np.testing.assert_allclose(emp.cov_x, ni_re @ Mx @ ni_im, rtol=1e-6)
    np.testing.assert_allclose(emp.dof_re, dof_re, rtol=1e-6)
    np.testing.assert_allclose(emp.dof_im, dof_im, rtol=1e-6)


def test_intervals_use_student_t_on_each_parameters_own_degrees_of_freedom() -> None:
    """Half-width = t_{ν}((1 + p)/2) · se with ν the parameter's own degrees of freedom (scipy's quantile), at
    two confidence levels: a one-sided quantile (t at p) or the normal quantile would be off by 10–20 %."""
    conn, free = two_mounts(noise=0.01, seed=3, n_lines=200)
    for p in (0.95, 0.90):
        res = identify(conn, free, GROUNDS, confidence=p)
        seen = 0
        for c in res.connections:
            for name, est in c.parameters.items():
                assert est.dof is not None and 3 < est.dof < 400, (c.name, name, est.dof)
                half = 0.5 * (est.ci[1] - est.ci[0])
                assert half == pytest.approx(stats.t.ppf(0.5 + p / 2, est.dof) * est.std_error, rel=1e-7)
                assert est.value == pytest.approx(0.5 * (est.ci[0] + est.ci[1]), rel=1e-12)
                seen += 1
        assert seen == 4


# ---------------------------------------------------------------------------------------------- budget
def test_budget_coverage_factor_is_the_two_sided_student_t_quantile() -> None:
    """The total interval's coverage factor is t_{ν_eff}((1 + p)/2), ν_eff by Welch–Satterthwaite from the
    parameter's own degrees of freedom (scipy's quantile; a one-sided t_{ν}(p) is 16 % short at p = 0.95)."""
    conn, free = two_mounts(noise=0.005, seed=1, n_lines=200)
    for p in (0.95, 0.80):
        res = identify(conn, free, GROUNDS, confidence=p, uncertainty={"calibration": 0.004, "type_b": 0.002})
        for c in res.connections:
            for name, est in c.parameters.items():
                b = c.budget[name]
                u = math.sqrt(est.std_error**2 + (0.004 * est.value) ** 2 + (0.002 * est.value) ** 2)
                nu = est.dof * (u / est.std_error) ** 4
                k = stats.t.ppf(0.5 + p / 2, nu)
                assert b["coverage_factor"] == pytest.approx(k, rel=1e-7), (c.name, name)
                assert b["ci"] == pytest.approx([est.value - k * u, est.value + k * u], rel=1e-9)


def _scaled(data, factor: float):
    return replace(data, values=data.values * factor)


def test_per_state_calibration_sensitivities_are_the_derivatives_of_the_estimate() -> None:
    """Exact FRFs: a calibration error ``a`` of one state changes each estimate by ``a · ∂θ/∂a``; the budget's
    connected-state and free-state terms are ``u · |∂θ/∂a|`` with the derivative of that state, here taken by
    central finite differences of the whole identification (a weighted fit of exact data: the weights' change
    is second order; no robust step, whose weights a perturbation of exact data would move). The two states'
    derivatives differ by the connection itself (``−H_c⁻¹`` against ``H_f⁻¹ = H_c⁻¹ − Zc``), so swapping them
    is caught."""
    conn, free = two_mounts(noise=0.0, n_lines=200)
    kw = {"noise": "relative", "robust": False}
    u = 0.01
    res = identify(conn, free, GROUNDS, uncertainty={"calibration_connected": u, "calibration_free": u}, **kw)
    h = 1e-6

    def estimates(c_factor: float, f_factor: float) -> dict[tuple[str, str], float]:
        r = identify(_scaled(conn, c_factor), _scaled(free, f_factor), GROUNDS, **kw)
        return {(c.name, p): e.value for c in r.connections for p, e in c.parameters.items()}

    plus_c, minus_c = estimates(1 + h, 1.0), estimates(1 - h, 1.0)
    plus_f, minus_f = estimates(1.0, 1 + h), estimates(1.0, 1 - h)
    differ = 0
    for c in res.connections:
        for p in c.parameters:
            d_conn = (plus_c[(c.name, p)] - minus_c[(c.name, p)]) / (2 * h)
            d_free = (plus_f[(c.name, p)] - minus_f[(c.name, p)]) / (2 * h)
            comp = c.budget[p]["components"]
            assert comp["calibration_connected"] == pytest.approx(u * abs(d_conn), rel=1e-4), (c.name, p)
            assert comp["calibration_free"] == pytest.approx(u * abs(d_free), rel=1e-4), (c.name, p)
            differ += abs(abs(d_conn) - abs(d_free)) > 0.05 * max(abs(d_conn), abs(d_free))
    assert differ >= 2  # the test can tell the two states apart


# ---------------------------------------------------------------------------------------------- set-up checks
def test_misfit_thresholds_decide_just_either_side() -> None:
    """The documented limits: a connection's residuals 5× the FRFs' own noise, or a lag-1 residual correlation
    of 0.8, mark its interval unreliable. 10 % either side of each limit decides the other way (a threshold
    doubled, halved or moved by one unit is caught)."""
    from frfid.engine.setup_checks import Misfit, misfit_reasons

    assert misfit_reasons(Misfit(0.0, 5.5, 200)) and not misfit_reasons(Misfit(0.0, 4.5, 200))
    assert misfit_reasons(Misfit(0.88, None, 200)) and not misfit_reasons(Misfit(0.72, None, 200))
    assert not misfit_reasons(Misfit(-0.95, 0.2, 200))  # anti-correlated, small residuals: nothing systematic
    assert len(misfit_reasons(Misfit(0.9, 30.0, 200))) == 2


def _untouched(mean: float, spread: float, n: int = 100):
    """Untouched-entry test on ``n`` lines of unit predicted variance whose values are ``mean ± spread``
    (alternating): the median normalised power is ``(mean ± spread)²`` over ln 2, the z-score ``mean · √n``."""
    from frfid.dof import parse_dof
    from frfid.engine.setup_checks import untouched_entries

    z = (mean + spread * (-1.0) ** np.arange(n))[:, None].astype(complex)
    dofs = [parse_dof("1Z+"), parse_dof("2Z+")]
    mask = np.array([[False, True], [False, False]])
    rows, suspects = untouched_entries(z, np.ones((n, 1)), mask, dofs, np.ones(n, bool), 1.0)
    return rows[0], suspects


def test_untouched_entry_thresholds_decide_just_either_side() -> None:
    """An untouched entry is a missing connection when its median normalised power exceeds 10 (≈ 1 for noise)
    and its mean is more than 5 standard errors from 0; each limit 10 % either side, the other far beyond."""
    ln2 = math.log(2.0)
    row, hit = _untouched(math.sqrt(11.0 * ln2), 0.0)  # median ratio 11, z ≈ 28
    assert row["median_power_ratio"] == pytest.approx(11.0, rel=1e-9) and len(hit) == 1
    row, hit = _untouched(math.sqrt(9.0 * ln2), 0.0)
    assert row["median_power_ratio"] == pytest.approx(9.0, rel=1e-9) and hit == []
    row, hit = _untouched(0.55, 10.0)  # power ≈ 100/ln 2 per line, mean 5.5 standard errors from 0
    assert row["z"] == pytest.approx(5.5, rel=1e-9) and row["median_power_ratio"] > 100 and len(hit) == 1
    row, hit = _untouched(0.45, 10.0)
    assert row["z"] == pytest.approx(4.5, rel=1e-9) and hit == []
    # with correlated lines the mean's standard error widens by the variance inflation (z = 5.5 / √1.5)
    from frfid.dof import parse_dof
    from frfid.engine.setup_checks import untouched_entries

    z = (0.55 + 10.0 * (-1.0) ** np.arange(100))[:, None].astype(complex)
    rows, hit = untouched_entries(z, np.ones((100, 1)), np.array([[False, True], [False, False]]),
                                  [parse_dof("1Z+"), parse_dof("2Z+")], np.ones(100, bool), 1.0, inflation=1.5)
    assert rows[0]["z"] == pytest.approx(5.5 / math.sqrt(1.5), rel=1e-9) and hit == []


def test_swap_threshold_decides_just_either_side() -> None:
    """States look swapped when a stiffness is more than 3 standard errors below 0 and no stiffness or damping is
    more than 3 standard errors above it (undetermined and insignificant estimates carry no evidence)."""
    from frfid.engine.setup_checks import swapped

    def negative(z: float) -> list[dict[str, tuple[float, float]]]:  # the one determined stiffness at -z se
        return [{"stiffness": (-z * 2.0, 2.0), "damping": (-0.5, 0.5)}, {"stiffness": (0.3, 1.0)}]

    def vetoed(z: float) -> list[dict[str, tuple[float, float]]]:  # a damping at +z se beside a clear negative
        return [{"stiffness": (-10.0, 1.0), "damping": (z * 0.5, 0.5)}, {"stiffness": (-8.0, 1.0)}]

    assert swapped(negative(3.3)) and not swapped(negative(2.7))
    assert swapped(vetoed(2.7)) and not swapped(vetoed(3.3))
    assert not swapped([{"stiffness": (-10.0, 1.0), "damping": (-8.0, 0.1)}, {"stiffness": (5.0, 1.0)}])
    assert not swapped([{"stiffness": (-10.0, math.inf)}]) and not swapped([])


def test_band_consistency_limit_is_the_chi2_quantile() -> None:
    """The band-consistency test compares its χ² with the χ²(blocks − 1) point of tail probability 1e-4."""
    conn, free = two_mounts(noise=0.01, seed=2, n_lines=200)
    res = identify(conn, free, GROUNDS)
    for name in TRUTH:
        bc = res.diagnostics["connection_misfit"][name]["band_consistency"]
        assert set(bc) == {"stiffness", "damping"}
        for v in bc.values():
            assert v["limit"] == pytest.approx(stats.chi2.isf(1e-4, 3), rel=1e-9)
            assert 0 <= v["chi2"] < v["limit"]


# ---------------------------------------------------------------------------------------------- joints
def test_every_coupling_of_a_joint_sits_at_its_two_directions() -> None:
    """For 2 to 6 directions, the connection that holds ``K_ij`` acts on directions ``i`` and ``j`` of both
    nodes (a grounded joint: of its node), for ``K_ij`` and ``K_ji`` alike; a diagonal joint has none."""
    from frfid.dof import DOF
    from frfid.engine.joints import ORDER, Joint, JointSpec

    for n in range(2, 7):
        dirs = ORDER[:n]
        for spec in (JointSpec.parse_joint("4:9"), JointSpec.parse_ground(f"4:{','.join(dirs)}")):
            jt = Joint(spec, dirs, "full", tuple(spec.connections(dirs, "full")))
            assert len(jt.connections) == n + n * (n - 1) // 2
            held = set()
            for i in range(n):
                for j in range(n):
                    c = jt.entry(i, j)
                    want = [DOF(4, dirs[i]), DOF(4, dirs[j])]
                    if i == j:
                        want = want[:1] if spec.b is None else [DOF(4, dirs[i]), DOF(9, dirs[i])]
                    elif spec.b is not None:
                        lo, hi = sorted((i, j))
                        want = [DOF(4, dirs[lo]), DOF(4, dirs[hi]), DOF(9, dirs[lo]), DOF(9, dirs[hi])]
                    else:
                        want = sorted(want, key=lambda d: ORDER.index(d.direction))
                    assert list(c.dofs) == want, (n, i, j, c.name)
                    held.add(c.name)
            assert len(held) == len(jt.connections)  # every connection holds one entry
            diag = Joint(spec, dirs, "diagonal", tuple(spec.connections(dirs, "diagonal")))
            assert diag.entry(0, 1) is None and diag.entry(n - 1, n - 1) == jt.entry(n - 1, n - 1)


DIRS3 = ("X", "Z", "RY")
K3 = np.array([[3e5, 4e4, 3e3], [4e4, 2e5, -5e3], [3e3, -5e3, 2e3]])
"""A 3-direction joint's stiffness: N/m between X and Z, N/rad to RY, N·m/rad for RY."""
C3 = np.array([[30.0, 4.0, 0.3], [4.0, 20.0, -0.6], [0.3, -0.6, 0.5]])


def _three_direction_joint(noise: float, seed: int = 0):
    """Two rigid-ish bodies (nodes 1 and 2, directions X, Z, RY, each with its own mass, stiffness to ground
    and damping, coupled within the node) joined by the joint ``K3 + jω C3``: the connected state is
    ``(Z_a ⊕ Z_b + J)⁻¹``, each free state ``Z_a⁻¹`` and ``Z_b⁻¹``."""
    from frfid.simulate import add_noise, to_frfdata

    f = np.linspace(5.0, 400.0, 240)
    w = 2 * np.pi * f[:, None, None]
    Ka = np.array([[8e5, 1e5, 2e3], [1e5, 5e5, 1e3], [2e3, 1e3, 4e3]])
    Ma = np.diag([2.0, 1.5, 2e-3])
    Kb, Mb = 1.3 * Ka[::-1, ::-1], np.diag([1.0, 2.5, 1e-3])
    Za, Zb = (K - w**2 * M + 1j * w * 2e-4 * K for K, M in ((Ka, Ma), (Kb, Mb)))
    J = K3 + 1j * w * C3
    Z = np.zeros((f.size, 6, 6), complex)
    Z[:, :3, :3], Z[:, 3:, 3:] = Za + J, Zb + J
    Z[:, :3, 3:] = Z[:, 3:, :3] = -J
    rng = np.random.default_rng(seed)
    Hs = [np.linalg.inv(Z), np.linalg.inv(Za), np.linalg.inv(Zb)]
    if noise:
        Hs = [add_noise(H, noise, rng) for H in Hs]
    a, b = [f"1{d}+" for d in DIRS3], [f"2{d}+" for d in DIRS3]
    return (to_frfdata(f, Hs[0], a + b, source="conn"), to_frfdata(f, Hs[1], a, source="a"),
            to_frfdata(f, Hs[2], b, source="b"))


def _joint_report(noise: float, units: str):
    from frfid.engine.joints import Joint, JointSpec, joint_reports
    from frfid.report import ReportUnits
    from frfid.units import make_units

    spec = JointSpec.parse_joint("1:2")
    jt = Joint(spec, DIRS3, "full", tuple(spec.connections(DIRS3, "full")))
    conn, fa, fb = _three_direction_joint(noise)
    res = identify(conn, [fa, fb], list(jt.connections))
    ru = ReportUnits() if units == "si" else ReportUnits.choose("file", make_units("in", "lbf", "receptance"))[0]
    return jt, res, joint_reports([jt], res, ru)[0]


def test_a_three_direction_joints_couplings_land_in_their_matrix_entries() -> None:
    """Exact FRFs of a joint over X, Z and RY with every coupling: the reported K and C are the truth, entry by
    entry, in SI and in inch-pound units (each entry in its own unit: lbf/in, lbf/rad, lbf·in/rad)."""
    from frfid.units import INCH, LBF

    per_in, per_rad, in_per_rad = LBF / INCH, LBF, LBF * INCH  # SI per report unit
    f = np.array([[per_in, per_in, per_rad], [per_in, per_in, per_rad], [per_rad, per_rad, in_per_rad]])
    label = {per_in: "lbf/in", per_rad: "lbf/rad", in_per_rad: "lbf·in/rad"}
    for units, factor in (("si", np.ones((3, 3))), ("file", f)):
        _, _, rep = _joint_report(0.0, units)
        assert rep["directions"] == list(DIRS3) and rep["matrix"] == "full"
        np.testing.assert_allclose(rep["matrices"]["stiffness"]["value"], K3 / factor, rtol=1e-6)
        np.testing.assert_allclose(rep["matrices"]["damping"]["value"], C3 / factor, rtol=1e-6)
        if units == "file":
            assert rep["matrices"]["stiffness"]["unit"] == [[label[x] for x in row] for row in f]
        for e in rep["entries"]:
            i, j = DIRS3.index(e["row"]), DIRS3.index(e["col"])
            assert e["stiffness"]["value"] == pytest.approx(K3[i, j] / factor[i, j], rel=1e-6), e["connection"]


def test_a_joints_covariance_is_converted_entry_by_entry() -> None:
    """1 % noise: the joint's covariance in inch-pound units is the SI covariance divided by the product of the
    two parameters' unit factors (from the unit constants), its diagonal the entries' squared standard errors."""
    from frfid.units import INCH, LBF

    jt, res, rep = _joint_report(0.01, "file")
    si = res.covariance
    pos = {n: i for i, n in enumerate(si["parameters"])}
    names = rep["covariance"]["parameters"]
    assert len(names) == 12 and set(names) <= set(pos)
    kind = {c.name: c.entry_kind for c in jt.connections}
    factor = {"translation": LBF / INCH, "coupling": LBF, "rotation": LBF * INCH}
    f = np.array([factor[kind[n.rsplit(".", 1)[0]]] for n in names])
    idx = [pos[n] for n in names]
    want = np.asarray(si["matrix"])[np.ix_(idx, idx)] / np.outer(f, f)
    got = np.array(rep["covariance"]["matrix"])
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert np.count_nonzero(np.abs(want - np.diag(np.diag(want))) > 1e-3 * np.sqrt(np.outer(*[np.diag(want)] * 2)))
    se = {f"{e['connection']}.{p}": e[p]["std_error"] for e in rep["entries"] for p in ("stiffness", "damping")}
    for i, n in enumerate(names):
        assert math.sqrt(got[i, i]) == pytest.approx(se[n], rel=1e-9)
        c, p = n.rsplit(".", 1)
        assert se[n] == pytest.approx(res[c][p].std_error / factor[kind[c]], rel=1e-12)


# ---------------------------------------------------------------------------------------------- bands, fractional
def _two_draws(shape: tuple[int, ...], seed: int, extra: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    size = (shape[0] + extra, *shape[1:])
    return [(rng.standard_normal(size) + 1j * rng.standard_normal(size)) / np.sqrt(2) for _ in range(2)]


def test_a_bands_interval_follows_the_noise_in_that_band() -> None:
    """The same noise draws at 0.5 % relative noise everywhere, then at 1.5 % above 250 Hz: each band value is a
    weighted average of its own lines only, so its standard error must triple in the bands above 250 Hz and stay
    in the bands below (measured: 1.000 and 3.00). A band variance pooled over all bands scales every band
    alike (2.64 here), which is wrong for both."""
    from frfid.simulate import kelvin_voigt, to_frfdata
    from tests.bands_cases import grounded_mount

    case = grounded_mount(kelvin_voigt(3e5, 60.0), "kv", n_lines=700)
    f = case.frequency
    draws = _two_draws(case.H_conn.shape, 4)
    runs = {}
    for hi in (0.005, 0.015):
        lev = np.where(f > 250.0, hi, 0.005)[:, None, None]
        conn = to_frfdata(f, case.H_conn * (1 + lev * draws[0]), case.dofs, source="c")
        free = to_frfdata(f, case.H_free[0] * (1 + lev * draws[1]), case.dofs, source="f")
        res = identify(conn, free, [case.connection], bands=("octave", ()), noise="relative", robust=False)
        runs[hi] = res.bands.estimates[case.connection.name]
    low = high = 0
    for a, b in zip(runs[0.005], runs[0.015], strict=True):
        assert a.status == b.status, a.band
        if a.status != "ok":
            continue
        for p in ("stiffness", "imag"):
            ratio = b.parameters[p].std_error / a.parameters[p].std_error
            if a.band.hi < 250.0 and a.lines_used >= 16:
                assert ratio == pytest.approx(1.0, abs=0.05), (a.band.nominal, p, ratio)
                low += 1
            elif a.band.lo > 250.0:
                assert ratio == pytest.approx(3.0, rel=0.05), (a.band.nominal, p, ratio)
                high += 1
    assert low >= 6 and high >= 4


def test_fractional_intervals_widen_for_noise_correlated_between_lines() -> None:
    """The same draws as white noise and as a moving average over two lines (lag-1 correlation ½, the same
    variance): the Zener parameters' variances grow by the long-run variance factor 1 + 2ρ₁ = 2 (the fit's
    AR(1) inflation, (1 + ρ)/(1 − ρ) = 3 at ρ = ½, errs high: measured 2.6–2.8); without the inflation they
    would stay (ratio ≈ 1)."""
    from frfid.simulate import to_frfdata
    from tests.bands_cases import ZENER, grounded_mount, zener

    case = grounded_mount(zener(), "z", n_lines=400)
    f = case.frequency
    draws = _two_draws(case.H_conn.shape, 6, extra=1)
    se = {}
    for kind in ("white", "ma1"):
        def noise(e: np.ndarray, kind: str = kind) -> np.ndarray:
            return e[1:] if kind == "white" else (e[1:] + e[:-1]) / np.sqrt(2)

        conn = to_frfdata(f, case.H_conn * (1 + 0.01 * noise(draws[0])), case.dofs, source="c")
        free = to_frfdata(f, case.H_free[0] * (1 + 0.01 * noise(draws[1])), case.dofs, source="f")
        res = identify(conn, free, [case.connection], model="fractional", noise="relative")
        se[kind] = {k: v.std_error for k, v in res.connections[0].parameters.items()}
        for k, v in ZENER.items():
            est = res.connections[0].parameters[k]
            assert abs(est.value - v) < 4 * est.std_error, (kind, k, est)
    for k in ZENER:
        assert 1.6 < (se["ma1"][k] / se["white"][k]) ** 2 < 3.5, (k, se)


# ---------------------------------------------------------------------------------------------- text from files
EVIL = '<script>alert("x")</script><img src=x onerror=y>&amp; "q" \'a\''
"""Text a file name, a label or a message could carry: tags, an entity and quotes."""


class _Page:
    """Every start tag of an HTML page, and its text (entities decoded)."""

    def __init__(self, text: str) -> None:
        from html.parser import HTMLParser

        self.tags: list[str] = []
        self.text: list[str] = []
        page = self

        class P(HTMLParser):
            def handle_starttag(self, tag: str, attrs: list) -> None:
                page.tags.append(tag)

            def handle_data(self, data: str) -> None:
                page.text.append(data)

        P(convert_charrefs=True).feed(text)


def _hostile_report() -> dict:
    est = {"value": 1.0e5, "ci": [0.9e5, 1.1e5], "std_error": 5e3}
    path = f"/data/{EVIL}.uff"
    return {"schema": "frfid.report/2", "frfid_version": EVIL, "settings": {"model": EVIL, "confidence": 0.95},
            "inputs": {"connected": {"path": path, "sha256": EVIL, "format": EVIL, "quantity": EVIL,
                                     "units": {"response": EVIL, "force": EVIL}, "lines": 1, "dofs": [EVIL]},
                       "free": [{"path": path}]},
            "units": {"stiffness": "N/m", "damping": "N s/m"}, "lines": {"used": 1, "total": 1, "excluded": {}},
            "warnings": [f"warning {EVIL}"], "notices": [f"notice {EVIL}"],
            "checks": {"passed": False, "items": [{"connection": EVIL, "parameter": EVIL, "check": EVIL,
                                                   "expected": EVIL, "value": EVIL, "passed": False,
                                                   "message": EVIL}]},
            "connections": [{"name": EVIL, "type": EVIL, "dofs": [EVIL], "stiffness": est, "damping": est,
                             "warnings": [f"connection {EVIL}"], "bands": [{"note": EVIL}]}]}


def test_the_html_reports_escape_every_text_from_a_file() -> None:
    """A report and a check page whose every text field carries tags and an entity: the page has no tag but its
    own, and shows each text exactly as it was (the entity as typed, not decoded)."""
    from frfid.htmlreport import render_check, render_report

    own = {"html", "head", "meta", "title", "style", "body", "h1", "h2", "h3", "h4", "p", "table", "thead",
           "tbody", "tr", "th", "td", "ul", "li", "span", "figure", "figcaption"}
    pages = [render_report(_hostile_report(), None, f"note {EVIL}"),
             render_check(f"{EVIL}.toml", [{"name": EVIL, "report": _hostile_report(), "error": None},
                                            {"name": "b", "report": None, "error": f"error {EVIL}"}],
                          [[EVIL, EVIL, EVIL, EVIL, EVIL, f"FAIL {EVIL}"]], False, EVIL)]
    for text in pages:
        page = _Page(text)
        assert set(page.tags) <= own, set(page.tags) - own
        body = "".join(page.text)
        assert body.count(EVIL) >= 10, body.count(EVIL)
    report_text = "".join(_Page(pages[0]).text)
    for shown in (f"warning {EVIL}", f"notice {EVIL}", f"connection {EVIL}", f"note {EVIL}", f"/data/{EVIL}.uff"):
        assert shown in report_text, shown
    check_text = "".join(_Page(pages[1]).text)
    assert f"error {EVIL}" in check_text and f"FAIL {EVIL}" in check_text and f"{EVIL}.toml" in check_text


def test_printable_writes_every_unsafe_character_as_an_escape() -> None:
    """Control characters, DEL, C1, line and paragraph separators, bidirectional overrides and the raw bytes of a
    non-UTF-8 file name become visible escapes; ordinary text, non-ASCII letters included, is unchanged."""
    from frfid.display import path_text, printable, utf8_safe

    assert printable("Öffnung µm 3Z+ a b") == "Öffnung µm 3Z+ a b"
    assert printable("a\x1b[31mb\x07\x00") == "a\\x1b[31mb\\x07\\x00"
    assert printable("t\tn\nr\r") == "t\\tn\\nr\\r"
    assert printable("\x7f\x85\x9f\x1f") == "\\x7f\\x85\\x9f\\x1f"
    assert printable("\u2028\u2029\u202a\u202e\u2066\u2069") == "\\u2028\\u2029\\u202a\\u202e\\u2066\\u2069"
    assert printable("\u202f\u2065\u206a\xa0") == "\u202f\u2065\u206a\xa0"  # neighbours of the ranges: kept
    name = b"caf\xe9\xff.uff".decode("utf-8", "surrogateescape")
    assert printable(name) == "caf\\xe9\\xff.uff" and path_text(name) == "caf\\xe9\\xff.uff"
    assert path_text(b"a\xe9.uff") == "a\\xe9.uff" and path_text("plain/é.uff") == "plain/é.uff"
    assert utf8_safe(f'{{"path": "{name}"}}') == '{"path": "caf\\\\xe9\\\\xff.uff"}'
    assert printable(12) == "12"


def test_hdf5_external_storage_in_one_file_or_several_is_refused(tmp_path, monkeypatch) -> None:
    """Raw storage in one external file is refused as surely as in two (the message counts the others)."""
    import h5py

    from frfid.errors import InputError
    from frfid.io import read

    monkeypatch.chdir(tmp_path)
    n = 60 * 4 * 16
    for name in ("one.bin", "two.bin"):
        (tmp_path / name).write_bytes(np.zeros(n // 2, np.uint8).tobytes() * 2)
    for ext, more in (([("one.bin", 0, n)], ""), ([("one.bin", 0, n // 2), ("two.bin", 0, n // 2)], " and 1 more")):
        path = tmp_path / f"x{len(ext)}.h5"
        with h5py.File(path, "w") as f:
            f.attrs["quantity"] = "receptance"
            f["freq"] = np.arange(1, 61) * 5.0
            f["dofs"] = np.array([b"1Z+", b"2Z+"])
            f.create_dataset("frf", shape=(60, 2, 2), dtype="c16", external=ext)
        with pytest.raises(InputError) as exc:
            read(path)
        size = n if len(ext) == 1 else n // 2
        assert exc.value.message == (f"dataset '/frf' stores its values in the external file 'one.bin' (byte 0, "
                                     f"{size} bytes){more}{' file(s)' if more else ''}: frfid reads only the file "
                                     "it is given (store the data in the file itself)")
