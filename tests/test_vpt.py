"""Virtual-point transformation: exact recovery on the 3-D bushing bench, the joint chain through the engine,
pyFBS agreement, consistency diagnosis, refusals, noise propagation.

Truth: :func:`frfid.simulate3d.bushing_bench` — two frames joined by a 6-DOF bushing with known K and C (with an
X–RY coupling), three tri-axial sensors (one rotated) and nine impacts per side, rigidly tied (RBE2) to the
virtual-point nodes unless said otherwise; the model's receptance at the VP nodes is the truth of the VP FRFs.
"""

from __future__ import annotations

import numpy as np
import pytest

from frfid.dof import DOF
from frfid.errors import InputError
from frfid.frf import FRFData
from frfid.simulate3d import bushing_bench, joint_entry
from frfid.vpt import transform, transform_states
from frfid.vpt.geometry import Channel, Geometry, VirtualPoint
from frfid.vpt.transformation import apply

F = np.linspace(20.0, 800.0, 40)
"""Lines, Hz (few: the FE solve of the bench is the slow part)."""
EXACT_RTOL = 1e-9
"""VP FRFs of a rigid block against the model's VP receptance: both come from one FE solve, so they differ by
round-off amplified by the solve (measured 1.2e-12 of the largest entry); 1e-9 leaves margin for other BLAS."""


@pytest.fixture(scope="module")
def bench():
    return bushing_bench()


@pytest.fixture(scope="module")
def measured(bench):
    return bench.measure(F)


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


# ---------------------------------------------------------------------- exact data
def test_exact_vp_frfs_equal_model(bench, measured) -> None:
    geo = bench.geometry()
    for state, data in measured.items():
        r = transform(data, geo)
        truth = bench.vp_receptance(F, state)
        assert r.data.responses == truth.responses and r.data.references == truth.references
        assert rel_err(r.data.values, truth.values) < EXACT_RTOL, state
        assert not r.consistency.findings
        for side in (*r.consistency.sensors.values(), *r.consistency.impacts.values()):
            assert np.nanmin(side.overall) > 1 - 1e-12  # a rigid block: the rigid modes explain everything


def test_quantity_kept_and_units_si(bench, measured) -> None:
    """Accelerance in, accelerance out: the transformation commutes with −ω²."""
    data = measured["free_a"]
    w2 = (2 * np.pi * F) ** 2
    acc = FRFData(F, -w2[:, None, None] * data.values, data.responses, data.references, "accelerance")
    r = transform(acc, bench.geometry(), consistency=False)
    truth = bench.vp_receptance(F, "free_a")
    assert r.data.quantity == "accelerance"
    assert rel_err(r.data.to_receptance().values, truth.values) < EXACT_RTOL


def test_elastic_block_is_seen_not_blamed_on_a_channel() -> None:
    """A real (elastic) block: the VP FRFs depart from the VP node's by its flexibility, the consistency shows a
    residual, and no channel is named (non-rigidity is shared by all channels)."""
    b = bushing_bench("elastic")
    data = b.measure(F, ["free_a"])["free_a"]
    r = transform(data, b.geometry())
    err = rel_err(r.data.values, b.vp_receptance(F, "free_a").values)
    assert 1e-4 < err < 0.05
    side = r.consistency.sensors[100]
    assert np.nanmin(side.overall) < 1 - 1e-9
    assert not r.consistency.findings


def _joint_connections(conn: FRFData, free: list[FRFData], matrix: str):
    from frfid.engine.joints import JointSpec, resolve_joints

    joints = resolve_joints([JointSpec.parse_joint("100:200")],
                            [set(conn.dofs), {d for f in free for d in f.dofs}], matrix)
    return [c for j in joints for c in j.connections]


@pytest.mark.parametrize("matrix", ["diagonal", "full"])
def test_joint_chain_exact(bench, measured, matrix) -> None:
    """Simulated channels → VPT → the engine's joint identification: every K, C entry within 1e-6."""
    from frfid.engine import identify

    conn, fa, fb = (r.data for r in transform_states(
        [measured["assembled"], measured["free_a"], measured["free_b"]], bench.geometry(), consistency=False))
    conns = _joint_connections(conn, [fa, fb], matrix)
    # robust=False: on noise-free data over these 40 lines the engine's robust step rejects every line of some
    # coupling entries and reports them as exactly 0 (an engine matter, reported for the integration round)
    res = identify(conn, [fa, fb], conns, robust=False)
    checked = 0
    for c in conns:
        i, j = joint_entry(c)
        for name, M in (("stiffness", bench.K), ("damping", bench.C)):
            est = res[c.name][name].value
            if M[i, j] == 0:
                assert abs(est) < 1e-6 * abs(M[i, i] * M[j, j]) ** 0.5, (c.name, name, est)
            else:
                assert abs(est - M[i, j]) < 1e-6 * abs(M[i, j]), (c.name, name, est, M[i, j])
                checked += 1
    assert checked == (12 if matrix == "diagonal" else 14)  # diagonal: exact although K has an X–RY coupling


# ---------------------------------------------------------------------- pyFBS
def test_pyfbs_vpt_agrees(bench, measured) -> None:
    """pyFBS's VPT on the same channels, impacts and virtual points gives the same VP FRFs to 1e-10."""
    pd = pytest.importorskip("pandas")
    vpt_mod = pytest.importorskip("pyfbs.interface.vpt")
    geo = bench.geometry()
    data = measured["assembled"]
    mine = transform(data, geo, consistency=False)
    groups = {100: 1, 200: 2}

    def frame(kind: str, dofs) -> object:
        rows = []
        for d in dofs:
            ch = geo.channel(d, kind)
            vp = next(v.node for v in geo.virtual_points if d.node in v.members)
            rows.append({"Name": d.name, "Grouping": groups[vp], "Quantity": "Acceleration",
                         **{f"Position_{k + 1}": ch.position[k] for k in range(3)},
                         **{f"Direction_{k + 1}": ch.direction[k] for k in range(3)}})
        return pd.DataFrame(rows)

    def vp_frame(labels) -> object:
        return pd.DataFrame([{"Grouping": g, "Description": lab, "Position_1": 0.0, "Position_2": 0.0,
                              "Position_3": 0.0} for g in (1, 2) for lab in labels])

    v = vpt_mod.VPT(frame("sensor", data.responses), frame("impact", data.references),
                    vp_frame(["ux", "uy", "uz", "rx", "ry", "rz"]), vp_frame(["fx", "fy", "fz", "mx", "my", "mz"]))
    v.apply_vpt(F, data.values)
    assert rel_err(mine.data.values, v.frf) < 1e-10


# ---------------------------------------------------------------------- diagnosis
def test_reversed_sensor_is_named() -> None:
    b = bushing_bench().perturbed(reversed=["102Y+"])
    r = transform(b.measure(F, ["free_a"])["free_a"], b.geometry())
    f = r.consistency.findings
    assert len(f) == 1 and f[0].problem == "reversed" and f[0].channel == "102Y+"
    assert f[0].after < 1e-10 * f[0].before


def test_sensor_10mm_off_is_named_with_its_offset() -> None:
    off = np.array([0.0, 0.01, 0.0])
    b = bushing_bench().perturbed(offsets={103: off})
    r = transform(b.measure(F, ["free_a"])["free_a"], b.geometry())
    f = r.consistency.findings
    assert len(f) == 1 and f[0].problem == "position" and f[0].channel.startswith("103X+")
    assert np.allclose(f[0].value, off, atol=1e-5)  # the offset itself, to 0.01 mm
    assert "10 mm" in f[0].detail


def test_mislabelled_direction_is_named() -> None:
    """A channel said to read along 101X+ that reads along global −Z (a swapped cable / wrong label)."""
    b = bushing_bench()
    data = b.measure(F, ["free_a"])["free_a"]
    geo = b.geometry()
    k = data.responses.index(DOF(101, "X"))
    true = geo.channel(DOF(101, "Z"), "sensor")
    wrong = data.values.copy()
    wrong[:, k] = -data.values[:, data.responses.index(DOF(101, "Z"))]
    bad = FRFData(F, wrong, data.responses, data.references)
    r = transform(bad, geo)
    f = r.consistency.findings
    assert f and f[0].channel == "101X+" and f[0].problem == "direction"
    assert np.allclose(f[0].value, -true.direction, atol=1e-6)
    assert "minus the direction of 101Z+" in f[0].detail or "global Z" in f[0].detail


def test_noise_alone_names_no_channel(bench, measured) -> None:
    """5 % complex noise on every channel: the rigid fit's residual is noise, spread over all channels; no
    alternative explains most of it, so nothing is named."""
    rng = np.random.default_rng(4)
    d = measured["free_a"]
    noisy = d.values * (1 + 0.05 * (rng.standard_normal(d.values.shape) + 1j * rng.standard_normal(d.values.shape))
                        / np.sqrt(2))
    r = transform(FRFData(F, noisy, d.responses, d.references), bench.geometry())
    assert not r.consistency.findings


# ---------------------------------------------------------------------- refusals and rank
def _line_geometry(n_sensors: int = 3, impacts: int = 9) -> tuple[FRFData, Geometry]:
    """Tri-axial sensors all on the X axis, and ``impacts`` well spread impacts: RX is not determined."""
    rng = np.random.default_rng(1)
    geo = Geometry(source="line.csv")
    sens, imps = [], []
    for k in range(n_sensors):
        for ax in "XYZ":
            d = DOF(10 + k, ax)
            geo.channels[("sensor", d)] = Channel(d, np.array([0.01 * (k + 1), 0, 0]), np.eye(3)["XYZ".index(ax)],
                                                  "sensor")
            sens.append(d)
    for k in range(impacts):
        d = DOF(50 + k, "XYZ"[k % 3])
        geo.channels[("impact", d)] = Channel(d, rng.uniform(-0.03, 0.03, 3), np.eye(3)[k % 3], "impact")
        imps.append(d)
    geo.virtual_points.append(VirtualPoint(1, np.zeros(3), 0.1))
    H = rng.standard_normal((3, len(sens), len(imps))) + 0j
    return FRFData(np.array([10.0, 20.0, 30.0]), H, tuple(sens), tuple(imps)), geo


def test_collinear_sensors_refused_or_reduced() -> None:
    data, geo = _line_geometry()
    with pytest.raises(InputError, match=r"collinear \(on a line along X\).*RX"):
        transform(data, geo, require_all=True)
    r = transform(data, geo, consistency=False)
    assert r.sensors[0].directions == ("X", "Y", "Z", "RY", "RZ")
    assert [d.name for d in r.data.responses] == ["1X+", "1Y+", "1Z+", "1RY+", "1RZ+"]
    assert any("RX" in n and "collinear" in n for n in r.notices)


def test_too_few_impacts_refused() -> None:
    data, geo = _line_geometry(n_sensors=3, impacts=5)
    sens = [DOF(10, "X"), DOF(10, "Y"), DOF(10, "Z"), DOF(11, "Y"), DOF(11, "Z"), DOF(12, "X")]
    for k, d in enumerate(sens):  # move the sensors off the line so that only the impacts are short
        geo.channels[("sensor", d)] = Channel(d, np.array([[0.01, 0, 0], [0, 0.02, 0], [0, 0, 0.03]])[k % 3],
                                              np.eye(3)["XYZ".index(d.direction)], "sensor")
    sub = FRFData(data.frequency, data.values[:, :6], tuple(sens), data.references)
    with pytest.raises(InputError, match="only 5 impacts"):
        transform(sub, geo, require_all=True)


def test_channel_without_geometry_names_both_files(bench, measured) -> None:
    geo = bench.geometry()
    del geo.nodes[101]
    with pytest.raises(InputError, match=r"sensor 101X\+ has no geometry") as exc:
        transform(measured["free_a"], geo)
    assert exc.value.path == "bench free_a"


def test_partial_block_drops_the_unmeasured_channel(bench, measured) -> None:
    """One sensor channel not measured with one impact: that channel is left out of the block, the remaining 8
    still determine the 6 DOFs, the result is still exact."""
    d = measured["free_a"]
    v = d.values.copy()
    v[:, 0, 3] = np.nan
    r = transform(FRFData(F, v, d.responses, d.references), bench.geometry(), consistency=False)
    assert rel_err(r.data.values, bench.vp_receptance(F, "free_a").values) < EXACT_RTOL
    assert any("101X+" in n and "left out" in n for n in r.notices)


# ---------------------------------------------------------------------- noise
def test_variance_propagation_matches_monte_carlo(bench, measured) -> None:
    """``(T_u∘T_u) V (T_f∘T_f)ᵀ`` against the sample variance of 4,000 noisy transforms of one line (the draws
    stacked as lines, so one batched call): within 8 % (the estimate's relative sd is 1/√4000 = 1.6 %; 8 % is
    5 sd, and the maximum over 36 entries)."""
    r = transform(measured["free_a"], bench.geometry(), consistency=False)
    H0 = measured["free_a"].values[10]
    V0 = (0.02 * np.abs(H0)) ** 2 + (0.01 * np.abs(H0).max()) ** 2  # relative part and a floor
    n = 4000
    rng = np.random.default_rng(7)
    noise = (rng.standard_normal((n, *H0.shape)) + 1j * rng.standard_normal((n, *H0.shape))) * np.sqrt(V0 / 2)
    out, var = apply(H0[None] + noise, r.sensors, r.impacts, np.broadcast_to(V0, (n, *H0.shape)), "mc", [])
    sample = np.mean(np.abs(out - out.mean(axis=0)) ** 2, axis=0)
    assert np.allclose(var[0], var[-1])
    assert np.max(np.abs(sample / var[0] - 1)) < 0.08


def test_chi2_reads_one_for_pure_noise(bench, measured) -> None:
    """With the true noise variance given, the rigid-fit residual's χ² is about 1 per channel (rigid block)."""
    from frfid.vpt.evaluate import evaluate

    d = measured["free_a"]
    rng = np.random.default_rng(3)
    V = (0.03 * np.abs(d.values)) ** 2
    noisy = d.values + (rng.standard_normal(V.shape) + 1j * rng.standard_normal(V.shape)) * np.sqrt(V / 2)
    r = transform(FRFData(F, noisy, d.responses, d.references), bench.geometry(), consistency=False)
    c = evaluate(r, variance=V)
    chi = np.nanmean(c.sensors[100].chi2, axis=0)  # mean over 40 lines of a χ²/dof estimate per channel
    assert np.all((chi > 0.6) & (chi < 1.5)), chi


def test_frfdata_variance_follows_operations(bench, measured) -> None:
    from frfid.frf import block_diagonal

    d = measured["free_a"]
    V = np.abs(d.values) ** 2 * 1e-4
    w = 2 * np.pi * F
    mob = FRFData(F, 1j * w[:, None, None] * d.values, d.responses, d.references, "mobility",
                  variance=V * w[:, None, None] ** 2)
    rec = mob.to_receptance()
    assert np.allclose(rec.variance, V, rtol=1e-12)
    sub = rec.select_lines(np.arange(5))
    assert sub.variance.shape == (5, *V.shape[1:]) and np.allclose(sub.variance, V[:5])
    other = measured["free_b"]
    both = block_diagonal([rec, other])
    n, m = V.shape[1:]
    assert np.allclose(both.variance[:, :n, :m], V) and np.isnan(both.variance[:, n:, m:]).all()
    assert (both.variance[:, :n, m:] == 0).all()
    with pytest.raises(InputError, match="variance"):
        FRFData(F, d.values, d.responses, d.references, variance=-V)


def test_vp_variance_reaches_output(bench, measured) -> None:
    d = measured["free_a"]
    V = (0.01 * np.abs(d.values)) ** 2
    r = transform(d, bench.geometry(), variance=V, consistency=False)
    assert r.data.variance is not None and r.data.variance.shape == r.data.values.shape
    assert np.isfinite(r.data.variance).all() and (r.data.variance > 0).all()


def _edit(data: FRFData, fn) -> FRFData:
    v = data.values.copy()
    fn(v, data)
    return FRFData(data.frequency, v, data.responses, data.references)


def _swap(v, d):
    i, j = d.responses.index(DOF(101, "X")), d.responses.index(DOF(101, "Y"))
    v[:, [i, j]] = v[:, [j, i]]


def _gain(v, d):
    v[:, d.responses.index(DOF(101, "Z"))] *= 1.2


def _impact(v, d):
    v[:, :, d.references.index(DOF(113, "Y"))] *= -1


@pytest.mark.parametrize(("edit", "problem", "channel", "text"), [
    (_swap, "swapped", "101X+, 101Y+", "are swapped"),
    (_gain, "direction", "101Z+", "reads 1.2 ×"),
    (_impact, "reversed", "113Y+", "impact 113Y+ is reversed"),
])
def test_other_channel_errors_named(bench, measured, edit, problem, channel, text) -> None:
    r = transform(_edit(measured["free_a"], edit), bench.geometry())
    f = r.consistency.findings
    assert len(f) == 1 and f[0].problem == problem and f[0].channel == channel and text in f[0].detail
    assert f[0].after < 1e-8 * f[0].before


def test_rotated_sensor_named_with_its_rotation(bench) -> None:
    """Sensor 103 actually mounted turned 20° about Z while the geometry says it is aligned."""
    from dataclasses import replace

    from frfid.simulate3d import rotation

    sensors = [replace(s, true_axes=s.axes @ rotation((0, 0, 1), 20.0).T) if s.node == 103 else s
               for s in bench.sensors]
    b = replace(bench, sensors=sensors)
    r = transform(b.measure(F, ["free_a"])["free_a"], bench.geometry())
    f = r.consistency.findings
    assert len(f) == 1 and f[0].problem == "orientation" and f[0].channel.startswith("103X+")
    assert np.allclose(f[0].value, np.radians(20.0) * np.array([0, 0, 1]), atol=1e-4)


def test_zero_weight_keeps_a_bad_channel_out_but_checked(bench, measured) -> None:
    """A reversed channel given weight 0: the VP FRFs are exact again (it is out of the fit), and the
    consistency still names it."""
    bad = _edit(measured["free_a"], lambda v, d: v.__setitem__((slice(None), d.responses.index(DOF(102, "Y"))),
                                                                 -v[:, d.responses.index(DOF(102, "Y"))]))
    r = transform(bad, bench.geometry(), sensor_weights={"102Y+": 0.0})
    assert rel_err(r.data.values, bench.vp_receptance(F, "free_a").values) < EXACT_RTOL
    assert r.consistency.findings and r.consistency.findings[0].channel == "102Y+"
    with pytest.raises(InputError, match="not a sensor channel"):
        transform(bad, bench.geometry(), sensor_weights={"999X+": 1.0})


def test_block_covariance_matches_monte_carlo(bench, measured) -> None:
    """Off-diagonal covariances of one VP block (entries share channels, so they correlate): the full covariance
    of :func:`frfid.vpt.noise.block_covariance` against 4,000 noisy transforms, within 0.05 of the product of
    the two entries' standard deviations (the sample correlation's sd is 1/√4000 = 0.016)."""
    from frfid.vpt.noise import block_covariance

    r = transform(measured["free_a"], bench.geometry(), consistency=False)
    H0 = measured["free_a"].values[5]
    V0 = (0.02 * np.abs(H0)) ** 2
    rng = np.random.default_rng(11)
    n = 4000
    noise = (rng.standard_normal((n, *H0.shape)) + 1j * rng.standard_normal((n, *H0.shape))) * np.sqrt(V0 / 2)
    out, _ = apply(H0[None] + noise, r.sensors, r.impacts, None, "mc", [])
    d = (out - out.mean(axis=0)).reshape(n, -1)
    sample = (d.T @ d.conj()) / n
    C = block_covariance(r.sensors[0].T, r.impacts[0].T, V0[None])[0].reshape(36, 36)
    sd = np.sqrt(np.diag(C))
    assert np.max(np.abs(sample - C) / np.outer(sd, sd)) < 0.05
    assert np.max(np.abs(C) / np.outer(sd, sd) - np.eye(36)) > 0.3  # the correlations are real, not negligible


def test_floor_variance_on_a_rectangular_matrix() -> None:
    """Noise ``a|H|² + b`` on smooth 3 × 5 FRFs over 2,000 lines: the floor model's per-entry fit gives back the
    variance to within 30 % (median over lines and entries of the ratio)."""
    from frfid.vpt.noise import floor_variance

    f = np.linspace(10.0, 1000.0, 2000)
    rng = np.random.default_rng(2)
    H = (rng.uniform(0.5, 2.0, (1, 3, 5)) / (1 + 1j * f[:, None, None] / rng.uniform(50, 500, (1, 3, 5)))) * 1e-6
    a, b = 0.02**2, (2e-9) ** 2
    V = a * np.abs(H) ** 2 + b
    noisy = H + (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) * np.sqrt(V / 2)
    est = floor_variance(FRFData(f, noisy, [f"{k}X+" for k in range(1, 4)], [f"{k}Z+" for k in range(11, 16)]))
    assert est.shape == H.shape
    assert abs(np.median(est / V) - 1) < 0.3


def test_joint_chain_with_the_robust_step_is_right_or_not_determined(bench, measured) -> None:
    """On exact data over 40 coarse lines the robust step and the screening leave some coupling entries without a
    single informative line (the X–RY coupling, 2 kN/rad, among them). Such an entry is not determined (no
    interval) — never an estimate of 0 with a zero-width interval."""
    import math

    from frfid.engine import identify

    conn, fa, fb = (r.data for r in transform_states(
        [measured["assembled"], measured["free_a"], measured["free_b"]], bench.geometry(), consistency=False))
    conns = _joint_connections(conn, [fa, fb], "full")
    res = identify(conn, [fa, fb], conns)
    undetermined = 0
    for c in conns:
        i, j = joint_entry(c)
        for name, M in (("stiffness", bench.K), ("damping", bench.C)):
            est = res[c.name][name]
            if not math.isfinite(est.std_error):
                undetermined += 1
                continue
            scale = abs(M[i, j]) if M[i, j] else abs(M[i, i] * M[j, j]) ** 0.5
            assert abs(est.value - M[i, j]) < 1e-6 * scale, (c.name, name, est, M[i, j])
    assert undetermined > 0  # the case this guards: some entries lose every line here
