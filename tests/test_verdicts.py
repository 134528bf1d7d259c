"""Verdicts a QA gate can stand on (issue 21): one decision rule with an inconclusive verdict, systematic bounds,
units in ranges, no silent drops, flags that travel with exports, and one diagnosis first.

Each case of the issue has a test here against a known truth; the false-alarm rates of the new diagnoses are
measured in tests/test_setup_checks.py (the false-alarm loops count each diagnosis) and below (a diagonal joint
without coupling, and a translational pair).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from frfid.checks import (
    DecisionInterval,
    decide_range,
    decide_width,
    evaluate,
    parse_expectation,
    parse_range_with_unit,
)
from frfid.cli import main
from frfid.engine import Connection, identify
from frfid.engine.bands import band_parameters, undetermined_reason
from frfid.engine.joints import JointSpec
from frfid.errors import InputError
from frfid.simulate import Structure, add_noise, steel_bar, to_frfdata
from frfid.simulate_joint import two_beam_joint
from tests.conftest import TRUTH, two_mounts
from tests.engine_cases import LBF_PER_IN, paper

GROUNDS = [Connection.ground(d) for d in TRUTH]


def _report(res, units=None) -> dict:
    from frfid.pipeline import IdentifyOptions
    from frfid.report import ReportUnits, build_report

    return build_report(res, {}, IdentifyOptions().settings(), units or ReportUnits())


def run(*args: object) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)
    return r.exit_code, r.stdout, r.stderr


# ---------------------------------------------------------------------------------------------- the rule
def test_guarded_rule_three_verdicts_and_simple_rule() -> None:
    di = DecisionInterval(100.0, (98.0, 102.0))
    assert decide_range(di, 95.0, 105.0)[0] == "pass"  # interval inside: conformance shown
    assert decide_range(di, 103.0, 110.0)[0] == "fail"  # interval outside: non-conformance shown
    assert decide_range(di, 99.0, 110.0)[0] == "inconclusive"  # value inside, interval across the limit
    assert decide_range(DecisionInterval(106.0, (104.0, 108.0)), 95.0, 105.0)[0] == "inconclusive"  # value out
    assert decide_range(di, 99.0, 110.0, "simple")[0] == "pass"
    assert decide_range(DecisionInterval(106.0, (104.0, 108.0)), 95.0, 105.0, "simple")[0] == "fail"
    # a systematic bound widens the interval: decided only where the widened one decides
    bounded = DecisionInterval(100.0, (98.0, 102.0), systematic=5.0)
    assert decide_range(bounded, 90.0, 110.0)[0] == "pass"
    assert decide_range(bounded, 96.0, 110.0)[0] == "unreliable"  # the plain interval would pass
    assert decide_range(bounded, 80.0, 99.0)[0] == "inconclusive"
    assert decide_range(bounded, 110.0, 120.0)[0] == "fail"  # 107 < 110: outside even with the bound
    assert decide_range(DecisionInterval(100.0, (98.0, 102.0), unbounded=("swapped",)), 0, 1e9)[0] == "unreliable"
    assert decide_range(DecisionInterval(100.0, None), 0, 1e9)[0] == "not determined"
    # the total interval of a declared budget is the one widened and judged
    assert decide_range(DecisionInterval(100.0, (99.0, 101.0), (97.0, 103.0)), 98.0, 110.0)[0] == "inconclusive"
    assert decide_width(DecisionInterval(100.0, (98.0, 102.0)), 0.03)[0] == "pass"
    assert decide_width(DecisionInterval(100.0, (98.0, 102.0), systematic=2.0), 0.03)[0] == "unreliable"
    assert decide_width(DecisionInterval(100.0, (98.0, 102.0), systematic=0.5), 0.03)[0] == "pass"
    assert decide_width(DecisionInterval(100.0, (90.0, 110.0)), 0.03)[0] == "fail"


def test_report_items_carry_the_decision_interval() -> None:
    est = {"value": 1000.0, "ci": [990.0, 1010.0], "std_error": 5.0,
           "systematic": {"bound": 20.0, "components": {"block_spread": 20.0}, "covers": ["misfit"]},
           "reasons": ["misfit"], "interval_reliable": False}
    rep = {"settings": {"model": "kd"}, "units": {"stiffness": "N/m"},
           "connections": [{"name": "1Z+", "stiffness": est, "units": {"stiffness": "N/m"}}]}
    (item,) = evaluate(rep, [parse_expectation("k=950:1050")])["items"]
    assert item["verdict"] == "pass"
    assert item["decision"]["interval"] == [970.0, 1030.0] and item["decision"]["statistical"] == [990.0, 1010.0]
    assert item["decision"]["systematic_bound"] == 20.0 and item["decision"]["basis"] == "statistical"
    (item,) = evaluate(rep, [parse_expectation("k=980:1050")])["items"]
    assert item["verdict"] == "unreliable" and "systematic" in item["message"]
    rep["connections"][0]["stiffness"] = {**est, "reasons": ["misfit", "a connection seems missing"]}
    (item,) = evaluate(rep, [parse_expectation("k=0:1e9")])["items"]
    assert item["verdict"] == "unreliable" and "a connection seems missing" in item["message"]
    (item,) = evaluate(rep, [parse_expectation("k=0:1e9")], rule="simple")["items"]
    assert item["verdict"] == "unreliable"  # an untrustworthy interval fails under any rule


def test_paper_example_passes_its_3_percent_range_and_a_tight_range_stays_undecided() -> None:
    """The paper's truncated modal series: residuals smooth (ρ = 1) but k 0.002 % from the truth; the block
    spread bounds the systematic error, so a ±3 % range is PASS and a 0.02 % wide one is not decided."""
    conn, frees = paper().draw(0.0, None)
    res = identify(conn, frees)
    k = res["1Z+"]["stiffness"]
    truth = 1000.0 * LBF_PER_IN
    assert not res["1Z+"].interval_reliable and abs(k.value / truth - 1) < 1e-4
    bound = res["1Z+"].systematic["stiffness"]["bound"]
    assert 0 < bound < 0.03 * truth and abs(k.value - truth) < bound  # the bound covers the true error
    rep = _report(res)
    (wide,) = evaluate(rep, [parse_expectation("k=170000:180000")])["items"]
    assert wide["verdict"] == "pass", wide["message"]
    lo, hi = truth * (1 - 1e-4), truth * (1 + 1e-4)
    (tight,) = evaluate(rep, [parse_expectation(f"k={lo}:{hi}")])["items"]
    assert tight["verdict"] in ("inconclusive", "unreliable")
    (outside,) = evaluate(rep, [parse_expectation("k=180000:190000")])["items"]
    assert outside["verdict"] == "fail"
    (bound_decides,) = evaluate(rep, [parse_expectation("k=174000:175200")])["items"]  # docs/checks.md's table
    assert bound_decides["verdict"] == "unreliable"


# ---------------------------------------------------------------------------------------------- units
def test_ranges_with_units_and_the_unit_hint() -> None:
    assert parse_range_with_unit("200kN/m:300kN/m") == (200.0, 300.0, "kN/m")
    assert parse_range_with_unit("200e3:300e3") == (2e5, 3e5, None)
    assert parse_range_with_unit("200:300 kN/m") == (200.0, 300.0, "kN/m")
    lo, hi, unit = parse_range_with_unit("200kN/m:0.3MN/m")  # each bound in its own unit: both in the first's
    assert (lo, unit) == (200.0, "kN/m") and hi == pytest.approx(300.0)
    for bad in ("200kN/m:300N", "200 furlongs:300", "k:"):
        with pytest.raises(ValueError):
            parse_range_with_unit(bad)
    res = identify(*two_mounts(noise=0.01, seed=5, n_lines=200), GROUNDS)
    rep = _report(res)
    items = evaluate(rep, [parse_expectation("3Z+.k=190kN/m:210kN/m"), parse_expectation("3Z+.k=190:210"),
                           parse_expectation("3Z+.k=190N/mm:210N/mm")])["items"]
    assert items[0]["verdict"] == "pass" and items[0]["expected"] == pytest.approx([1.9e5, 2.1e5])
    assert items[1]["verdict"] == "fail" and "10^3 times smaller" in items[1]["message"]
    assert items[2]["verdict"] == "pass"
    assert "kN/m" in items[0]["message"] and "± " in items[0]["message"]  # the table's rounding and scale
    with pytest.raises(InputError, match="not a unit of stiffness"):
        evaluate(rep, [parse_expectation("3Z+.k=190kN:210kN")])


def test_check_file_unit(tmp_path: Path, mounts_files: dict[str, Path]) -> None:
    toml = tmp_path / "c.toml"
    toml.write_text(f'[[dataset]]\nconnected = "{mounts_files["conn_h5"]}"\nfree = "{mounts_files["free_h5"]}"\n'
                    '[dataset.expect]\n"3Z+.k" = {range = [190, 210], unit = "kN/m"}\n'
                    '"9Z+.k" = [480, 520, "kN/m"]\n')
    code, out, _ = run("check", toml)
    assert code == 0, out
    toml.write_text(f'[[dataset]]\nconnected = "{mounts_files["conn_h5"]}"\nfree = "{mounts_files["free_h5"]}"\n'
                    '[dataset.expect]\n"3Z+.k" = {range = [190, 210], unit = "kN/furlong"}\n')
    code, _, err = run("check", toml)
    assert code == 2 and "line 5" in err and "not recognised" in err


# ---------------------------------------------------------------------------------------------- no silent drops
def _four_dof_bar(free_dofs: list[str]) -> tuple:
    s = Structure([steel_bar(1, 1.0, 40)]).ground("7Z+", 2.9e5, 50.0).ground("35Z+", 4e5, 60.0)
    f = np.linspace(5, 800, 300)
    dc = ["7Z+", "15Z+", "25Z+", "35Z+"]
    rng = np.random.default_rng(1)
    conn = to_frfdata(f, add_noise(s.receptance(f, dc), 0.005, rng), dc, source="conn.uff")
    free = to_frfdata(f, add_noise(s.without_connections().receptance(f, free_dofs), 0.005, rng), free_dofs,
                      source="free.uff")
    return conn, free


def test_a_dof_measured_in_one_state_only_is_named() -> None:
    conn, free = _four_dof_bar(["7Z+", "15Z+", "25Z+"])
    with pytest.raises(InputError, match=r"35Z\+ is measured in the connected state only") as exc:
        identify(conn, free)  # default connections: grounding 7Z+, 15Z+, 25Z+ alone would give a wrong 7Z+
    assert "conn.uff" in str(exc.value)
    res = identify(conn, free, [Connection.ground("7Z+")])  # connections given: a notice, and the report lists it
    assert res.ignored_dofs == {"35Z+": "measured in the connected state only"}
    assert any("35Z+" in n and "not used" in n for n in res.notices)
    assert _report(res)["dofs_ignored"] == {"35Z+": "measured in the connected state only"}
    conn2, free2 = _four_dof_bar(["7Z+", "15Z+", "25Z+", "35Z+"])
    with pytest.raises(InputError, match="free state only"):
        identify(replace(conn2, values=conn2.values[:, :3, :3], responses=conn2.responses[:3],
                         references=conn2.references[:3]), free2)


def test_free_state_equal_to_the_connected_one_on_every_used_line_is_refused() -> None:
    conn, _ = two_mounts(noise=0.01, seed=2, n_lines=200)
    v = conn.values.copy()
    v[0] *= 1.5  # they differ at the first line only, and the band leaves it out
    free = replace(conn, values=v, source="free")
    with pytest.raises(InputError, match="same FRFs as the connected state"):
        identify(conn, free, GROUNDS, band=(10.0, 800.0))


# ---------------------------------------------------------------------------------------------- exports
def test_band_values_without_information_are_not_determined_and_magnitude_stays_positive() -> None:
    tq = 1.97
    p = band_parameters(2.8e4, 1.0e4, (3.6e5 / tq) ** 2, (1e4 / tq) ** 2, 0.0, 2 * np.pi * 800, tq)
    assert p["magnitude"].ci[0] > 0 and p["level"].ci[0] == pytest.approx(20 * math.log10(p["magnitude"].ci[0]))
    assert "exceeds the band's |k|" in undetermined_reason(p)
    good = band_parameters(3e5, 6e4, 1e6, 1e6, 0.0, 2 * np.pi * 100, tq)
    assert undetermined_reason(good) == ""
    assert good["magnitude"].ci[0] == pytest.approx(math.hypot(3e5, 6e4) - tq * 1e3, rel=1e-3)


def test_per_line_csv_and_stiffness_table_carry_the_flags() -> None:
    import csv
    import io

    from frfid.report import ReportUnits, per_line_csv, stiffness_table

    conn, free = two_mounts(noise=0.01, seed=4, n_lines=200)
    jw = 2j * np.pi * conn.frequency[:, None, None]  # mobility read as receptance: flagged for every connection
    res = identify(replace(conn, values=conn.values * jw), replace(free, values=free.values * jw), GROUNDS)
    assert all(not c.interval_reliable for c in res.connections)
    rows = list(csv.DictReader(io.StringIO(per_line_csv(res, ReportUnits()))))
    assert rows and {r["connection_reliable"] for r in rows} == {"no"}
    table = list(csv.DictReader(io.StringIO(stiffness_table(res, ReportUnits()))))
    assert table and {r["status"] for r in table} == {"unreliable"}
    good = identify(conn, free, GROUNDS)
    table = list(csv.DictReader(io.StringIO(stiffness_table(good, ReportUnits()))))
    assert {r["status"] for r in table} == {"ok"}


def test_a_fractional_misfit_is_not_exported_as_the_tables_source() -> None:
    """Mounts with a mass term: the fractional Zener law cannot describe a falling Re k; frfid says so, marks the
    parameters unreliable, and the stiffness table comes from the band values (which follow the truth)."""
    import csv
    import io

    from frfid.report import ReportUnits, stiffness_table, table_source

    s = Structure([steel_bar(n_elements=10)]).ground("3Z+", 3e5, 40.0, 0.3).ground("9Z+", 5e5, 80.0, 0.2)
    f = np.linspace(5, 800, 300)
    d = ["3Z+", "9Z+"]
    rng = np.random.default_rng(1)
    conn = to_frfdata(f, add_noise(s.receptance(f, d), 0.01, rng), d)
    free = to_frfdata(f, add_noise(s.without_connections().receptance(f, d), 0.01, rng), d)
    res = identify(conn, free, [Connection.ground(x) for x in d], model="fractional")
    assert res.diagnostics["fractional"]["misfit"] and all(not c.interval_reliable for c in res.connections)
    assert table_source(res) == "bands" and any("stiffness table is made from them" in n for n in res.notices)
    rows = list(csv.DictReader(io.StringIO(stiffness_table(res, ReportUnits()))))
    assert rows and all(r["source"].startswith("band ") for r in rows)
    for r in rows:  # Re k = k - w^2 m: each band value within the truth's range over its band
        m, k = (0.3, 3e5) if r["connection"] == "3Z+" else (0.2, 5e5)
        w_lo, w_hi = (2 * np.pi * float(r["frequency_hz"]) * 2 ** (s / 6) for s in (-1, 1))
        assert k - w_hi**2 * m - 0.02 * k <= float(r["storage_stiffness"]) <= k - w_lo**2 * m + 0.02 * k


# ---------------------------------------------------------------------------------------------- one diagnosis first
def _mounts4(noise: float, seed: int, n_lines: int = 200) -> tuple:
    s = Structure([steel_bar(n_elements=10)]).ground("3Z+", 2e5, 40.0).ground("9Z+", 5e5, 80.0)
    f = np.linspace(5.0, 800.0, n_lines)
    d = ["3Z+", "5Z+", "7Z+", "9Z+"]
    rng = np.random.default_rng(seed)
    return (to_frfdata(f, add_noise(s.receptance(f, d), noise, rng), d, source="conn"),
            to_frfdata(f, add_noise(s.without_connections().receptance(f, d), noise, rng), d, source="free"))


def test_swapped_states_with_default_grounding_are_diagnosed_first() -> None:
    """Default grounding at every DOF: the DOFs without a connection give k ≈ 0, yet the states are named as
    swapped (the determined stiffnesses are all negative), first of every message."""
    from frfid.terminal import messages

    conn, free = _mounts4(0.01, 3)
    res = identify(free, conn)
    assert res.diagnosis is not None and res.diagnosis.cause == "states_swapped" and res.diagnosis.blocking
    msgs = messages(_report(res))
    assert msgs[0][1].startswith("DIAGNOSIS: the connected and free states look swapped")
    assert len(msgs) <= 4  # the symptoms are folded into one line


def test_swapped_files_exit_non_zero_unless_forced(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    code, _, err = run("identify", mounts_files["free_h5"], mounts_files["conn_h5"], "-o", out)
    assert code == 1 and err.splitlines()[0].startswith("warning: DIAGNOSIS: the connected and free states look")
    rep = json.loads(out.read_text())
    assert rep["checks"]["items"][0]["check"] == "setup" and not rep["checks"]["passed"]
    code, _, _ = run("identify", mounts_files["free_h5"], mounts_files["conn_h5"], "-o", out, "--force")
    assert code == 0


@pytest.mark.parametrize(("factor", "name"), [(1 / 9.80665, "1/9.80665 (g against m/s²)"),
                                               (1000.0, "1000 (mm against m"), (25.4, "25.4 (mm against in)")])
def test_a_unit_factor_between_the_states_is_named_first(factor: float, name: str) -> None:
    """A connected file in g labelled m/s² (and the like): one real factor explains the data; it is estimated,
    named as the unit factor it matches, and said first."""
    from frfid.terminal import messages

    conn, free = _mounts4(0.01, 5)
    res = identify(replace(conn, values=conn.values * factor), free)
    d = res.diagnosis
    assert d is not None and d.cause == "scale_factor" and name in d.headline and d.blocking
    assert d.evidence["factor"] == pytest.approx(factor, rel=0.01)
    msgs = messages(_report(res))
    assert msgs[0][1].startswith("DIAGNOSIS: one factor between the states explains the data")
    assert not any("try --pair" in t for _, t in msgs)  # the hints it explains are folded


def test_a_factor_that_is_no_unit_factor_is_said_but_does_not_block() -> None:
    conn, free = _mounts4(0.01, 6)
    res = identify(replace(conn, values=conn.values * 1.3), free)
    assert res.diagnosis is not None and res.diagnosis.cause == "scale_factor"
    assert "no common unit factor" in res.diagnosis.headline and not res.diagnosis.blocking


def _joint_case(k_ztheta: float, z_only: bool, seed: int, n_lines: int = 400):
    case = two_beam_joint(k_ztheta=k_ztheta, d_ztheta=0.0 if k_ztheta == 0 else 1.0)  # as sample_data/rotjoint_*
    f = np.arange(1, n_lines + 1) * (400.0 / n_lines)
    dofs = [d for d in case.measured if d.direction == "Z" or not z_only]
    da, db = [d for d in dofs if d.node < 100], [d for d in dofs if d.node > 100]
    rng = np.random.default_rng(seed)
    conn = to_frfdata(f, add_noise(case.assembled.receptance(f, dofs), 0.005, rng), dofs)
    fa = to_frfdata(f, add_noise(case.free_a.receptance(f, da), 0.005, rng), da)
    fb = to_frfdata(f, add_noise(case.free_b.receptance(f, db), 0.005, rng), db)
    return case, conn, [fa, fb]


def test_unmeasured_joint_rotations_are_diagnosed() -> None:
    case, conn, frees = _joint_case(5e3, True, 1)
    res = identify(conn, frees, [Connection.pair(f"{case.a}Z+", f"{case.b}Z+")])
    assert res.diagnosis is not None and res.diagnosis.cause == "rotations_unmeasured"
    assert "rotations are not measured" in res.diagnosis.headline


def test_a_diagonal_joint_missing_its_coupling_is_told_joint_matrix_full() -> None:
    case, conn, frees = _joint_case(5e3, False, 2)
    spec = JointSpec.parse_joint(f"{case.a}:{case.b}")
    res = identify(conn, frees, spec.connections(("Z", "RY"), "diagonal"))
    d = res.diagnosis
    assert d is not None and d.cause == "coupling_missing" and "--joint-matrix full" in d.action
    assert "N/rad" in d.headline and "N/m" not in d.headline  # a translation-rotation entry's unit
    from frfid.terminal import messages

    assert not any("try --pair" in t for _, t in messages(_report(res)))


def test_false_alarms_joint_diagnoses() -> None:
    """Correct set-ups of the two joint diagnoses: a diagonal joint whose coupling is 0, and a joint between two
    bars that carries no moment measured in translations only — each diagnosis in ≤ 2 of 100 runs."""
    hits = {"coupling_missing": 0, "rotations_unmeasured": 0, "other": 0}
    rng = np.random.default_rng(21)
    for _i in range(100):
        case, conn, frees = _joint_case(0.0, False, int(rng.integers(1 << 31)), n_lines=150)
        spec = JointSpec.parse_joint(f"{case.a}:{case.b}")
        res = identify(conn, frees, spec.connections(("Z", "RY"), "diagonal"))
        if res.diagnosis is not None:
            hits[res.diagnosis.cause if res.diagnosis.cause in hits else "other"] += 1
    s = Structure([steel_bar(1, 0.6, 10), steel_bar(101, 0.8, 10)]).pair("11Z+", "101Z+", 3e5, 60.0)
    f = np.linspace(4, 1000, 150)
    da, db = ["6Z+", "11Z+"], ["101Z+", "106Z+"]
    sa, sb = Structure([steel_bar(1, 0.6, 10)]), Structure([steel_bar(101, 0.8, 10)])
    for _i in range(100):
        r = np.random.default_rng(int(rng.integers(1 << 31)))
        conn = to_frfdata(f, add_noise(s.receptance(f, da + db), 0.01, r), da + db)
        frees = [to_frfdata(f, add_noise(sa.receptance(f, da), 0.01, r), da),
                 to_frfdata(f, add_noise(sb.receptance(f, db), 0.01, r), db)]
        res = identify(conn, frees, [Connection.pair("11Z+", "101Z+")])
        if res.diagnosis is not None:
            hits[res.diagnosis.cause if res.diagnosis.cause in hits else "other"] += 1
    print("diagnoses in 200 correct runs:", hits)
    assert hits["coupling_missing"] <= 2 and hits["rotations_unmeasured"] <= 2 and hits["other"] <= 4


# ---------------------------------------------------------------------------------------------- streams
def test_check_streams_and_junit(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    toml = tmp_path / "c.toml"
    toml.write_text(f'[[dataset]]\nname = "swapped"\nconnected = "{mounts_files["free_h5"]}"\n'
                    f'free = "{mounts_files["conn_h5"]}"\n[dataset.expect]\n"k" = [-1e9, 1e9]\n\n'
                    f'[[dataset]]\nname = "good"\nconnected = "{mounts_files["conn_h5"]}"\n'
                    f'free = "{mounts_files["free_h5"]}"\n[dataset.expect]\n"3Z+.k" = [150, 250, "kN/m"]\n'
                    '"9Z+.k" = [499.5, 501, "kN/m"]\n"d" = [0, 1]\n')
    junit = tmp_path / "j.xml"
    code, out, err = run("check", toml, "--junit", junit)
    assert code == 1
    assert "warning:" not in out and "warning: swapped: DIAGNOSIS:" in err  # warnings on stderr, as identify
    assert "INCONCLUSIVE" in out and "PASS" in out and "UNRELIABLE" in out
    root = ET.parse(junit).getroot()
    suites = root.findall("testsuite")
    assert [s.get("name") for s in suites] == ["swapped", "good"]
    text = suites[0].find("system-out").text
    assert "\\n" not in text and len(text.splitlines()) == len(set(text.splitlines())) >= 2
    assert all(c.find("system-out") is None for c in root.iter("testcase"))  # once per dataset, not per case
    types = {f.get("type") for f in root.iter("failure")}
    assert {"Inconclusive", "ExpectationFailed"} <= types


def test_batch_says_why_each_line_failed(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    man = tmp_path / "m.txt"
    man.write_text(f"{mounts_files['conn_h5']} {tmp_path / 'gone.h5'}\n{mounts_files['conn_h5']} "
                   f"{tmp_path / 'gone.h5'}\n{mounts_files['conn_h5']} {mounts_files['free_h5']} --expect k=0:1\n")
    code, _out, err = run("batch", man)
    assert code == 2
    assert err.count("error: manifest line") == 2 and "manifest line 3: 3Z+.stiffness: FAIL" in err


def test_summary_csv_gives_run_warnings_once(tmp_path: Path) -> None:
    import csv
    import io

    from frfid.report import summary_csv

    conn, free = two_mounts(noise=0.01, seed=4, n_lines=200)
    jw = 2j * np.pi * conn.frequency[:, None, None]
    res = identify(replace(conn, values=conn.values * jw), replace(free, values=free.values * jw), GROUNDS)
    rep = _report(res)
    assert rep["warnings"]
    rows = list(csv.DictReader(io.StringIO(summary_csv(rep))))
    assert rows[0]["run_warnings"] and all(r["run_warnings"] == "" for r in rows[1:])
    assert all(w not in r["warnings"] for r in rows for w in rep["warnings"])
