"""Master-curve checks in ``frfid check``: per-band verdicts against a reference curve with a tolerance."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from frfid.cli import main
from frfid.errors import InputError
from frfid.master import evaluate_curve, load_curve

ROOT = Path(__file__).resolve().parents[1]
TRUE_3Z = (2e5, 8e5, 1e-3, 0.5)  # sample_data/README.md


def _law(f: np.ndarray, k0: float, ki: float, tau: float, a: float) -> np.ndarray:
    x = (1j * 2 * np.pi * f * tau) ** a
    return (k0 + ki * x) / (1 + x)


def _write_curve(path: Path, scale: float = 1.0, magnitude: bool = False) -> None:
    f = np.geomspace(4, 1200, 40)
    k = _law(f, *TRUE_3Z) * scale
    col = "magnitude" if magnitude else "k"
    rows = [f"{a:.6g},{(abs(b) if magnitude else b.real):.6g},{b.imag / b.real:.6g}" for a, b in zip(f, k, strict=True)]
    path.write_text(f"f,{col},eta\n" + "\n".join(rows) + "\n")


def _check_file(d: Path, master: str, extra: str = "") -> Path:
    for name in ("mount_conn.uff", "mount_free.uff"):
        if not (d / name).exists():
            shutil.copy(ROOT / "sample_data" / name, d / name)
    p = d / "checks.toml"
    p.write_text(f'''
[[dataset]]
name = "mount"
connected = "mount_conn.uff"
free = "mount_free.uff"
ground = ["3Z+", "19Z+"]
[dataset.master_curve]
file = "{master}"
connection = "3Z+"
{extra}
''')
    return p


def run(*args: object) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)
    return r.exit_code, r.stdout, r.stderr


def test_example_check_file_passes_with_one_case_per_band_and_parameter(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    junit = tmp_path / "j.xml"
    code, out, _ = run("check", "examples/mount-checks.toml", "--junit", junit)
    assert code == 0, out
    cases = ET.parse(junit).getroot().findall(".//testcase")
    names = [c.get("name") for c in cases]
    bands = {n.split("@")[1].split(" Hz")[0].strip() for n in names}
    assert len(bands) >= 15 and len(names) == 2 * len(bands)  # k and η per band, 10–315 Hz
    assert any("stiffness @ 100 Hz" in n for n in names) and any("loss_factor @ 100 Hz" in n for n in names)


def test_out_of_tolerance_band_fails(tmp_path: Path) -> None:
    _write_curve(tmp_path / "m.csv", scale=1.25)  # the part is 20 % softer than its master curve
    p = _check_file(tmp_path, "m.csv", 'tolerance = 0.05\nrange = [20.0, 400.0]')
    junit = tmp_path / "j.xml"
    code, _, _ = run("check", p, "--junit", junit)
    assert code == 1
    root = ET.parse(junit).getroot()
    fails = root.findall(".//failure")
    assert fails and any("non-conformance shown" in f.get("message") for f in fails)
    assert {f.get("type") for f in fails} <= {"ExpectationFailed", "Inconclusive"}
    stiff = [c for c in root.findall(".//testcase") if c.get("name").startswith("3Z+.stiffness")]
    assert stiff and all(c.find("failure") is not None for c in stiff)


def test_db_tolerance_on_magnitude_passes_and_not_determined_fails(tmp_path: Path) -> None:
    _write_curve(tmp_path / "m.csv", magnitude=True)
    p = _check_file(tmp_path, "m.csv", 'tolerance_db = 0.5\neta_tolerance = 0.2\nrange = [5.0, 800.0]')
    code, out, _ = run("check", p)
    assert code == 1  # the 5–8 Hz bands have fewer than five lines: not determined, and say why
    lines = [ln.split("\t") for ln in out.strip().splitlines()[1:]]
    failed = [ln for ln in lines if ln[-1].startswith("NOT DETERMINED")]
    assert failed and all("not determined" in ln[-1] and "fewer than 5" in ln[-1] for ln in failed)
    assert all(float(ln[2].split("@")[1].split()[0]) < 10 for ln in failed)
    assert sum(ln[-1] == "PASS" for ln in lines) >= 36


def test_bad_master_curve_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("f,k\n10,1e5\n5,2e5\n")
    with pytest.raises(InputError, match="increase"):
        load_curve(bad, tolerance=0.1)
    bad.write_text("freq,stiff\n10,1\n20,2\n")
    with pytest.raises(InputError, match="columns"):
        load_curve(bad, tolerance=0.1)
    bad.write_text("f,k\n10,1e5\n20,2e5\n")
    with pytest.raises(InputError, match="tolerance"):
        load_curve(bad)
    p = _check_file(tmp_path, "missing.csv", "tolerance = 0.1")
    code, _, err = run("check", p)
    assert code == 2
    p = _check_file(tmp_path, "bad.csv", "tolerance = 0.1\nsmoothing = 3")
    code, _, err = run("check", p)
    assert code == 2 and "unknown key 'smoothing'" in err


def _band(v: float, lo: float, hi: float, status: str = "ok", key: str = "stiffness") -> dict:
    return {"f_centre": 100.0, "f_nominal": 100.0, "status": status, "reason": "", key: {"value": v, "ci": [lo, hi],
                                                                                        "std_error": (hi - lo) / 4}}


def test_evaluate_curve_decision_rule() -> None:
    """A band value outside tolerance whose interval reaches it is INCONCLUSIVE, never PASS; wholly outside:
    FAIL; wholly inside: PASS; the simple rule decides on the value."""
    from frfid.master import MasterCurve

    mc = MasterCurve("m", (10.0, 1000.0), (1e5, 1e5), "stiffness", tolerance=0.1)  # tolerance [0.9e5, 1.1e5]
    cases = [((1.12e5, 1.08e5, 1.16e5), "inconclusive"), ((1.2e5, 1.15e5, 1.25e5), "fail"),
             ((1.05e5, 1.01e5, 1.09e5), "pass"), ((1.08e5, 1.05e5, 1.11e5), "inconclusive")]
    for (v, lo, hi), want in cases:
        (item,) = evaluate_curve({"connections": [{"name": "a", "bands": [_band(v, lo, hi)]}]}, mc)
        assert item["verdict"] == want and item["passed"] == (want == "pass"), (v, item["message"])
        assert item["expected"] == pytest.approx([0.9e5, 1.1e5])
        assert item["decision"]["interval"] == pytest.approx([lo, hi])
    (item,) = evaluate_curve({"connections": [{"name": "a", "bands": [_band(1.08e5, 1.05e5, 1.11e5)]}]}, mc,
                             "simple")
    assert item["verdict"] == "pass"
    # the cases: Re k 3.399e5 against [3.036e5, 3.355e5]; eta 0.335 +- 0.55 against [0.128, 0.173]
    mk = MasterCurve("m", (10.0, 1000.0), (3.1955e5, 3.1955e5), "stiffness", tolerance=0.05)
    (item,) = evaluate_curve({"connections": [{"name": "a", "bands": [_band(3.399e5, 3.30e5, 3.50e5)]}]}, mk)
    assert item["verdict"] == "inconclusive"
    me = MasterCurve("m", (10.0, 1000.0), (3.1955e5, 3.1955e5), "stiffness", eta=(0.1505, 0.1505), tolerance=0.05,
                     eta_tolerance=0.15)
    band = {**_band(3.2e5, 3.19e5, 3.21e5), "loss_factor": {"value": 0.335, "ci": [-0.215, 0.885],
                                                             "std_error": 0.27}}
    k_item, eta_item = evaluate_curve({"connections": [{"name": "a", "bands": [band]}]}, me)
    assert k_item["verdict"] == "pass" and eta_item["verdict"] == "inconclusive"
    (item,) = evaluate_curve({"connections": [{"name": "a", "bands": [_band(1.05e5, 1.01e5, 1.09e5, "misfit")]}]},
                             mc)
    assert item["verdict"] == "unreliable"


def test_master_curve_per_band_max_rel_ci_and_unit() -> None:
    from frfid.master import MasterCurve

    rep = {"connections": [{"name": "a", "bands": [_band(1.05e5, 1.01e5, 1.09e5)]}],
           "bands": {"units": {"stiffness": "N/m"}}, "units": {"stiffness": "N/m"}}
    mc = MasterCurve("m", (10.0, 1000.0), (100.0, 100.0), "stiffness", tolerance=0.1, max_rel_ci=0.03,
                     unit="kN/m")  # the curve in kN/m: 100 kN/m
    k_item, width = evaluate_curve(rep, mc)
    assert k_item["verdict"] == "pass" and k_item["master"] == pytest.approx(1e5)
    assert width["check"] == "max_rel_ci" and width["verdict"] == "fail"  # ±4e3/1.05e5 = 3.8 % > 3 %
    mc = MasterCurve("m", (10.0, 1000.0), (100.0, 100.0), "stiffness", tolerance=0.1, max_rel_ci=0.05, unit="kN/m")
    assert [i["verdict"] for i in evaluate_curve(rep, mc)] == ["pass", "pass"]


def test_no_band_outside_its_tolerance_passes_on_the_mount_data(tmp_path: Path) -> None:
    """The real third-octave estimates of the mount sample against its master curve with tight tolerances: every
    band value outside the tolerance band is INCONCLUSIVE or FAIL, never PASS, and inconclusive exactly when its
    interval reaches across a limit."""
    from frfid.pipeline import IdentifyOptions, identify_files

    run_ = identify_files(ROOT / "sample_data" / "mount_conn.uff", [ROOT / "sample_data" / "mount_free.uff"],
                          IdentifyOptions(ground=("3Z+", "19Z+"), bands="third-octave"))
    curve = load_curve(ROOT / "examples" / "mount-master.csv", tolerance=0.02, eta_tolerance=0.05,
                       connection="3Z+", f_range=(10.0, 800.0))
    items = evaluate_curve(run_.report, curve)
    outside = [i for i in items if i["value"] is not None and not i["expected"][0] <= i["value"] <= i["expected"][1]]
    assert outside, "tolerances this tight leave some band values outside"
    for i in items:
        lo, hi = i["decision"]["interval"] or (None, None)
        if lo is None:
            continue
        inside = i["expected"][0] <= lo and hi <= i["expected"][1]
        beyond = hi < i["expected"][0] or lo > i["expected"][1]
        want = "pass" if inside else "fail" if beyond else "inconclusive"
        assert i["verdict"] == want, i["message"]
    assert all(i["verdict"] in ("inconclusive", "fail") for i in outside)
    assert {i["verdict"] for i in items} >= {"pass", "inconclusive"}
