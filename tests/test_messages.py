"""Warnings and notices are seen in every format; check summaries; JUnit output; bad-invocation exit codes."""

from __future__ import annotations

import csv
import io
import json
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from frfid.engine.diagnostics import bootstrap_warnings
from frfid.terminal import MessageSink, messages
from tests.test_cli import run

SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"
JOINED = [SAMPLE / "joined_conn.uff", SAMPLE / "joined_free_a.uff", SAMPLE / "joined_free_b.uff"]


def test_warnings_on_stderr_in_every_format_and_quiet(mounts_files: dict[str, Path]) -> None:
    swapped = [mounts_files["free_h5"], mounts_files["conn_h5"]]  # free given as connected
    for fmt in ("plain", "json", "table"):
        code, out, err = run("identify", *swapped, "--format", fmt)
        assert code == 1, err  # swapped states fail the run (unless --force)
        assert err.count("look swapped") == 1 and err.startswith("warning: DIAGNOSIS: ")  # first, once
        assert "further warnings this explains" in err  # each connection's symptom folded into one line
    code, out, err = run("identify", *swapped, "-q")
    assert out == "" and "look swapped" in err  # -q silences stdout only
    code, out, err = run("identify", *swapped, "--format", "table")
    assert "3Z+ ✗" in out and "DIAGNOSIS" in out and "look swapped" in out


def test_gates_fail_on_unreliable_and_expect_naming_no_connection_is_exit_2(mounts_files: dict[str, Path]) -> None:
    swapped = [mounts_files["free_h5"], mounts_files["conn_h5"]]
    code, out, err = run("identify", *swapped, "--expect", "k=-1e9:1e9", "--format", "plain")
    assert code == 1 and "check failed (unreliable): 3Z+.stiffness" in out and "look swapped" in out
    code, out, err = run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "--expect", "2Z+.k=1:2")
    assert code == 2 and out == "" and "no connection named '2Z+'" in err and "3Z+, 9Z+" in err
    code, _, err = run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "--expect", "m=0:1")
    assert code == 2 and "no mass" in err


def test_messages_are_deduplicated() -> None:
    rep = {"connections": [{"name": "1Z+", "reasons": [], "warnings": ["w1", "w1"]}], "warnings": ["a", "a"],
           "notices": ["SI assumed"] * 32}
    assert messages(rep) == [("warning", "a"), ("warning", "1Z+: w1"), ("notice", "SI assumed")]
    buf = io.StringIO()
    sink = MessageSink(buf)
    sink.emit(rep, "line 1")
    sink.emit(rep, "line 2")  # the same messages from another dataset: not again
    assert buf.getvalue().splitlines() == ["warning: line 1: a", "warning: line 1: 1Z+: w1",
                                           "notice: line 1: SI assumed"]


def test_report_notices_once(mounts_files: dict[str, Path]) -> None:
    from frfid.pipeline import identify_files

    rep = identify_files(mounts_files["conn_uff"], [mounts_files["free_uff"]]).report
    assert len(rep["notices"]) == len(set(rep["notices"]))


def test_check_summary_warnings_and_junit_system_out(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    for key in ("conn_h5", "free_h5"):
        shutil.copy(mounts_files[key], tmp_path / mounts_files[key].name)
    toml = tmp_path / "checks.toml"
    toml.write_text(
        '[[dataset]]\nname = "good"\nconnected = "conn.h5"\nfree = "free.h5"\ncalibration = 0.01\n'
        '[dataset.expect]\n"3Z+.k" = [1.9e5, 2.1e5]\n\n'
        '[[dataset]]\nname = "swapped"\nconnected = "free.h5"\nfree = "conn.h5"\n'
        '[dataset.expect]\n"k" = [-1e9, 1e9]\n\n'
        '[[dataset]]\nname = "broken"\nconnected = "gone.h5"\nfree = "free.h5"\n')
    junit = tmp_path / "junit.xml"
    code, out, _ = run("check", toml, "--junit", junit, "--json", tmp_path / "c.json")
    assert code == 2
    lines = out.strip().splitlines()
    assert lines[-1] == "1 passed, 3 failed (2 unreliable), 1 error (3 datasets)"  # the set-up item fails too
    assert any(ln.startswith("swapped\t\tstates_swapped\t") and "look swapped" in ln for ln in lines)
    assert sum("UNRELIABLE" in ln for ln in lines if ln.count("\t") == 5) == 2
    root = ET.parse(junit).getroot()
    cases = root.findall(".//testcase")
    fails = [c.find("failure") for c in cases if c.find("failure") is not None]
    assert len(fails) == 3 and [f.get("type") for f in fails] == ["ExpectationFailed", "UnreliableInterval",
                                                                  "UnreliableInterval"]
    outs = [s.find("system-out").text for s in root.findall("testsuite") if s.find("system-out") is not None]
    assert any("look swapped" in t for t in outs)
    full = json.loads((tmp_path / "c.json").read_text())
    good = full["datasets"][0]["report"]["connections"][0]["stiffness"]
    assert good["total"]["components"]["calibration"] == pytest.approx(0.01 * good["value"], rel=1e-9)
    bad = tmp_path / "bad.toml"
    bad.write_text('[[dataset]]\nconnected = "conn.h5"\nfree = "free.h5"\ncalibration = {shard = 0.1}\n')
    code, _, err = run("check", bad)
    assert code == 2 and "line 4" in err and "shared, connected, free" in err


def test_calibration_flags_give_a_total_interval(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    args = ["identify", mounts_files["conn_h5"], mounts_files["free_h5"]]
    code, out, _ = run(*args, "--calibration", "0.01", "--calibration-free", "0.002", "--type-b", "0.001", "-o", "-")
    rep = json.loads(out)
    k = rep["connections"][0]["stiffness"]
    assert set(k["total"]["components"]) == {"statistical", "calibration", "calibration_free", "type_b"}
    assert k["total"]["ci"][0] < k["ci"][0] and k["total"]["ci"][1] > k["ci"][1]
    assert rep["settings"]["uncertainty_budget"] == {"calibration": 0.01, "calibration_free": 0.002,
                                                     "type_b": 0.001}
    run(*args, "--calibration", "0.01", "--summary-csv", tmp_path / "s.csv", "-q")
    rows = list(csv.DictReader(io.StringIO((tmp_path / "s.csv").read_text())))
    assert float(rows[0]["total_ci_low"]) < float(rows[0]["ci_low"]) and rows[0]["interval_reliable"] == "yes"
    code, _, err = run(*args, "--calibration", "1.5")
    assert code == 2 and "--calibration" in err
    code, out, _ = run(*args, "--calibration", "0.01", "--max-rel-ci", "k=0.01", "--format", "plain")
    assert code == 1 and "total interval" in out  # the gate judges the total interval


def test_forgotten_pair_and_discovery_on_the_sample(tmp_path: Path) -> None:
    code, out, err = run("identify", *JOINED, "--ground", "6Z+", "--ground", "11Z+", "--ground", "101Z+",
                         "--ground", "106Z+", "--max-rel-ci", "11Z+.k=0.5", "--format", "plain")
    assert code == 1 and "try --pair 11Z+:101Z+" in err
    code, out, err = run("identify", *JOINED, "-o", "-")
    rep = json.loads(out)
    assert [c["name"] for c in rep["connections"]] == ["11Z+:101Z+"]
    assert "found from the data" in rep["warnings"][0] and "found from the data" in err


def test_kdm_on_the_sample_is_not_a_tight_wrong_number() -> None:
    code, out, _ = run("identify", *JOINED, "--pair", "11Z+:101Z+", "--model", "kdm", "-o", "-")
    assert code == 0
    c = json.loads(out)["connections"][0]
    assert c["stiffness"]["value"] == pytest.approx(3e5, rel=0.01)
    assert c["mass"]["ci"][0] <= 0.0 <= c["mass"]["ci"][1]


def test_bootstrap_in_the_table_and_its_warning(mounts_files: dict[str, Path]) -> None:
    code, out, _ = run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "--bootstrap", "50",
                       "--format", "table")
    assert code == 0 and "bootstrap (50 replicates" in out and "× the analytic" in out
    boot = {"replicates": 200, "connections": {"1Z+": {"stiffness": {"std_ratio": 2.3}, "damping": {"std_ratio": 1.1}}}}
    w = bootstrap_warnings(boot)
    assert len(w) == 1 and "2.3× the analytic" in w[0] and "too narrow" in w[0]
    assert bootstrap_warnings({**boot, "replicates": 10}) == []
    low = {"replicates": 200, "connections": {"1Z+": {"stiffness": {"std_ratio": 0.4}}}}
    assert "too wide" in bootstrap_warnings(low)[0]


def test_batch_prints_each_distinct_warning_once(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    line = f"{mounts_files['free_h5']} {mounts_files['conn_h5']}\n"  # swapped, twice
    manifest = tmp_path / "m.txt"
    manifest.write_text(line * 2)
    code, out, err = run("batch", manifest)
    assert code == 1 and len(out.strip().splitlines()) == 2  # swapped states fail each line's set-up check
    assert err.count("warning: manifest line 1: DIAGNOSIS: the connected and free states look swapped") == 1
    assert "warning: manifest line 2" not in err  # the same warnings again: not repeated
    assert err.count("check failed: manifest line 2: ") == err.count("check failed: manifest line 1: ") == 1


def test_band_runs_fold_the_constant_models_frf_check_with_its_other_misfit_messages() -> None:
    """Third-octave bands on two mounts whose stiffness rises with frequency (the golden report of
    ``sample_data/mount_*.uff --bands third-octave``): the FRF-level check couples the constant model, which
    does not reproduce the FRFs; the bands answer that, so it is folded with the constant model's other misfit
    messages on the terminal, and kept in the report."""
    import json
    from pathlib import Path

    from frfid.terminal import messages

    report = json.loads((Path(__file__).parent / "data" / "golden" / "mount_bands.json").read_text())
    assert any("do not reproduce the measured connected FRFs" in w for w in report["warnings"])
    shown = [text for _, text in messages(report)]
    assert not any("do not reproduce" in t for t in shown)
    assert any(t.startswith("the whole-band (constant) model does not describe every connection") for t in shown)


def test_band_runs_check_their_band_values_against_the_measured_frfs(tmp_path) -> None:
    """The same band run couples its band values too (``diagnostics.frf_check_bands``, joined between band
    centres): they reproduce the FRFs the constant model does not; with one of the two mounts left out the band
    values cannot, and that warning is shown, not folded."""
    import json
    from pathlib import Path

    from frfid.terminal import messages
    from tests.test_cli import run

    report = json.loads((Path(__file__).parent / "data" / "golden" / "mount_bands.json").read_text())
    d = report["diagnostics"]
    assert not d["frf_check"]["passed"] and d["frf_check"]["worst"]["relative_error"] > 0.2
    assert d["frf_check_bands"]["passed"] and d["frf_check_bands"]["model"] == "bands"
    assert d["frf_check_bands"]["worst"]["noise_ratio"] < 2 and d["frf_check_bands"]["worst"]["relative_error"] < 0.1
    out = tmp_path / "r.json"
    sample = Path(__file__).parents[1] / "sample_data"
    code, _, err = run("identify", sample / "mount_conn.uff", sample / "mount_free.uff", "--bands", "third-octave",
                       "--ground", "3Z+", "-o", out)
    assert code == 0, err  # warnings, no failed expectation
    missing = json.loads(out.read_text())
    assert not missing["diagnostics"]["frf_check_bands"]["passed"]
    assert missing["diagnostics"]["frf_check_bands"]["worst"]["noise_ratio"] > 8
    shown = [text for _, text in messages(missing)]
    assert any(t.startswith("bands: the per-band values (joined between band centres) do not reproduce") for t in shown)
