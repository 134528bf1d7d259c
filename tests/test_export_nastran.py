"""``frfid export --to nastran``: decks of the sample data read back with pyNastran's BDF reader.

Every value the deck holds (K, B or GE, table x/y, DMIG terms) is checked against the report's (round-off,
relative 1e-9) in each units system, against hand conversion constants (1 lbf/in = 175.126835 N/m,
1 lbf·in = 0.112984829 N·m) and against the simulator's truth where the sample data have one (the Makefile's
demo text: the paper's 1000 lbf/in spring, the joined bars' k = 3e5 N/m and d = 60 N·s/m, the joint's
k_z = 1e5 N/m, k_θ = 2e3 N·m/rad, k_z,θ = 5e3 N/rad, the mounts' Zener laws).
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.export_cases import LBF, LBF_IN, LBF_IN_MOMENT, MOUNT, SAMPLE, make_reports, run
from tests.nastran_reader import dmig_matrix, read_bdf

SYSTEMS = {"SI": {"k": 1.0, "kr": 1.0, "kc": 1.0}, "mm-t-s": {"k": 1e-3, "kr": 1e3, "kc": 1.0},
           "in-lbf-s": {"k": 1 / LBF_IN, "kr": 1 / LBF_IN_MOMENT, "kc": 1 / LBF}}
"""Target value per SI value: translational (N/m, N·s/m), rotational (N·m/rad), coupling (N/rad)."""
HAND = 2e-8  # the hand constants' own rounding (9 significant digits)


@pytest.fixture(scope="module")
def reports(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The sample data's reports: paper (in file units, lbf/in), joined bars, mounts with bands and with the
    fractional model, the joint with its full matrix."""
    return make_reports(tmp_path_factory.mktemp("reports"), ["paper", "joined", "bands", "fractional", "joint"])


def export(report: Path, out: Path, *args: object) -> str:
    code, _, err = run("export", report, "--to", "nastran", "-o", out, *args)
    assert code == 0, err
    return out.read_text()


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


# ---------------------------------------------------------------------------------------------- CBUSH / PBUSH
@pytest.mark.parametrize("system", list(SYSTEMS))
def test_paper_spring_to_ground(reports: dict[str, Path], tmp_path: Path, system: str) -> None:
    """1000 lbf/in to ground (exact FRFs): one CBUSH with a blank GB, K3 in each system; the damping, consistent
    with 0, is left out with the reason."""
    rep = json.loads(reports["paper"].read_text())
    c = rep["connections"][0]
    assert c["units"]["stiffness"] == "lbf/in"  # a report in file units
    text = export(reports["paper"], tmp_path / "p.bdf", "--units", system)
    model = read_bdf(tmp_path / "p.bdf")
    (eid, el), = model.elements.items()
    assert el.type == "CBUSH" and el.nodes == [1, None] and el.cid == 0 and eid == 13  # 10*node + component 3
    k3 = model.properties[el.pid].Ki[2]
    want = c["stiffness"]["value"] * LBF_IN * SYSTEMS[system]["k"]
    assert rel(k3, want) < HAND  # the report's value, converted with the hand constant
    assert rel(k3, 1000 * LBF_IN * SYSTEMS[system]["k"]) < HAND  # the simulator's truth (exact data)
    assert not any(model.properties[el.pid].Bi)  # damping left out ...
    assert "LEFT OUT B3" in text and "consistent with 0" in text  # ... saying why
    assert ("small field" in text) == (system == "in-lbf-s")  # 1000. fits 8 characters exactly
    assert text.startswith("$ frfid export: Nastran bulk data") and "sha256" in text and rep["inputs"][
        "connected"]["sha256"] in text.replace("\n$     ", " ")


@pytest.mark.parametrize("system", list(SYSTEMS))
def test_joined_bars_pair(reports: dict[str, Path], tmp_path: Path, system: str) -> None:
    """Two bars joined at 11Z–101Z: a CBUSH from GA 11 to GB 101, K3 and B3 equal to the report's (1e-9) and to
    the truth k = 3e5 N/m, d = 60 N·s/m within the estimate's accuracy (0.1 %)."""
    c = json.loads(reports["joined"].read_text())["connections"][0]
    export(reports["joined"], tmp_path / "j.bdf", "--units", system)
    model = read_bdf(tmp_path / "j.bdf")
    (el,) = model.elements.values()
    assert el.nodes == [11, 101] and el.cid == 0
    prop = model.properties[el.pid]
    f = SYSTEMS[system]["k"]
    assert rel(prop.Ki[2], c["stiffness"]["value"] * f) < HAND
    assert rel(prop.Bi[2], c["damping"]["value"] * f) < HAND
    assert rel(prop.Ki[2], 3e5 * f) < 1e-3 and rel(prop.Bi[2], 60.0 * f) < 2e-3
    assert [k for k in prop.Ki if k] == [prop.Ki[2]] and not prop.GEi


def test_structural_damping_of_a_constant_needs_a_frequency(reports: dict[str, Path], tmp_path: Path) -> None:
    code, _, err = run("export", reports["joined"], "--to", "nastran", "-o", tmp_path / "x.bdf", "--damping",
                       "structural")
    assert code == 2 and "--reference-frequency" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.bdf").exists()
    export(reports["joined"], tmp_path / "g.bdf", "--damping", "structural", "--reference-frequency", 100)
    prop = next(iter(read_bdf(tmp_path / "g.bdf").properties.values()))
    c = json.loads(reports["joined"].read_text())["connections"][0]
    want = 2 * math.pi * 100 * c["damping"]["value"] / c["stiffness"]["value"]  # η = ωd/k at 100 Hz
    assert rel(prop.GEi[0], want) < 1e-9 and rel(prop.GEi[0], 2 * math.pi * 100 * 60 / 3e5) < 3e-3


# ---------------------------------------------------------------------------------------------- PBUSHT tables
@pytest.mark.parametrize("system", list(SYSTEMS))
def test_mount_bands_tables(reports: dict[str, Path], tmp_path: Path, system: str) -> None:
    """Band values: PBUSHT → TABLED1 of K(f) and B(f) at the bands' centres, the bands not estimated left out,
    the whole-band estimate as the PBUSH nominal; each number the report's."""
    rep = json.loads(reports["bands"].read_text())
    text = export(reports["bands"], tmp_path / "b.bdf", "--units", system)
    model = read_bdf(tmp_path / "b.bdf")
    f = SYSTEMS[system]["k"]
    assert len(model.elements) == 2 and len(model.pbusht) == 2
    for c in rep["connections"]:
        node = int(c["name"][:-2])
        el = model.elements[10 * node + 3]
        assert el.nodes == [node, None]
        prop, pt = model.properties[el.pid], model.pbusht[el.pid]
        assert rel(prop.Ki[2], c["stiffness"]["value"] * f) < HAND and rel(prop.Bi[2], c["damping"]["value"] * f) < HAND
        tk, tb = model.tables_d[pt.k_tables[2]], model.tables_d[pt.b_tables[2]]
        used = [b for b in c["bands"] if b["status"] in ("ok", "weakly_determined")]
        assert 10 < len(used) < len(c["bands"])  # some bands have too few lines
        assert np.allclose(tk.x, [b["f_centre"] for b in used], rtol=1e-11, atol=0)
        np.testing.assert_allclose(tk.y, [b["stiffness"]["value"] * f for b in used], rtol=HAND)
        np.testing.assert_allclose(tb.y, [b["damping"]["value"] * f for b in used], rtol=HAND)
        k0, ki, tau, a = MOUNT[c["name"]]  # the truth at the band centres, within 3 half-widths of each band's
        x = (1j * 2 * np.pi * np.asarray(tk.x) * tau) ** a  # interval and 1.2 % (a band averages a third octave)
        true = (k0 + ki * x) / (1 + x)
        half = np.array([(b["stiffness"]["ci"][1] - b["stiffness"]["ci"][0]) / 2 for b in used])
        assert np.all(np.abs(np.asarray(tk.y) / f - true.real) <= 3 * half + 0.012 * true.real)
    assert "WARNING weakly determined band values written at" in text and "LEFT OUT 1 point(s), excluded: " \
        "too_few_lines" in text.replace("\n$     ", " ")


def test_mount_fractional_tables(reports: dict[str, Path], tmp_path: Path) -> None:
    """The fractional model: K(f) = Re k(f) and GE(f) = Im k / Re k on a log grid over the fit's range (12 per
    octave), from the report's parameters to round-off, and the simulator's Zener law within 1 %."""
    rep = json.loads(reports["fractional"].read_text())
    export(reports["fractional"], tmp_path / "f.bdf", "--units", "mm-t-s")
    model = read_bdf(tmp_path / "f.bdf")
    lo, hi = rep["diagnostics"]["fractional"]["frequency_range_hz"]
    for c in rep["connections"]:
        el = model.elements[10 * int(c["name"][:-2]) + 3]
        pt = model.pbusht[el.pid]
        tk, tg = model.tables_d[pt.k_tables[2]], model.tables_d[pt.ge_tables[0]]
        x = np.asarray(tk.x)
        assert x[0] == pytest.approx(lo, rel=1e-12) and x[-1] == pytest.approx(hi, rel=1e-12)
        assert len(x) == math.ceil(12 * math.log2(hi / lo)) + 1
        p = [c[k]["value"] for k in ("k0", "k_inf", "tau", "alpha")]
        z = (1j * 2 * np.pi * x * p[2]) ** p[3]
        k = (p[0] + p[1] * z) / (1 + z)
        np.testing.assert_allclose(np.asarray(tk.y), k.real * 1e-3, rtol=1e-9)  # N/mm
        np.testing.assert_allclose(np.asarray(tg.y), k.imag / k.real, rtol=1e-9)
        k0, ki, tau, a = MOUNT[c["name"]]
        zt = (1j * 2 * np.pi * x * tau) ** a
        true = (k0 + ki * zt) / (1 + zt)
        assert np.max(np.abs(np.asarray(tk.y) * 1e3 / true.real - 1)) < 0.01  # 0.22 % measured
        f_ref = math.sqrt(lo * hi)  # nominal: the model at the geometric centre of the range
        zr = (1j * 2 * np.pi * f_ref * p[2]) ** p[3]
        assert rel(model.properties[el.pid].Ki[2], ((p[0] + p[1] * zr) / (1 + zr)).real * 1e-3) < 1e-9


# ---------------------------------------------------------------------------------------------- DMIG
@pytest.mark.parametrize("system", list(SYSTEMS))
def test_full_joint_as_dmig(reports: dict[str, Path], tmp_path: Path, system: str) -> None:
    """The joint 21:101 with its coupling: K2GG/B2GG DMIG terms [[K, −K], [−K, K]] over (21, 101) × (Z, RY),
    each the report's entry in its own unit (N/mm, N·mm/rad, N/rad …), the truth within 1 %, no CBUSH."""
    rep = json.loads(reports["joint"].read_text())
    text = export(reports["joint"], tmp_path / "k.bdf", "--units", system)
    model = read_bdf(tmp_path / "k.bdf")
    assert not model.elements and set(model.dmig) == {"FRFIDK", "FRFIDB"}
    assert "K2GG = FRFIDK" in text and "B2GG = FRFIDB" in text
    K, B = dmig_matrix(model, "FRFIDK"), dmig_matrix(model, "FRFIDB")
    by = {e["row"] + e["col"]: e for e in rep["joints"][0]["entries"]}
    s = SYSTEMS[system]
    Z, R = (21, 3), (21, 5)
    Zb, Rb = (101, 3), (101, 5)
    for M, part in ((K, "stiffness"), (B, "damping")):
        kz, kr, kc = (by["ZZ"][part]["value"] * s["k"], by["RYRY"][part]["value"] * s["kr"],
                      by["ZRY"][part]["value"] * s["kc"])
        assert rel(M[(Z, Z)], kz) < HAND and rel(M[(Zb, Zb)], kz) < HAND and rel(M[(Z, Zb)], -kz) < HAND
        assert rel(M[(R, R)], kr) < HAND and rel(M[(R, Rb)], -kr) < HAND
        assert rel(M[(Z, R)], kc) < HAND and rel(M[(Zb, Rb)], kc) < HAND
        assert rel(M[(Z, Rb)], -kc) < HAND and rel(M[(R, Zb)], -kc) < HAND
    assert rel(K[(Z, Z)], 1e5 * s["k"]) < 0.01 and rel(K[(R, R)], 2e3 * s["kr"]) < 0.01
    assert rel(K[(Z, R)], 5e3 * s["kc"]) < 0.01
    keys = [Z, R, Zb, Rb]
    A = np.array([[K.get((r, c), 0.0) for c in keys] for r in keys])
    assert np.allclose(A @ [1, 0, 1, 0], 0, atol=1e-9 * np.abs(A).max())  # both sides moving together: no force
    assert np.allclose(A @ [0, 1, 0, 1], 0, atol=1e-9 * np.abs(A).max())
    assert np.linalg.eigvalsh(A).min() > -1e-9 * np.abs(A).max()  # positive semi-definite


def test_diagonal_joint_is_cbush_with_its_warnings(tmp_path: Path) -> None:
    """The same joint fitted diagonal: two CBUSHes 21→101 (K3, K5), each written with a WARNING: the report
    marks their intervals unreliable (the coupling it leaves out)."""
    s = SAMPLE
    rep_p = tmp_path / "d.json"
    assert run("identify", s / "rotjoint_conn.uff", s / "rotjoint_free_a.uff", s / "rotjoint_free_b.uff", "--joint",
               "21:101", "-o", rep_p, "-q")[0] == 0
    text = export(rep_p, tmp_path / "d.bdf", "--units", "mm-t-s")
    model = read_bdf(tmp_path / "d.bdf")
    assert sorted(model.elements) == [213, 215] and all(e.nodes == [21, 101] for e in model.elements.values())
    rep = json.loads(rep_p.read_text())
    rot = next(c for c in rep["connections"] if "RY" in c["name"])
    assert rel(model.properties[215].Ki[4], rot["stiffness"]["value"] * 1e3) < HAND  # N·mm/rad
    assert text.count("interval not reliable") >= 4 and "DIAGNOSIS" in text


# ---------------------------------------------------------------------------------------------- statuses, IDs
def _edited(path: Path, tmp_path: Path, edit: Any) -> Path:
    rep = json.loads(path.read_text())
    edit(rep)
    out = tmp_path / f"edited_{path.name}"
    out.write_text(json.dumps(rep))
    return out


def test_weak_and_undetermined_values(reports: dict[str, Path], tmp_path: Path) -> None:
    def weak(rep: dict) -> None:
        rep["connections"][0]["warnings"].append("stiffness is weakly determined: its interval is wider than ±50% "
                                                 "of the estimate")

    text = export(_edited(reports["joined"], tmp_path, weak), tmp_path / "w.bdf")
    assert "WARNING stiffness is weakly determined" in text
    assert next(iter(read_bdf(tmp_path / "w.bdf").properties.values())).Ki[2] > 0  # written, loudly

    def zero(rep: dict) -> None:
        rep["connections"][0]["warnings"].append("stiffness is consistent with 0: its interval contains 0 (weakly "
                                                 "determined)")

    text = export(_edited(reports["joined"], tmp_path, zero), tmp_path / "z.bdf")
    prop = next(iter(read_bdf(tmp_path / "z.bdf").properties.values()))
    assert not any(prop.Ki) and prop.Bi[2] > 0 and "LEFT OUT K3" in text

    def nothing(rep: dict) -> None:
        c = rep["connections"][0]
        c["stiffness"]["std_error"] = None
        c["damping"]["ci"] = None

    target = tmp_path / "n.bdf"
    target.write_text("")
    code, _, err = run("export", _edited(reports["joined"], tmp_path, nothing), "-o", target)
    assert code == 2 and "nothing to export" in err and len(err.strip().splitlines()) == 1
    assert target.read_text() == ""  # not touched


def test_ids_and_grid_map(reports: dict[str, Path], tmp_path: Path) -> None:
    export(reports["bands"], tmp_path / "i.bdf", "--eid-start", 9001, "--pid-start", 501, "--tid-start", 7000,
           "--grid", "3=1003", "--grid", "19=1019")
    model = read_bdf(tmp_path / "i.bdf")
    assert sorted(model.elements) == [9001, 9002] and sorted(model.properties) == [501, 502]
    assert [model.elements[e].nodes for e in (9001, 9002)] == [[1003, None], [1019, None]]
    assert sorted(model.tables_d) == [7000, 7001, 7002, 7003]
    assert model.pbusht[501].k_tables[2] == 7000 and model.pbusht[501].b_tables[2] == 7001
    code, _, err = run("export", reports["bands"], "-o", tmp_path / "x.bdf", "--grid", "3")
    assert code == 2 and "NODE=GRID" in err


def test_python_api_is_the_cli(reports: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from frfid.export import load_report, nastran_deck, read_report

    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1800000000")
    cli = export(reports["joined"], tmp_path / "a.bdf", "--units", "in-lbf-s")
    assert nastran_deck(load_report(reports["joined"]), units="in-lbf-s") == cli
    rep = json.loads(reports["joined"].read_text())
    from_dict = nastran_deck(copy.deepcopy(rep), units="in-lbf-s")
    assert from_dict.split("\n", 3)[3] != "" and "CBUSH" in from_dict
    with pytest.raises(Exception, match="unknown units system 'cgs'"):
        nastran_deck(read_report(rep), units="cgs")


# ---------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("content, words", [
    ('{"a": 1}', "is not an frfid report"),
    ("not json at all", "is not a JSON file"),
    ('{"schema": "frfid.report/2", "connections": []}', "holds no connection"),
    ('{"schema": "frfid.report/2", "connections": [{"name": "1Z+"}]}', "without what an export needs"),
])
def test_bad_reports(tmp_path: Path, content: str, words: str) -> None:
    src = tmp_path / "bad.json"
    src.write_text(content)
    out = tmp_path / "out.bdf"
    code, stdout, err = run("export", src, "--to", "nastran", "-o", out)
    assert code == 2 and not out.exists() and stdout == ""
    (line,) = err.strip().splitlines()
    assert line.startswith(f"error: {src}: ") and words in line and "Traceback" not in err


def test_bad_options(reports: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "out.bdf"
    for args, words in ((("--units", "cgs"), "'cgs' is not one of"), (("--source", "bands"), "has no band values"),
                        (("--source", "fractional"), "is not a fractional-model report")):
        code, _, err = run("export", reports["joined"], "-o", out, *args)
        assert code == 2 and words in err and len(err.strip().splitlines()) == 1 and not out.exists()
    code, _, err = run("export", reports["joined"], "-o", tmp_path / "out.txt")
    assert code == 2 and "--to nastran, csv or json" in err
    code, _, err = run("export", reports["joint"], "-o", out, "--source", "constant", "--eid-start", 0)
    assert code == 2
    for target, words in ((reports["joined"], "is an input file"), (f"{tmp_path}/x.bdf/", "names a folder")):
        code, _, err = run("export", reports["joined"], "--to", "nastran", "-o", target)
        assert code == 2 and words in err and len(err.strip().splitlines()) == 1
    assert json.loads(reports["joined"].read_text())["schema"] == "frfid.report/2"  # the input untouched
    readme = tmp_path / "README.bdf"
    readme.write_text("my notes\n")
    code, _, err = run("export", reports["joined"], "-o", readme)
    assert code == 2 and "refusing to replace it" in err and readme.read_text() == "my notes\n"


def test_hysteretic_and_kdm_models(tmp_path: Path) -> None:
    """A hysteretic report: GE1 = η by default (the truth's k = 2e5 N/m within 1 %), B = ηk/(2πf) only with a
    frequency; a kdm report: K and B written, its mass term named in a WARNING (a CBUSH has no mass)."""
    s = SAMPLE
    files = [s / "mounts_conn.uff", s / "mounts_free.uff", "--ground", "3Z+", "--ground", "19Z+"]
    hy = tmp_path / "h.json"
    assert run("identify", *files, "--model", "hysteretic", "-o", hy, "-q")[0] == 0
    c = json.loads(hy.read_text())["connections"][0]
    export(hy, tmp_path / "h.bdf")
    prop = read_bdf(tmp_path / "h.bdf").properties[33]
    assert rel(prop.GEi[0], c["loss_factor"]["value"]) < 1e-9 and not prop.Bi
    assert rel(prop.Ki[2], c["stiffness"]["value"]) < 1e-9 and rel(prop.Ki[2], 2e5) < 0.01
    code, _, err = run("export", hy, "-o", tmp_path / "v.bdf", "--damping", "viscous")
    assert code == 2 and "--reference-frequency" in err
    export(hy, tmp_path / "v.bdf", "--damping", "viscous", "--reference-frequency", 50)
    prop = read_bdf(tmp_path / "v.bdf").properties[33]
    want = c["loss_factor"]["value"] * c["stiffness"]["value"] / (2 * math.pi * 50)
    assert rel(prop.Bi[2], want) < 1e-9 and not prop.GEi
    kdm = tmp_path / "m.json"
    assert run("identify", *files, "--model", "kdm", "-o", kdm, "-q")[0] == 0
    text = export(kdm, tmp_path / "m.bdf")
    assert "its mass term" in text and "is NOT in the CBUSH" in text.replace("\n$     ", " ")


def test_full_joint_with_bands_needs_the_constant(tmp_path: Path) -> None:
    """A DMIG cannot hold frequency-dependent values: a full joint's band report is refused (exit 2, nothing
    written) unless --source constant, whose DMIG holds the whole-band estimate."""
    s = SAMPLE
    rep_p = tmp_path / "b.json"
    assert run("identify", s / "rotjoint_conn.uff", s / "rotjoint_free_a.uff", s / "rotjoint_free_b.uff", "--joint",
               "21:101", "--joint-matrix", "full", "--bands", "octave", "-o", rep_p, "-q")[0] == 0
    out = tmp_path / "b.bdf"
    code, _, err = run("export", rep_p, "-o", out)
    assert code == 2 and "--source constant" in err and not out.exists()
    export(rep_p, out, "--source", "constant")
    rep = json.loads(rep_p.read_text())
    kz = next(e for e in rep["joints"][0]["entries"] if e["row"] == e["col"] == "Z")["stiffness"]["value"]
    assert rel(dmig_matrix(read_bdf(out), "FRFIDK")[((21, 3), (21, 3))], kz) < 1e-9 and rel(kz, 1e5) < 0.01


def test_full_joint_structural_damping_is_k4gg(reports: dict[str, Path], tmp_path: Path) -> None:
    """--damping structural on a viscous joint: the loss stiffness 2πf·D at the reference frequency in a K4GG
    matrix (truth d_z = 20 N·s/m, d_z,θ = 1 N·s/rad)."""
    text = export(reports["joint"], tmp_path / "s.bdf", "--damping", "structural", "--reference-frequency", 100)
    model = read_bdf(tmp_path / "s.bdf")
    assert set(model.dmig) == {"FRFIDK", "FRFIDK4"} and "K4GG = FRFIDK4" in text
    K4 = dmig_matrix(model, "FRFIDK4")
    by = {e["row"] + e["col"]: e for e in json.loads(reports["joint"].read_text())["joints"][0]["entries"]}
    w = 2 * math.pi * 100
    assert rel(K4[((21, 3), (21, 3))], w * by["ZZ"]["damping"]["value"]) < 1e-9
    assert rel(K4[((21, 3), (101, 5))], -w * by["ZRY"]["damping"]["value"]) < 1e-9
    assert rel(K4[((21, 3), (21, 3))], w * 20.0) < 0.01 and rel(K4[((21, 3), (21, 5))], w * 1.0) < 0.02
