"""The FRF estimator's own systematic errors against known truth: the H1 force-noise bias, the window's smoothing,
repeated runs and the FRF-level check (docs/noise.md, "Systematic errors")."""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest

from frfid.dof import parse_dof
from frfid.engine import identify
from frfid.engine.h1bias import estimate_h1_bias
from frfid.engine.identity import STANDARD
from frfid.engine.options import Options, parse_force_noise
from frfid.engine.prepare import prepare
from frfid.errors import InputError
from frfid.frf import with_repeats
from frfid.shaker import ShakerTest
from frfid.simulate import Structure, noise_with_coherence, steel_bar, to_frfdata
from frfid.windows import kernel, parse_window, power_kernel, samples, second_moment
from tests.shaker_cases import LAB, grounded

TRUTH = {"3Z+": (2e5, 40.0), "11Z+": (1e6, 100.0)}


@functools.cache
def _bar() -> Structure:
    s = Structure([steel_bar(n_elements=16)])
    for d, (k, c) in TRUTH.items():
        s.ground(d, k, c)
    return s


def _exact(f: np.ndarray, s: Structure | None = None, dofs=("3Z+", "11Z+")) -> tuple[np.ndarray, np.ndarray]:
    s = s or _bar()
    return s.receptance(f, list(dofs)), s.without_connections().receptance(f, list(dofs))


def _rel(res, conn: str, p: str) -> float:
    true = TRUTH[conn][0 if p == "stiffness" else 1]
    return res[conn][p].value / true - 1.0


# ---------------------------------------------------------------------------------------------------- windows
def test_window_moments_are_the_continuous_ones() -> None:
    """σ² = Σ j² p_j of the line-domain power kernel equals ∫|w′|²/(4π²∫w²) of the window in time."""
    assert second_moment("hann") == pytest.approx(1 / 3, rel=1e-12)
    assert second_moment("rect") == 0.0
    for name in ("hann", "flattop"):
        w = samples(name, 1 << 14)
        cont = np.sum(np.diff(np.append(w, w[0])) ** 2) * w.size / (4 * np.pi**2 * np.mean(w**2))
        assert cont == pytest.approx(second_moment(name), rel=1e-4)
        assert power_kernel(name).sum() == pytest.approx(1.0)
    assert np.allclose(kernel("hann"), [-0.25, 0.5, -0.25])
    assert parse_window("Hanning") == ("hann", None) and parse_window("none") == ("rect", None)
    assert parse_window("exponential:0.25") == ("exponential", 0.25)
    for bad in ("kaiser", "exponential", "exponential:-1", "hann:3"):
        with pytest.raises(InputError):
            parse_window(bad)


# ---------------------------------------------------------------------------------------------------- H1 bias
def test_declared_force_noise_corrects_h1_exactly() -> None:
    """Exact FRFs made low by 1 + ε as H1 makes them: declaring ε gives back k and d; not declaring leaves them
    high by ε (exact data: the correction is the only difference)."""
    f = np.linspace(5, 800, 300)
    Hc, Hf = _exact(f)
    eps = 0.004
    conn = to_frfdata(f, Hc / (1 + eps), list(TRUTH))
    free = to_frfdata(f, Hf / (1 + eps), list(TRUTH))
    raw = identify(conn, free)
    fixed = identify(conn, free, force_noise=eps)
    for c in TRUTH:
        assert _rel(raw, c, "stiffness") == pytest.approx(eps, rel=1e-6)
        assert abs(_rel(fixed, c, "stiffness")) < 1e-9
        assert abs(_rel(fixed, c, "damping")) < 1e-9
    assert fixed.diagnostics["h1_bias"]["methods"] == ["declared"]
    assert parse_force_noise("-30dB") == pytest.approx(1e-3) and parse_force_noise(0.002) == 0.002
    for bad in ("loud", "3dB", 1.5):
        with pytest.raises(InputError):
            parse_force_noise(bad)


def test_force_noise_ratio_estimated_from_the_coherence() -> None:
    """noise_with_coherence's relative part is force noise of ratio ε = N level² (with H1's bias): the estimate
    finds it within 10 % on every column, and the identified k lose the bias (exact otherwise)."""
    f = np.linspace(5, 800, 600)
    Hc, Hf = _exact(f)
    rng = np.random.default_rng(3)
    level, n = 0.01, 20
    eps = n * level**2
    data = []
    for H, src in ((Hc, "c"), (Hf, "f")):
        Hn, coh = noise_with_coherence(H, level, 0.002 * float(np.median(np.abs(Hf))), n, rng)
        data.append(to_frfdata(f, Hn, list(TRUTH), coherence=coh, averages=n, source=src))
    res = identify(*data)
    cols = [c for st in res.diagnostics["h1_bias"]["states"].values() for ds in st for c in ds]
    assert all(abs(c["ratio"] / eps - 1) < 0.1 for c in cols), [c["ratio"] for c in cols]
    for c in TRUTH:
        k = res[c]["stiffness"]
        assert k.contains(TRUTH[c][0])


def test_shaker_force_noise_estimate_and_coverage() -> None:
    """Shaker tests with force noise 25 dB below the force (ε = 3.2e-3): the estimated ratio is within a factor
    1.3 of the truth on every column, and the stiff spring's k, biased by +ε ≈ 8 standard errors without the
    correction, is covered (12 runs: ≥ 10)."""
    case = grounded(512)
    test = ShakerTest(response_noise=LAB, force_noise=10 ** (-25 / 20))
    rng = np.random.default_rng(5)
    covered = 0
    for i in range(12):
        conn, frees = case.draw(test, rng)
        res = identify(conn, frees, case.connections)
        if i == 0:
            cols = [c for st in res.diagnostics["h1_bias"]["states"].values() for ds in st for c in ds]
            assert all(1 / 1.3 < c["ratio"] / 10 ** -2.5 < 1.3 for c in cols), [c["ratio"] for c in cols]
            raw = identify(conn, frees, case.connections, force_noise=0.0)["19Z+"]["stiffness"]
            assert (raw.value / 5e7 - 1) > 4 * raw.std_error / 5e7  # the bias the correction removes
        covered += res["19Z+"]["stiffness"].contains(5e7)
    assert covered >= 10


def test_force_noise_from_repeated_runs_without_coherence() -> None:
    """No coherence, five repeated runs and the number of averages: the ratio from the runs' scatter."""
    case = grounded(512)
    test = ShakerTest(response_noise=LAB, force_noise=10 ** (-25 / 20), coherence=False)
    conn, frees = case.draw(test, np.random.default_rng(9), repeats=5)
    conn, frees = replace(conn, averages=29), [replace(x, averages=29) for x in frees]
    problem = prepare(conn, frees, case.connections, Options(), STANDARD)
    _, h1 = estimate_h1_bias(problem, Options())
    cols = [c for v in h1.columns.values() for ds in v for c in ds]
    assert {c.method for c in cols} == {"repeats"}
    assert all(1 / 1.4 < c.ratio / 10 ** -2.5 < 1.4 for c in cols), [c.ratio for c in cols]


# ---------------------------------------------------------------------------------------------------- leakage
def _windowed_case(n_lines: int = 200, name: str = "hann"):
    """Exact FRFs of the bar smoothed by a window's power kernel, as a periodic-excitation H1 gives them in
    expectation: the truth is the unsmoothed structure."""
    f = np.linspace(5, 805, n_lines)
    df = f[1] - f[0]
    p = power_kernel(name)
    J = p.size // 2
    fe = np.concatenate([f[0] - df * np.arange(J, 0, -1), f, f[-1] + df * np.arange(1, J + 1)])
    out = []
    for st in (_bar(), _bar().without_connections()):
        H = st.receptance(fe, list(TRUTH)) * -(2 * np.pi * fe[:, None, None]) ** 2  # accelerance
        G = sum(p[j] * H[j:j + n_lines] for j in range(p.size))
        out.append(to_frfdata(f, G / -(2 * np.pi * f[:, None, None]) ** 2, list(TRUTH), quantity="accelerance",
                              window=None))
    return out


def test_known_window_smoothing_is_undone() -> None:
    """A Hann window's smoothing on 200 lines (4 Hz apart) biases the soft spring by several 0.1 %; declared
    (--window hann), the second-order correction removes ≥ 90 % of it."""
    conn, free = _windowed_case()
    off = identify(replace(conn, window="rect"), replace(free, window="rect"))
    on = identify(conn, free, window="hann")
    for c in TRUTH:
        for p in ("stiffness", "damping"):
            assert abs(_rel(on, c, p)) < 0.1 * abs(_rel(off, c, p)) + 1e-5, (c, p, _rel(on, c, p), _rel(off, c, p))
    assert abs(_rel(off, "3Z+", "stiffness")) > 1e-3
    assert on.diagnostics["leakage"]["windows"]["connected"][0]["treatment"] == "corrected"


def test_unknown_window_carries_the_smoothing() -> None:
    """The window not stated: nothing corrected, the Hann smoothing carried as a type-B term in the headline
    interval (the statistical one beside it), which covers the truth."""
    conn, free = _windowed_case()
    res = identify(conn, free)
    k = res["3Z+"]
    assert "leakage" in k.systematic_terms["stiffness"]["components"]
    st = k.statistical["stiffness"]
    assert k["stiffness"].std_error > st.std_error
    assert k["stiffness"].contains(TRUTH["3Z+"][0])
    assert k.systematic_terms["stiffness"]["shares"]["leakage"] > 0.3
    assert any("window not stated" in n for n in res.notices)


def test_exponential_window_maps_back_exactly() -> None:
    """Impact test FRFs with an exponential window are the transfer functions at s = iω + 1/τ; with
    --window exponential:τ the kd and kdm parameters come back exact."""
    f = np.linspace(5, 800, 300)
    s = _bar()
    tau = 0.05
    a = 1.0 / tau
    dofs = list(TRUTH)
    out = []
    for st in (s, s.without_connections()):
        K, M, D = st.matrices()
        idx = [st.dofs.index(parse_dof(d)) for d in dofs]
        sv = 2j * np.pi * f + a
        Z = K[None] + sv[:, None, None] * D[None] + sv[:, None, None] ** 2 * M[None]
        H = np.linalg.inv(Z)[:, idx][:, :, idx]
        out.append(to_frfdata(f, H, dofs, window=None))
    for model in ("kd", "kdm"):
        plain = identify(*out, model=model, window="rect")
        mapped = identify(*out, model=model, window=f"exponential:{tau}")
        for c in TRUTH:
            assert abs(_rel(plain, c, "stiffness")) > 1e-3  # the window's shift: k' = k + a d
            assert abs(_rel(mapped, c, "stiffness")) < 1e-6
            assert abs(_rel(mapped, c, "damping")) < 1e-6
        if model == "kdm":
            assert all(abs(mapped[c]["mass"].value) < 1e-6 for c in TRUTH)
    hyst = identify(*out, model="hysteretic", window=f"exponential:{tau}")
    assert any("not analytic" in w for w in hyst.warnings)


# ---------------------------------------------------------------------------------------------------- repeats
def test_repeated_runs_give_the_noise() -> None:
    """Four runs of each state: the noise model is the runs' scatter, its scale ≈ 1 (the scatter is the noise),
    the intervals cover, and a run of other DOFs is refused."""
    case = grounded(512)
    test = ShakerTest(response_noise=LAB, coherence=False)
    conn, frees = case.draw(test, np.random.default_rng(4), repeats=4)
    res = identify(conn, frees, case.connections)
    assert res.noise_model == "repeats"
    assert 0.7 < res.noise_scale < 1.4
    assert sum(res[c]["stiffness"].contains(v["stiffness"]) for c, v in case.truth.items()) >= 2
    other = to_frfdata(conn.frequency, conn.to_receptance().values[:, :2, :2], ["3Z+", "11Z+"])
    with pytest.raises(InputError, match="repeated run"):
        with_repeats(conn, [other])
    single = replace(conn, records=None)
    joined = with_repeats(single, [single])
    assert joined.n_records == 2 and np.allclose(joined.values, conn.values)


# ---------------------------------------------------------------------------------------------------- FRF check
def test_frf_check_quiet_on_a_correct_set_up_loud_on_a_missing_connection() -> None:
    case = grounded(512)
    conn, frees = case.draw(ShakerTest(response_noise=LAB), np.random.default_rng(8))
    good = identify(conn, frees, case.connections)
    chk = good.diagnostics["frf_check"]
    assert chk["passed"] and max(e["noise_ratio"] for e in chk["entries"]) < 2.0
    assert not any("do not reproduce" in w for w in good.warnings)
    missing = identify(conn, frees, case.connections[:2])  # the 5e7 N/m spring at 19Z+ left out
    assert not missing.diagnostics["frf_check"]["passed"]
    assert any("do not reproduce the measured connected FRFs" in w for w in missing.warnings)
    f = np.linspace(5, 800, 200)
    exact = identify(*(to_frfdata(f, H, list(TRUTH)) for H in _exact(f)))
    assert exact.diagnostics["frf_check"]["worst"]["relative_error"] < 1e-8


def _beam_on_springs(seed: int, n_springs: int = 12) -> tuple[list, list[str]]:
    """A free-free bar on ``n_springs`` grounded spring–dampers (2, 4, 6 × 1e5 N/m, 40 N s/m), one at each of the
    DOFs measured, 800 lines, 1 % noise: many connections, each determined to a few per cent."""
    from frfid.simulate import add_noise

    s = Structure([steel_bar(n_elements=2 * n_springs)])
    dofs = [f"{n}Z+" for n in np.linspace(1, 2 * n_springs + 1, n_springs).round().astype(int)]
    for i, d in enumerate(dofs):
        s.ground(d, 2e5 * (1 + i % 3), 40.0)
    f = np.linspace(5.0, 1000.0, 800)
    rng = np.random.default_rng(seed)
    return [to_frfdata(f, add_noise(st.receptance(f, dofs), 0.01, rng), dofs) for st in (s, s.without_connections())], \
        dofs


def test_frf_check_allows_for_the_parameters_own_scatter() -> None:
    """Twelve springs, each known to 1–10 %: the prediction's difference from the measured FRFs between DOFs far
    apart is the parameters' scatter, not noise. Left out of the expected power, all of 4 correct runs warned
    (worst 4.3–10× the noise); with it (twice the parameters' standard uncertainty) none does, and one spring
    left out is still far beyond it."""
    from frfid.engine import Connection

    for seed in range(3):
        (conn, free), dofs = _beam_on_springs(seed)
        good = identify(conn, free)
        assert good.diagnostics["frf_check"]["passed"], good.diagnostics["frf_check"]["worst"]
        assert max(e["noise_ratio"] for e in good.diagnostics["frf_check"]["entries"]) < 2.0
    missing = identify(conn, free, [Connection.ground(d) for i, d in enumerate(dofs) if i != 5])
    assert missing.diagnostics["frf_check"]["worst"]["noise_ratio"] > 50
    assert any("do not reproduce the measured connected FRFs" in w for w in missing.warnings)


def test_frf_check_loud_on_a_wrong_parameter_model() -> None:
    """A constant spring–damper fitted to a Zener mount whose stiffness rises 2.4× over the band: the fit's
    residual scale (8× the FRFs' noise) and its parameters' inflated covariance must not hide the misfit. The
    fractional model's run couples its own law, which describes the mount, and is quiet."""
    from tests.bands_cases import grounded_mount, zener

    case = grounded_mount(zener(), "zener")
    conn, free = case.draw(np.random.default_rng(3), 0.01, False)
    res = identify(conn, free, [case.connection])
    chk = res.diagnostics["frf_check"]
    assert not chk["passed"] and chk["worst"]["noise_ratio"] > 8 and chk["worst"]["relative_error"] > 0.3
    assert any("do not reproduce the measured connected FRFs" in w for w in res.warnings)
    assert chk["model"] == "kd"  # the default: stiffness and viscous damping
    fractional = identify(conn, free, [case.connection], model="fractional")  # the law that describes it
    chk = fractional.diagnostics["frf_check"]
    assert chk["model"] == "fractional" and chk["passed"] and chk["worst"]["noise_ratio"] < 2
    assert chk["worst"]["relative_error"] < 0.05
    assert not any("do not reproduce" in w for w in fractional.warnings)


def test_headline_interval_holds_the_estimated_terms() -> None:
    """The report's ci is the headline interval; statistical and the shares sit beside it."""
    from frfid.report import ReportUnits, build_report

    conn, free = _windowed_case(120)
    res = identify(conn, free)
    rep = build_report(res, {"connected": {"path": "c"}, "free": []}, {}, ReportUnits())
    k = rep["connections"][0]["stiffness"]
    assert k["std_error"] > k["statistical"]["std_error"]  # (the interval's dof: Welch–Satterthwaite, GUM)
    assert k["ci"][0] <= k["value"] <= k["ci"][1]
    assert math.isclose(sum(k["systematic_terms"]["shares"].values()), 1.0, rel_tol=1e-9)
    assert "statistical" in rep["intervals"]["statistical.ci"]


@pytest.mark.parametrize("window", ["hann", "exponential:0.5"])
def test_window_round_trip(tmp_path, window: str) -> None:
    from frfid.io import read, write

    f = np.linspace(5, 500, 40)
    name, tau = parse_window(window)
    d = replace(to_frfdata(f, _exact(f)[0], list(TRUTH)), window=name, window_tau=tau)
    for ext in ("uff", "h5"):
        write(d, tmp_path / f"x.{ext}")
        back = read(tmp_path / f"x.{ext}")
        assert (back.window, back.window_tau) == (name, tau)


def test_uff_1858_window_and_repeated_runs(tmp_path) -> None:
    """A dataset 1858 before the 58s states the window (Hanning), and every pair written twice is two runs."""
    import pyuff

    from frfid.io import read, write

    f = np.linspace(5, 500, 40)
    d = to_frfdata(f, _exact(f)[0], list(TRUTH), window=None)
    write(d, tmp_path / "a.uff")
    write(replace(d, values=d.values * 1.01), tmp_path / "b.uff")
    q = pyuff.prepare_1858(record_num=1, octave_format=0, measurement_run=1, weighting_type=0, window_type=1,
                           amplitude_units=0, normalization_method=0, abscissa_data_type_qualifier=0,
                           ordinate_numerator_data_type_qualifier=0, ordinate_denominator_data_type_qualifier=0,
                           z_axis_data_type_qualifier=0, sampling_type=0, z_rpm_value=0.0, z_time_value=0.0,
                           z_order_value=0.0, num_of_samples=0.0, user_value_1=0.0, user_value_2=0.0,
                           user_value_3=0.0, user_value_4=0.0, exponential_window_damping_factor=0.0,
                           response_direction="+Z", reference_direction="+Z")
    pyuff.UFF(str(tmp_path / "q.uff")).write_sets(q, mode="add")
    raw = (tmp_path / "q.uff").read_bytes() + (tmp_path / "a.uff").read_bytes() + (tmp_path / "b.uff").read_bytes()
    (tmp_path / "both.uff").write_bytes(raw)
    back = read(tmp_path / "both.uff")
    assert back.window == "hann"
    assert back.n_records == 2 and np.allclose(back.values, d.values * 1.005)
    (tmp_path / "twice.uff").write_bytes((tmp_path / "a.uff").read_bytes() * 2)
    with pytest.raises(InputError, match="written twice"):
        read(tmp_path / "twice.uff")


def test_cli_flags(tmp_path) -> None:
    from click.testing import CliRunner

    from frfid.cli import main
    from frfid.io import write

    f = np.linspace(5, 800, 200)
    Hc, Hf = _exact(f)
    write(to_frfdata(f, Hc, list(TRUTH)), tmp_path / "c.uff")
    write(to_frfdata(f, Hf, list(TRUTH)), tmp_path / "f.uff")
    r = CliRunner().invoke(main, ["identify", str(tmp_path / "c.uff"), str(tmp_path / "f.uff"), "--force-noise",
                                  "-20dB", "--window", "hann", "--format", "json"])
    assert r.exit_code == 0, r.output
    import json

    rep = json.loads(r.stdout)
    assert rep["settings"]["force_noise"] == pytest.approx(0.01)
    assert rep["connections"][0]["stiffness"]["value"] < TRUTH["3Z+"][0]  # exact data corrected by 1/1.01
    bad = CliRunner().invoke(main, ["identify", str(tmp_path / "c.uff"), str(tmp_path / "f.uff"), "--window",
                                    "kaiser"])
    assert bad.exit_code == 2 and "unknown window" in bad.output


# ------------------------------------------------------------------ a state that cannot resolve its force noise
def test_a_state_its_coherence_cannot_resolve_borrows_the_other_states_ratio() -> None:
    """The paper's stiff spring (1e6 lbf/in) with coherence noise: the connected driving point is so stiff that its
    response noise exceeds the force noise's share on every line, so only the free state resolves ε; the connected
    state takes it (corrected, its size added to the uncertainty) and k is not biased by ε H_c⁻¹."""
    from tests.validation import montecarlo as mc

    sc = mc.paper_fe(1e6)
    noise = mc.Noise("coherence", 0.01, floor=0.002, averages=20)
    eps = 20 * 0.01**2  # the force-noise ratio the coherence model's relative part stands for (n_avg level²)
    res = sc.identify(noise, np.random.default_rng(21))
    states = res.diagnostics["h1_bias"]["states"]
    conn, free = states["connected"][0][0], states["free"][0][0]
    assert free["method"] == "coherence" and 0.5 < free["ratio"] / eps < 2.0
    assert conn["method"] == "borrowed" and conn["ratio"] == free["ratio"]
    assert conn["std_uncertainty"] >= free["ratio"]  # its own size: the force level may differ between the states
    assert any("the free state's estimate" in n for n in res.notices)
    run = mc.run(sc, noise, 20, seed=21)[("1Z+", "stiffness")]
    assert abs(run.bias) < 0.2 * run.sd  # one state corrected alone: +0.2 sd at 40 runs


def test_an_unknowable_h1_bias_is_named_where_it_would_matter() -> None:
    """No coherence, repeats or declared ratio: the parameters whose standard error is below a −30 dB force-noise
    bias are named in a warning; declaring the ratio (0: not H1 estimates) or wide intervals silence it."""
    from frfid.engine import Connection
    from tests.conftest import TRUTH, two_mounts

    grounds = [Connection.ground(d) for d in TRUTH]
    conn, free = two_mounts(noise=1e-5)  # relative se ~1e-5: far below 0.1 %
    said = [n for n in identify(conn, free, grounds).warnings if n.startswith("neither coherence")]
    assert len(said) == 1 and all(f"{d} stiffness" in said[0] for d in TRUTH)
    assert not [n for n in identify(conn, free, grounds, force_noise=0.0).warnings if "H1 estimator" in n]
    noisy_c, noisy_f = two_mounts(noise=0.05)  # 5 % noise: the intervals are wider than any such bias
    assert not [n for n in identify(noisy_c, noisy_f, grounds).warnings if "H1 estimator" in n]
