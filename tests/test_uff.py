"""UFF dataset 58 / 58b reader and writer: round trips against known truth, pyuff quirks, vendor and broken files."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest
import pyuff

from frfid.dof import DOF, parse_dof
from frfid.errors import InputError
from frfid.frf import GRID_RTOL, FRFData
from frfid.io import read, write
from frfid.io.uff import read_uff, split_frf_unit_label, write_uff
from frfid.simulate import noise_with_coherence, paper_beam, to_frfdata
from frfid.units import G0, make_units

VENDOR = Path(__file__).resolve().parent / "data" / "vendor-uff"
"""Real UFF files from other tools (pyuff's test data, MIT; see the README there)."""
IN_LBF = 0.0254 / 4.4482216152605
"""One in/lbf in m/N."""
ASCII_RTOL = 1e-11
"""pyuff writes ASCII values %20.11e: 12 significant digits (<= 5e-12 relative per part)."""

DOFS = ["1Z+", "9Z+", "17Z+"]


# ---------------------------------------------------------------------- helpers
@pytest.fixture(scope="module")
def beam() -> tuple[np.ndarray, np.ndarray]:
    """The paper's beam, receptance in in/lbf over three DOFs, on a grid whose step has more than 6 digits."""
    f = np.linspace(2.0, 600.0, 301)  # step 1.99333… Hz: not representable in E13.5
    return f, paper_beam().receptance(f, DOFS)


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    """Largest error relative to each entry's magnitude."""
    return float(np.max(np.abs(a - b) / np.abs(b)))


def dset(rsp: tuple[int, int], ref: tuple[int, int], data: np.ndarray, x: np.ndarray, *, binary: int = 0,
         func_type: int = 4, spec: int = 12, denom: int = 13, units: str = "m/s^2", force: str = "N",
         even: bool = True) -> dict:
    """A dataset 58 prepared directly with pyuff (bypassing frfid's writer)."""
    d = pyuff.prepare_58(binary=binary, func_type=func_type, rsp_node=rsp[0], rsp_dir=rsp[1], ref_node=ref[0],
                         ref_dir=ref[1], data=data, x=x, abscissa_spacing=int(even), abscissa_spec_data_type=18,
                         ordinate_spec_data_type=spec, orddenom_spec_data_type=denom,
                         ordinate_axis_units_lab=units, orddenom_axis_units_lab=force)
    return d


def pyuff_file(path: Path, dsets: list[dict]) -> Path:
    if path.exists():
        path.unlink()
    pyuff.UFF(str(path)).write_sets(dsets, mode="add")  # 'overwrite' loses the first 58b header (pyuff bug)
    return path


def small_file(tmp_path: Path, name: str = "ok.uff", n: int = 8) -> tuple[Path, FRFData]:
    """A valid ASCII file with a 2×2 receptance in m/N, values known exactly.

    Dataset 1 is the units dataset 164, datasets 2–5 the FRFs 101Z+/101Z+, 101Z+/202Z+, 202Z+/101Z+, 202Z+/202Z+.
    """
    f = np.arange(1, n + 1) * 10.0
    H = np.empty((n, 2, 2), complex)
    for i in range(2):
        for j in range(2):
            H[:, i, j] = (1 + i + 2 * j) * 1e-6 * (1 + 1j * np.arange(n))
    data = to_frfdata(f, H, ["101Z+", "202Z+"])
    path = tmp_path / name
    write_uff(data, path)
    return path, data


def edit(path: Path, new_name: str, fn) -> Path:
    """Write ``fn(lines)`` (lines of ``path`` with their ends) to a sibling file."""
    lines = path.read_text().splitlines(True)
    out = path.with_name(new_name)
    out.write_text("".join(fn(lines)))
    return out


def data_line(lines: list[str], dataset: int = 1, k: int = 0) -> int:
    """Index of the ``k``-th data line of the ``dataset``-th (1-based) dataset 58 in ``lines``."""
    starts = [i for i, ln in enumerate(lines) if ln.strip() == "58"]
    return starts[dataset - 1] + 12 + k


def raises(path: Path, *fragments: str, **kw) -> InputError:
    with pytest.raises(InputError) as info:
        read_uff(path, **kw)
    msg = str(info.value)
    assert path.name in msg
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in {msg!r}"
    return info.value


# ---------------------------------------------------------------------- round trips
def test_round_trip_ascii_receptance_in_lbf(tmp_path, beam):
    f, H = beam
    data = to_frfdata(f, H, DOFS, units=make_units("in", "lbf", "receptance"), averages=16)
    write_uff(data, tmp_path / "r.uff")
    back = read_uff(tmp_path / "r.uff")
    assert back.format == "uff58" and back.source == str(tmp_path / "r.uff")
    assert back.quantity == "receptance"
    assert (back.units.response, back.units.force, back.units.known) == ("in", "lbf", True)
    assert back.units.to_si == pytest.approx(IN_LBF, rel=1e-15)
    assert back.responses == back.references == tuple(parse_dof(d) for d in DOFS)
    assert back.averages == 16
    assert back.function_types == {"4 frequency response function": 9}
    assert back.coherence is None and back.notices == []
    # values: SI, 12 significant digits; frequency: 6-digit start/step, within the grid tolerance
    assert rel_err(back.values, H * IN_LBF) < ASCII_RTOL
    assert rel_err(back.values, data.values) > 0  # really went through text
    np.testing.assert_allclose(back.frequency, f, rtol=GRID_RTOL / 2, atol=0)
    assert back.values[0, 0, 0].real == pytest.approx(H[0, 0, 0].real * IN_LBF, rel=1e-11)


def test_round_trip_binary_is_exact_in_file_units(tmp_path, beam):
    f, H = beam
    units = make_units("g", "N", "accelerance")
    data = to_frfdata(f, H * IN_LBF, DOFS, quantity="accelerance", units=units)
    write_uff(data, tmp_path / "a.uff", binary=True)
    assert b"58b" in (tmp_path / "a.uff").read_bytes()[:200]
    back = read_uff(tmp_path / "a.uff")
    assert back.format == "uff58b" and back.quantity == "accelerance"
    assert (back.units.response, back.units.force, back.units.to_si) == ("g", "N", G0)
    ts = units.to_si
    np.testing.assert_array_equal(back.values, (data.values * (1.0 / ts)) * ts)  # doubles, bit for bit
    w = 2 * np.pi * f[:, None, None]
    assert rel_err(back.values, -(w**2) * H * IN_LBF * G0) < 1e-14  # the truth in m/s^2/N (file had g/N)
    np.testing.assert_allclose(back.frequency, f, rtol=GRID_RTOL / 2, atol=0)


def test_round_trip_mobility_mm_per_s_and_coherence(tmp_path, beam):
    f, H = beam
    rng = np.random.default_rng(1)
    noisy, coh = noise_with_coherence(H, 0.02, 1e-9, 20, rng)
    data = to_frfdata(f, noisy * 25.4, DOFS, quantity="mobility", units=make_units("mm/s", "N", "mobility"),
                      coherence=coh, averages=20)
    for binary in (False, True):
        path = tmp_path / f"m{int(binary)}.uff"
        write_uff(data, path, binary=binary)
        back = read_uff(path)
        assert back.quantity == "mobility" and back.units.response == "mm/s" and back.units.to_si == 1e-3
        assert back.function_types == {"4 frequency response function": 9, "6 coherence": 9}
        assert back.averages == 20
        tol = ASCII_RTOL if not binary else 1e-15
        assert rel_err(back.values, 1j * 2 * np.pi * f[:, None, None] * noisy * 0.0254) < tol
        np.testing.assert_allclose(back.coherence, coh, rtol=tol, atol=0)


def test_si_binary_round_trip_exact_and_unmeasured_pairs(tmp_path, beam):
    f, H = beam
    data = to_frfdata(f, H, DOFS)
    v = data.values.copy()
    v[:, 1, 2] = np.nan  # not measured
    v[:, 2, 1] = np.nan
    v[:, 2, 2] = np.nan
    data = FRFData(f, v, data.responses, data.references, "receptance")
    write_uff(data, tmp_path / "p.uff", binary=True)
    back = read_uff(tmp_path / "p.uff")
    assert back.function_types == {"4 frequency response function": 6}
    np.testing.assert_array_equal(back.measured, ~np.isnan(v).any(axis=0))
    np.testing.assert_array_equal(back.values, v)  # NaN where not measured, exact elsewhere


def test_uneven_grid(tmp_path, beam):
    _, H = beam
    f = np.geomspace(2.0, 600.0, 301)
    data = to_frfdata(f, H, DOFS)
    write_uff(data, tmp_path / "u.uff", binary=True)
    back = read_uff(tmp_path / "u.uff")
    np.testing.assert_array_equal(back.frequency, f)  # x stored as doubles in 58b
    write_uff(data, tmp_path / "u_ascii.uff")
    lines = (tmp_path / "u_ascii.uff").read_text().splitlines(True)
    assert lines[data_line(lines, 1) - 5].split()[2] == "0"  # record 7: abscissa spacing uneven
    back = read_uff(tmp_path / "u_ascii.uff")
    np.testing.assert_allclose(back.frequency, f, rtol=5e-6, atol=0)  # E13.5 abscissa values
    assert rel_err(back.values, data.values) < ASCII_RTOL


def test_even_grid_written_as_even(tmp_path):
    path, data = small_file(tmp_path)
    lines = path.read_text().splitlines(True)
    rec7 = lines[data_line(lines, 1) - 5].split()
    assert rec7[:3] == ["6", "8", "1"] and float(rec7[3]) == 10.0 and float(rec7[4]) == 10.0
    back = read(path)  # through the dispatcher
    np.testing.assert_array_equal(back.frequency, data.frequency)
    assert rel_err(back.values, data.values) < ASCII_RTOL


def test_dispatcher_write_by_extension(tmp_path):
    _, data = small_file(tmp_path)
    write(data, tmp_path / "x.unv")
    write(data, tmp_path / "x.bin", format="uff58b")
    assert read(tmp_path / "x.unv").format == "uff58"
    assert read(tmp_path / "x.bin").format == "uff58b"


def test_writer_is_atomic(tmp_path, monkeypatch):
    path, data = small_file(tmp_path)
    before = path.read_bytes()
    calls = []

    def failing(self, dsets, mode="add", force_double=True):
        calls.append(1)
        if len(calls) == 3:
            raise Exception("disk full")  # pyuff style
        return original(self, dsets, mode=mode, force_double=force_double)

    original = pyuff.UFF.write_sets
    monkeypatch.setattr(pyuff.UFF, "write_sets", failing)
    with pytest.raises(InputError, match="disk full"):
        write_uff(data, path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.uff"]  # no temporary or scratch file left


def test_writer_refuses_partly_nan_pair(tmp_path):
    _, data = small_file(tmp_path)
    data.values[3, 0, 1] = np.nan
    with pytest.raises(InputError, match=r"101Z\+/202Z\+ is NaN on some lines"):
        write_uff(data, tmp_path / "bad.uff")
    assert not (tmp_path / "bad.uff").exists()


def test_unknown_units_stay_unknown(tmp_path):
    x = np.arange(1, 9) * 1.0
    h = (1 + 2j) * np.arange(1, 9)
    path = pyuff_file(tmp_path / "furlong.uff", [dset((1, 3), (1, 3), h, x, units="furlong/s^2", force="N")])
    back = read_uff(path)
    assert not back.units.known and back.units.response == "furlong/s^2"
    np.testing.assert_array_equal(back.values[:, 0, 0], h)  # left as in the file
    assert any("units unknown" in n for n in back.notices)
    write_uff(back, tmp_path / "again.uff")
    again = read_uff(tmp_path / "again.uff")
    assert not again.units.known and again.units.response == "furlong/s^2"
    np.testing.assert_allclose(again.values, back.values, rtol=ASCII_RTOL)


# ---------------------------------------------------------------------- directions and units
@pytest.mark.parametrize("binary", [0, 1])
def test_negative_direction_flips_sign(tmp_path, binary):
    x = np.arange(1, 11) * 5.0
    h = (np.arange(1, 11) + 0.5j) * 1e-3
    coh = np.linspace(0.5, 1.0, 10)
    path = pyuff_file(tmp_path / "neg.uff", [
        dset((101, -3), (201, 3), h, x, binary=binary),
        dset((101, -3), (201, 3), coh, x, binary=binary, func_type=6, spec=0, denom=0, units="NONE", force="NONE"),
        dset((102, -1), (201, 3), 2 * h, x, binary=binary),
        dset((102, -1), (202, -2), 3 * h, x, binary=binary),
    ])
    back = read_uff(path)
    assert [d.name for d in back.responses] == ["101Z+", "102X+"]
    assert [d.name for d in back.references] == ["201Z+", "202Y+"]
    np.testing.assert_allclose(back.values[:, 0, 0], -h, rtol=ASCII_RTOL)
    np.testing.assert_allclose(back.values[:, 1, 0], -2 * h, rtol=ASCII_RTOL)
    np.testing.assert_allclose(back.values[:, 1, 1], 3 * h, rtol=ASCII_RTOL)  # (-)(-) = +
    assert np.isnan(back.values[:, 0, 1]).all()
    np.testing.assert_allclose(back.coherence[:, 0, 0], coh, rtol=ASCII_RTOL)  # sign does not touch coherence
    assert np.isnan(back.coherence[:, 1]).all()


@pytest.mark.parametrize(("units", "force", "spec", "factor"), [
    ("in", "lbf", 8, IN_LBF),
    ("in/lbf", "NONE", 8, IN_LBF),
    ("g", "N", 12, G0),
    ("g/N", "NONE", 12, G0),
    ("(m/s^2)/N", "NONE", 12, 1.0),
    ("mm/s", "N", 11, 1e-3),
    ("mm/s/N", "NONE", 11, 1e-3),
    ("(1/N)*(mm/s)", "NONE", 11, 1e-3),
    ("in/s^2", "lbf", 12, IN_LBF),
])
def test_units_to_si(tmp_path, units, force, spec, factor):
    x = np.arange(1, 7) * 2.0
    h = np.array([1, 2, 3, 4, 5, 6]) * (1 - 1j)
    path = pyuff_file(tmp_path / "u.uff", [dset((1, 3), (2, 3), h, x, spec=spec, units=units, force=force)])
    back = read_uff(path)
    assert back.units.known
    assert back.units.to_si == pytest.approx(factor, rel=1e-14)
    np.testing.assert_allclose(back.values[:, 0, 0], h * factor, rtol=ASCII_RTOL)
    assert back.quantity == {8: "receptance", 11: "mobility", 12: "accelerance"}[spec]


def test_units_from_dataset_164(tmp_path):
    x = np.arange(1, 7) * 2.0
    h = np.arange(1, 7) * (2 + 1j)
    units = pyuff.prepare_164(units_code=7, units_description="IN: Inch (pound f)", temp_mode=1,
                              length=1 / 0.0254, force=1 / 4.4482216152605, temp=1.8, temp_offset=459.67)
    path = pyuff_file(tmp_path / "u164.uff", [units, dset((1, 3), (2, 3), h, x, spec=8, units="NONE",
                                                          force="NONE")])
    back = read_uff(path)
    assert (back.units.response, back.units.force) == ("in", "lbf")
    np.testing.assert_allclose(back.values[:, 0, 0], h * IN_LBF, rtol=ASCII_RTOL)
    # without the 164 the same record has no units
    path = pyuff_file(tmp_path / "no164.uff", [dset((1, 3), (2, 3), h, x, spec=8, units="NONE", force="NONE")])
    back = read_uff(path)
    assert not back.units.known
    np.testing.assert_array_equal(back.values[:, 0, 0], h)


def test_writer_emits_164_for_length_units(tmp_path, beam):
    f, H = beam
    write_uff(to_frfdata(f, H, DOFS, units=make_units("in", "lbf", "receptance")), tmp_path / "w.uff")
    sets = pyuff.UFF(str(tmp_path / "w.uff")).read_sets()
    assert sets[0]["type"] == 164 and sets[0]["units_code"] == 7
    assert 1 / sets[0]["length"] == pytest.approx(0.0254, rel=1e-14)
    assert sets[1]["ordinate_axis_units_lab"] == "in" and sets[1]["orddenom_axis_units_lab"] == "lbf"
    assert sets[1]["ordinate_spec_data_type"] == 8 and sets[1]["orddenom_spec_data_type"] == 13


def test_split_frf_unit_label():
    assert split_frf_unit_label("(m/s^2)/N") == ("m/s^2", "N")
    assert split_frf_unit_label("in/lbf") == ("in", "lbf")
    assert split_frf_unit_label("mm/s/N") == ("mm/s", "N")
    assert split_frf_unit_label("(1/N)*(m/s²)") == ("m/s²", "N")
    assert split_frf_unit_label("m/s^2") is None
    assert split_frf_unit_label("g") is None


def test_quantity_required_and_override(tmp_path):
    x = np.arange(1, 7) * 2.0
    h = np.arange(1, 7) * (2 + 1j)
    path = pyuff_file(tmp_path / "q.uff", [dset((1, 3), (2, 3), h, x, spec=1, denom=0, units="V", force="NONE")])
    raises(path, "dataset 1", "--quantity")
    back = read_uff(path, quantity="accelerance")
    assert back.quantity == "accelerance" and not back.units.known
    path = pyuff_file(tmp_path / "q2.uff", [dset((1, 3), (2, 3), h, x)])
    back = read_uff(path, quantity="receptance")
    assert back.quantity == "receptance"
    assert any("the file says accelerance" in n for n in back.notices)
    with pytest.raises(InputError, match="unknown quantity"):
        read_uff(path, quantity="compliance")


# ---------------------------------------------------------------------- vendor files
def vendor(name: str) -> Path:
    path = VENDOR / name
    assert path.is_file(), f"vendor file {path} is part of the repository"
    return path


def test_vendor_non_ascii_header_frf():
    data = read_uff(vendor("non_ascii_header.uff"))
    assert data.n_lines == 6 and data.format == "uff58"
    assert data.responses == data.references == (DOF(0, ""),)
    assert data.quantity == "accelerance"  # from the label (1/N)*(m/s²): Latin-1 '²' decoded, not U+FFFD
    assert (data.units.response, data.units.force, data.units.known) == ("m/s²", "N", True)
    np.testing.assert_allclose(data.frequency, np.arange(6) * 0.195313, rtol=1e-12)
    assert data.values[1, 0, 0] == pytest.approx(-5.99924e-02 - 5.53260e-02j, rel=1e-6)
    assert data.values[5, 0, 0] == pytest.approx(3.75037 + 2.93363j, rel=1e-6)
    assert data.function_types == {"4 frequency response function": 1}
    assert any("quantity accelerance taken from the unit labels" in n for n in data.notices)


@pytest.mark.parametrize(("name", "what"), [
    ("Sample_UFF58_ascii.uff", "1 dataset 58 of function type 1 (time response)"),
    ("Sample_UFF58b_bin.uff", "1 dataset 58 of function type 1 (time response)"),
    ("binary8byte.uff", "1 dataset 58 of function type 1 (time response)"),
    ("dataset_milestone_in_header.uff", "1 dataset 58 of function type 1 (time response)"),
    ("time-history-not-all-columns-filled.uff", "1 dataset 58 of function type 1 (time response)"),
    ("sample_dataset58_psd.uff", "1 dataset 58 of function type 9 (power spectral density)"),
    ("testlab_161_164_18_15_82.uff", "no dataset 58: the file holds datasets 151, 164, 18, 15, 82"),
])
def test_vendor_files_without_frf(name, what):
    err = raises(vendor(name), what)
    if "no dataset 58" not in what:
        assert "no FRF (dataset 58, function type 4)" in str(err)


# ---------------------------------------------------------------------- malformed files
def test_empty_and_random_text(tmp_path):
    (tmp_path / "empty.uff").write_text("")
    raises(tmp_path / "empty.uff", "file is empty")
    (tmp_path / "blank.uff").write_text("   \n\n")
    raises(tmp_path / "blank.uff", "file is empty")
    (tmp_path / "text.uff").write_text("Lorem ipsum dolor sit amet\n1 2 3\n")
    raises(tmp_path / "text.uff", "not a universal file", "no '-1' delimiter")
    raises(tmp_path / "missing.uff", "file not found")


def test_truncated_inside_dataset(tmp_path):
    path, _ = small_file(tmp_path)
    lines = path.read_text().splitlines(True)
    cut = data_line(lines, 3, 2)
    raises(edit(path, "cut.uff", lambda ls: ls[:cut]), "ends inside dataset 4", "truncated")
    # pyuff on its own silently returns the 3 complete datasets (164 and two FRFs)
    assert len(pyuff.UFF(str(path.with_name("cut.uff"))).read_sets()) == 3


def test_missing_final_delimiter(tmp_path):
    path, _ = small_file(tmp_path)
    raises(edit(path, "nofinal.uff", lambda ls: ls[:-1]), "ends inside dataset 5", "closing '-1' line is missing")


def test_text_after_last_dataset(tmp_path):
    path, _ = small_file(tmp_path)
    raises(edit(path, "tail.uff", lambda ls: [*ls, "    -1\n    58\nNONE\n"]), "ends inside dataset 6")
    raises(edit(path, "junk.uff", lambda ls: [*ls, "garbage\n"]), "text after the closing '-1'")


def test_non_numeric_node_and_direction(tmp_path):
    path, _ = small_file(tmp_path)

    def node(ls):
        i = [k for k, ln in enumerate(ls) if ln.startswith("    4 ")][1]
        ls[i] = ls[i][:41] + "      abcd" + ls[i][51:]
        return ls

    raises(edit(path, "node.uff", node), "dataset 3", "response node is 'abcd'", "not an integer")
    assert pyuff.UFF(str(path.with_name("node.uff"))).read_sets()[2]["rsp_node"] == 0  # what pyuff makes of it

    def direction(ls):
        i = [k for k, ln in enumerate(ls) if ln.startswith("    4 ")][3]
        ls[i] = ls[i][:76] + "  +Z" + ls[i][80:]
        return ls

    raises(edit(path, "dir.uff", direction), "dataset 5", "reference direction is '+Z'")


def test_fewer_values_than_header(tmp_path):
    path, _ = small_file(tmp_path)
    lines = path.read_text().splitlines(True)
    k = data_line(lines, 2, 1)
    raises(edit(path, "short.uff", lambda ls: ls[:k] + ls[k + 1:]), "dataset 3", "says 8 points", "hold 6")


def test_nan_in_data(tmp_path):
    path, _ = small_file(tmp_path)
    k = data_line(path.read_text().splitlines(True), 3, 1)

    def put_nan(ls):
        ls[k] = f"{'nan':>20s}" + ls[k][20:]
        return ls

    raises(edit(path, "nan.uff", put_nan), "dataset 4", "non-finite value", "point 3 of 8")


def test_duplicate_pair(tmp_path):
    x = np.arange(1, 7) * 2.0
    h = np.arange(1, 7) * (1 + 1j)
    path = pyuff_file(tmp_path / "dup.uff", [dset((1, 3), (2, 3), h, x), dset((1, 3), (3, 3), h, x),
                                             dset((1, -3), (2, 3), h, x)])
    raises(path, "dataset 3", "pair 1Z+/2Z+ appears again", "first in dataset 1")


def test_mismatched_grids(tmp_path):
    h = np.arange(1, 7) * (1 + 1j)
    path = pyuff_file(tmp_path / "grid.uff", [dset((1, 3), (2, 3), h, np.arange(1, 7) * 2.0),
                                              dset((1, 3), (3, 3), h, np.arange(1, 7) * 2.5)])
    raises(path, "dataset 2 (1Z+/3Z+)", "frequency grid 2.5–15 Hz, 6 lines differs from dataset 1 (2–12 Hz")
    path = pyuff_file(tmp_path / "grid2.uff", [dset((1, 3), (2, 3), h, np.arange(1, 7) * 2.0),
                                               dset((1, 3), (3, 3), h[:5], np.arange(1, 6) * 2.0)])
    raises(path, "dataset 2", "5 lines differs")


def test_bad_abscissa(tmp_path):
    path, _ = small_file(tmp_path)

    def zero_step(ls):
        i = next(k for k, ln in enumerate(ls) if ln.startswith("         6         8"))
        ls[i] = ls[i].replace("1.00000e+01  0.00000e+00", "0.00000e+00  0.00000e+00", 1)
        return ls

    raises(edit(path, "step.uff", zero_step), "dataset 2", "increment 0.0", "must be > 0")


def test_fortran_d_exponents_are_read(tmp_path):
    path, data = small_file(tmp_path)

    d_path = path.with_name("fortran.uff")
    d_path.write_text(re.sub(r"(\d)e([+-]\d\d)", r"\1D\2", path.read_text()))
    assert "e+" not in d_path.read_text() and "1.00000D+01" in d_path.read_text()
    with pytest.raises(Exception, match="Error when reading"):  # pyuff raises a bare Exception
        pyuff.UFF(str(d_path)).read_sets()
    back = read_uff(d_path)
    assert rel_err(back.values, data.values) < ASCII_RTOL
    np.testing.assert_array_equal(back.frequency, data.frequency)
    assert any("Fortran 'D' exponents" in n for n in back.notices)


def test_pyuff_failure_names_dataset(tmp_path):
    path, _ = small_file(tmp_path)
    k = data_line(path.read_text().splitlines(True), 2, 0)

    def garble(ls):
        ls[k] = "   x.yz" + ls[k][7:]
        return ls

    err = raises(edit(path, "garbled.uff", garble), "dataset 3 (58): pyuff cannot read it", "x.yz")
    assert "#58b" not in str(err)  # pyuff's wrong '58b' for an ASCII dataset is corrected


def test_nonstandard_delimiter(tmp_path):
    path, _ = small_file(tmp_path)
    raises(edit(path, "delim.uff", lambda ls: ["  -1\n" if ln == "    -1\n" and i > 0 else ln
                                                 for i, ln in enumerate(ls)]), "not in the standard form")


def test_other_function_types_counted(tmp_path):
    x = np.arange(1, 7) * 2.0
    h = np.arange(1, 7) * (1 + 1j)
    path = pyuff_file(tmp_path / "mixed.uff", [
        dset((1, 3), (2, 3), h, x),
        dset((1, 3), (2, 3), np.abs(h), x, func_type=9, spec=0, denom=0),
        dset((1, 3), (2, 3), np.abs(h), x, func_type=9, spec=0, denom=0),
        dset((3, 3), (4, 3), np.abs(h) / 10, x, func_type=6, spec=0, denom=0),
    ])
    back = read_uff(path)
    assert back.function_types == {"4 frequency response function": 1, "9 power spectral density": 2,
                                   "6 coherence": 1}
    assert any("ignored 2 dataset(s) 58 of function type 9 power spectral density" in n for n in back.notices)
    assert any("coherence record(s) without a matching FRF" in n for n in back.notices)
    assert back.coherence is None
    path = pyuff_file(tmp_path / "psd_only.uff", [dset((1, 3), (2, 3), np.abs(h), x, func_type=9)] * 2
                      + [dset((1, 3), (2, 3), np.abs(h), x, func_type=1)])
    raises(path, "holds 3 datasets 58: 1 of function type 1 (time response), 2 of function type 9")


def test_benchmark_size_round_trip(tmp_path):
    """6 DOFs × 6400 lines (36 records), as in the sample data: values and grid survive both formats."""
    rng = np.random.default_rng(7)
    f = np.arange(1, 6401) * 0.5
    dofs = [f"{n}Z+" for n in range(1, 7)]
    H = (rng.standard_normal((6400, 6, 6)) + 1j * rng.standard_normal((6400, 6, 6))) * 1e-6
    data = to_frfdata(f, H, dofs, quantity="accelerance", units=make_units("g", "N", "accelerance"))
    for binary in (False, True):
        path = tmp_path / f"big{int(binary)}.uff"
        write_uff(data, path, binary=binary)
        back = read_uff(path)
        assert back.values.shape == (6400, 6, 6) and back.responses == data.responses
        if binary:
            np.testing.assert_allclose(back.values, data.values, rtol=1e-15, atol=0)
        else:
            assert np.max(np.abs(back.values - data.values) / np.abs(data.values)) < ASCII_RTOL
        np.testing.assert_array_equal(back.frequency, f)
    assert os.path.getsize(tmp_path / "big1.uff") < os.path.getsize(tmp_path / "big0.uff")


def test_binary_payload_may_hold_delimiter_like_bytes(tmp_path):
    tricky = np.frombuffer(b"\n-1\n\x00\x00\xf0?" + b"\n -1\r\n\x00?", dtype="<f8")  # two finite doubles
    assert np.all(np.isfinite(tricky))
    x = np.arange(1, 5) * 1.0
    h = np.array([tricky[0] + 1j * tricky[1], 1 + 1j, 2 + 2j, 3 + 3j])
    path = pyuff_file(tmp_path / "tricky.uff", [dset((1, 3), (1, 3), h, x, binary=1)])
    assert b"\n-1\n" in path.read_bytes()
    np.testing.assert_array_equal(read_uff(path).values[:, 0, 0], h)


def test_crlf_line_ends(tmp_path):
    path, data = small_file(tmp_path)
    crlf = path.with_name("crlf.uff")
    crlf.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    back = read_uff(crlf)
    assert rel_err(back.values, data.values) < ASCII_RTOL
    assert back.units.response == "m" and back.quantity == "receptance"


# ---------------------------------------------------------------------- vectorised data lines
def _pyuff_and_fast(path: Path) -> list[tuple[dict | None, dict]]:
    """(frfid's vectorised parse or None, pyuff's full parse) of every ASCII dataset 58 in ``path``."""
    from frfid.io.uff import bridge, scan

    raw = path.read_bytes()
    reader = pyuff.UFF(str(path))
    out = []
    for block in scan._scan(raw, str(path)):
        if block.type == 58 and not block.binary:
            out.append((bridge._read_fast(raw, block), reader.read_sets(block.number - 1)))
    return out


def _assert_same_dataset(fast: dict, full: dict) -> None:
    assert set(fast) == set(full)
    for key, value in full.items():
        if isinstance(value, np.ndarray):
            assert fast[key].dtype == value.dtype, key
            np.testing.assert_array_equal(fast[key], value, err_msg=key)  # bit for bit, not approximately
        else:
            assert fast[key] == value, key


def _layout_file(path: Path, ord_type: int, even: bool, x: np.ndarray, h: np.ndarray) -> Path:
    """A dataset 58 in the standard layout of ``ord_type`` (pyuff's writer always writes double precision:
    single-precision layouts 6E13.5 are made here from its header)."""
    d = dset((1, 3), (2, 3), h, x, even=even)
    text = pyuff_file(path, [d]).read_text().splitlines(True)
    header, closing = text[:13], text[-1]
    header[8] = f"{ord_type:10d}" + header[8][10:]
    if ord_type in (2, 5):
        seq = h if even and ord_type == 2 else np.column_stack([x, h]).ravel() if ord_type == 2 else (
            np.column_stack([h.real, h.imag]).ravel() if even else np.column_stack([x, h.real, h.imag]).ravel())
        rows = [seq[i:i + 6] for i in range(0, len(seq), 6)]
        body = ["".join(f"{v:13.5e}" for v in row) + "\n" for row in rows]
    else:
        body = text[13:-1]
    path.write_text("".join(header + body + [closing]))
    return path


@pytest.mark.parametrize("n", [2, 3, 5, 6, 7, 12])
@pytest.mark.parametrize(("ord_type", "even"), [(2, True), (2, False), (4, True), (4, False), (5, True),
                                                (5, False), (6, True), (6, False)])
def test_vectorised_data_lines_equal_pyuff(tmp_path, ord_type, even, n):
    """Every standard layout (single/double, real/complex, even/uneven; full and partial last lines)."""
    rng = np.random.default_rng(n + 10 * ord_type)
    x = np.cumsum(rng.uniform(0.5, 2.0, n)) if not even else np.arange(1, n + 1) * 2.5
    scale = 10.0 ** rng.integers(-14, 6, n)
    h = rng.standard_normal(n) * scale
    if ord_type in (5, 6):
        h = h + 1j * rng.standard_normal(n) * scale
    path = _layout_file(tmp_path / "layout.uff", ord_type, even, x, h)
    width = {2: 78, 5: 78, 4: 66 if not even else 80, 6: 53 if not even else 80}[ord_type]
    data_lines = path.read_text().splitlines()[13:-1]
    assert {len(line) for line in data_lines[:-1]} <= {width}  # the layout under test
    for crlf in (False, True):
        if crlf:
            path.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
        [(fast, full)] = _pyuff_and_fast(path)
        assert fast is not None, "the standard layout must take the vectorised path"
        _assert_same_dataset(fast, full)
        assert fast["data"].size == n


def test_vectorised_data_lines_equal_pyuff_on_every_known_file():
    root = Path(__file__).resolve().parents[1]
    files = sorted((root / "sample_data").rglob("*.uff")) + sorted(VENDOR.glob("*.uff"))
    compared = 0
    for path in files:
        try:
            pairs = _pyuff_and_fast(path)
        except InputError:  # vendor files frfid refuses before any dataset is parsed
            continue
        for fast, full in pairs:
            if fast is not None:
                _assert_same_dataset(fast, full)
                compared += 1
    assert compared >= 50


@pytest.mark.parametrize(("what", "change"), [
    ("padded line", lambda t: t.replace("\n", "   \n", 1)),
    ("tab", lambda t: t.replace(" ", "\t", 1)),
    ("Fortran D", lambda t: t.replace("e", "D", 1)),
    ("blank field", lambda t: t[:20] + " " * 20 + t[40:]),
    ("short line", lambda t: t.replace("\n", "", 1)[20:]),
    ("garbled number", lambda t: "  1.2.3" + t[7:]),
])
def test_non_standard_data_lines_go_to_pyuff(tmp_path, what, change):
    """Outside the exact layout the vectorised parser declines, and reading falls back to pyuff's rules."""
    from frfid.io.uff.values import fixed_width_values

    text = "".join("".join(f"{v:20.11e}" for v in row) + "\n" for row in np.arange(1.0, 13.0).reshape(3, 4))
    np.testing.assert_array_equal(fixed_width_values(text.encode(), (20,) * 4), np.arange(1.0, 13.0))
    assert fixed_width_values(change(text).encode(), (20,) * 4) is None, what


@pytest.mark.parametrize(("form", "width"), [("{:20.12e}", 20), ("{:20.11E}", 20), ("{:21.14e}", 21),
                                             ("{:13.5e}", 13), ("{:+13.5e}", 13)])
def test_e_form_columns_give_the_doubles_float_gives(form, width):
    """The integer fast path for E-form columns (exponents within 10**±22 of the digits) and numpy's parser for
    the rest of the column give, bit for bit, what ``float()`` gives for each field: signs, -0.0, 15 digits,
    exponents up to ±99 (the subnormal and overflow ends included)."""
    from frfid.io.uff.values import _e_form, fixed_width_values

    rng = np.random.default_rng(7)
    values = rng.standard_normal(400) * 10.0 ** rng.integers(-99, 99, 400)
    values[:6] = [0.0, -0.0, 1.0, -1.0, 9.999999999999999e98, 1.0000000000000001e-99]
    fields = [form.format(v) for v in values]
    assert {len(x) for x in fields} == {width}
    per_line = 80 // width
    lines = ["".join(fields[i:i + per_line]) + "\n" for i in range(0, len(fields), per_line)]
    got = fixed_width_values("".join(lines).encode(), (width,) * per_line)
    expected = np.array([float(x) for x in fields])
    column = np.frombuffer("".join(fields).encode(), dtype=np.uint8).reshape(-1, width)
    assert _e_form(column.min(axis=0), column.max(axis=0)) is not None  # the fast path is the one under test
    np.testing.assert_array_equal(got.view(np.int64), expected.view(np.int64))


def test_fixed_width_fields_may_touch():
    """Fixed-width fields are cut by column, not by blanks: ``-1.5e-100`` fills its 20 characters' neighbour."""
    from frfid.io.uff.values import fixed_width_values

    text = b"-1.2345678901234e-05-2.0000000000000e+00\n"
    np.testing.assert_array_equal(fixed_width_values(text, (20,) * 4, 1), [-1.2345678901234e-05, -2.0])
    assert fixed_width_values(text, (20,) * 4, 4) is None  # last line must hold whole groups


def _known_uff_files() -> list[Path]:
    root = Path(__file__).resolve().parents[1]
    return sorted((root / "sample_data").rglob("*.uff")) + sorted((root / "tests" / "data").rglob("*.uff"))


def test_pyuff_parsers_on_frfid_blocks_equal_pyuff_file_reads():
    """frfid delimits the datasets and hands each to pyuff's own parser: the same dicts as ``UFF.read_sets``."""
    from frfid.io.uff import bridge, scan

    compared = 0
    for path in _known_uff_files():
        raw = path.read_bytes()
        try:
            blocks = scan._scan(raw, str(path))
        except InputError:
            continue
        reader = pyuff.UFF(str(path))
        for block in blocks:
            if block.type not in (58, 164):
                continue
            try:
                full = reader.read_sets(block.number - 1)
            except Exception:  # pyuff raises bare Exception; then frfid's parse must fail too
                with pytest.raises(bridge._PyuffFailure):
                    bridge._pyuff_parse(block, bridge._block_bytes(raw, block))
                continue
            _assert_same_dataset(bridge._pyuff_parse(block, bridge._block_bytes(raw, block)), full)
            compared += 1
    assert compared >= 100


def test_without_pyuffs_dataset_parsers_reading_is_unchanged(tmp_path, monkeypatch, beam):
    """Should a pyuff release move its per-dataset parsers, frfid parses through ``pyuff.UFF`` instead."""
    from frfid.io.uff import bridge

    f, H = beam
    paths = []
    for binary in (0, 1):
        data = to_frfdata(f, H, DOFS, quantity="receptance", units=make_units("in", "lbf", "receptance"))
        paths.append(tmp_path / f"b{binary}.uff")
        write_uff(data, paths[-1], binary=bool(binary))
    paths.append(vendor("non_ascii_header.uff"))
    expected = [read_uff(p) for p in paths]
    monkeypatch.setattr(bridge, "_EXTRACTORS", {58: bridge._via_pyuff_file,
                                               164: lambda t: bridge._via_pyuff_file(t.encode())})
    for p, e in zip(paths, expected, strict=True):
        got = read_uff(p)
        np.testing.assert_array_equal(got.values, e.values)
        np.testing.assert_array_equal(got.frequency, e.frequency)
        assert got.units == e.units and got.notices == e.notices


# ---------------------------------------------------------------------- SDynPy: every line blank-filled to 80
def _sdynpy_padded(path: Path) -> Path:
    """The file as SDynPy's writer lays it out: every line (header and data) filled with blanks to 80."""
    lines = path.read_text().splitlines()
    padded = path.with_name("padded_" + path.name)
    padded.write_text("".join(f"{line:<80s}\n" if line.strip() != "-1" else line + "\n" for line in lines))
    return padded


@pytest.mark.parametrize("n", [5, 6, 7])
@pytest.mark.parametrize(("ord_type", "even"), [(2, True), (2, False), (4, True), (4, False), (5, True),
                                                (5, False), (6, True), (6, False)])
def test_sdynpy_padded_lines_on_the_fast_path(tmp_path, ord_type, even, n):
    """Padded last lines are read vectorised, without a notice, to the same values as the unpadded file (and
    bit-identical to pyuff wherever pyuff reads the padded file: it fails on padded double-precision lines)."""
    from frfid.io.uff import bridge, scan

    rng = np.random.default_rng(n + 10 * ord_type)
    x = np.cumsum(rng.uniform(0.5, 2.0, n)) if not even else np.arange(1, n + 1) * 2.5
    h = rng.standard_normal(n) * 10.0 ** rng.integers(-14, 6, n)
    if ord_type in (5, 6):
        h = h + 1j * rng.standard_normal(n)
    plain = _layout_file(tmp_path / "layout.uff", ord_type, even, x, h)
    padded = _sdynpy_padded(plain)
    assert {len(line) for line in padded.read_text().splitlines() if line.strip() != "-1"} == {80}
    raw = padded.read_bytes()
    [block] = [b for b in scan._scan(raw, str(padded)) if b.type == 58]
    fast = bridge._read_fast(raw, block)
    assert fast is not None, "padded lines must take the vectorised path"
    [(reference, _)] = _pyuff_and_fast(plain)
    np.testing.assert_array_equal(fast["data"], reference["data"])
    np.testing.assert_array_equal(fast["x"], reference["x"])
    try:
        full = pyuff.UFF(str(padded)).read_sets(0)
    except Exception:  # pyuff cannot read it (float('   ') on the padded last line of double data)
        assert ord_type in (4, 6)
    else:
        _assert_same_dataset(fast, full)
    d = read_uff(padded, quantity="accelerance")
    assert not any("normalis" in m for m in d.notices)
