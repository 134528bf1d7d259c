"""Rotational DOFs with their own units, multi-DOF joints (diagonal and full), in-situ identification.

Truth: two free–free steel bars (Z bending and RY per node) joined at 21–101 by a joint with k_z, k_θ and a
coupling k_zθ, with damping (:func:`frfid.simulate_joint.two_beam_joint`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from frfid.cli import main
from frfid.dof import DOF, parse_dof
from frfid.dofunits import factor_matrix
from frfid.engine import identify
from frfid.engine.insitu import identify_in_situ
from frfid.engine.joints import JointSpec
from frfid.errors import InputError
from frfid.simulate import Structure, add_noise, steel_bar, to_frfdata
from frfid.simulate_joint import JointedStructure, two_beam_joint
from frfid.units import INCH, LBF, make_units

F = np.arange(1, 401) * 1.0
"""Lines, Hz (a step UFF's 6-digit abscissa stores exactly)."""
JOINT = JointSpec.parse_joint("21:101")
ENTRY = {("Z", "Z"): "21Z+:101Z+", ("RY", "RY"): "21RY+:101RY+", ("Z", "RY"): "21Z+/21RY+:101Z+/101RY+"}


def states(case, noise: float = 0.0, seed: int = 0, drop: tuple[str, ...] = (), f: np.ndarray = F):
    """Assembled state, and the two bars each alone, as FRFData (SI)."""
    m = [d for d in case.measured if d.name not in drop]
    ma = [d for d in m if d.node in case.side_a]
    mb = [d for d in m if d.node in case.side_b]
    H = [case.assembled.receptance(f, m), case.free_a.receptance(f, ma), case.free_b.receptance(f, mb)]
    if noise:
        rng = np.random.default_rng(seed)
        H = [add_noise(h, noise, rng) for h in H]
    return (to_frfdata(f, H[0], m, source="assembled"), to_frfdata(f, H[1], ma, source="bar A"),
            to_frfdata(f, H[2], mb, source="bar B"))


def run(*args: object) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)
    return r.exit_code, r.stdout, r.stderr


def check_truth(result, case, tol: float) -> None:
    for (row, col), (k, d) in case.truth().items():
        if k == 0 and (row, col) not in ((r, r) for r in case.directions):
            continue
        cr = result[ENTRY[(row, col)]]
        for name, true in (("stiffness", k), ("damping", d)):
            est = cr[name]
            assert abs(est.value - true) <= tol * abs(true), (cr.name, name, est.value, true)
            # exact data: the standard error is round-off too (measured ≤ 1e-13 of the value); a disjunction
            # "interval holds the truth or the error is round-off" accepted any interval
            assert est.std_error <= 1e-9 * abs(true), (cr.name, name, est.std_error, true)


# ---------------------------------------------------------------------- units per DOF
def test_entry_units_follow_dof_kinds() -> None:
    u = make_units("in", "lbf", "receptance")
    dofs = [parse_dof("1Z+"), parse_dof("1RY+")]
    fac, problems = factor_matrix(u, dofs, dofs, "receptance")
    assert not problems
    assert fac[0, 0] == pytest.approx(INCH / LBF, rel=1e-15)       # in/lbf
    assert fac[1, 0] == pytest.approx(1 / LBF, rel=1e-15)          # rad/lbf
    assert fac[0, 1] == pytest.approx(INCH / (LBF * INCH), rel=1e-15)  # in/(lbf·in)
    assert fac[1, 1] == pytest.approx(1 / (LBF * INCH), rel=1e-15)  # rad/(lbf·in)
    acc = make_units("g", "N", "accelerance")
    fac, problems = factor_matrix(acc, dofs[1:], dofs[:1], "accelerance")  # rad/s² over N: no length needed
    assert not problems and fac[0, 0] == 1.0


def _write_uff(path: Path, f: np.ndarray, H: np.ndarray, dofs: list[DOF], labels, inch_164: bool = False) -> None:
    """A UFF58 file written with pyuff directly (frfid's writer not involved), one record per entry; with
    ``inch_164`` a dataset 164 (in, lbf) first."""
    import pyuff

    sets = [pyuff.prepare_164(units_code=7, units_description="IN: Inch (pound f)", temp_mode=1, length=1 / INCH,
                              force=1 / LBF, temp=1.0, temp_offset=273.15)] if inch_164 else []
    for i, r in enumerate(dofs):
        for j, c in enumerate(dofs):
            resp, exc = labels(r, c)
            sets.append(pyuff.prepare_58(func_type=4, rsp_node=r.node, rsp_dir=r.code, ref_node=c.node,
                                         ref_dir=c.code, data=H[:, i, j], x=f, abscissa_spacing=1,
                                         abscissa_spec_data_type=18, abscissa_axis_units_lab="Hz",
                                         ordinate_spec_data_type=8, ordinate_axis_units_lab=resp,
                                         orddenom_spec_data_type=13, orddenom_axis_units_lab=exc, binary=0,
                                         id1="test", id2="NONE", id3="NONE", id4="NONE", id5="NONE"))
    pyuff.UFF(str(path)).write_sets(sets, mode="add")


@pytest.fixture(scope="module")
def mixed_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """A bar with a grounded rotational spring at 3RY+ (5000 N·m/rad) and a translational one at 1Z+, stored
    in inches, pound-force, inch-pound-force and degrees, labelled per record."""
    d = tmp_path_factory.mktemp("mixed")
    s = Structure([steel_bar(1, n_elements=10)]).ground("3RY+", 5e3, 1.0).ground("1Z+", 1e5, 5.0)
    f = np.arange(2, 402) * 1.0
    dofs = [parse_dof(x) for x in ("1Z+", "3Z+", "3RY+", "6RY+")]
    deg = math.pi / 180
    unit = {"translation": ("in", "lbf", INCH, LBF), "rotation": ("deg", "lbf*in", deg, LBF * INCH)}

    def kind(x: DOF) -> str:
        return "rotation" if x.direction.startswith("R") else "translation"

    def labels(r: DOF, c: DOF) -> tuple[str, str]:
        return unit[kind(r)][0], unit[kind(c)][1]

    scale = np.array([[unit[kind(r)][2] / unit[kind(c)][3] for c in dofs] for r in dofs])
    out: dict[str, object] = {"scale": scale, "f": f, "dofs": dofs}
    for name, st in (("conn", s), ("free", s.without_connections())):
        H = st.receptance(f, dofs)
        _write_uff(d / f"{name}.uff", f, H / scale, dofs, labels)
        out[name] = d / f"{name}.uff"
        out[name + "_H"] = H
    return out


def test_mixed_non_si_file_converts_per_entry(mixed_files) -> None:
    from frfid.io import read

    data = read(mixed_files["conn"])
    assert data.units.angle == "deg"
    np.testing.assert_allclose(data.values, mixed_files["conn_H"], rtol=1e-10)


def test_units_from_dataset_164_at_rotational_dofs(tmp_path: Path) -> None:
    """No unit labels: dataset 164 (in, lbf) and the standard's exponents make rotations radians and a force at a
    rotational DOF a moment in lbf·in."""
    from frfid.io import read

    s = Structure([steel_bar(1, n_elements=6)])
    f = np.arange(2, 52) * 1.0
    dofs = [parse_dof("3Z+"), parse_dof("3RY+")]
    H = s.receptance(f, dofs)
    scale = factor_matrix(make_units("in", "lbf", "receptance"), dofs, dofs, "receptance")[0]
    _write_uff(tmp_path / "u164.uff", f, H / scale, dofs, lambda r, c: ("NONE", "NONE"), inch_164=True)
    data = read(tmp_path / "u164.uff")
    assert data.units.known and data.units.length == "in"
    np.testing.assert_allclose(data.values, H, rtol=1e-10)


def test_rotational_spring_reported_in_moment_per_radian(mixed_files) -> None:
    code, out, err = run("identify", mixed_files["conn"], mixed_files["free"], "--ground", "3RY+", "--ground",
                         "1Z+", "--format", "json")
    assert code == 0, err
    rep = json.loads(out)
    rot, trans = rep["connections"]
    assert rot["units"]["stiffness"] == "N·m/rad" and rot["units"]["damping"] == "N·m·s/rad"
    assert trans["units"]["stiffness"] == "N/m"
    assert rot["stiffness"]["value"] == pytest.approx(5e3, rel=1e-6)
    assert trans["stiffness"]["value"] == pytest.approx(1e5, rel=1e-6)
    code, out, _ = run("identify", mixed_files["conn"], mixed_files["free"], "--ground", "3RY+", "--ground", "1Z+",
                       "--units", "file", "--format", "json")
    rot = json.loads(out)["connections"][0]
    assert rot["units"]["stiffness"] == "lbf·in/deg"
    assert rot["stiffness"]["value"] == pytest.approx(5e3 * (math.pi / 180) / (LBF * INCH), rel=1e-6)



def test_per_line_csv_names_each_rows_unit(mixed_files, tmp_path: Path) -> None:
    """Rotational and translational connections in one per-line CSV: each row says its unit, and the values are
    in it (N·m/rad for 3RY+, N/m for 1Z+); a translational-only table keeps the units in its header."""
    import csv

    out = tmp_path / "lines.csv"
    code, _, err = run("identify", mixed_files["conn"], mixed_files["free"], "--ground", "3RY+", "--ground", "1Z+",
                       "--csv", out, "-q")
    assert code == 0, err
    rows = list(csv.DictReader(out.open()))
    assert "stiffness_unit" in rows[0] and "stiffness [N/m]" not in rows[0]
    by = {r["connection"]: r for r in rows if r["used"] == "1"}
    assert by["3RY+"]["stiffness_unit"] == "N·m/rad" and by["3RY+"]["damping_unit"] == "N·m·s/rad"
    assert by["1Z+"]["stiffness_unit"] == "N/m"
    assert float(by["3RY+"]["stiffness"]) == pytest.approx(5e3, rel=1e-4)
    assert float(by["1Z+"]["stiffness"]) == pytest.approx(1e5, rel=1e-4)
    code, _, err = run("identify", mixed_files["conn"], mixed_files["free"], "--ground", "1Z+", "--csv", out, "-q")
    assert code == 0, err
    head = out.read_text().splitlines()[0]
    assert head.startswith("frequency [Hz],connection,stiffness [N/m],damping [N s/m]") and "unit" not in head

def test_info_shows_each_dof_kind_and_units(mixed_files) -> None:
    code, out, _ = run("info", mixed_files["conn"], "--json")
    assert code == 0
    units = {d["dof"]: d for d in json.loads(out)["dof_units"]}
    assert units["3RY+"]["kind"] == "rotation" and units["3RY+"]["response"] == "deg"
    assert units["3RY+"]["excitation"] == "lbf·in"
    assert units["1Z+"] == {"dof": "1Z+", "kind": "translation", "response": "in", "excitation": "lbf"}


@pytest.mark.parametrize("target", ["out.uff", "out.h5"])
def test_convert_round_trips_rotational_dofs(mixed_files, tmp_path: Path, target: str) -> None:
    from frfid.io import read

    code, _, err = run("convert", mixed_files["conn"], tmp_path / target)
    assert code == 0, err
    back, orig = read(tmp_path / target), read(mixed_files["conn"])
    assert back.units.angle == "deg"
    np.testing.assert_allclose(back.values, orig.values, rtol=1e-11)
    code, _, err = run("convert", tmp_path / target, tmp_path / ("again" + Path(target).suffix))
    assert code == 0, err
    np.testing.assert_allclose(read(tmp_path / ("again" + Path(target).suffix)).values, orig.values, rtol=1e-11)


def test_rotational_record_with_translational_label_is_refused(tmp_path: Path) -> None:
    s = Structure([steel_bar(1, n_elements=6)])
    f = np.arange(2, 52) * 1.0
    dofs = [parse_dof("3Z+"), parse_dof("3RY+")]
    _write_uff(tmp_path / "bad.uff", f, s.receptance(f, dofs), dofs, lambda r, c: ("in", "lbf"))
    code, _, err = run("info", tmp_path / "bad.uff")
    assert code == 2
    assert "do not fit its DOFs" in err


# ---------------------------------------------------------------------- joints, standard method
@pytest.mark.parametrize("matrix", ["diagonal", "full"])
def test_joint_exact(matrix: str) -> None:
    case = two_beam_joint() if matrix == "full" else two_beam_joint(k_ztheta=0.0, d_ztheta=0.0)
    conn, fa, fb = states(case)
    r = identify(conn, [fa, fb], JOINT.connections(("Z", "RY"), matrix))
    check_truth(r, case, 1e-6)
    assert r["21RY+:101RY+"].to_dict()["parameters"]["stiffness"]["unit"] == "N·m/rad"


def test_joint_report_units_matrices_and_covariance(tmp_path: Path) -> None:
    from frfid.io import write

    case = two_beam_joint()
    for x, name in zip(states(case, 0.02, 3), ("conn", "fa", "fb"), strict=True):
        write(x, tmp_path / f"{name}.h5")
    code, out, err = run("identify", tmp_path / "conn.h5", tmp_path / "fa.h5", tmp_path / "fb.h5", "--joint",
                         "21:101:Z,RY", "--joint-matrix", "full", "--format", "json")
    assert code == 0, err
    rep = json.loads(out)
    (jt,) = rep["joints"]
    assert jt["directions"] == ["Z", "RY"] and jt["matrix"] == "full"
    assert jt["matrices"]["stiffness"]["unit"] == [["N/m", "N/rad"], ["N/rad", "N·m/rad"]]
    assert jt["matrices"]["damping"]["unit"][0][1] == "N·s/rad"
    K = np.array(jt["matrices"]["stiffness"]["value"])
    assert np.allclose(K, K.T) and np.allclose(K, case.K, rtol=0.05)
    cov = np.array(jt["covariance"]["matrix"])
    assert cov.shape == (6, 6) and np.allclose(cov, cov.T, rtol=1e-9, atol=0)
    assert np.linalg.eigvalsh(cov / np.sqrt(np.outer(np.diag(cov), np.diag(cov)))).min() > -1e-9
    se = {f"{e['connection']}.{p}": e[p]["std_error"] for e in jt["entries"] for p in ("stiffness", "damping")}
    for i, name in enumerate(jt["covariance"]["parameters"]):
        assert math.sqrt(cov[i, i]) == pytest.approx(se[name], rel=1e-9)
    assert any(abs(cov[i, j]) > 0 for i in range(6) for j in range(6) if i != j)  # coupled entries correlate


def test_grounded_multi_dof_joint() -> None:
    bar = steel_bar(1, n_elements=10)
    K, C = np.array([[2e5, 3e3], [3e3, 1.5e3]]), np.array([[30.0, 0.4], [0.4, 0.3]])
    s = JointedStructure([bar]).joint(11, None, ("Z", "RY"), K, C)
    dofs = ["1Z+", "1RY+", "11Z+", "11RY+", "6Z+"]
    conn = to_frfdata(F, s.receptance(F, dofs), dofs)
    free = to_frfdata(F, s.without_connections().receptance(F, dofs), dofs)
    spec = JointSpec.parse_ground("11:Z,RY")
    r = identify(conn, free, spec.connections(("Z", "RY"), "full"))
    for name, k, d, unit in (("11Z+", 2e5, 30.0, "N/m"), ("11RY+", 1.5e3, 0.3, "N·m/rad"),
                             ("11Z+/11RY+", 3e3, 0.4, "N/rad")):
        assert r[name]["stiffness"].value == pytest.approx(k, rel=1e-6)
        assert r[name]["damping"].value == pytest.approx(d, rel=1e-6)
        assert r[name].to_dict()["parameters"]["stiffness"]["unit"] == unit


def test_joint_direction_not_measured_is_refused(tmp_path: Path) -> None:
    from frfid.io import write

    case = two_beam_joint()
    for x, name in zip(states(case), ("conn", "fa", "fb"), strict=True):
        write(x, tmp_path / f"{name}.h5")
    code, _, err = run("identify", tmp_path / "conn.h5", tmp_path / "fa.h5", tmp_path / "fb.h5", "--joint",
                       "21:101:Z,RX")
    assert code == 2 and "21RX+" in err and "not measured" in err
    code, _, err = run("identify", tmp_path / "conn.h5", tmp_path / "fa.h5", "--joint", "21:101:Q")
    assert code == 2 and "not a direction" in err


# ---------------------------------------------------------------------- in situ
@pytest.mark.parametrize("matrix", ["diagonal", "full"])
def test_in_situ_exact(matrix: str) -> None:
    case = two_beam_joint() if matrix == "full" else two_beam_joint(k_ztheta=0.0, d_ztheta=0.0)
    conn, _, _ = states(case)
    r = identify_in_situ(conn, JOINT.connections(("Z", "RY"), matrix), side_a=case.side_a, side_b=case.side_b)
    check_truth(r, case, 1e-6)
    assert r.diagnostics["in_situ"]["away_from_joint"]["rms_ratio"] < 1e-8
    # no free state to couple: the FRF-level check says it did not run (it once coupled the assembled state
    # with the joint and called an exact result 500× the noise)
    assert r.diagnostics["frf_check"]["skipped"].startswith("in-situ")
    assert not r.diagnostics["frf_check"]["entries"] and not any("do not reproduce" in w for w in r.warnings)


def test_in_situ_cli_full(tmp_path: Path) -> None:
    from frfid.io import write

    case = two_beam_joint()
    write(states(case)[0], tmp_path / "assembled.uff")
    code, out, err = run("identify", tmp_path / "assembled.uff", "--in-situ", "--joint", "21:101", "--joint-matrix",
                         "full", "--side-a", "1,11", "--side-b", "111,121", "--format", "json")
    assert code == 0, err
    jt = json.loads(out)["joints"][0]
    assert np.allclose(jt["matrices"]["stiffness"]["value"], case.K, rtol=1e-6)
    assert np.allclose(jt["matrices"]["damping"]["value"], case.C, rtol=1e-6)
    code, _, err = run("identify", tmp_path / "assembled.uff", tmp_path / "assembled.uff", "--in-situ", "--joint",
                       "21:101")
    assert code == 2 and "no free-state file" in err


@pytest.mark.parametrize("noise", [0.0, 0.02])
def test_in_situ_refuses_when_the_joint_rotation_is_not_measured(noise: float) -> None:
    case = two_beam_joint()
    conn, _, _ = states(case, noise, seed=5, drop=("21RY+", "101RY+"))
    with pytest.raises(InputError, match="in-situ condition violated"):
        identify_in_situ(conn, JOINT.connections(("Z",), "diagonal"), side_a=case.side_a, side_b=case.side_b)


def test_in_situ_refuses_a_direction_measured_at_one_joint_node_only() -> None:
    case = two_beam_joint()
    conn, _, _ = states(case, drop=("101RY+",))
    with pytest.raises(InputError, match="21RY\\+ measured but 101RY\\+ not"):
        identify_in_situ(conn, JOINT.connections(("Z",), "diagonal"), side_a=case.side_a, side_b=case.side_b)


def test_in_situ_warns_about_coupling_a_diagonal_joint_leaves_out() -> None:
    case = two_beam_joint()
    conn, _, _ = states(case, 0.02, seed=2)
    r = identify_in_situ(conn, JOINT.connections(("Z", "RY"), "diagonal"), side_a=case.side_a, side_b=case.side_b)
    assert any("--joint-matrix full" in w for w in r.warnings)


def test_in_situ_refuses_grounded_connections() -> None:
    case = two_beam_joint()
    conn, _, _ = states(case)
    from frfid.engine import Connection

    with pytest.raises(InputError, match="free state"):
        identify_in_situ(conn, [Connection.ground("21Z+")])


# ---------------------------------------------------------------------- coverage at 2 % noise
def coverage(n: int, f: np.ndarray) -> tuple[dict[str, tuple[float, int]], dict[str, tuple[float, int]]]:
    """Pooled 95 % interval coverage of every joint entry (k and d of k_z, k_θ, k_zθ) per method over ``n``
    datasets with 2 % complex noise on every FRF of every state, and that of the intervals shrunk to half their
    width: ``{method: (coverage, intervals)}`` each."""
    case = two_beam_joint()
    diag_case = two_beam_joint(k_ztheta=0.0, d_ztheta=0.0)
    hits: dict[str, list[bool]] = {"diagonal": [], "full": [], "in-situ": []}
    half: dict[str, list[bool]] = {m: [] for m in hits}
    for seed in range(n):
        for method, c in (("diagonal", diag_case), ("full", case), ("in-situ", case)):
            conn, fa, fb = states(c, 0.02, seed=10_000 + seed, f=f)
            matrix = "diagonal" if method == "diagonal" else "full"
            conns = JOINT.connections(("Z", "RY"), matrix)
            r = (identify_in_situ(conn, conns, side_a=c.side_a, side_b=c.side_b) if method == "in-situ"
                 else identify(conn, [fa, fb], conns))
            for (row, col), (k, d) in c.truth().items():
                if matrix == "diagonal" and row != col:
                    continue
                cr = r[ENTRY[(row, col)]]
                for est, true in ((cr["stiffness"], k), (cr["damping"], d)):
                    hits[method].append(est.contains(true))
                    half[method].append(abs(true - 0.5 * (est.ci[0] + est.ci[1])) <= 0.25 * (est.ci[1] - est.ci[0]))
    return ({m: (float(np.mean(v)), len(v)) for m, v in hits.items()},
            {m: (float(np.mean(v)), len(v)) for m, v in half.items()})


def test_coverage_small() -> None:
    """A quick version in the normal suite: 12 datasets × (4 or 6) parameters per method, pooled (the intervals
    of one dataset taken as independent), in the two-sided binomial ranges at both widths."""
    from tests.coverage_checks import interval_failures

    failures = interval_failures(*coverage(12, np.arange(1, 151) * (400.0 / 150)))
    assert not failures, "; ".join(failures)


@pytest.mark.slow
def test_coverage_200() -> None:
    """Pooled coverage over 200 datasets for each method, two-sided binomial at both widths (the issue's floor was
    92–98 %)."""
    from tests.coverage_checks import interval_failures

    failures = interval_failures(*coverage(200, F))
    assert not failures, "; ".join(failures)


# ---------------------------------------------------------------------- sample data
def test_sample_rotational_joint() -> None:
    """sample_data/rotjoint_*: the truth of sample_data/README.md, in SI and in the file's in/lbf/rad units."""
    root = Path(__file__).resolve().parents[1] / "sample_data"
    truth = {"Z.Z": (1e5, 20.0, "N/m"), "RY.RY": (2e3, 0.5, "N·m/rad"), "Z.RY": (5e3, 1.0, "N/rad")}
    for extra in ([str(root / "rotjoint_free_a.uff"), str(root / "rotjoint_free_b.uff")],
                  ["--in-situ", "--side-a", "11", "--side-b", "111"]):
        code, out, err = run("identify", root / "rotjoint_conn.uff", *extra, "--joint", "21:101", "--joint-matrix",
                             "full", "--format", "json")
        assert code == 0, err
        for e in json.loads(out)["joints"][0]["entries"]:
            k, d, unit = truth[f"{e['row']}.{e['col']}"]
            assert e["stiffness"]["value"] == pytest.approx(k, rel=0.01) and e["stiffness"]["unit"] == unit
            assert e["damping"]["value"] == pytest.approx(d, rel=0.03)
    code, out, _ = run("identify", root / "rotjoint_conn.uff", "--in-situ", "--joint", "21:101", "--joint-matrix",
                       "full", "--side-a", "11", "--side-b", "111", "--units", "file", "--format", "json")
    ent = {f"{e['row']}.{e['col']}": e for e in json.loads(out)["joints"][0]["entries"]}
    assert ent["RY.RY"]["stiffness"]["unit"] == "lbf·in/rad"
    assert ent["RY.RY"]["stiffness"]["value"] == pytest.approx(2e3 / (LBF * INCH), rel=0.01)
    assert ent["Z.RY"]["stiffness"]["unit"] == "lbf/rad"
    assert ent["Z.RY"]["stiffness"]["value"] == pytest.approx(5e3 / LBF, rel=0.01)


def test_batch_in_situ_takes_one_file_per_line() -> None:
    root = Path(__file__).resolve().parents[1] / "sample_data"
    r = CliRunner().invoke(main, ["batch", "-", "--in-situ", "--joint", "21:101", "--side-a", "11", "--side-b", "111"],
                           input=f"{root / 'rotjoint_conn.uff'}\n{root / 'rotjoint_conn.uff'} extra.uff\n")
    first, second = (json.loads(line) for line in r.stdout.splitlines())
    assert first["connections"][0]["stiffness"]["value"] == pytest.approx(1e5, rel=0.01)
    assert "one file" in second["error"] and r.exit_code == 2


def test_check_file_with_a_full_joint(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[1] / "sample_data"
    toml = tmp_path / "lab.toml"
    toml.write_text(f"""
[[dataset]]
name = "rotjoint"
connected = "{root / 'rotjoint_conn.uff'}"
free = ["{root / 'rotjoint_free_a.uff'}", "{root / 'rotjoint_free_b.uff'}"]
joint = "21:101"
joint_matrix = "full"
[dataset.expect]
"21RY+:101RY+.k" = [1.95e3, 2.05e3]
"21Z+/21RY+:101Z+/101RY+.k" = [4.8e3, 5.2e3]
""", encoding="utf-8")
    code, out, err = run("check", toml)
    assert code == 0, out + err
    assert "N·m/rad" in out and "N/rad" in out


@pytest.mark.parametrize("noise", [0.0, 0.02])
def test_diagonal_joint_warns_about_coupling_it_leaves_out(tmp_path: Path, noise: float) -> None:
    from frfid.io import write

    for truth, coupled in ((two_beam_joint(), True), (two_beam_joint(k_ztheta=0.0, d_ztheta=0.0), False)):
        for x, name in zip(states(truth, noise, seed=1), ("conn", "fa", "fb"), strict=True):
            write(x, tmp_path / f"{name}.h5")
        code, out, err = run("identify", tmp_path / "conn.h5", tmp_path / "fa.h5", tmp_path / "fb.h5", "--joint",
                             "21:101", "--format", "json")
        assert code == 0, err
        rep = json.loads(out)
        diagnosis = rep["diagnosis"] or {}
        warned = any("--joint-matrix full" in w for w in [*rep["warnings"], *diagnosis.get("explains", [])])
        assert (diagnosis.get("cause") == "coupling_missing") == coupled  # said first, as the cause
        assert warned == coupled, (noise, coupled)
