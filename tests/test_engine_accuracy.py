"""Accuracy floors of the identification on simulated data with a known truth (seeded).

The cases live in ``tests/engine_cases.py``; ``.venv/bin/python tests/engine_cases.py 200`` prints the Monte
Carlo table behind the numbers quoted here.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from frfid.engine import Connection, identify
from frfid.errors import InputError
from frfid.frf import FRFData
from frfid.simulate import Structure, add_noise, to_frfdata
from frfid.units import make_units
from tests.engine_cases import (
    LBF_PER_IN,
    joined,
    one_spring,
    paper,
    paper_fe,
    steel_bar,
    three_springs,
)


def rel(a: float, b: float) -> float:
    return abs(a / b - 1.0)


# ---------------------------------------------------------------------- exact data
def test_exact_fe_beam_grounded_springs_within_0_1_percent() -> None:
    case = three_springs()
    conn, frees = case.draw(0.0, None)
    res = identify(conn, frees, case.connections)
    for cr in res.connections:
        truth = case.truth[cr.name]
        assert rel(cr["stiffness"].value, truth["stiffness"]) < 1e-3
        assert rel(cr["damping"].value, truth["damping"]) < 1e-3
    # per line it is the identity itself: exact on every line
    k_true = np.array([case.truth[c.name]["stiffness"] for c in case.connections])
    good = res.per_line.reason != "singular"
    np.testing.assert_allclose(res.per_line.stiffness[good], np.broadcast_to(k_true, (good.sum(), 3)), rtol=1e-6)


def test_exact_pair_between_two_beams_within_0_1_percent() -> None:
    case = joined()
    conn, frees = case.draw(0.0, None)
    res = identify(conn, frees, case.connections)
    cr = res["11Z+:101Z+"]
    assert rel(cr["stiffness"].value, 3e5) < 1e-3
    assert rel(cr["damping"].value, 60.0) < 1e-3
    assert res.diagnostics["untouched"]["rms_ratio"] < 1e-6  # cross entries between the bars are 0


def test_exact_mass_model() -> None:
    s = Structure([steel_bar()]).ground("5Z+", 3e5, 50.0, 0.2).ground("17Z+", 8e5, 120.0, 0.05)
    f = np.linspace(5, 805, 800)
    d = ["5Z+", "17Z+"]
    res = identify(to_frfdata(f, s.receptance(f, d), d), to_frfdata(f, s.without_connections().receptance(f, d), d),
                   model="kdm")
    for name, (k, c, m) in {"5Z+": (3e5, 50.0, 0.2), "17Z+": (8e5, 120.0, 0.05)}.items():
        p = res[name].parameters
        assert set(p) == {"stiffness", "damping", "mass"}
        assert rel(p["stiffness"].value, k) < 1e-6 and rel(p["damping"].value, c) < 1e-6
        assert rel(p["mass"].value, m) < 1e-6


def test_hysteretic_model_exact_and_noisy() -> None:
    s = Structure([steel_bar()])
    f = np.linspace(5, 805, 800)
    d = ["5Z+", "17Z+"]
    Hf = s.receptance(f, d)
    Hc = np.linalg.inv(np.linalg.inv(Hf) + np.diag([3e5 * (1 + 0.05j), 8e5 * (1 + 0.02j)]))
    res = identify(to_frfdata(f, Hc, d), to_frfdata(f, Hf, d), model="hysteretic")
    assert set(res["5Z+"].parameters) == {"stiffness", "loss_factor"}
    assert rel(res["5Z+"]["loss_factor"].value, 0.05) < 1e-6
    assert rel(res["17Z+"]["stiffness"].value, 8e5) < 1e-6
    # per-line damping is the equivalent viscous Im/ω for every model
    np.testing.assert_allclose(res.per_line.damping[:, 0] * 2 * np.pi * f, 3e5 * 0.05, rtol=1e-6)
    rng = np.random.default_rng(0)
    res = identify(to_frfdata(f, add_noise(Hc, 0.02, rng), d), to_frfdata(f, add_noise(Hf, 0.02, rng), d),
                   model="hysteretic")
    for name, (k, eta) in {"5Z+": (3e5, 0.05), "17Z+": (8e5, 0.02)}.items():
        est = res[name]
        assert rel(est["stiffness"].value, k) < 0.01
        assert abs(est["loss_factor"].value - eta) < 3 * est["loss_factor"].std_error
        assert est["loss_factor"].std_error < 0.2 * eta


# ---------------------------------------------------------------------- the source paper's example
def test_paper_modal_series_exact_within_0_5_percent() -> None:
    case = paper()
    conn, frees = case.draw(0.0, None)
    res = identify(conn, frees)  # default: one grounded connection at the common DOF
    k = res["1Z+"]["stiffness"]
    assert rel(k.value / LBF_PER_IN, 1000.0) < 0.005
    assert abs(res["1Z+"]["damping"].value) < 1e-6  # undamped series
    # the series is truncated: per-line k is not 1000 everywhere (median ≈ 998), and the engine says so
    assert np.median(res.per_line.stiffness[:, 0]) / LBF_PER_IN == pytest.approx(998.0, abs=0.5)
    assert res.diagnostics["residual_autocorrelation"] > 0.9
    # the truncation's misfit widens the interval to about ±0.016 % (measured: 999.81–1000.14 lbf/in), which holds
    # the truth; its half-width is that of the misfit, not of round-off
    assert k.contains(1000.0 * LBF_PER_IN)
    assert 1e-5 < k.std_error / k.value < 1e-3


def test_paper_with_magnitude_noise_within_1_5_percent_and_plain_mean_fails() -> None:
    case = paper()
    rng = np.random.default_rng(2026)
    est, plain = [], []
    for _ in range(20):
        conn, frees = case.draw(0.10, rng, kind="magnitude")
        res = identify(conn, frees)
        est.append(res["1Z+"]["stiffness"].value / LBF_PER_IN)
        k_line = res.per_line.stiffness[:, 0] / LBF_PER_IN
        plain.append(k_line.mean())
    est, plain = np.array(est), np.array(plain)
    assert np.max(np.abs(est / 1000 - 1)) < 0.015  # measured: max 0.9 %, mean +0.37 % (see the report)
    assert np.mean(np.abs(plain / 1000 - 1)) >= 0.10  # measured: 32 % mean absolute error (paper: 1106 ± 485)


def test_results_in_si_from_inch_pound_files() -> None:
    case = paper()
    conn, frees = case.draw(0.0, None)
    assert conn.units.stiffness == "lbf/in"
    res = identify(conn, frees)
    assert res["1Z+"]["stiffness"].value == pytest.approx(1000.0 * 175.1268, rel=1e-3)  # N/m


# ---------------------------------------------------------------------- noisy FE cases
def _diagonal_weighted_mean(conn: FRFData, free: FRFData) -> np.ndarray:
    """The naive estimator of docs/method.md, section 3: diagonal entries of Zc, weights 1/(|Zc|² + |Zf|²)
    from the same data."""
    sym = [0.5 * (x.values + np.swapaxes(x.values, 1, 2)) for x in (conn, free)]
    Zc, Zf = (np.linalg.inv(h) for h in sym)
    dc, df = np.diagonal(Zc, axis1=1, axis2=2), np.diagonal(Zf, axis1=1, axis2=2)
    w = 1.0 / (np.abs(dc) ** 2 + np.abs(df) ** 2)
    return np.sum(w * (dc - df).real, axis=0) / np.sum(w, axis=0)


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_three_springs_soft_to_stiff_5_percent_noise(seed: int) -> None:
    case = three_springs()
    rng = np.random.default_rng(seed)
    conn, frees = case.draw(0.05, rng)
    res = identify(conn, frees, case.connections)
    k_true = np.array([case.truth[c.name]["stiffness"] for c in case.connections])
    for cr in res.connections:
        truth = case.truth[cr.name]
        assert rel(cr["stiffness"].value, truth["stiffness"]) < 0.02
        assert rel(cr["damping"].value, truth["damping"]) < 0.15
    assert res.noise_model == "floor"  # no coherence: relative + floor, here found (nearly) purely relative
    assert res.noise_scale == pytest.approx(0.05, rel=0.1)
    # An earlier study found this naive estimator 28 % off on a 1e6 N/m spring of its own case; on this case the
    # diagonal-only mean with weights from the noisy data is ~1 % low on 2e5 and 1e6 and ~7 % low on 5e7 N/m
    # (20 seeds: -1.2 %, -1.1 %, -6.6 % on average), against |error| < 0.5 % here.
    naive = _diagonal_weighted_mean(conn, frees[0]) / k_true - 1
    ours = np.array([cr["stiffness"].value for cr in res.connections]) / k_true - 1
    assert naive[2] < -0.03
    assert np.abs(ours).max() < 0.01


@pytest.mark.parametrize("seed", [21, 22, 23])
def test_two_beams_joined_by_one_spring_2_percent(seed: int) -> None:
    case = joined()
    conn, frees = case.draw(0.02, np.random.default_rng(seed))
    assert len(frees) == 2  # each bar measured on its own
    res = identify(conn, frees, case.connections)
    cr = res["11Z+:101Z+"]
    assert rel(cr["stiffness"].value, 3e5) < 0.01
    assert rel(cr["damping"].value, 60.0) < 0.05
    assert [d.name for d in res.dofs] == ["11Z+", "101Z+"]
    assert res.diagnostics["check_dofs"] == ["11Z+", "101Z+", "6Z+", "106Z+"]
    assert res.diagnostics["untouched"]["chi2"] < 3.0


def test_joined_from_mobility_files_gives_the_same_answer() -> None:
    case = joined()
    rng = np.random.default_rng(5)
    conn, frees = case.draw(0.02, rng)
    mob = make_units("m/s", "N", "mobility")

    def as_mobility(x: FRFData) -> FRFData:
        H = x.values  # receptance, SI
        return to_frfdata(x.frequency, H, x.responses, quantity="mobility", units=mob, source=x.source)

    a = identify(conn, frees, case.connections, noise="relative")
    b = identify(as_mobility(conn), [as_mobility(f) for f in frees], case.connections, noise="relative")
    assert b["11Z+:101Z+"]["stiffness"].value == pytest.approx(a["11Z+:101Z+"]["stiffness"].value, rel=1e-9)
    # the floor model (the default) takes the sensors' noise floor as flat in the file's quantity, so the file's
    # quantity may move the estimate, but only by a small fraction of its standard error when the noise is relative
    a, b = identify(conn, frees, case.connections), identify(as_mobility(conn), [as_mobility(f) for f in frees],
                                                             case.connections)
    ka, kb = a["11Z+:101Z+"]["stiffness"], b["11Z+:101Z+"]["stiffness"]
    assert abs(ka.value - kb.value) < 0.1 * ka.std_error


def test_coherence_noise_model_with_a_noise_floor() -> None:
    """Noise that varies strongly across lines: 1 % relative plus an absolute floor (5 % of the free state's median
    |H|, the same in both states), 20 averages. The 5e7 N/m spring's connected FRFs sit near the floor: its
    interval is ~10x wider than the others' (Monte Carlo, 300 runs: sd 0.07 %, 0.06 %, 1.2 % for k)."""
    case = three_springs()
    rng = np.random.default_rng(8)
    covered = 0
    tol = {"3Z+": (0.01, 0.10), "11Z+": (0.01, 0.10), "19Z+": (0.04, 0.30)}
    for _ in range(10):
        conn, frees = case.draw(0.01, rng, coherence=(0.05, 20))
        res = identify(conn, frees, case.connections)
        assert res.noise_model == "coherence"
        assert res.noise_scale == pytest.approx(1.0, abs=0.15)  # the coherence-predicted noise is right
        for cr in res.connections:
            truth = case.truth[cr.name]
            assert rel(cr["stiffness"].value, truth["stiffness"]) < tol[cr.name][0]
            assert rel(cr["damping"].value, truth["damping"]) < tol[cr.name][1]
            covered += cr["stiffness"].contains(truth["stiffness"]) + cr["damping"].contains(truth["damping"])
        se = {c.name: c["stiffness"].std_error / case.truth[c.name]["stiffness"] for c in res.connections}
        assert se["19Z+"] > 5 * max(se["3Z+"], se["11Z+"])
    assert covered >= 51  # of 60 intervals (Monte Carlo: 93–97 % coverage, tests/engine_cases.py)
    assert "relative" == identify(conn, frees, case.connections, noise="relative").noise_model


def test_unknown_averages_warns_but_does_not_change_the_estimate() -> None:
    case = three_springs()
    conn, frees = case.draw(0.01, np.random.default_rng(9), coherence=(0.05, 20))
    a = identify(conn, frees, case.connections)
    conn.averages = frees[0].averages = None
    b = identify(conn, frees, case.connections)
    assert any("averages" in w for w in b.warnings)
    assert b["11Z+"]["stiffness"].value == pytest.approx(a["11Z+"]["stiffness"].value, rel=1e-9)
    assert b.noise_scale == pytest.approx(a.noise_scale * np.sqrt(10 / 20), rel=1e-6)  # 10 assumed: U twice too big
    c = identify(conn, frees, case.connections, averages=20)
    assert c.noise_scale == pytest.approx(a.noise_scale, rel=1e-9)


def test_outlier_lines_are_rejected_and_do_not_move_the_estimate() -> None:
    case = three_springs()
    rng = np.random.default_rng(4)
    conn, frees = case.draw(0.02, rng)
    clean = identify(conn, frees, case.connections)
    spiked = conn.values.copy()
    lines = [100, 250, 400, 401, 620]  # spikes, hum
    spiked[lines] *= 1.0 + 0.5 * np.exp(1j * rng.uniform(0, 2 * np.pi, (len(lines), 1, 1)))
    bad = FRFData(conn.frequency, spiked, conn.responses, conn.references, source="spiked")
    res = identify(bad, frees, case.connections)
    # each spiked line is rejected, or (floor model: a spike also looks like window leakage, whose variance the
    # line then carries) left with a negligible share of the information
    gone = np.isin(res.per_line.reason[lines], ("outlier", "sensitive"))
    assert np.all(gone | (res.per_line.weight[lines].max(axis=1) < 1e-3))
    assert res.lines["excluded"]["outlier"] >= 3
    for cr in res.connections:
        c0 = clean[cr.name]
        assert abs(cr["stiffness"].value - c0["stiffness"].value) < 0.5 * c0["stiffness"].std_error
        assert abs(cr["damping"].value - c0["damping"].value) < 0.5 * c0["damping"].std_error
    # the robust step has teeth (under the relative model, where nothing else tames a spike)
    clean_r = identify(conn, frees, case.connections, noise="relative")
    plain = identify(bad, frees, case.connections, robust=False, noise="relative")
    assert plain.lines["excluded"]["outlier"] == 0
    worst = max(abs(plain[n]["stiffness"].value - clean_r[n]["stiffness"].value) / clean_r[n]["stiffness"].std_error
                for n in case.truth)
    assert worst > 1.0  # without the robust step the spikes do move it


def test_stiff_connection_gets_a_wider_interval_that_stays_honest() -> None:
    """The paper's tube on 1e3 and on 1e6 lbf/in (its Fig. 7), measured with a noise floor."""
    widths, zs = {}, {}
    for k in (1e3, 1e6):
        case = paper_fe(k)
        rng = np.random.default_rng(1)
        zk = []
        for _ in range(5):
            conn, frees = case.draw(0.01, rng, coherence=(0.002, 20))
            est = identify(conn, frees)["1Z+"]["stiffness"]
            zk.append((est.value / LBF_PER_IN - k) / (est.std_error / LBF_PER_IN))
            widths[k] = (est.ci[1] - est.ci[0]) / est.value
        zs[k] = np.array(zk)
    assert widths[1e6] > 3 * widths[1e3]
    assert np.all(np.abs(zs[1e6]) < 3.5) and np.all(np.abs(zs[1e3]) < 3.5)


def test_connected_measured_at_more_dofs_than_free() -> None:
    case = three_springs(extra=True)
    conn, _ = case.draw(0.0, None)
    s = Structure([steel_bar()])
    f = conn.frequency
    d = ["3Z+", "11Z+", "19Z+"]
    free = to_frfdata(f, s.receptance(f, d), d, source="free3")
    with pytest.raises(InputError, match=r"7Z\+, 15Z\+ are measured in the connected state only"):
        identify(conn, free)  # default connections: grounding the shared DOFs would drop two silently
    res = identify(conn, free, [Connection.ground(x) for x in d])  # named: the others are listed as not used
    assert [c.name for c in res.connections] == ["3Z+", "11Z+", "19Z+"]
    assert rel(res["3Z+"]["stiffness"].value, 2e5) < 1e-3
    assert set(res.ignored_dofs) == {"7Z+", "15Z+"}


def test_extra_dofs_option_over_determines() -> None:
    case = three_springs(extra=True)
    conn, frees = case.draw(0.0, None)
    res = identify(conn, frees, case.connections, extra_dofs=True)
    assert len(res.dofs) == 5
    assert rel(res["11Z+"]["stiffness"].value, 1e6) < 1e-3
    assert len(identify(conn, frees, case.connections).dofs) == 3


def test_missing_connection_shows_in_the_untouched_entries() -> None:
    case = three_springs()
    conn, frees = case.draw(0.02, np.random.default_rng(3))
    good = identify(conn, frees, case.connections)
    bad = identify(conn, frees, case.connections[:2])  # the 19Z+ spring is there but not in the model
    assert good.diagnostics["untouched"]["chi2"] < 3.0
    assert bad.diagnostics["untouched"]["chi2"] > 10.0
    assert any("missing or misplaced" in w for w in bad.warnings)


def test_band_exclude_and_line_accounting() -> None:
    case = one_spring()
    conn, frees = case.draw(0.02, np.random.default_rng(1))
    res = identify(conn, frees, band=(50.0, 700.0), exclude=[(100.0, 120.0), (300.0, 310.0)])
    f = res.per_line.frequency
    assert np.all(res.per_line.reason[(f < 50) | (f > 700)] == "band")
    assert np.all(res.per_line.reason[(f >= 100) & (f <= 120)] == "exclude")
    assert not res.per_line.used[(f < 50) | (f > 700)].any()
    lines = res.lines
    assert lines["total"] == f.size
    assert lines["used"] + sum(lines["excluded"].values()) == lines["total"]
    assert lines["used"] == int(res.per_line.used.sum())
    assert np.all(res.per_line.weight[~res.per_line.used] == 0)
    assert res.per_line.weight.sum(axis=0) == pytest.approx(1.0)
    assert rel(res["1Z+"]["stiffness"].value, 5e5) < 0.01


def test_common_lines_and_progress() -> None:
    case = one_spring()
    conn, frees = case.draw(0.02, np.random.default_rng(1))
    shorter = frees[0].select_lines(np.arange(100, 700))
    calls: list[tuple[int, int]] = []
    res = identify(conn, shorter, common_lines=True, progress=lambda i, n: calls.append((i, n)))
    assert res.lines["total"] == 600
    assert any("common to both states" in n for n in res.notices)
    assert calls[-1] == (600, 600)


def test_result_to_dict_is_json_ready_and_deterministic() -> None:
    case = joined()
    conn, frees = case.draw(0.02, np.random.default_rng(2))
    res = identify(conn, frees, case.connections, bootstrap=50, seed=3)
    d = res.to_dict()
    text = json.dumps(d, allow_nan=False, sort_keys=True)
    again = json.dumps(identify(conn, frees, case.connections, bootstrap=50, seed=3).to_dict(), sort_keys=True)
    assert text == again
    c = d["connections"][0]
    assert c["name"] == "11Z+:101Z+" and c["parameters"]["stiffness"]["unit"] == "N/m"
    assert set(d["lines"]) == {"total", "used", "excluded"}
    assert len(d["per_line"]["frequency"]) == d["lines"]["total"]
    boot = d["diagnostics"]["bootstrap"]["connections"]["11Z+:101Z+"]["stiffness"]
    assert 0.5 < boot["std_ratio"] < 2.0  # an independent check of the analytic interval
    assert "per_line" not in res.to_dict(per_line=False)


def test_undetermined_connection_is_reported_not_faked() -> None:
    """A very stiff spring whose connected-state FRFs sit far below the noise floor: no interval, a warning."""
    case = three_springs()
    conn, frees = case.draw(0.01, np.random.default_rng(3), coherence=(3.0, 20))
    res = identify(conn, frees, case.connections)
    stiff = res["19Z+"]
    assert any(w.startswith("not determined") for w in stiff.warnings)
    assert stiff["stiffness"].std_error == np.inf
    assert res.to_dict()["connections"][2]["parameters"]["stiffness"]["ci"] == [None, None]
    json.dumps(res.to_dict(), allow_nan=False)


def test_pair_and_ground_on_a_shared_dof() -> None:
    a, b = steel_bar(1, 0.6, 10), steel_bar(101, 0.8, 10)
    s = Structure([a, b]).pair("11Z+", "101Z+", 3e5, 60.0).ground("11Z+", 1e5, 20.0)
    f = np.linspace(4, 1000, 997)
    d = ["11Z+", "101Z+"]
    conn = to_frfdata(f, s.receptance(f, d), d)
    fa = to_frfdata(f, Structure([a]).receptance(f, ["11Z+"]), ["11Z+"], source="a")
    fb = to_frfdata(f, Structure([b]).receptance(f, ["101Z+"]), ["101Z+"], source="b")
    res = identify(conn, [fa, fb], [Connection.pair("11Z+", "101Z+"), Connection.ground("11Z+")])
    assert rel(res["11Z+:101Z+"]["stiffness"].value, 3e5) < 1e-6
    assert rel(res["11Z+"]["damping"].value, 20.0) < 1e-6


def test_damping_is_weakly_determined_at_low_frequency() -> None:
    """Im Zc = ωd: the same data give a far wider damping interval from a low band than from a high one."""
    case = one_spring()
    conn, frees = case.draw(0.02, np.random.default_rng(6))
    low = identify(conn, frees, band=(5.0, 60.0))["1Z+"]
    high = identify(conn, frees, band=(600.0, 805.0))["1Z+"]
    assert low["damping"].std_error > 5 * high["damping"].std_error
    assert abs(low["damping"].value - 100.0) < 3.5 * low["damping"].std_error
    assert abs(low["stiffness"].value - 5e5) < 3.5 * low["stiffness"].std_error


def test_engine_imports_stay_light() -> None:
    import subprocess
    import sys

    code = ("import sys, frfid.engine; bad = [m for m in ('click', 'rich', 'matplotlib', 'scipy.stats') "
            "if m in sys.modules]; print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_zero_hz_line_is_dropped_with_a_notice() -> None:
    s = Structure([steel_bar()]).ground("1Z+", 5e5, 100.0)
    f = np.linspace(0.0, 800.0, 401)
    d = ["1Z+"]
    acc = make_units("m/s^2", "N", "accelerance")
    H = [st.receptance(np.where(f == 0, 1.0, f), d) for st in (s, s.without_connections())]
    conn, free = (to_frfdata(f, h, d, quantity="accelerance", units=acc, source=n)
                  for h, n in zip(H, "cf", strict=True))
    res = identify(conn, free)
    assert res.per_line.frequency[0] == pytest.approx(2.0)
    assert res.lines["total"] == 400
    assert any("0 Hz" in n for n in res.notices)
    assert rel(res["1Z+"]["stiffness"].value, 5e5) < 1e-3


def test_a_handful_of_lines_is_enough_for_exact_data() -> None:
    case = three_springs()
    conn, frees = case.draw(0.0, None)
    idx = np.arange(100, 800, 100)
    res = identify(conn.select_lines(idx), [frees[0].select_lines(idx)], case.connections)
    assert res.lines["total"] == 7
    assert rel(res["11Z+"]["stiffness"].value, 1e6) < 1e-3


def test_robust_step_stops_when_the_fit_stands_still_on_exact_data() -> None:
    """Exact data: Huber weights dither in round-off but move no estimate; the robust step stops instead of
    running to its iteration cap (it used to take all 50 iterations here)."""
    m = 6
    rng = np.random.default_rng(0)
    f = np.linspace(1.0, 1000.0, 1000)
    w = 2 * np.pi * f
    A = rng.standard_normal((m, m))
    K = A @ A.T + m * np.eye(m)
    Zf = K[None] * 1e4 - (w**2)[:, None, None] * 1e-6 * np.eye(m)[None] + 1j * w[:, None, None] * 1e-3 * K[None]
    kc = 1e4 * (1 + np.arange(m))
    dofs = [f"{i + 1}Z+" for i in range(m)]
    conn = FRFData(f, np.linalg.inv(Zf + np.diag(kc)[None]), dofs, dofs)
    free = FRFData(f, np.linalg.inv(Zf), dofs, dofs)
    res = identify(conn, [free])
    assert res.diagnostics["robust_iterations"] < 10
    for cr, k in zip(res.connections, kc, strict=True):
        assert rel(cr["stiffness"].value, k) < 1e-9
