"""Geometry readers for virtual points: UFF 2411/2420 (written by pyuff here), 15/18 (a Testlab export), CSV and
TOML channel tables, HDF5 /geometry; every format gives the same VP FRFs as the bench's own geometry; bad
geometry is refused naming the file and the record."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from frfid.errors import InputError
from frfid.io.geometry import read_geometry
from frfid.io.geometry_table import table_csv
from frfid.io.geometry_uff import uff_geometry_sets
from frfid.simulate3d import bushing_bench
from frfid.vpt import transform

F = np.linspace(20.0, 800.0, 12)
TESTLAB = "/work/shared/data/vendor-uff/testlab_161_164_18_15_82.uff"


@pytest.fixture(scope="module")
def case():
    b = bushing_bench()
    data = b.measure(F, ["free_a"])["free_a"]
    return b, data, transform(data, b.geometry(), consistency=False).data.values


def _uff_with_geometry(path, data, geometry, nodes, mm: bool = False) -> None:
    """The FRFs (frfid's writer) after a geometry block written by pyuff directly (optionally in mm, with its
    own dataset 164)."""
    import pyuff

    from frfid.io import write

    write(data, path)
    frf = path.read_bytes()
    sets = uff_geometry_sets(geometry, nodes)
    if mm:
        for s in sets:
            if s["type"] == 2411:
                for k in ("x", "y", "z"):
                    s[k] = np.asarray(s[k]) * 1000.0
        sets.insert(0, pyuff.prepare_164(units_code=9, units_description="mm", temp_mode=1, length=1000.0,
                                         force=1.0, temp=1.0, temp_offset=273.15))
    geo = path.with_suffix(".geo")
    pyuff.UFF(str(geo)).write_sets(sets, mode="add")
    path.write_bytes(geo.read_bytes() + (b"" if mm else frf))


def _with_vps(geometry, b):
    """The bench's virtual points (they are not part of a UFF file) on a UFF-read geometry."""
    geometry.virtual_points = b.geometry().virtual_points
    return geometry


def test_uff_2411_2420_round_trip(tmp_path, case) -> None:
    b, data, vp_ref = case
    geo = b.geometry()
    nodes = sorted({d.node for d in data.responses})
    p = tmp_path / "free_a.uff"
    _uff_with_geometry(p, data, geo, nodes)
    g = read_geometry(p)
    assert sorted(g.nodes) == nodes
    rotated = g.systems[1102].axes
    assert np.allclose(rotated, geo.systems[1102].axes, atol=1e-15)
    assert np.allclose(g.nodes[102].position, geo.nodes[102].position, atol=1e-15)
    g.channels = {k: v for k, v in geo.channels.items() if k[0] == "impact"}  # impacts from the bench
    r = transform(data, _with_vps(g, b), consistency=False)
    assert np.abs(r.data.values - vp_ref).max() < 1e-12 * np.abs(vp_ref).max()
    from frfid.io import read

    back = read(p)  # the FRF reader skips the geometry datasets (with a notice)
    assert back.values.shape == data.values.shape
    assert any("2411" in n for n in back.notices)


def test_uff_164_converts_coordinates(tmp_path, case) -> None:
    b, _, _ = case
    p = tmp_path / "geo_mm.uff"
    _uff_with_geometry(p, case[1], b.geometry(), [101, 102, 103], mm=True)
    g = read_geometry(p)
    assert np.allclose(g.nodes[103].position, [-0.030, 0.005, -0.020], atol=1e-15)


def test_uff_15_18_testlab_export() -> None:
    """A Simcenter Testlab export: nodes in dataset 15, each with its own dataset-18 system (origin, +X point,
    +XZ point): node 7 at (−1.75, 0, 0.1), its X axis along global +Z (from the file's numbers)."""
    g = read_geometry(TESTLAB)
    assert len(g.nodes) == 36
    n7 = g.nodes[7]
    assert np.allclose(n7.position, [-1.75, 0.0, 0.1])
    assert n7.disp_cs == 7
    assert np.allclose(g.direction(n7, "X"), [0, 0, 1], atol=1e-6)
    axes = g.systems[7].axes
    assert np.allclose(axes @ axes.T, np.eye(3), atol=1e-12) and np.linalg.det(axes) > 0


def test_csv_table_in_mm_gives_the_same_vp_frfs(tmp_path, case) -> None:
    b, data, vp_ref = case
    text = table_csv(b.geometry(), list(data.responses), list(data.references), unit="mm")
    p = tmp_path / "channels.csv"
    p.write_text(text)
    g = read_geometry(p)
    assert g.virtual_points[0].members is not None and 116 in g.virtual_points[0].members
    r = transform(data, g, consistency=False)
    assert np.abs(r.data.values - vp_ref).max() < 1e-10 * np.abs(vp_ref).max()


def test_toml_table_with_triaxial_axes(tmp_path, case) -> None:
    b, data, vp_ref = case
    geo = b.geometry()
    lines = ['unit = "mm"', "[[virtual_point]]", "node = 100", "position = [0, 0, 0]", "radius = 60"]
    for s in b.sensors[:3]:
        ax = ", ".join("[" + ", ".join(f"{v:.17g}" for v in row) + "]" for row in s.axes)
        lines += ["[[sensor]]", f"node = {s.node}", f"position = [{', '.join(f'{v * 1e3:.17g}' for v in s.position)}]",
                  f"axes = [{ax}]"]
    for d in data.references:
        ch = geo.channel(d, "impact")
        lines += ["[[channel]]", 'kind = "impact"', f"node = {d.node}", f'direction = "{d.direction}"',
                  f"position = [{', '.join(f'{v * 1e3:.17g}' for v in ch.position)}]"]
    p = tmp_path / "channels.toml"
    p.write_text("\n".join(lines) + "\n")
    r = transform(data, read_geometry(p), consistency=False)  # assigned by the 60 mm radius
    assert np.abs(r.data.values - vp_ref).max() < 1e-10 * np.abs(vp_ref).max()


def test_hdf5_geometry_round_trip(tmp_path, case) -> None:
    import h5py

    from frfid.io.geometry_h5 import write_geometry_h5

    b, data, vp_ref = case
    csv_path = tmp_path / "c.csv"
    csv_path.write_text(table_csv(b.geometry(), list(data.responses), list(data.references)))
    g = read_geometry(csv_path)
    g.virtual_points = [type(v)(v.node, v.position, 0.06) for v in g.virtual_points]  # HDF5 stores radii
    p = tmp_path / "geo.h5"
    with h5py.File(p, "w") as f:
        write_geometry_h5(g, f.create_group("geometry"))
    r = transform(data, read_geometry(p), consistency=False)
    assert np.abs(r.data.values - vp_ref).max() < 1e-12 * np.abs(vp_ref).max()


@pytest.mark.parametrize(("row", "message"), [
    ("sensor,101,X,0,0,0,0,0,0,,,,", "row 3: direction vector has zero length"),
    ("sensor,101,X,0,0,0,,,,,,,,1,0,0,0,2,0,0,0,1", "row 3: axes are not orthonormal"),
    ("sensor,101,X,0,0,0,,,,,,,,1,0,0,0,-1,0,0,0,1", "row 3: axes form a left-handed system"),
    ("probe,101,X,0,0,0,1,0,0,,,,", "row 3: kind 'probe' is not sensor, impact or vp"),
    ("sensor,101,W,0,0,0,1,0,0,,,,", "row 3: direction 'W' is not X, Y, Z"),
    ("sensor,101,X,0,a,0,1,0,0,,,,", "row 3: coordinate 'a' is not a number"),
    ("sensor,101,X,0,0,0,1,0,0,,,,furlong", "row 3: length unit 'furlong' not recognised"),
])
def test_bad_table_rows_named(tmp_path, row, message) -> None:
    header = "kind,node,direction,x,y,z,dx,dy,dz,vp,radius,members,unit,xx,xy,xz,yx,yy,yz,zx,zy,zz"
    p = tmp_path / "bad.csv"
    p.write_text(f"{header}\nvp,100,,0,0,0,,,,,0.1,,\n{row}\n")
    with pytest.raises(InputError, match=message) as exc:
        read_geometry(p)
    assert exc.value.path == str(p)


def test_uff_node_in_undefined_system_named(tmp_path, case) -> None:
    import pyuff

    p = tmp_path / "bad.uff"
    pyuff.UFF(str(p)).write_sets([pyuff.prepare_2411(node_nums=np.array([7]), def_cs=np.array([0]),
                                                     disp_cs=np.array([3]), color=np.array([8]), x=np.array([0.0]),
                                                     y=np.array([0.0]), z=np.array([0.0]))], mode="add")
    with pytest.raises(InputError, match=r"dataset 1 \(2411\): node 7 measures in coordinate system 3, which the "
                                         "file does not define") as exc:
        read_geometry(p)
    assert exc.value.path == str(p)


def test_uff_non_orthonormal_system_named(tmp_path) -> None:
    import pyuff

    p = tmp_path / "bad.uff"
    m = np.array([[1.0, 0, 0], [0, 1.1, 0], [0, 0, 1], [0, 0, 0]])
    pyuff.UFF(str(p)).write_sets([pyuff.prepare_2420(Part_UID=1, Part_Name="x", CS_sys_labels=[4], CS_types=[0],
                                                     CS_colors=[8], CS_names=["c"], CS_matrices=[m])], mode="add")
    with pytest.raises(InputError, match=r"dataset 1 \(2420\), coordinate system 4: axes are not orthonormal"):
        read_geometry(p)


def test_uff_without_nodes_refused() -> None:
    with pytest.raises(InputError, match="no node dataset"):
        read_geometry("sample_data/joined_conn.uff")


def test_vpt_command_writes_uff_and_json(tmp_path, case) -> None:
    import json

    from frfid.io import read, write
    from frfid.vpt.command import vpt_command

    b, data, vp_ref = case
    meas = tmp_path / "free_a.h5"
    write(data, meas)
    table = tmp_path / "c.csv"
    table.write_text(table_csv(b.geometry(), list(data.responses), list(data.references), unit="mm"))
    out, js = tmp_path / "vp.uff", tmp_path / "vp.json"
    r = CliRunner().invoke(vpt_command, [str(meas), "-g", str(table), "-o", str(out), "--json", str(js),
                                         "--noise", "relative:0.01"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    assert "VP 100 sensors: 9 channels → X Y Z RX RY RZ" in r.output
    back = read(out)
    assert np.abs(back.values - vp_ref).max() < 1e-10 * np.abs(vp_ref).max()
    doc = json.loads(js.read_text())
    assert doc["runs"][0]["consistency"]["sensors"]["100"]["overall_median"] > 1 - 1e-12


def test_vpt_command_bad_geometry_exit_2(tmp_path, case) -> None:
    from frfid.cli import FrfidGroup
    from frfid.io import write
    from frfid.vpt.command import vpt_command

    _, data, _ = case
    meas = tmp_path / "m.h5"
    write(data, meas)
    bad = tmp_path / "g.csv"
    bad.write_text("kind,node,x,y,z\nvp,100,0,0,0\n")
    group = FrfidGroup(commands={"vpt": vpt_command})
    out = tmp_path / "vp.h5"
    r = CliRunner().invoke(group, ["vpt", str(meas), "-g", str(bad), "-o", str(out)])
    assert r.exit_code == 2
    assert f"{meas}: sensor 101X+ has no geometry" in r.stderr
    assert "Traceback" not in r.stderr and not out.exists()


def test_find_geometry_none_or_the_nodes(tmp_path) -> None:
    from frfid.io.geometry import find_geometry

    assert find_geometry("sample_data/joined_conn.uff") is None      # FRFs only
    assert find_geometry("sample_data/paper_conn.h5") is None        # HDF5 without /geometry
    g = find_geometry("sample_data/bushing_conn.uff")                 # FRFs with 2411/2420 in front
    assert g is not None and len(g.nodes) == 18 and 1102 in g.systems


def test_uff_damaged_node_record_named(tmp_path) -> None:
    p = tmp_path / "bad.uff"
    p.write_text("    -1\n  2411\n         7         0         0         8\n   1.0e+00   x.0e+00\n    -1\n")
    with pytest.raises(InputError, match=r"dataset 1 \(2411\) could not be read") as exc:
        read_geometry(p)
    assert exc.value.path == str(p)
