"""The command line end to end: exit codes, report and CSV contracts, gates, outputs, batch, check."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner

from frfid.cli import main
from tests.conftest import TRUTH


def run(*args: object) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False, prog_name="frfid")
    return r.exit_code, r.stdout, r.stderr


def test_identify_report_contract(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    code, stdout, _ = run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "-o", out)
    assert code == 0
    rep = json.loads(out.read_text())
    assert rep["schema"] == "frfid.report/2"
    assert rep["units"]["stiffness"] == "N/m" and rep["units"]["damping"] == "N s/m"
    assert set(rep["inputs"]) == {"connected", "free"} and len(rep["inputs"]["free"][0]["sha256"]) == 64
    assert rep["lines"]["total"] == 400 and 0 < rep["lines"]["used"] <= 400
    names = [c["name"] for c in rep["connections"]]
    assert names == ["3Z+", "9Z+"]
    for c in rep["connections"]:
        k, d = TRUTH[c["name"]]
        assert c["type"] == "ground" and c["dofs"] == [c["name"]]
        assert c["stiffness"]["value"] == pytest.approx(k, rel=0.02)
        assert c["damping"]["value"] == pytest.approx(d, rel=0.15)
        lo, hi = c["stiffness"]["ci"]
        assert lo < c["stiffness"]["value"] < hi and c["stiffness"]["std_error"] > 0
    assert rep["checks"] == {"passed": True, "decision_rule": "guarded", "items": []}
    # stdout is not a terminal here: plain tab-separated lines
    rows = [ln.split("\t") for ln in stdout.strip().splitlines()]
    assert rows[0][:5] == ["connection", "type", "dofs", "parameter", "value"]
    assert {(r[0], r[3]) for r in rows[1:]} == {(n, p) for n in names for p in ("stiffness", "damping")}


def test_identify_json_stdout_and_determinism(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    args = ["identify", mounts_files["conn_uff"], mounts_files["free_uff"]]
    code1, out1, _ = run(*args, "--format", "json")
    code2, out2, _ = run(*args, "-o", "-")
    assert code1 == code2 == 0
    assert out1 == out2 and json.loads(out1)["schema"] == "frfid.report/2"
    run(*args, "--csv", tmp_path / "a.csv", "-q")
    run(*args, "--csv", tmp_path / "b.csv", "-q")
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_per_line_and_summary_csv(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    code, stdout, _ = run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "--csv", tmp_path / "l.csv",
                          "--summary-csv", tmp_path / "s.csv", "-q")
    assert code == 0 and stdout == ""
    rows = list(csv.DictReader(io.StringIO((tmp_path / "l.csv").read_text())))
    assert list(rows[0]) == ["frequency [Hz]", "connection", "stiffness [N/m]", "damping [N s/m]",
                             "stiffness_std [N/m]", "damping_std [N s/m]", "weight [1]", "used", "excluded",
                             "connection_reliable"]
    assert len(rows) == 400 * 2
    import numpy as np

    for name, (k, _) in TRUTH.items():
        ks = [float(r["stiffness [N/m]"]) for r in rows if r["connection"] == name and r["used"] == "1"]
        assert np.median(ks) == pytest.approx(k, rel=0.03)
    # every line left out says why, every used line says nothing; the counts are the report's
    rep = json.loads(run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "--format", "json")[1])
    reasons = [r["excluded"] for r in rows if r["connection"] == "3Z+"]
    assert all((r == "") == (u["used"] == "1") for r, u in zip(reasons, rows[::2], strict=True))
    counts = {k: reasons.count(k) for k in set(reasons) - {""}}
    assert counts == {k: v for k, v in rep["lines"]["excluded"].items() if v} and counts
    summary = list(csv.DictReader(io.StringIO((tmp_path / "s.csv").read_text())))
    assert [(r["connection"], r["parameter"]) for r in summary] == [
        ("3Z+", "stiffness"), ("3Z+", "damping"), ("9Z+", "stiffness"), ("9Z+", "damping")]
    assert float(summary[0]["value"]) == pytest.approx(2e5, rel=0.02) and summary[0]["unit"] == "N/m"
    assert {r["dataset"] for r in summary} == {str(mounts_files["conn_h5"])}


def test_file_units(inch_files: dict[str, Path]) -> None:
    code, out, _ = run("identify", inch_files["conn"], inch_files["free"], "--units", "file", "--format", "json")
    assert code == 0
    rep = json.loads(out)
    assert rep["units"]["stiffness"] == "lbf/in"
    assert rep["connections"][0]["stiffness"]["value"] == pytest.approx(1000.0, rel=1e-3)
    code, out, _ = run("identify", inch_files["conn"], inch_files["free"], "--format", "json")
    assert json.loads(out)["connections"][0]["stiffness"]["value"] == pytest.approx(175126.8, rel=1e-3)


def test_gates_and_exit_codes(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    base = ["identify", mounts_files["conn_h5"], mounts_files["free_h5"], "-q"]
    assert run(*base, "--expect", "3Z+.k=1.9e5:2.1e5", "--expect", "d=0:200")[0] == 0
    out = tmp_path / "fail.json"
    code, _, _ = run(*base, "--expect", "k=1.9e5:2.1e5", "-o", out)
    assert code == 1  # 9Z+ is 5e5
    rep = json.loads(out.read_text())
    assert rep["checks"]["passed"] is False
    failed = [i for i in rep["checks"]["items"] if not i["passed"]]
    assert [(i["connection"], i["parameter"]) for i in failed] == [("9Z+", "stiffness")]
    assert "outside" in failed[0]["message"]
    assert run(*base, "--max-rel-ci", "k=1e-6")[0] == 1
    assert run(*base, "--max-rel-ci", "k=0.5")[0] == 0
    code, _, err = run(*base, "--expect", "q=1:2")
    assert code == 2 and "unknown parameter" in err


def test_bad_input_exit_2_nothing_written(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    existing = tmp_path / "r.json"
    keep = '{"schema": "frfid.report/2", "note": "keep me"}\n'  # a previous report, not for a failed run
    existing.write_text(keep)
    missing = tmp_path / "nope.uff"
    code, stdout, err = run("identify", missing, mounts_files["free_h5"], "-o", existing, "--csv",
                            tmp_path / "x.csv")
    assert code == 2 and stdout == ""
    assert err.strip() == f"error: {missing}: file not found"
    assert existing.read_text() == keep and not (tmp_path / "x.csv").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary files left
    code, _, err = run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "--ground", "77Z+")
    assert code == 2 and "77Z+" in err and err.startswith("error: ")
    code, _, err = run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "--band", "2000:3000")
    assert code == 2 and err.startswith("error: ")


def test_no_traceback_in_subprocess(tmp_path: Path) -> None:
    bad = tmp_path / "bad.uff"
    bad.write_text("this is not a UFF file\n")
    r = subprocess.run([sys.executable, "-m", "frfid", "info", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith(f"error: {bad}: ") and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_startup_does_not_import_numpy() -> None:
    code = ("import sys; from frfid.cli import main; heavy = [m for m in ('numpy', 'scipy', 'h5py', 'pyuff', "
            "'rich', 'matplotlib') if m in sys.modules]; print(heavy)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "[]"


def test_plot(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    png = tmp_path / "p.png"
    code, _, _ = run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "--plot", png, "-q")
    assert code == 0
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    code, _, err = run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "--plot", tmp_path / "p.gif")
    assert code == 2 and "png" in err


def test_info_json(mounts_files: dict[str, Path]) -> None:
    code, out, _ = run("info", mounts_files["conn_uff"], "--json")
    assert code == 0
    d = json.loads(out)
    assert d["format"] == "uff58" and d["dofs"] == ["3Z+", "9Z+"] and d["lines"] == 400
    assert d["quantity"] == "receptance" and d["frequency_hz"] == pytest.approx([5.0, 800.0])


def test_batch_order_isolation_and_jobs(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    c, f = mounts_files["conn_h5"], mounts_files["free_h5"]
    manifest = tmp_path / "m.txt"
    manifest.write_text(f"# three datasets\n{c} {f}\n{tmp_path / 'missing.uff'} {f}\n\n{c} {f}\n")
    code1, out1, _ = run("batch", manifest)
    code2, out2, _ = run("batch", manifest, "--jobs", "2")
    assert code1 == code2 == 2
    assert out1 == out2
    lines = [json.loads(ln) for ln in out1.strip().splitlines()]
    assert len(lines) == 3
    assert lines[0]["schema"] == "frfid.report/2" and lines[2]["schema"] == "frfid.report/2"
    assert "not found" in lines[1]["error"] and lines[1]["inputs"]["line"] == 3
    code, out, _ = run("batch", manifest, "--shard", "2/2")
    assert code == 2 and len(out.strip().splitlines()) == 1 and "error" in json.loads(out)
    good = tmp_path / "good.txt"
    good.write_text(f"{c} {f}\n{c} {f}\n")
    assert run("batch", good)[0] == 0
    assert run("batch", good, "--expect", "k=0:1")[0] == 1
    r = CliRunner().invoke(main, ["batch", "-"], input=f"{c} {f}\n")
    assert r.exit_code == 0 and json.loads(r.stdout)["connections"][0]["name"] == "3Z+"


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_batch_goes_on_after_an_internal_error(mounts_files: dict[str, Path], tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch, jobs: str) -> None:
    """A fault in frfid on one dataset (not bad input) is that dataset's error line; the others are identified."""
    import frfid.pipeline

    c, f = mounts_files["conn_h5"], mounts_files["free_h5"]
    real = frfid.pipeline.identify_files

    def faulty(connected, free, options=None, **kw):
        if "second" in str(connected):
            raise ZeroDivisionError("float division by zero")
        return real(connected, free, options, **kw)

    monkeypatch.setattr(frfid.pipeline, "identify_files", faulty)  # forked workers inherit the patch
    second = tmp_path / "second.h5"
    second.write_bytes(c.read_bytes())
    manifest = tmp_path / "m.txt"
    manifest.write_text(f"{c} {f}\n{second} {f}\n{c} {f}\n")
    code, out, _ = run("batch", manifest, "--jobs", jobs)
    lines = [json.loads(ln) for ln in out.strip().splitlines()]
    assert code == 2 and len(lines) == 3
    assert lines[1]["error"].startswith("internal error: ZeroDivisionError: float division by zero")
    assert lines[1]["inputs"]["line"] == 2
    for good in (lines[0], lines[2]):
        assert abs(good["connections"][0]["stiffness"]["value"] / lines[0]["connections"][0]["stiffness"]["value"]
                   - 1) < 1e-12 and "error" not in good


def test_check_command(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    import shutil

    for key in ("conn_h5", "free_h5"):
        shutil.copy(mounts_files[key], tmp_path / mounts_files[key].name)
    toml = tmp_path / "checks.toml"
    toml.write_text(
        '[defaults]\nband = [5.0, 800.0]\n\n'
        '[[dataset]]\nname = "good"\nconnected = "conn.h5"\nfree = "free.h5"\n'
        '[dataset.expect]\n"3Z+.k" = [1.9e5, 2.1e5]\n"9Z+.k" = [4.8e5, 5.2e5]\n\n'
        '[[dataset]]\nname = "drifted"\nconnected = "conn.h5"\nfree = ["free.h5"]\nmax_rel_ci = {k = 0.5}\n'
        '[dataset.expect]\n"3Z+.k" = [3e5, 4e5]\n\n'
        '[[dataset]]\nname = "broken"\nconnected = "gone.h5"\nfree = "free.h5"\n')
    junit = tmp_path / "junit.xml"
    code, out, _ = run("check", toml, "--junit", junit, "--json", tmp_path / "c.json")
    assert code == 2  # one dataset invalid; the others still ran
    root = ET.parse(junit).getroot()
    suites = root.findall("testsuite")  # one per dataset
    assert [s.get("name") for s in suites] == ["good", "drifted", "broken"]
    cases = root.findall(".//testcase")
    assert int(root.get("tests")) == len(cases) == 2 + 3 + 1
    assert [int(s.get("tests")) for s in suites] == [2, 3, 1]
    assert int(root.get("failures")) == len([c for c in cases if c.find("failure") is not None]) == 1
    assert int(root.get("errors")) == len([c for c in cases if c.find("error") is not None]) == 1
    assert "gone.h5" in cases[-1].find("error").get("message")
    assert "FAIL" in out and "ERROR" in out
    full = json.loads((tmp_path / "c.json").read_text())
    assert [d["name"] for d in full["datasets"]] == ["good", "drifted", "broken"]
    bad = tmp_path / "bad.toml"
    bad.write_text('[[dataset]]\nname = "x"\nconnected = "conn.h5"\nfree = "free.h5"\nbandd = [1, 2]\n')
    code, _, err = run("check", bad)
    assert code == 2 and "line 5" in err and "bandd" in err
    bad.write_text('[[dataset]]\nconnected = "conn.h5"\nfree = "free.h5"\n[dataset.expect]\nk = [2, 1]\n')
    code, _, err = run("check", bad)
    assert code == 2 and "line 5" in err


# ---------------------------------------------------------------------- batch: per-line options, one record shape
SAMPLE = Path(__file__).resolve().parents[1] / "sample_data"


def test_shipped_manifest_sets_every_line_up_right() -> None:
    """Each line of sample_data/manifest.txt carries its own options and gives the known truth."""
    root = SAMPLE.parent
    r = subprocess.run([sys.executable, "-m", "frfid", "batch", "sample_data/manifest.txt", "--units", "si",
                        "--jobs", "2"], cwd=root, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    reps = [json.loads(ln) for ln in r.stdout.splitlines()]
    key = {7: "k0"}  # the frequency-dependent mount: the fractional model's static stiffness
    got = {rep["inputs"]["line"]: {c["name"]: c[key.get(rep["inputs"]["line"], "stiffness")]["value"]
                                   for c in rep["connections"]} for rep in reps}
    assert [rep["units"]["stiffness"] for rep in reps] == ["lbf/in", "lbf/in", "N/m", "N/m", "N/m"]  # the line wins
    assert got[3] == pytest.approx({"1Z+": 1000.0}, rel=1e-3)
    assert got[4] == pytest.approx({"1Z+": 1000.0}, rel=0.05)
    assert got[5] == pytest.approx({"3Z+": 2e5, "19Z+": 5e5}, rel=0.01)
    assert got[6] == pytest.approx({"11Z+:101Z+": 3e5}, rel=0.01)
    assert got[7] == pytest.approx({"3Z+": 2e5, "19Z+": 1e5}, rel=0.05)


def test_batch_line_options_errors_and_record_shape(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    c, f = mounts_files["conn_uff"], mounts_files["free_uff"]
    m = tmp_path / "m.txt"
    m.write_text(f"{c} {f} --ground 3Z+\n{c} {f} --ground\n{c} {f}\n{c} nope.uff --units file\n")
    code, out, _ = run("batch", m, "--ground", "9Z+")
    assert code == 2
    recs = [json.loads(ln) for ln in out.splitlines()]
    assert [x["name"] for x in recs[0]["connections"]] == ["3Z+"]  # the line's --ground replaces the run's
    assert recs[1]["error"] == "manifest line 2: Option '--ground' requires an argument."
    assert [x["name"] for x in recs[2]["connections"]] == ["9Z+"]
    assert "nope.uff: file not found" in recs[3]["error"]
    for rec in recs:  # one shape: inputs.connected is an object with the path, every record has its line
        assert rec["inputs"]["connected"]["path"] == str(c)
        assert [x["path"] for x in rec["inputs"]["free"]] in ([str(f)], ["nope.uff"])
    assert [rec["inputs"]["line"] for rec in recs] == [1, 2, 3, 4]


def test_empty_manifest_says_so(tmp_path: Path, mounts_files: dict[str, Path]) -> None:
    m = tmp_path / "m.txt"
    m.write_text("# nothing yet\n\n")
    code, out, err = run("batch", m)
    assert code == 2 and out == ""
    assert err == f"error: {m}: the manifest lists no dataset (only blank or comment lines): expected lines " \
                  "CONN FREE [FREE ...] [OPTIONS]\n"
    r = CliRunner().invoke(main, ["batch", "-"], input="")
    assert r.exit_code == 2 and r.stderr.startswith("error: stdin: the manifest lists no dataset")
    m.write_text(f"{mounts_files['conn_uff']} {mounts_files['free_uff']}\n")
    code, out, err = run("batch", m, "--shard", "2/3")  # an empty shard is normal in an array job: said, exit 0
    assert code == 0 and out == "" and err == "notice: shard 2/3 holds no dataset (the manifest lists fewer than 2)\n"


def test_manifest_with_non_utf8_paths_from_a_file_and_from_stdin(mounts_files: dict[str, Path],
                                                                  tmp_path: Path) -> None:
    import shutil

    odd = os.fsdecode(b"conn\xe9.uff")  # Latin-1 e-acute: not UTF-8
    shutil.copy(mounts_files["conn_uff"], tmp_path / odd)
    raw = b"conn\xe9.uff " + os.fsencode(str(mounts_files["free_uff"])) + b"\n"
    (tmp_path / "m.txt").write_bytes(raw)
    a = subprocess.run([sys.executable, "-m", "frfid", "batch", "m.txt"], cwd=tmp_path, capture_output=True,
                       timeout=300)
    b = subprocess.run([sys.executable, "-m", "frfid", "batch", "-"], cwd=tmp_path, input=raw, capture_output=True,
                       timeout=300)
    assert a.returncode == b.returncode == 0, (a.stderr, b.stderr)
    assert a.stdout == b.stdout
    assert json.loads(a.stdout)["inputs"]["connected"]["path"] == "conn\\xe9.uff"


# ---------------------------------------------------------------------- check files: BOM, inline tables
def test_check_file_with_bom_and_inline_tables(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    c, f = mounts_files["conn_uff"], mounts_files["free_uff"]
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + f'[[dataset]]\nname = "a"\nconnected = "{c}"\nfree = "{f}"\n'.encode())
    code, _, err = run("check", bom)
    assert code == 0, err
    inline = tmp_path / "inline.toml"
    inline.write_text(f'dataset = [\n  {{ name = "a", connected = "{c}", free = "{f}", expect = {{ k = [1, 2] }} }},\n'
                      f'  {{ name = "b", connected = "{c}", free = "{f}", model = "xx" }},\n]\n')
    code, _, err = run("check", inline)
    assert code == 2 and err == (f"error: {inline}: line 3: dataset 'b': 'model' must be kd or kdm or hysteretic "
                                 "or fractional, got 'xx'\n")
    inline.write_text(f'dataset = [{{ name = "a", connected = "{c}", free = "{f}" }},\n'
                      f'  {{ name = "b", connected = "{c}", free = "{f}", bogus = 1 }}]\n')
    code, _, err = run("check", inline)
    assert code == 2 and err.startswith(f"error: {inline}: line 2: unknown key 'bogus' in dataset 2")


# ---------------------------------------------------------------------- help and messages
def test_help_texts() -> None:
    helps = {name: run(name, "--help")[1] for name in ("identify", "batch", "check", "convert", "info")}
    helps["main"] = run("--help")[1]
    for name, text in helps.items():
        assert "CI gate" not in text and "gate" not in text.lower(), name
    flat = {name: " ".join(text.split()) for name, text in helps.items()}
    assert "PNG, SVG or PDF" in flat["identify"]
    assert "--shard $((SLURM_ARRAY_TASK_ID+1))/8" in flat["batch"]
    assert "[OPTIONS]" in flat["batch"] and "--pair 11Z+:101Z+" in flat["batch"]
    q = flat["identify"].split("--quantity")[1].split("--units")[0]
    assert "needed when a file does not say" in q and "overrides" not in q  # one rule, stated per format
    assert "141" in flat["main"] and "130" in flat["main"] and "143" in flat["main"]


def test_pdf_plot_works(mounts_files: dict[str, Path], tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    for ext, magic in (("pdf", b"%PDF"), ("svg", b"<?xml")):
        target = tmp_path / f"p.{ext}"
        code, _, err = run("identify", mounts_files["conn_h5"], mounts_files["free_h5"], "--plot", target, "-q")
        assert code == 0, err
        assert target.read_bytes().startswith(magic)


def test_band_error_gives_a_frequency_band_example(mounts_files: dict[str, Path]) -> None:
    r = CliRunner().invoke(main, ["identify", str(mounts_files["conn_h5"]), str(mounts_files["free_h5"]),
                                  "--band", "5-1500"])
    assert r.exit_code == 2
    assert "'5-1500' is not a frequency band FMIN:FMAX in Hz (e.g. 5:1500)" in r.stderr
    assert "9.5e5" not in r.stderr


def test_averages_option_says_what_it_does(mounts_files: dict[str, Path]) -> None:
    conn, free = SAMPLE / "mounts_conn.uff", SAMPLE / "mounts_free.uff"  # coherence, 20 averages stated
    code, out, _ = run("identify", conn, free, "--averages", "5", "--ground", "3Z+", "--format", "json")
    assert code == 0
    rep = json.loads(out)
    assert rep["noise"]["model"] == "coherence"
    assert f"--averages 5 overrides the 20 averages stated in {conn}" in rep["notices"]
    assert f"--averages 5 overrides the 20 averages stated in {free}" in rep["notices"]
    same = json.loads(run("identify", conn, free, "--averages", "20", "--ground", "3Z+", "--format", "json")[1])
    assert not any(n.startswith("--averages") for n in same["notices"])
    # no coherence in these files: the floor noise model, where the number of averages plays no part
    rel = json.loads(run("identify", mounts_files["conn_uff"], mounts_files["free_uff"], "--averages", "5",
                         "--format", "json")[1])
    assert "--averages 5 has no effect: the noise model is floor" in " ".join(rel["notices"])


@pytest.mark.parametrize(("args", "message"), [
    (("identify", "c.uff", "f.uff", "--bootstrap", "1e8"), "error: Invalid value for '--bootstrap': '1e8' is not a "
                                                           "valid integer range. (see 'frfid identify --help')"),
    (("identify", "c.uff", "--bogus"), "error: No such option '--bogus'. (see 'frfid identify --help')"),
    (("identify",), "error: Missing argument 'CONNECTED'. (see 'frfid identify --help')"),
    (("nosuch",), "error: No such command 'nosuch'. (see 'frfid --help')"),
])
def test_usage_errors_are_one_error_line(args: tuple[str, ...], message: str) -> None:
    """A bad invocation is bad input too: one `error:` line on stderr, exit 2, nothing on stdout."""
    code, out, err = run(*args)
    assert (code, out, err) == (2, "", message + "\n")


def test_a_fault_in_frfid_is_one_line_and_exit_3_never_an_expectations_verdict(
        mounts_files: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A crash must not read as "expectation not met" (exit 1) in a CI job, nor as bad input (2)."""
    import frfid.pipeline

    def broken(*_args: object, **_kwargs: object) -> None:
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(frfid.pipeline, "_run_engine", broken)
    out = tmp_path / "r.json"
    args = ["identify", str(mounts_files["conn_h5"]), str(mounts_files["free_h5"]), "-o", str(out)]
    r = CliRunner().invoke(main, args, prog_name="frfid")
    assert r.exit_code == 3 and not out.exists()
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert r.stderr.startswith("error: internal error: ZeroDivisionError: float division by zero")
    r = CliRunner().invoke(main, ["--debug", *args], prog_name="frfid")
    assert isinstance(r.exception, ZeroDivisionError)  # --debug: the exception itself, for its traceback
