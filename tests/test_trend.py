"""``frfid trend`` end to end on reports made through the engine: a step change in a simulated production batch
flagged at the run it happens, no alarm on an in-control batch, exit codes, the CSV, JSON, PNG and HTML
outputs, every input form, specification limits from the command line and a check file, bad input."""

from __future__ import annotations

import csv
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from frfid.cli import main
from tests.trend_cases import K_NOMINAL, PART_SCATTER, make_batch, part_stiffness

GOLDEN = Path(__file__).parent / "data" / "golden"
STEP_SEED, STEP_AT, STEP_SIGMAS = 1, 21, 5.0
"""The step batch: 30 parts, k shifted by 5 part-scatter sigmas (10 kN/m) from part 21 on, seed 1. A point 5σ
off is beyond 3σ with probability 98 %; over seeds 1–6 the first flag fell on part 21 five times, 22 once (the
baseline's σ is estimated from 20 parts), so the seed is fixed."""
CONTROL_SEED = 101
"""The in-control batch: 30 parts, no shift, seed 101. WE rules 1–4 together fire at about 1 % of in-control
points, so a 30-part batch shows some alarm on one of its two parameters about half the time (seeds 101–108:
4 of 8 clean); the seed is fixed, not a tolerance."""
U_MEAS = 350.0
"""The engine's standard error of k on one part, N/m (about; from the reports)."""


@pytest.fixture(scope="session")
def step_batch(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[Path], np.ndarray]:
    k = part_stiffness(30, STEP_SEED, shift_from=STEP_AT, shift_sigmas=STEP_SIGMAS)
    return make_batch(tmp_path_factory.mktemp("step"), k, STEP_SEED), k


@pytest.fixture(scope="session")
def control_batch(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[Path], np.ndarray]:
    k = part_stiffness(30, CONTROL_SEED)
    return make_batch(tmp_path_factory.mktemp("control"), k, CONTROL_SEED), k


def run(*args: object) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False, prog_name="frfid")
    return r.exit_code, r.stdout, r.stderr


def test_step_flagged_at_its_run(step_batch: tuple[list[Path], np.ndarray], tmp_path: Path) -> None:
    paths, k_true = step_batch
    out = tmp_path / "t.json"
    code, stdout, _ = run("trend", *paths, "--baseline", 20, "--json", out)
    assert code == 1
    t = json.loads(out.read_text())
    k = next(p for p in t["parameters"] if p["name"] == "3Z+.k")
    assert k["first_failing_run"] == STEP_AT
    assert not [v for v in t["violations"] if v["run"] < STEP_AT]            # nothing before the step
    first = [v for v in t["violations"] if v["run"] == STEP_AT and v["parameter"] == "3Z+.k"]
    assert {v["rule"] for v in first} >= {"we1"} and first[0]["run_name"] == "part21"
    # the centre line is the baseline parts' mean stiffness, measured: within 4 standard errors of the truth
    assert k["centre"] == pytest.approx(k_true[:20].mean(), abs=4 * U_MEAS / np.sqrt(20))
    # the step located and sized against the truth (the parts' true means before and after)
    assert k["step"]["run"] == STEP_AT
    true_shift = k_true[20:].mean() - k_true[:20].mean()
    tol = 4 * U_MEAS * np.sqrt(1 / 10 + 1 / 20)                 # 4 standard errors of a difference of means
    assert k["step"]["after"] - k["step"]["before"] == pytest.approx(true_shift, abs=tol)
    assert "3Z+.k" in stdout and f"{STEP_AT} (part21)" in stdout


def test_step_located_with_every_run_as_baseline(step_batch: tuple[list[Path], np.ndarray]) -> None:
    """Limits from all 30 runs include the step, so rules fire on both sides of it (documented); the step
    estimate still names run 21."""
    from frfid.trend import trend

    res = trend(step_batch[0])
    c = res.chart("3Z+.k")
    assert res.exit_status == 1 and c.step is not None and c.step["run"] == STEP_AT
    assert c.capability == {} and c.sigma_overall > 2 * c.sigma_within   # the step inflates σ_overall, not MR̄


def test_no_false_alarm_in_control(control_batch: tuple[list[Path], np.ndarray], tmp_path: Path) -> None:
    paths = control_batch[0]
    for extra in ((), ("--baseline", 20)):
        code, stdout, _ = run("trend", *paths, *extra, "--json", tmp_path / "c.json", "--force")
        t = json.loads((tmp_path / "c.json").read_text())
        assert code == 0 and t["violations"] == [] and t["passed"], extra
        assert stdout.splitlines()[-1].endswith("PASS")
    k = next(p for p in t["parameters"] if p["name"] == "3Z+.k")
    truth = np.hypot(PART_SCATTER * K_NOMINAL, U_MEAS)       # part scatter and measurement, run to run
    assert 0.6 * truth < k["sigma_within"] < 1.5 * truth       # 19 moving ranges: about ±17 % (1 σ)


def test_capability_and_min_cpk(control_batch: tuple[list[Path], np.ndarray], tmp_path: Path) -> None:
    paths = control_batch[0]
    out = tmp_path / "cap.json"
    code, _, _ = run("trend", *paths, "--spec", "3Z+.k=190kN/m:210kN/m", "--min-cpk", 1.0, "--json", out)
    k = next(p for p in json.loads(out.read_text())["parameters"] if p["name"] == "3Z+.k")
    assert code == 0 and k["spec"]["low"] == pytest.approx(1.9e5) and k["spec"]["high"] == pytest.approx(2.1e5)
    values = [p["value"] for p in k["points"]]
    mr = np.abs(np.diff(values)).mean() / (2 / np.sqrt(np.pi))
    mu = np.mean(values)
    assert k["capability"]["cpk"] == pytest.approx(min(2.1e5 - mu, mu - 1.9e5) / (3 * mr), rel=1e-9)
    assert k["capability"]["ppk"] == pytest.approx(min(2.1e5 - mu, mu - 1.9e5) / (3 * np.std(values, ddof=1)),
                                                   rel=1e-9)
    # the truth: σ ≈ 2.03 kN/m, 10 kN/m to each limit: Cpk ≈ 1.6
    assert 1.1 < k["capability"]["cpk"] < 2.4
    code, stdout, _ = run("trend", *paths, "--spec", "3Z+.k=190kN/m:210kN/m", "--min-cpk", 3.0)
    assert code == 1 and "capability: Cpk" in stdout
    code, _, err = run("trend", *paths, "--min-cpk", 1.33)
    assert code == 2 and "--min-cpk needs specification limits" in err


def test_fail_on_chooses_the_rules(step_batch: tuple[list[Path], np.ndarray]) -> None:
    paths = step_batch[0]
    assert run("trend", *paths, "--baseline", 20, "--fail-on", "none")[0] == 0
    assert run("trend", *paths, "--baseline", 20, "--fail-on", "we1")[0] == 1
    assert run("trend", *paths[:20], "--fail-on", "we1,we2,we3,we4,trend")[0] == 0
    code, _, err = run("trend", *paths, "--fail-on", "we7")
    assert code == 2 and "we7" in err and len(err.strip().splitlines()) == 1


def test_csv_rows(step_batch: tuple[list[Path], np.ndarray], tmp_path: Path) -> None:
    paths = step_batch[0]
    out = tmp_path / "t.csv"
    code, _, _ = run("trend", *paths, "--baseline", 20, "--spec", "3Z+.k=1.9e5:2.1e5", "--csv", out, "-q")
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert code == 1 and len(rows) == 60                          # 30 runs × (k, d)
    r21 = next(r for r in rows if r["parameter"] == "3Z+.k" and r["run"] == "21")
    rep = json.loads(paths[20].read_text())["connections"][0]["stiffness"]
    assert float(r21["value"]) == pytest.approx(rep["value"], rel=1e-9)
    assert float(r21["ci_low"]) == pytest.approx(rep["ci"][0], rel=1e-9) and r21["unit"] == "N/m"
    assert "we1" in r21["violations"].split(";") and "we1" in r21["failing"] and r21["baseline"] == "no"
    assert float(r21["spec_high"]) == 2.1e5
    assert all(r["violations"] == "" for r in rows if int(r["run"]) < STEP_AT)


def test_png_and_html(step_batch: tuple[list[Path], np.ndarray], tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    import matplotlib.image

    png, page = tmp_path / "t.png", tmp_path / "t.html"
    code, _, _ = run("trend", *step_batch[0], "--baseline", 20, "--spec", "3Z+.k=1.9e5:2.1e5", "--png", png,
                     "--html", page, "-q")
    assert code == 1 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = matplotlib.image.imread(png)
    assert img.shape[0] > 400 and img.shape[1] > 600 and img[..., :3].std() > 0.05   # a picture, not a blank
    text = page.read_text()
    assert text.startswith("<!DOCTYPE html>") and "data:image/png;base64," in text and "<script" not in text
    assert len(text) < 300_000 and "3Z+.k" in text and "3Z+.k: run 21 (part21): we1" in text


def test_input_forms(step_batch: tuple[list[Path], np.ndarray], tmp_path: Path) -> None:
    """A folder, a list of paths, JSON Lines (with an error record: a gap) and a check result give the same
    chart."""
    from frfid.trend import trend

    paths = step_batch[0]
    ref = trend(paths, baseline=20).chart("3Z+.k")
    listing = tmp_path / "sub" / "list.txt"
    listing.parent.mkdir()
    listing.write_text("# the batch\n" + "".join(f"{p}\n" for p in paths[:10])
                       + "".join(f"../reports/{p.name}\n" for p in paths[10:]))
    shutil.copytree(paths[0].parent, tmp_path / "reports", ignore=shutil.ignore_patterns("*.h5"))
    lines = [json.dumps(json.loads(p.read_text())) for p in paths]
    jsonl = tmp_path / "batch.jsonl"
    jsonl.write_text("\n".join([*lines[:5], json.dumps({"inputs": {"connected": {"path": "x.uff"}}, "error":
                                                        "x.uff: file not found"}), *lines[5:]]) + "\n")
    check = tmp_path / "check.json"
    check.write_text(json.dumps({"schema": "frfid.check/1", "datasets": [
        {"name": f"P{i}", "report": json.loads(p.read_text()), "error": None} for i, p in enumerate(paths, 1)]}))
    for inputs in ([tmp_path / "reports"], [listing], [check]):
        c = trend(inputs, baseline=20).chart("3Z+.k")
        assert [p.value for p in c.series.points] == [p.value for p in ref.series.points]
        assert c.centre == ref.centre and c.ucl == ref.ucl
    res = trend([jsonl], baseline=20)
    c = res.chart("3Z+.k")
    assert len(res.runs) == 31 and c.series.points[5] is None and res.runs[5].error
    assert any("error record" in n for n in res.notices)
    assert res.runs[0].name == json.loads(lines[0])["inputs"]["connected"]["path"]
    assert trend([check]).runs[2].name == "P3"


def test_order_by(step_batch: tuple[list[Path], np.ndarray], tmp_path: Path) -> None:
    from frfid.trend import trend

    paths = step_batch[0]
    by_name = trend(list(reversed(paths)), order_by="name")
    assert [r.name for r in by_name.runs] == [p.name[:-5] for p in paths]
    meta = []
    for i, p in enumerate(paths[:6]):                         # serials in the reverse of the file order
        rep = json.loads(p.read_text())
        rep["meta"] = {"serial": f"SN{6 - i}", "date": f"2026-12-{10 + (i * 5) % 6:02d}"}
        meta.append(tmp_path / p.name)
        meta[-1].write_text(json.dumps(rep))
    res = trend(meta, order_by="meta:serial", label="serial")
    assert [r.name for r in res.runs] == ["SN1", "SN2", "SN3", "SN4", "SN5", "SN6"]
    res = trend(meta, order_by="date")
    assert [r.meta["date"][-2:] for r in res.runs] == ["10", "11", "12", "13", "14", "15"]
    code, _, err = run("trend", *meta, paths[10], "--order-by", "meta:serial")
    assert code == 2 and err.startswith(f"error: {paths[10]}: ") and "serial" in err


def test_bands_and_joints_parameters(tmp_path: Path) -> None:
    """Band results give a parameter per (connection, quantity, band); a joint's matrix entries one each, with
    their own units (reports made by the engine: the golden files)."""
    from frfid.trend import trend

    res = trend([GOLDEN / "mount_bands.json", GOLDEN / "mount_bands.json"], specs=["3Z+.k@100Hz=2e5:6e5"])
    names = [c.name for c in res.charts]
    assert "3Z+.k@100Hz" in names and "19Z+.eta@10Hz" in names and "3Z+.k" in names
    band = json.loads((GOLDEN / "mount_bands.json").read_text())["connections"][0]["bands"]
    row = next(b for b in band if b["f_nominal"] == 100)
    c = res.chart("3Z+.k@100Hz")
    assert c.series.points[0].value == row["stiffness"]["value"] and c.series.unit == "N/m"
    assert c.has_spec and not res.chart("3Z+.k@125Hz").has_spec and not res.chart("3Z+.k").has_spec
    res = trend([GOLDEN / "rotjoint_full.json", GOLDEN / "rotjoint_diagonal.json"])
    units = {c.name: c.series.unit for c in res.charts}
    assert units["21RY+:101RY+.k"] == "N·m/rad" and units["21Z+/21RY+:101Z+/101RY+.k"] == "N/rad"
    coupling = res.chart("21Z+/21RY+:101Z+/101RY+.k")
    assert coupling.series.points[1] is None                    # the diagonal joint has no coupling: a gap
    assert any("missing in some runs" in n for n in res.notices)


def test_limits_from_check_file(control_batch: tuple[list[Path], np.ndarray], tmp_path: Path) -> None:
    from frfid.trend import trend

    toml = tmp_path / "lab.toml"
    toml.write_text('[[dataset]]\nname = "a"\nconnected = "c.h5"\nfree = "f.h5"\n[dataset.expect]\n'
                    '"3Z+.k" = [190, 210, "kN/m"]\n"d" = [30.0, 50.0]\n')
    res = trend(control_batch[0], limits=str(toml))
    assert (res.chart("3Z+.k").spec_low, res.chart("3Z+.k").spec_high) == (pytest.approx(1.9e5),
                                                                            pytest.approx(2.1e5))
    assert (res.chart("3Z+.d").spec_low, res.chart("3Z+.d").spec_high) == (30.0, 50.0)
    res = trend(control_batch[0], limits=str(toml), specs=["d=35:45"])   # the command line overrides
    assert (res.chart("3Z+.d").spec_low, res.chart("3Z+.d").spec_high) == (35.0, 45.0)
    toml.write_text(toml.read_text() + '[[dataset]]\nname = "b"\nconnected = "c.h5"\nfree = "f.h5"\n'
                    '[dataset.expect]\n"d" = [31.0, 50.0]\n')
    code, _, err = run("trend", *control_batch[0], "--limits", toml)
    assert code == 2 and "--limits-dataset" in err
    assert run("trend", *control_batch[0], "--limits", toml, "--limits-dataset", "b", "-q")[0] == 0


def test_unit_conversion(tmp_path: Path) -> None:
    """Reports in other units (lbf/in from --units file) are converted to the first run's."""
    from frfid.trend import trend

    rep = json.loads((GOLDEN / "paper.json").read_text())
    si = json.loads(json.dumps(rep))
    c = si["connections"][0]
    f = 175.12683524637762                                   # N/m per lbf/in
    for key in ("stiffness", "damping"):
        c[key]["value"] *= f
        c[key]["ci"] = [x * f for x in c[key]["ci"]]
        c["units"][key] = {"stiffness": "N/m", "damping": "N s/m"}[key]
    res = trend([rep, si])
    k = res.chart("1Z+.k")
    assert k.series.unit == "lbf/in" and k.series.points[1].value == pytest.approx(k.series.points[0].value,
                                                                                    rel=1e-6)
    c["units"]["stiffness"] = "furlong"
    from frfid.errors import InputError

    with pytest.raises(InputError, match="cannot convert"):
        trend([rep, si])


@pytest.mark.parametrize("content, message", [
    ("{not json", "not valid JSON"),
    ('{"schema": "frfid.trend/1"}', "not an frfid report"),
    ("[1, 2]", "a JSON array"),
    ("", "empty file"),
    ("missing.json\n", "report 'missing.json' not found"),
    ("a_conn.uff a_free.uff --ground 3Z+\n", "batch manifest"),
    ('{"schema": "frfid.report/2"}', "without a 'connections' list"),
])
def test_bad_input_one_line(content: str, message: str, tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    code, stdout, err = run("trend", GOLDEN / "mounts.json", bad, "--csv", tmp_path / "out.csv")
    assert code == 2 and stdout == "" and not (tmp_path / "out.csv").exists()
    assert err.startswith(f"error: {bad}: ") and message in err and len(err.strip().splitlines()) == 1


def test_bad_invocations(tmp_path: Path) -> None:
    mounts = GOLDEN / "mounts.json"
    for args, message in [((mounts,), "at least two runs"),
                          ((mounts, mounts, "--baseline", 3), "--baseline 3"),
                          ((mounts, mounts, "--param", "nope.*"), "matches no parameter"),
                          ((mounts, GOLDEN / "mounts_kdm.json"), "different models"),
                          ((mounts, mounts, GOLDEN / "paper.json"), "shares no parameter"),
                          ((mounts, mounts, "--spec", "3Z+.q=1:2"), "unknown parameter"),
                          ((mounts, tmp_path), "holds no *.json"),
                          ((mounts, mounts, "--order-by", "colour"), "--order-by"),
                          ((mounts, mounts, "--png", tmp_path / "t.gif"), "ending in .png"),
                          ((mounts, mounts, "--limits-dataset", "a"), "needs --limits")]:
        code, _, err = run("trend", *args)
        assert code == 2 and err.startswith("error: ") and message in err, (args, err)
        assert len(err.strip().splitlines()) == 1


def test_findings_and_table(control_batch: tuple[list[Path], np.ndarray], tmp_path: Path) -> None:
    """A specification window narrower than the runs' intervals makes every run unmeasurable; the table on a
    terminal shows the values in kN/m; Nelson's trend rule is applied when asked for."""
    paths = control_batch[0]
    out = tmp_path / "f.csv"
    code, stdout, _ = run("trend", *paths, "--spec", "d=39.9:40.1", "--fail-on", "unmeasurable", "--csv", out,
                          "--format", "table")
    rows = [r for r in csv.DictReader(io.StringIO(out.read_text())) if r["parameter"] == "3Z+.d"]
    widths = [float(r["ci_high"]) - float(r["ci_low"]) for r in rows]
    assert min(widths) > 0.2 and code == 1
    assert all("unmeasurable" in r["failing"].split(";") for r in rows)
    assert "kN/m" in stdout and "3Z+.k" in stdout and "frfid trend: 30 runs" in stdout
    assert run("trend", *paths, "--spec", "d=39.9:40.1", "--fail-on", "we1", "-q")[0] == 0
    from frfid.trend import trend

    res = trend(paths, rules=("trend",))
    assert res.settings["rules"] == ["trend"]
    vals = [p.value for p in res.chart("3Z+.k").series.points]
    runs = [i for i in range(5, 30) if all(vals[j] < vals[j + 1] for j in range(i - 5, i))
            or all(vals[j] > vals[j + 1] for j in range(i - 5, i))]
    assert [v.run - 1 for v in res.violations if v.parameter == "3Z+.k"] == runs    # checked by hand


def test_master_curve_limits_are_those_frfid_check_uses() -> None:
    """--limits with a check file's master curve: each band's limits are the tolerance band frfid check decided
    that band on (its own output, tests/data/golden/mount_checks.json, from examples/mount-checks.toml)."""
    from frfid.trend import trend

    check = json.loads((GOLDEN / "mount_checks.json").read_text())["datasets"][0]["report"]["checks"]["items"]
    res = trend([GOLDEN / "mount_bands.json"] * 2, limits=str(Path(__file__).parents[1] / "examples" /
                                                              "mount-checks.toml"))
    compared = 0
    for item in check:
        if item["check"] != "master_curve":
            continue
        key, band = item["parameter"].split(" @ ")
        name = f"{item['connection']}.{ {'stiffness': 'k', 'loss_factor': 'eta'}[key]}@{band.replace(' ', '')}"
        c = res.chart(name)
        assert (c.spec_low, c.spec_high) == pytest.approx(tuple(item["expected"]), rel=1e-12), name
        compared += 1
    assert compared == 30 and sum(c.has_spec for c in res.charts) == 30    # 15 bands of 3Z+, k and eta
    assert not res.chart("19Z+.k@100Hz").has_spec                          # the curve names 3Z+ only


def test_spec_overrides_check_file_whatever_its_specificity(control_batch: tuple[list[Path], np.ndarray],
                                                           tmp_path: Path) -> None:
    from frfid.trend import trend

    toml = tmp_path / "lab.toml"
    toml.write_text('[[dataset]]\nname = "a"\nconnected = "c.h5"\nfree = "f.h5"\n[dataset.expect]\n'
                    '"3Z+.k" = [190000.0, 210000.0]\n')
    c = trend(control_batch[0], limits=str(toml), specs=["k=195000:205000"]).chart("3Z+.k")
    assert (c.spec_low, c.spec_high, c.spec_source) == (195000.0, 205000.0, "--spec")
    c = trend(control_batch[0], specs=["k=195000:205000", "3Z+.k=1:2e6", "k=1:3e6"]).chart("3Z+.k")
    assert (c.spec_low, c.spec_high) == (1.0, 2e6)                  # one source: the most specific


def test_an_output_never_replaces_a_report_a_list_names(step_batch: tuple[list[Path], np.ndarray],
                                                       tmp_path: Path) -> None:
    paths = step_batch[0]
    listing = tmp_path / "list.txt"
    listing.write_text("".join(f"{p}\n" for p in paths[:5]))
    before = paths[2].read_bytes()
    for option in ("--json", "--csv"):
        code, _, err = run("trend", listing, option, paths[2], "--force")
        assert code == 2 and str(paths[2]) in err and paths[2].read_bytes() == before
    code, _, err = run("trend", paths[0].parent, "--json", paths[3])
    assert code == 2 and paths[3].read_bytes().startswith(b'{\n  "schema": "frfid.report/')
