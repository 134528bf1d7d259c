"""MATLAB v7.3 .mat files: files made with h5py the way MATLAB writes them (tests/matfiles.py), and by hdf5storage."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from frfid.dof import DOF
from frfid.errors import InputError
from frfid.io import read, sniff
from frfid.io.matlab import read_matlab
from frfid.units import FORCE_TO_N, LENGTH_TO_M
from tests.matfiles import Cell, CharMatrix, Empty, MatString, write_mat73

IN_PER_LBF = LENGTH_TO_M["in"] / FORCE_TO_N["lbf"]
N, NR, NC = 5, 3, 2  # lines, responses, references: all different so a wrong transposition cannot pass


@pytest.fixture
def H() -> np.ndarray:
    """``[n_lines, n_resp, n_ref]`` with every entry distinct: H[k, i, j] = (k+1) + 10 (i+1) + 100 (j+1) (1 + 0.5j)."""
    k, i, j = np.meshgrid(np.arange(N), np.arange(NR), np.arange(NC), indexing="ij")
    return ((k + 1) + 10 * (i + 1) + 100 * (j + 1)) * (1.0 + 0.5j)


FREQ = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
RESP = ["1Z+", "2Z+", "3Z+"]
REF = ["1Z+", "2Z+"]


# ---------------------------------------------------------------------- the helper replicates MATLAB's layout
def test_helper_layout_is_matlabs(tmp_path, H):
    p = tmp_path / "m.mat"
    write_mat73(p, {"H": H, "f": FREQ, "dofs": ["1Z+", "101X-"], "quantity": "receptance"})
    head = p.read_bytes()[:128]
    assert head.startswith(b"MATLAB 7.3 MAT-file, Platform: ") and head[124:128] == b"\x00\x02IM"
    assert p.read_bytes()[512:520] == b"\x89HDF\r\n\x1a\n"
    with h5py.File(p) as f:
        assert f.userblock_size == 512
        assert f["H"].shape == (NC, NR, N)  # reversed axes
        assert f["H"].dtype.names == ("real", "imag")
        assert f["H"][1, 2, 3]["real"] == H[3, 2, 1].real
        assert f["f"].shape == (5, 1)  # a 1×5 row vector
        assert f["quantity"].dtype == np.uint16 and f["quantity"].shape == (10, 1)
        assert f["dofs"].attrs["MATLAB_class"] == b"cell" and f["dofs"].shape == (2, 1)
        target = f[f["dofs"][1, 0]]
        assert target.parent.name == "/#refs#" and target.attrs["MATLAB_class"] == b"char"
        assert bytes(target[()].astype("<u2").ravel()).decode("utf-16-le") == "101X-"


def test_helper_files_load_in_independent_readers(tmp_path, H):
    """mat73 and hdf5storage read what the helper writes: it follows MATLAB's conventions, not just ours."""
    mat73 = pytest.importorskip("mat73")
    hdf5storage = pytest.importorskip("hdf5storage")
    p = tmp_path / "m.mat"
    write_mat73(p, {"H": H, "f": FREQ, "dofs": RESP, "quantity": "mobility",
                    "names": CharMatrix(["1Z+", "101Z+"]), "s": {"frf": H}}, compress=True)
    m = mat73.loadmat(str(p))
    assert_array_equal(m["H"], H)
    assert m["dofs"] == RESP and m["quantity"] == "mobility"
    assert_array_equal(m["s"]["frf"], H)
    h = hdf5storage.loadmat(str(p))
    assert_array_equal(h["H"], H)
    assert_array_equal(h["f"], FREQ[None, :])
    assert h["names"].ravel().tolist() == ["1Z+  ", "101Z+"]


# ---------------------------------------------------------------------- reading
def test_read_mat_transposes_and_decodes(tmp_path, H):
    p = tmp_path / "conn.mat"
    write_mat73(p, {"H": H, "f": FREQ, "responses": Cell(RESP, column=True), "references": REF,
                    "quantity": "receptance", "units": "in/lbf", "averages": 8.0}, compress=True)
    assert sniff(p) == "matlab"
    d = read(p)
    assert d.format == "matlab-v7.3" and d.source == str(p)
    assert d.values.shape == (N, NR, NC)
    assert_allclose(d.values, H * IN_PER_LBF, rtol=1e-15)
    assert d.values[3, 2, 1] == pytest.approx((4 + 30 + 200) * (1 + 0.5j) * IN_PER_LBF, rel=1e-15)
    assert d.responses == (DOF(1, "Z"), DOF(2, "Z"), DOF(3, "Z")) and d.references == (DOF(1, "Z"), DOF(2, "Z"))
    assert_array_equal(d.frequency, FREQ)
    assert d.units.stiffness == "lbf/in" and d.averages == 8 and d.quantity == "receptance"
    assert d.notices == []


def test_char_matrix_dofs_and_column_frequency(tmp_path):
    H = np.arange(1.0, 4 * 4 + 1).reshape(4, 2, 2) * (1 - 1j)
    p = tmp_path / "c.mat"
    write_mat73(p, {"FRF": H, "freq": np.array([0.0, 5.0, 10.0, 15.0]), "dof": CharMatrix(["7RX-", "101Z+"]),
                    "quantity": "Accelerance"}, oned_as="column")
    d = read_matlab(p)
    assert d.responses == (DOF(7, "RX"), DOF(101, "Z"))
    assert d.quantity == "accelerance"
    assert_array_equal(d.values[:, 0, 1], -H[:, 0, 1])  # 7RX- folded: sign of row 0 and column 0 flipped
    assert_array_equal(d.values[:, 1, 1], H[:, 1, 1])
    assert_array_equal(d.values[:, 0, 0], H[:, 0, 0])
    assert any("SI assumed" in n for n in d.notices)


def test_struct_fields_by_option_and_by_default(tmp_path, H):
    p = tmp_path / "s.mat"
    data = {"frf": H, "freq": FREQ, "responses": RESP, "references": REF, "quantity": "mobility",
            "response_unit": "mm/s", "force_unit": "N"}
    write_mat73(p, {"data": data, "other": {"x": np.ones(3)}})
    by_default = read(p)
    for name in ("data.frf", "data/frf", "/data/frf"):
        d = read(p, h5_frf=name)
        assert_array_equal(d.values, by_default.values)
    assert_allclose(by_default.values, H * 1e-3, rtol=1e-15)
    assert by_default.quantity == "mobility" and by_default.units.response == "mm/s"
    d = read(p, h5_frf="data.frf", h5_freq="data.freq", h5_dofs="data.responses,data.references")
    assert d.references == (DOF(1, "Z"), DOF(2, "Z"))


def test_per_line_matrices_and_dropped_singleton(tmp_path, H):
    p = tmp_path / "p.mat"
    write_mat73(p, {"H": np.transpose(H, (1, 2, 0)), "f": FREQ, "responses": RESP, "references": REF,
                    "quantity": "receptance"})
    d = read(p)
    assert_array_equal(d.values, H)
    assert any("last axis as frequency" in n for n in d.notices)
    write_mat73(p, {"H": H[:, :, :1], "f": FREQ, "responses": RESP, "references": ["1Z+"],
                    "quantity": "receptance"})
    with h5py.File(p) as f:
        assert f["H"].shape == (NR, N)  # MATLAB drops the trailing reference dimension of 1
    d = read(p)
    assert d.values.shape == (N, NR, 1)
    assert_array_equal(d.values, H[:, :, :1])


def test_single_frf_numeric_dofs_and_quantity_option(tmp_path):
    h = np.array([1 + 2j, 3 + 4j, 5 + 6j])
    p = tmp_path / "one.mat"
    write_mat73(p, {"h": h, "f": np.array([10.0, 20.0, 30.0]), "dofs": np.array([[12.0, 3.0], [14.0, -2.0]])})
    d = read(p, quantity="mobility")
    assert d.responses == (DOF(12, "Z"),) and d.references == (DOF(14, "Y"),)
    assert_array_equal(d.values[:, 0, 0], -h)
    assert d.quantity == "mobility"


def test_mat_without_header_is_still_read_as_matlab(tmp_path, H):
    """An HDF5 file whose variables carry MATLAB_class (header stripped) must not be read with C axis order."""
    stripped = tmp_path / "stripped.h5"
    write_mat73(stripped, {"H": H, "f": FREQ, "responses": RESP, "references": REF, "quantity": "receptance"},
                header=False)
    assert sniff(stripped) == "hdf5"
    d = read(stripped)
    assert d.format == "matlab-v7.3"
    assert_array_equal(d.values, H)
    assert "MATLAB_class" in d.notices[0]


# ---------------------------------------------------------------------- hdf5storage: genuine v7.3 layouts
def test_hdf5storage_files(tmp_path, H):
    hdf5storage = pytest.importorskip("hdf5storage")
    p = tmp_path / "h.mat"
    cell = np.empty(NR, dtype=object)
    cell[:] = RESP
    ref = np.empty(NC, dtype=object)
    ref[:] = REF
    hdf5storage.savemat(str(p), {"H": H, "f": FREQ, "responses": cell, "references": ref, "quantity": "accelerance",
                                 "units": "g/lbf", "meas": {"frf": H, "freq": FREQ, "dofs": ref}},
                        fmt="7.3", store_python_metadata=False)
    assert sniff(p) == "matlab"
    with h5py.File(p) as f:
        assert f["H"].shape == (NC, NR, N) and f["H"].dtype.names == ("real", "imag")
    d = read(p)
    assert_allclose(d.values, H * 9.80665 / FORCE_TO_N["lbf"], rtol=1e-15)
    assert d.responses == tuple(DOF(i, "Z") for i in (1, 2, 3)) and d.quantity == "accelerance"
    s = read(p, h5_frf="meas.frf", h5_freq="meas.freq", h5_dofs="responses,meas.dofs")
    assert_array_equal(s.values, d.values)


# ---------------------------------------------------------------------- errors
def good(tmp_path: Path, frf: np.ndarray, **override: object) -> Path:
    variables: dict[str, object] = {"H": frf, "f": FREQ, "responses": RESP, "references": REF,
                                    "quantity": "receptance"}
    variables.update(override)
    for k in [k for k, v in variables.items() if v is None]:
        del variables[k]
    write_mat73(tmp_path / "e.mat", variables)
    return tmp_path / "e.mat"


@pytest.mark.parametrize(("override", "message"), [
    ({"responses": MatString(RESP)}, r"variable 'responses' is a MATLAB string array.*cellstr"),
    ({"H": None}, r"no FRF variable: looked for frf, FRF, H.*the file has: f \[1×5 double\], quantity \[1×10 char\]"
                  r", references \[1×2 cell\], responses \[1×3 cell\]"),
    ({"H": "not numbers"}, r"variable 'H' is of class char, expected a numeric array"),
    ({"H": Empty()}, r"variable 'H' is empty"),
    ({"H": np.ones((N, NR, NC), dtype=bool)}, r"variable 'H' is of class logical"),
    ({"H": np.ones((N + 1, NR, NC))}, r"variable 'H' has shape \[6, 3, 2\]; with 5 frequency lines \(in variable "
                                      r"'f'\)"),
    ({"f": np.array([1.0, 2.0, 4.0, 3.0, 5.0])}, r"variable 'f' is not strictly increasing \(index 2"),
    ({"f": np.array([1.0, np.inf, 4.0, 8.0, 16.0])}, r"variable 'f' has 1 non-finite"),
    ({"responses": ["1Z+", "2Z+"]}, r"DOF count mismatch: variable 'responses' has 2 and variable 'references' 2"),
    ({"responses": Cell(["1Z+", "?", "3Z+"])}, r"variable 'responses': entry 2, '\?', is not a DOF name"),
    ({"quantity": None}, r"does not say whether variable 'H'.*--quantity"),
    ({"quantity": "strain"}, r"unknown quantity 'strain'"),
    ({"units": "furlong"}, r"'units' of variable 'H'"),
    ({"units": ["in", "lbf"]}, r"variable 'units' should hold one value, it holds 2"),
    ({"averages": np.array([4.0, 5.0])}, r"variable 'averages' should hold one value"),
    ({"references": {"a": np.ones(2)}}, r"variable 'references' \(named by --h5-dofs\) is a group"),
])
def test_matlab_errors(tmp_path, H, override, message):
    p = good(tmp_path, H, **override)
    dofs = "responses,references" if "references" in override else None
    with pytest.raises(InputError, match=message) as exc:
        read(p, h5_dofs=dofs)
    assert exc.value.path == str(p)


def test_cell_with_a_number_and_broken_reference(tmp_path, H):
    p = good(tmp_path, H)
    with h5py.File(p, "r+") as f:
        target = f[f["responses"][1, 0]]
        target.attrs["MATLAB_class"] = np.bytes_(b"double")
    with pytest.raises(InputError, match=r"variable 'responses' element 2 is of class double, expected char"):
        read(p)
    with h5py.File(p, "r+") as f:
        del f["#refs#"][f[f["responses"][2, 0]].name.split("/")[-1]]
    with pytest.raises(InputError, match=r"variable 'responses' element (2|3)"):
        read(p)


def test_old_mat_and_truncated_mat(tmp_path, H):
    old = tmp_path / "old.mat"
    old.write_bytes(b"MATLAB 5.0 MAT-file, Platform: GLNXA64".ljust(128, b" ") + bytes(200))
    with pytest.raises(InputError, match=r"old\.mat: not a readable MATLAB v5/v7 file"):
        read(old)
    p = good(tmp_path, H)
    raw = p.read_bytes()
    cut = tmp_path / "cut.mat"
    cut.write_bytes(raw[: len(raw) // 2])
    assert sniff(cut) == "matlab"
    with pytest.raises(InputError, match=r"cut\.mat: "):
        read(cut)


# ---------------------------------------------------------------------- other writers: hdf5storage, MATLAB v5
@pytest.mark.parametrize("oned_as", ["row", "column"])
def test_hdf5storage_one_column_char_names(tmp_path, H, oned_as):
    """hdf5storage with oned_as='column' stores each name of a cell as a one-column char array (and the quantity
    as one column): one string each, as mat73 reads them (was: 'a char matrix of 3 rows, expected one name')."""
    hdf5storage = pytest.importorskip("hdf5storage")
    p = tmp_path / "hs.mat"
    hdf5storage.savemat(str(p), {"H": H, "f": FREQ, "responses": RESP, "references": REF, "quantity": "mobility",
                                 "units": "in/s/lbf"}, format="7.3", oned_as=oned_as)
    d = read(p)
    assert [x.name for x in d.responses] == RESP and [x.name for x in d.references] == REF
    assert d.quantity == "mobility" and d.units.response == "in/s" and d.units.force == "lbf"
    assert_allclose(d.values, H * IN_PER_LBF, rtol=1e-15)
    assert_array_equal(d.frequency, FREQ)


def test_matlab_v5_read_through_scipy(tmp_path, H):
    """MATLAB's default save (v5 / v7, compressed or not): the same variables and checks as v7.3."""
    from scipy.io import savemat

    for compress in (False, True):
        p = tmp_path / f"v5_{compress}.mat"
        savemat(p, {"H": H, "f": FREQ, "responses": np.array(RESP, dtype=object),
                    "references": np.array(REF, dtype=object), "quantity": "receptance", "units": "in/lbf"},
                do_compression=compress)
        assert sniff(p) == "matlab5"
        d = read(p)
        assert d.format == "matlab-v5" and d.quantity == "receptance"
        assert [x.name for x in d.responses] == RESP and [x.name for x in d.references] == REF
        assert_allclose(d.values, H * IN_PER_LBF, rtol=1e-15)
        assert_array_equal(d.frequency, FREQ)


def test_matlab_v5_struct_fields_and_char_matrix(tmp_path, H):
    from scipy.io import savemat

    p = tmp_path / "s.mat"
    savemat(p, {"test": {"frf": H[:, :2, :], "freq": FREQ[:, None], "dofs": np.array(["1Z+", "2Z+"]),
                         "quantity": "accelerance", "units": "g/N"}})
    d = read(p, h5_frf="test.frf", h5_freq="test.freq", h5_dofs="test.dofs")
    assert d.quantity == "accelerance" and [x.name for x in d.responses] == ["1Z+", "2Z+"]
    assert_allclose(d.values, H[:, :2, :] * 9.80665, rtol=1e-15)


def test_matlab_v5_errors_name_the_variable(tmp_path, H):
    from scipy.io import savemat

    p = tmp_path / "bad.mat"
    savemat(p, {"H": H, "f": FREQ, "dofs": np.array(["1Z+", "up", "3Z+"], dtype=object)})
    with pytest.raises(InputError, match=r"bad\.mat: variable 'dofs': entry 2, 'up', is not a DOF name"):
        read(p, quantity="receptance")
