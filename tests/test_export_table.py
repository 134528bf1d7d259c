"""``frfid export --to csv|json`` (the joint table) and ``identify --stiffness-table``'s unit column.

Numbers are checked against the report's (round-off) and the simulator's truth (the joint's k_z = 1e5 N/m,
k_θ = 2e3 N·m/rad, k_z,θ = 5e3 N/rad, d_z = 20 N·s/m; the mounts' Zener laws; 1 lbf/in = 175.126835 N/m).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from tests.export_cases import JOINT, LBF, LBF_IN, LBF_IN_MOMENT, MOUNT, SAMPLE, make_reports, run


@pytest.fixture(scope="module")
def reports(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return make_reports(tmp_path_factory.mktemp("tables"), ["bands", "fractional", "joint"])


def read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    text = path.read_text()
    header = next(csv.reader(io.StringIO(text)))
    return header, list(csv.DictReader(io.StringIO(text)))


def test_band_table_csv(reports: dict[str, Path], tmp_path: Path) -> None:
    """One row per band centre, the report's band values in columns with their units, a status per entry and
    per row; a band not estimated is a row of empty cells marked excluded."""
    rep = json.loads(reports["bands"].read_text())
    out = tmp_path / "t.csv"
    assert run("export", reports["bands"], "-o", out, "--units", "mm-t-s")[0] == 0
    header, rows = read_csv(out)
    assert header[:2] == ["frequency [Hz]", "status"]
    assert "k_3Z_storage [N/mm]" in header and "k_19Z_damping [N·s/mm]" in header
    assert "k_3Z_loss_factor [1]" in header and "k_3Z_status" in header
    for c in rep["connections"]:
        stem = "k_" + c["name"][:-1]
        assert len(rows) == len(c["bands"])
        for r, b in zip(rows, c["bands"], strict=True):
            assert float(r["frequency [Hz]"]) == pytest.approx(b["f_centre"], rel=1e-11)
            if b["status"] in ("too_few_lines", "not_determined", "misfit"):
                assert r[f"{stem}_status"] == f"excluded ({b['status']})" and r[f"{stem}_storage [N/mm]"] == ""
                assert r["status"] == "excluded"
                continue
            assert r[f"{stem}_status"] == b["status"]
            assert float(r[f"{stem}_storage [N/mm]"]) == pytest.approx(b["stiffness"]["value"] * 1e-3, rel=1e-11)
            assert float(r[f"{stem}_loss [N/mm]"]) == pytest.approx(b["imag"]["value"] * 1e-3, rel=1e-11)
            assert float(r[f"{stem}_damping [N·s/mm]"]) == pytest.approx(b["damping"]["value"] * 1e-3, rel=1e-9)
            assert float(r[f"{stem}_loss_factor [1]"]) == pytest.approx(b["loss_factor"]["value"], rel=1e-9)
            lo, hi = (float(r[f"{stem}_storage_ci_{s} [N/mm]"]) for s in ("low", "high"))
            assert lo == pytest.approx(b["stiffness"]["ci"][0] * 1e-3, rel=1e-11) and lo < hi
    assert {r["status"] for r in rows} == {"excluded", "weakly_determined", "ok"}


def test_fractional_table_json(reports: dict[str, Path], tmp_path: Path) -> None:
    """The fractional model on its grid: storage Re k, loss Im k (the truth's within 1 %), their intervals
    around them; a units map, the report's provenance."""
    rep = json.loads(reports["fractional"].read_text())
    out = tmp_path / "t.json"
    assert run("export", reports["fractional"], "--to", "json", "-o", out, "--units", "in-lbf-s")[0] == 0
    doc = json.loads(out.read_text())
    assert doc["schema"] == "frfid.jointtable/1" and doc["source"] == "fractional"
    assert doc["report"]["inputs"][0]["sha256"] == rep["inputs"]["connected"]["sha256"]
    assert doc["units"]["k_3Z_storage"] == "lbf/in" and doc["units"]["k_3Z_damping"] == "lbf·s/in"
    f = np.array([r["frequency"] for r in doc["rows"]])
    lo, hi = rep["diagnostics"]["fractional"]["frequency_range_hz"]
    assert f[0] == pytest.approx(lo) and f[-1] == pytest.approx(hi) and np.all(np.diff(f) > 0)
    for c in rep["connections"]:
        stem = "k_" + c["name"][:-1]
        ks = np.array([r[f"{stem}_storage"] for r in doc["rows"]]) * LBF_IN
        kl = np.array([r[f"{stem}_loss"] for r in doc["rows"]]) * LBF_IN
        k0, ki, tau, a = MOUNT[c["name"]]
        x = (1j * 2 * np.pi * f * tau) ** a
        true = (k0 + ki * x) / (1 + x)
        assert np.max(np.abs(ks / true.real - 1)) < 0.01  # 0.2 % measured
        kl_lo, kl_hi = (np.array([r[f"{stem}_loss_ci_{s}"] for r in doc["rows"]]) * LBF_IN for s in ("low", "high"))
        assert np.all(np.abs(kl - true.imag) <= 3 * (kl_hi - kl_lo) / 2)  # 3.1 % off at most: within its interval
        low = np.array([r[f"{stem}_storage_ci_low"] for r in doc["rows"]]) * LBF_IN
        high = np.array([r[f"{stem}_storage_ci_high"] for r in doc["rows"]]) * LBF_IN
        assert np.all(low < ks) and np.all(ks < high)
        d = np.array([r[f"{stem}_damping"] for r in doc["rows"]]) * LBF_IN
        np.testing.assert_allclose(d, kl / (2 * np.pi * f), rtol=1e-8)
        assert {r[f"{stem}_status"] for r in doc["rows"]} == {"ok"}


def test_joint_table_each_entry_in_its_unit(reports: dict[str, Path], tmp_path: Path) -> None:
    """The full joint's three entries side by side, each in its own unit (lbf/in, lbf·in/rad, lbf/rad): the
    constant model on the grid asked for, k'' = 2πf·d."""
    out = tmp_path / "j.csv"
    code, _, err = run("export", reports["joint"], "-o", out, "--units", "in-lbf-s", "--frequencies", "10:80",
                       "--points-per-octave", 1)
    assert code == 0, err
    header, rows = read_csv(out)
    assert [float(r["frequency [Hz]"]) for r in rows] == pytest.approx([10, 20, 40, 80])
    cols = {"k_21Z_101Z_storage [lbf/in]": (1e5, 1 / LBF_IN), "k_21RY_101RY_storage [lbf·in/rad]":
            (2e3, 1 / LBF_IN_MOMENT), "k_21Z_21RY_101Z_101RY_storage [lbf/rad]": (5e3, 1 / LBF)}
    for col, (truth, f) in cols.items():
        assert col in header
        assert all(float(r[col]) == pytest.approx(truth * f, rel=0.01) for r in rows)
    for r in rows:
        loss = float(r["k_21Z_101Z_loss [lbf/in]"]) * LBF_IN
        assert loss == pytest.approx(2 * math.pi * float(r["frequency [Hz]"]) * 20.0, rel=0.01)  # d_z = 20 N·s/m
        assert float(r["k_21Z_101Z_damping [lbf·s/in]"]) * LBF_IN == pytest.approx(20.0, rel=0.01)
    code, _, err = run("export", reports["joint"], "-o", tmp_path / "x.csv")
    assert code == 2 and "--frequencies" in err and not (tmp_path / "x.csv").exists()


def test_stiffness_table_unit_column(tmp_path: Path) -> None:
    """identify --stiffness-table with --units file (in/lbf file): each row's stiffness in its own unit, named in
    the last column, equal to the report's value of that connection (rotational entries were divided by the
    translational factor before)."""
    rep_p, tab = tmp_path / "r.json", tmp_path / "k.csv"
    assert run("identify", *JOINT, "--units", "file", "-o", rep_p, "--stiffness-table", tab, "-q")[0] == 0
    rep = json.loads(rep_p.read_text())
    rows = list(csv.DictReader(io.StringIO(tab.read_text())))
    by = {c["name"]: c for c in rep["connections"]}
    seen = set()
    for r in rows:
        c = by[r["connection"]]
        assert r["stiffness_unit"] == c["units"]["stiffness"]
        assert float(r["storage_stiffness"]) == pytest.approx(c["stiffness"]["value"], rel=1e-9)
        seen.add(r["stiffness_unit"])
    assert seen == {"lbf/in", "lbf·in/rad", "lbf/rad"}
    rot = next(r for r in rows if r["stiffness_unit"] == "lbf·in/rad")
    assert float(rot["storage_stiffness"]) * LBF_IN_MOMENT == pytest.approx(2e3, rel=0.01)  # k_θ = 2e3 N·m/rad


def test_band_stiffness_table_statuses(reports: dict[str, Path], tmp_path: Path) -> None:
    """A band value's row carries its band's status (weakly determined bands were 'ok' before)."""
    tab = tmp_path / "b.csv"
    assert run("identify", SAMPLE / "mount_conn.uff", SAMPLE / "mount_free.uff", "--bands", "third-octave",
               "--stiffness-table", tab, "-q")[0] == 0
    rows = list(csv.DictReader(io.StringIO(tab.read_text())))
    rep = json.loads(reports["bands"].read_text())
    want = {(c["name"], round(b["f_centre"], 6)): b["status"] for c in rep["connections"] for b in c["bands"]}
    assert {r["status"] for r in rows} == {"ok", "weakly_determined"}
    assert all(r["status"] == want[(r["connection"], round(float(r["frequency_hz"]), 6))] for r in rows)
    assert {r["stiffness_unit"] for r in rows} == {"N/m"}
