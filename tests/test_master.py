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
    assert len(bands) >= 18 and len(names) == 2 * len(bands)  # k and η per band
    assert any("stiffness @ 100 Hz" in n for n in names) and any("loss_factor @ 100 Hz" in n for n in names)


def test_out_of_tolerance_band_fails(tmp_path: Path) -> None:
    _write_curve(tmp_path / "m.csv", scale=1.25)  # the part is 20 % softer than its master curve
    p = _check_file(tmp_path, "m.csv", 'tolerance = 0.05\nrange = [20.0, 400.0]')
    junit = tmp_path / "j.xml"
    code, _, _ = run("check", p, "--junit", junit)
    assert code == 1
    root = ET.parse(junit).getroot()
    fails = root.findall(".//failure")
    assert fails and any("by more than its interval" in f.get("message") for f in fails)
    stiff = [c for c in root.findall(".//testcase") if c.get("name").startswith("3Z+.stiffness")]
    assert stiff and all(c.find("failure") is not None for c in stiff)


def test_db_tolerance_on_magnitude_passes_and_not_determined_fails(tmp_path: Path) -> None:
    _write_curve(tmp_path / "m.csv", magnitude=True)
    p = _check_file(tmp_path, "m.csv", 'tolerance_db = 0.5\neta_tolerance = 0.2\nrange = [5.0, 800.0]')
    code, out, _ = run("check", p)
    assert code == 1  # the 5–8 Hz bands have fewer than five lines: not determined, and say why
    lines = [ln.split("\t") for ln in out.strip().splitlines()[1:]]
    failed = [ln for ln in lines if ln[-1].startswith("FAIL")]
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


def test_evaluate_curve_interval_rule() -> None:
    """Outside tolerance but with an interval reaching it: pass (with a note); wholly outside: fail."""
    def band(v: float, lo: float, hi: float) -> dict:
        return {"f_centre": 100.0, "f_nominal": 100.0, "status": "ok", "reason": "",
                "stiffness": {"value": v, "ci": [lo, hi]}}

    from frfid.master import MasterCurve

    mc = MasterCurve("m", (10.0, 1000.0), (1e5, 1e5), "stiffness", tolerance=0.1)
    rep = {"connections": [{"name": "a", "bands": [band(1.12e5, 1.08e5, 1.16e5)]}]}
    (item,) = evaluate_curve(rep, mc)
    assert item["passed"] and "reaches the tolerance" in item["message"]
    rep = {"connections": [{"name": "a", "bands": [band(1.2e5, 1.15e5, 1.25e5)]}]}
    (item,) = evaluate_curve(rep, mc)
    assert not item["passed"] and item["expected"] == pytest.approx([0.9e5, 1.1e5])
