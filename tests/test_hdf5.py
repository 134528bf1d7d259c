"""frfid HDF5 layout (write/read) and generic HDF5 files with named datasets."""

from __future__ import annotations

import re
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import frfid.io.hdf5 as h5mod
from frfid.dof import DOF
from frfid.errors import InputError
from frfid.frf import FRFData
from frfid.io import read, sniff, write
from frfid.io.hdf5 import read_hdf5, write_hdf5
from frfid.simulate import Beam, Structure, to_frfdata
from frfid.units import FORCE_TO_N, G0, LENGTH_TO_M, make_units

IN_PER_LBF = LENGTH_TO_M["in"] / FORCE_TO_N["lbf"]  # m/N in one in/lbf
DOCS = Path(__file__).resolve().parents[1] / "docs" / "file-formats.md"


# ---------------------------------------------------------------------- fixtures
def beam_receptance(f_hz: np.ndarray, dofs: list[str]) -> np.ndarray:
    """A small FE beam on a grounded spring, inch-lbf-s: receptance in in/lbf, ``(n, m, m)``."""
    beam = Beam.tube(30.0, 2.0, 1.75, 30e6, 5.2827e-4, n_elements=6, rayleigh=(0.0, 2e-6))
    return Structure([beam]).ground("1Z+", 1000.0).receptance(f_hz, dofs)


@pytest.fixture
def receptance_in_lbf() -> FRFData:
    f = np.linspace(2.0, 500.0, 250)
    dofs = ["1Z+", "4Z+", "7Z+"]
    H = beam_receptance(f, dofs)
    H[:, 0, 2] = np.nan  # not measured
    return to_frfdata(f, H, dofs, units=make_units("in", "lbf", "receptance"), source="conn.uff", averages=12)


@pytest.fixture
def accelerance_with_coherence() -> FRFData:
    rng = np.random.default_rng(7)
    f = np.linspace(5.0, 800.0, 160)
    dofs = ["1Z+", "7Z+"]
    H = beam_receptance(f, dofs)
    coh = rng.uniform(0.5, 1.0, H.shape)
    coh[:, 1, 0] = np.nan
    return to_frfdata(f, H, dofs, quantity="accelerance", units=make_units("g", "lbf", "accelerance"),
                      coherence=coh, averages=40)


def assert_same(a: FRFData, b: FRFData) -> None:
    assert_array_equal(a.frequency, b.frequency)
    assert_array_equal(a.values, b.values)
    assert a.responses == b.responses and a.references == b.references
    assert a.quantity == b.quantity
    assert a.units == b.units
    assert a.averages == b.averages
    if a.coherence is None:
        assert b.coherence is None
    else:
        assert b.coherence is not None
        assert_array_equal(a.coherence, b.coherence)


def h5(path: Path, **datasets: object) -> Path:
    """Write datasets (``name=array`` or ``name=(array, attrs)``); ``_attrs`` sets root attributes."""
    with h5py.File(path, "w") as f:
        for k, v in dict(datasets.pop("_attrs", {})).items():  # type: ignore[call-overload]
            f.attrs[k] = v
        for name, spec in datasets.items():
            data, attrs = spec if isinstance(spec, tuple) else (spec, {})
            name = name.replace("__", "/")
            if isinstance(data, list) and data and isinstance(data[0], str):
                ds = f.create_dataset(name, data=data, dtype=h5py.string_dtype())
            else:
                ds = f.create_dataset(name, data=data)
            for k, v in attrs.items():
                ds.attrs[k] = v
    return path


def generic(tmp_path: Path, n: int = 6, nr: int = 2, nc: int = 2, name: str = "g.h5", **extra: object):
    """A generic file: frf [n, nr, nc] native complex, freq, dofs, quantity attribute."""
    rng = np.random.default_rng(3)
    H = rng.standard_normal((n, nr, nc)) + 1j * rng.standard_normal((n, nr, nc))
    f = np.arange(1.0, n + 1)
    spec: dict[str, object] = {"frf": (H, {"quantity": "receptance"}), "freq": f,
                               "dofs": [f"{i + 1}Z+" for i in range(max(nr, nc))]}
    spec.update(extra)
    return h5(tmp_path / name, **spec), H, f


def error_text(excinfo: pytest.ExceptionInfo[InputError]) -> str:
    return str(excinfo.value)


# ---------------------------------------------------------------------- frfid layout: round trip
def test_round_trip_receptance_in_lbf_is_exact(tmp_path, receptance_in_lbf):
    p = tmp_path / "conn.h5"
    write_hdf5(receptance_in_lbf, p)
    back = read_hdf5(p)
    assert_same(receptance_in_lbf, back)
    assert back.format == "frfid-hdf5"
    assert back.units.response == "in" and back.units.force == "lbf" and back.units.to_si == IN_PER_LBF
    assert np.isnan(back.values[:, 0, 2]).all() and not back.measured[0, 2] and back.measured[2, 0]
    with h5py.File(p) as f:  # the file holds in/lbf, not m/N
        assert f.attrs["format"] == "frfid-frf" and f.attrs["format_version"] == 1
        assert f.attrs["quantity"] == "receptance"
        assert (f.attrs["response_unit"], f.attrs["force_unit"]) == ("in", "lbf")
        stored = f["frf"][()]
        assert stored.dtype == np.complex128 and stored.shape == (250, 3, 3)
        assert [s.decode() for s in f["responses"][()]] == ["1Z+", "4Z+", "7Z+"]
    ok = ~np.isnan(stored)
    assert_allclose(stored[ok], receptance_in_lbf.values[ok] / IN_PER_LBF, rtol=1e-15)
    assert_array_equal(stored.real[ok] * IN_PER_LBF, receptance_in_lbf.values.real[ok])


def test_round_trip_accelerance_with_coherence(tmp_path, accelerance_with_coherence):
    p = tmp_path / "acc.h5"
    write(accelerance_with_coherence, p)  # the dispatcher picks HDF5 from the extension
    assert sniff(p) == "hdf5"
    back = read(p)
    assert_same(accelerance_with_coherence, back)
    assert back.quantity == "accelerance" and back.averages == 40
    assert back.units.response == "g" and back.units.to_si == pytest.approx(G0 / FORCE_TO_N["lbf"], rel=1e-15)
    assert np.isnan(back.coherence[:, 1, 0]).all()


@pytest.mark.parametrize(("response", "force", "quantity"), [
    ("in", "lbf", "receptance"), ("mm", "N", "receptance"), ("g", "lbf", "accelerance"), ("mil", "ozf", "receptance"),
    ("cm/s", "kgf", "mobility"),
])
def test_round_trip_exact_for_values_from_file_units(tmp_path, response, force, quantity):
    """SI values x = fl(v * to_si), as every reader makes them, must come back bit for bit (x * (1 / to_si) would
    lose a fifth of them)."""
    units = make_units(response, force, quantity)
    rng = np.random.default_rng(0)
    v = rng.uniform(-1e-2, 1e-2, (4000, 2, 2)) + 1j * rng.uniform(-1e-2, 1e-2, (4000, 2, 2))
    x = np.empty_like(v)
    x.real, x.imag = v.real * units.to_si, v.imag * units.to_si
    data = FRFData(np.arange(4000.0), x, ("1Z+", "2Z+"), ("1Z+", "2Z+"), quantity, units)
    write_hdf5(data, tmp_path / "x.h5")
    assert_array_equal(read_hdf5(tmp_path / "x.h5").values, x)


def test_si_values_not_from_file_units_come_back_within_one_ulp(tmp_path):
    rng = np.random.default_rng(1)
    vals = (rng.uniform(1e-7, 1e-3, 500) + 1j * rng.uniform(-1e-3, 1e-3, 500)).reshape(500, 1, 1)
    data = FRFData(np.arange(500.0), vals, ("1Z+",), ("1Z+",), "receptance", make_units("mm", "kN", "receptance"))
    write_hdf5(data, tmp_path / "x.h5")
    back = read_hdf5(tmp_path / "x.h5").values
    np.testing.assert_array_max_ulp(back.real, vals.real, maxulp=1)
    np.testing.assert_array_max_ulp(back.imag, vals.imag, maxulp=1)


def test_si_conversion_of_a_hand_written_file(tmp_path):
    """2 in/lbf is 0.0114202943 m/N; 3 mm/s/N is 0.003 m/s/N."""
    p = h5(tmp_path / "hand.h5", _attrs={"format": "frfid-frf", "format_version": 1, "quantity": "receptance",
                                         "response_unit": "in", "force_unit": "lbf"},
           frequency=np.array([10.0, 20.0]), frf=np.full((2, 1, 1), 2.0 - 1.0j), responses=["5X+"],
           references=["5X+"])
    d = read(p)
    assert_allclose(d.values[:, 0, 0], [0.0114202943 - 0.00571014715j] * 2, rtol=1e-9)
    assert d.units.stiffness == "lbf/in" and d.responses == (DOF(5, "X"),)
    with h5py.File(p, "r+") as f:
        f.attrs["quantity"] = "mobility"
        f.attrs["response_unit"] = "mm/s"
        f.attrs["force_unit"] = "N"
        f["frf"][...] = np.full((2, 1, 1), 3.0 + 0j)
    assert_allclose(read(p).values.real, 0.003, rtol=1e-15)


def test_docs_example_writes_a_file_frfid_reads(tmp_path):
    code = re.search(r"### Writing one by hand\s+```python\n(.*?)```", DOCS.read_text(encoding="utf-8"), re.S)
    assert code is not None
    path = tmp_path / "conn.h5"
    exec(code.group(1), {"path": path})
    d = read(path)
    assert d.format == "frfid-hdf5" and d.averages == 20 and d.units.stiffness == "lbf/in"
    assert np.isnan(d.values[:, 0, 1]).all() and d.measured[1, 0]
    w = 2 * np.pi * 100.0
    k = int(np.argmin(np.abs(d.frequency - 100.0)))
    assert d.frequency[k] == 100.0
    assert_allclose(d.values[k, 0, 0], IN_PER_LBF / (1000.0 - 0.05 * w**2 + 0.2j * w), rtol=1e-14)


def test_default_units_are_fixed_to_fit_the_quantity(tmp_path):
    """FRFData's default units are SI receptance; written accelerance gets m/s^2/N, values unchanged."""
    data = FRFData(np.array([1.0, 2.0]), np.ones((2, 1, 1)) * (3 + 4j), ("1Z+",), ("1Z+",), "accelerance")
    write_hdf5(data, tmp_path / "a.h5")
    back = read_hdf5(tmp_path / "a.h5")
    assert back.units.response == "m/s^2" and back.units.known
    assert_array_equal(back.values, data.values)


def test_unknown_units_are_kept_by_name(tmp_path):
    data = FRFData(np.array([1.0]), np.ones((1, 1, 1)), ("1Z+",), ("1Z+",), "receptance",
                   make_units("furlong", "N", "receptance"))
    write_hdf5(data, tmp_path / "u.h5")
    back = read_hdf5(tmp_path / "u.h5")
    assert back.units == data.units and not back.units.known
    assert any("not recognised" in n for n in back.notices)


def test_writing_twice_gives_identical_bytes(tmp_path, accelerance_with_coherence):
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    write_hdf5(accelerance_with_coherence, a)
    time.sleep(1.1)  # HDF5 time stamps have one-second resolution
    write_hdf5(accelerance_with_coherence, b)
    assert a.read_bytes() == b.read_bytes()
    with h5py.File(a) as f:
        for name in ("frequency", "frf", "responses", "references", "coherence"):
            info = h5py.h5o.get_info(f[name].id)
            assert (info.atime, info.mtime, info.ctime, info.btime) == (0, 0, 0, 0)


def test_write_is_atomic(tmp_path, receptance_in_lbf, monkeypatch):
    p = tmp_path / "out.h5"
    p.write_bytes(b"old content")

    def broken(tmp, data, units, frf):
        with h5py.File(tmp, "w") as f:
            f.create_dataset("frequency", data=data.frequency)
        raise RuntimeError("disk full")

    monkeypatch.setattr(h5mod, "_write_layout", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        write_hdf5(receptance_in_lbf, p)
    assert p.read_bytes() == b"old content"
    assert [q.name for q in tmp_path.iterdir()] == ["out.h5"]


def test_negative_directions_are_folded(tmp_path):
    p = h5(tmp_path / "neg.h5", _attrs={"format": "frfid-frf", "format_version": 1, "quantity": "receptance",
                                        "response_unit": "m", "force_unit": "N"},
           frequency=np.array([1.0]), frf=np.array([[[1.0, 2.0], [3.0, 4.0]]], dtype=complex),
           responses=["1Z-", "2Z+"], references=["1Z+", "2X-"])
    d = read_hdf5(p)
    assert d.responses == (DOF(1, "Z"), DOF(2, "Z")) and d.references == (DOF(1, "Z"), DOF(2, "X"))
    assert_array_equal(d.values[0].real, [[-1.0, 2.0], [3.0, -4.0]])
    assert any("1Z-" in n and "2X-" in n for n in d.notices)


# ---------------------------------------------------------------------- frfid layout: errors
def layout_file(tmp_path: Path) -> Path:
    data = FRFData(np.array([1.0, 2.0]), np.ones((2, 2, 1)), ("1Z+", "2Z+"), ("1Z+",), "receptance")
    write_hdf5(data, tmp_path / "l.h5")
    return tmp_path / "l.h5"


@pytest.mark.parametrize(("change", "message"), [
    (lambda f: f.attrs.__setitem__("format_version", 2), r"version 2.*newer frfid"),
    (lambda f: f.__delitem__("references"), r"without the 'references' dataset; the file has: .*frf \[2, 2, 1\]"),
    (lambda f: f.attrs.__delitem__("force_unit"), r"root attribute 'force_unit'"),
    (lambda f: f.attrs.__setitem__("quantity", "displacement"), r"unknown quantity 'displacement'"),
    (lambda f: (f.__delitem__("responses"), f.create_dataset("responses", data=np.array([b"1Z+"]))),
     r"dataset '/frf' has shape \[2, 2, 1\].*\[2, 1, 1\]"),
    (lambda f: f.create_dataset("coherence", data=np.ones(3)), r"coherence.*shape of 'frf'"),
    (lambda f: f.attrs.__setitem__("averages", 0), r"'averages' is not a positive integer"),
])
def test_layout_errors(tmp_path, change, message):
    p = layout_file(tmp_path)
    with h5py.File(p, "r+") as f:
        change(f)
    with pytest.raises(InputError, match=message) as exc:
        read(p)
    assert exc.value.path == str(p)


def test_layout_quantity_option_must_agree(tmp_path):
    p = layout_file(tmp_path)
    assert read(p, quantity="receptance").quantity == "receptance"
    with pytest.raises(InputError, match=r"says its FRFs are receptance, but mobility"):
        read(p, quantity="mobility")


# ---------------------------------------------------------------------- generic HDF5: layouts
def test_generic_native_complex_with_units_attribute(tmp_path):
    rng = np.random.default_rng(3)
    H = rng.standard_normal((6, 2, 2)) + 1j * rng.standard_normal((6, 2, 2))
    f = np.arange(1.0, 7.0)
    p = h5(tmp_path / "g.h5", frf=(H, {"quantity": "Inertance", "units": "in/s^2/lbf"}), freq=f,
           dofs=["1Z+", "2Z+"])
    d = read(p)
    assert d.format == "hdf5" and d.quantity == "accelerance"
    assert_allclose(d.values, H * IN_PER_LBF, rtol=1e-15)
    assert d.units.response == "in/s^2" and d.units.length == "in"
    assert_array_equal(d.frequency, f)
    assert not any("SI assumed" in n for n in d.notices)


@pytest.mark.parametrize("fields", [("real", "imag"), ("r", "i"), ("Re", "Im")])
def test_generic_compound_complex(tmp_path, fields):
    rng = np.random.default_rng(5)
    H = rng.standard_normal((4, 2, 2)) + 1j * rng.standard_normal((4, 2, 2))
    comp = np.empty(H.shape, dtype=[(fields[0], "<f8"), (fields[1], "<f4")])
    comp[fields[0]], comp[fields[1]] = H.real, H.imag
    p = h5(tmp_path / "c.h5", H=comp, f=np.array([0.0, 1.0, 2.0, 3.0]), DOFs=["1X+", "1Y+"],
           _attrs={"quantity": "receptance"})
    d = read_hdf5(p)
    assert_array_equal(d.values.real, H.real)
    assert_array_equal(d.values.imag, H.imag.astype(np.float32))
    assert d.responses == (DOF(1, "X"), DOF(1, "Y"))
    assert any("SI assumed (m/N)" in n for n in d.notices)


def test_generic_frequency_last_axis(tmp_path):
    rng = np.random.default_rng(9)
    H = rng.standard_normal((7, 2, 3)) + 1j * rng.standard_normal((7, 2, 3))
    p = h5(tmp_path / "t.h5", frf=(np.transpose(H, (1, 2, 0)), {"quantity": "mobility"}),
           frequency=np.linspace(10, 70, 7), responses=["1Z+", "2Z+"], references=["1Z+", "2Z+", "3Z+"])
    d = read_hdf5(p)
    assert d.values.shape == (7, 2, 3)
    assert_array_equal(d.values, H)
    assert any("took the last axis as frequency" in n for n in d.notices)


def test_generic_single_frf_with_response_and_reference(tmp_path):
    H = np.array([1 + 1j, 2 + 2j, 3 + 3j])
    p = h5(tmp_path / "s.h5", h=H, freqs=np.array([1.0, 2.0, 4.0]), dof=["3Y+", "5Y+"],
           _attrs={"quantity": "receptance", "response_unit": "mm", "force_unit": "N"})
    d = read_hdf5(p)
    assert d.responses == (DOF(3, "Y"),) and d.references == (DOF(5, "Y"),)
    assert_allclose(d.values[:, 0, 0], H * 1e-3, rtol=1e-15)


def test_generic_single_point_frf_and_rad_per_s(tmp_path):
    w = np.array([2 * np.pi, 4 * np.pi])
    p = h5(tmp_path / "s.h5", Hxf=np.array([5.0, 6.0]), Frequency=(w, {"units": "rad/s"}), dofs=["9RX+"])
    d = read_hdf5(p, quantity="receptance")
    assert_allclose(d.frequency, [1.0, 2.0], rtol=1e-15)
    assert_array_equal(d.values[:, 0, 0], [5.0, 6.0])
    assert d.responses == (DOF(9, "RX"),)
    assert any("real-valued" in n for n in d.notices) and any("rad/s" in n for n in d.notices)


def test_generic_two_dimensional_one_reference(tmp_path):
    H = np.arange(12.0).reshape(4, 3) + 1j
    p = h5(tmp_path / "2d.h5", frf=H, freq=np.arange(4.0), responses=["1Z+", "2Z+", "3Z+"], references=["1Z+"],
           _attrs={"quantity": "receptance"})
    d = read_hdf5(p)
    assert d.values.shape == (4, 3, 1)
    assert_array_equal(d.values[:, :, 0], H)
    assert any("one reference" in n for n in d.notices)


def test_generic_named_options_in_groups(tmp_path):
    H = np.ones((3, 2, 2)) * (1 - 2j)
    p = h5(tmp_path / "n.h5", run1__Hxy=(H, {"quantity": "receptance"}), run1__fr=np.array([1.0, 2.0, 3.0]),
           run1__resp=["1Z+", "2Z+"], run1__ref=np.array([[1, 3], [2, -3]]), frf=np.zeros(1))
    d = read(p, h5_frf="run1/Hxy", h5_freq="/run1/fr", h5_dofs="run1/resp, run1/ref")
    assert d.references == (DOF(1, "Z"), DOF(2, "Z"))  # numeric (node, code); 2 -Z folded to 2Z+
    assert_array_equal(d.values[:, :, 0], H[:, :, 0])
    assert_array_equal(d.values[:, :, 1], -H[:, :, 1])


def test_generic_defaults_inside_one_group(tmp_path):
    p = h5(tmp_path / "g.h5", meas__frf=np.ones((2, 1, 1)) + 0j, meas__freq=np.array([1.0, 2.0]),
           meas__dofs=["1Z+"], meas__coherence=np.full((2, 1, 1), 0.9), _attrs={"quantity": "receptance"})
    d = read(p)
    assert_array_equal(d.coherence, np.full((2, 1, 1), 0.9))
    assert d.n_lines == 2


def test_generic_metadata_as_datasets(tmp_path):
    p = h5(tmp_path / "m.h5", frf=np.ones((2, 1, 1)) + 0j, freq=np.array([1.0, 2.0]), dofs=["1Z+"],
           quantity=np.bytes_(b"mobility"), units=["in/s/lbf"], averages=np.array([16]))
    d = read(p)
    assert d.quantity == "mobility" and d.averages == 16 and d.units.response == "in/s"
    assert_allclose(d.values, IN_PER_LBF, rtol=1e-15)


def test_generic_quantity_argument_and_conflict(tmp_path):
    p = h5(tmp_path / "q.h5", frf=np.ones((2, 1, 1)) + 0j, freq=np.array([1.0, 2.0]), dofs=["1Z+"])
    assert read(p, quantity="mobility").quantity == "mobility"
    with pytest.raises(InputError, match=r"does not say .*--quantity"):
        read(p)
    with h5py.File(p, "r+") as f:
        f["frf"].attrs["quantity"] = "accelerance"
    assert read(p).quantity == "accelerance"
    with pytest.raises(InputError, match=r"holds accelerance, but --quantity says mobility"):
        read(p, quantity="mobility")


# ---------------------------------------------------------------------- generic HDF5: errors
def test_missing_named_dataset_lists_what_exists(tmp_path):
    p, _, _ = generic(tmp_path, extra__temperature=np.zeros(3))
    with pytest.raises(InputError) as exc:
        read(p, h5_frf="H_measured")
    msg = error_text(exc)
    assert msg.startswith(f"{p}: no dataset '/H_measured' (named by --h5-frf)")
    for listed in ("frf [6, 2, 2] complex128", "freq [6] float64", "dofs [2] string", "extra/temperature [3]"):
        assert listed in msg


def test_no_default_frf_lists_what_exists(tmp_path):
    p = h5(tmp_path / "x.h5", data=np.ones((2, 2)), freq=np.array([1.0, 2.0]))
    with pytest.raises(InputError, match=r"no FRF dataset: looked for frf, FRF, H, h, Hxf .*--h5-frf.*"
                                         r"the file has: data \[2, 2\] float64, freq \[2\] float64"):
        read(p)


def test_missing_frequency_and_dofs(tmp_path):
    p = h5(tmp_path / "x.h5", frf=np.ones((2, 1, 1)), w=np.array([1.0, 2.0]))
    with pytest.raises(InputError, match=r"no frequency dataset next to dataset '/frf'.*--h5-freq"):
        read(p, quantity="receptance")
    with pytest.raises(InputError, match=r"no DOF names next to dataset '/frf'.*--h5-dofs"):
        read(p, quantity="receptance", h5_freq="w")


def test_ambiguous_groups_and_group_named(tmp_path):
    p = h5(tmp_path / "x.h5", a__frf=np.ones(2), b__H=np.ones(2))
    with pytest.raises(InputError, match=r"several FRF datasets \(dataset '/a/frf', dataset '/b/H'\)"):
        read(p)
    with pytest.raises(InputError, match=r"dataset '/a' \(named by --h5-frf\) is a group"):
        read(p, h5_frf="a")


@pytest.mark.parametrize(("spec", "message"), [
    ({"frf": np.ones((7, 2, 2))},
     r"dataset '/frf' has shape \[7, 2, 2\]; with 6 frequency lines \(in dataset '/freq'\) expected"),
    ({"frf": np.ones((6, 2, 2, 1))}, r"shape \[6, 2, 2, 1\]"),
    ({"frf": np.full((6, 2, 2), 1j * np.inf)}, r"dataset '/frf' has 24 infinite value\(s\) \(first at index \[0, 0"),
    ({"freq": np.array([1.0, 2.0, np.nan, 4.0, 5.0, 6.0])}, r"dataset '/freq' has 1 non-finite value.*index 2"),
    ({"freq": np.array([1.0, 2.0, 2.0, 4.0, 5.0, 6.0])}, r"dataset '/freq' is not strictly increasing \(index 1"),
    ({"freq": np.arange(6.0) - 1}, r"starts below 0 Hz"),
    ({"freq": np.arange(6.0) + 1j}, r"dataset '/freq' is complex"),
    ({"freq": np.ones((6, 2))}, r"dataset '/freq' has shape \[6, 2\]"),
    ({"freq": (np.arange(1.0, 7.0), {"units": "ms"})}, r"units 'ms', not a frequency unit"),
    ({"freq": (np.arange(1.0, 7.0), {"units": "MHZ"})}, r"'MHZ' could be MHz \(megahertz\) or mHz"),
    ({"dofs": ["1Z+", "2Z+", "3Z+"]}, r"DOF count mismatch: dataset '/dofs' has 3 names, but dataset '/frf' has 2"),
    ({"dofs": ["1Z+", "banana"]}, r"dataset '/dofs': entry 2, 'banana', is not a DOF name"),
    ({"dofs": np.array([1.5, 2.5])}, r"dataset '/dofs' should hold DOF names"),
    ({"frf": ["a", "b"]}, r"dataset '/frf' holds text or object references, not numbers"),
    ({"frf": np.zeros((6, 2, 2), dtype=[("mag", "<f8"), ("phase", "<f8")])},
     r"compound type with fields \(mag, phase\): expected complex"),
    ({"frf": (np.ones((6, 2, 2)), {"quantity": "transmissibility"})}, r"unknown quantity 'transmissibility'"),
    ({"frf": (np.ones((6, 2, 2)), {"quantity": "receptance", "units": "inches"})}, r"'units' of dataset '/frf'"),
    ({"frf": (np.ones((6, 2, 2)), {"quantity": "receptance", "averages": -3})}, r"'averages' .* not a positive"),
    ({"coherence": np.ones((6, 2))}, r"dataset '/coherence' has shape \[6, 2\], but dataset '/frf' \[6, 2, 2\]"),
])
def test_generic_errors(tmp_path, spec, message):
    p, _, _ = generic(tmp_path, **spec)
    with pytest.raises(InputError, match=message) as exc:
        read(p, quantity="receptance")
    assert exc.value.path == str(p)


def test_random_bytes_behind_an_hdf5_signature(tmp_path):
    p = tmp_path / "junk.h5"
    p.write_bytes(b"\x89HDF\r\n\x1a\n" + np.random.default_rng(0).bytes(4000))
    assert sniff(p) == "hdf5"
    with pytest.raises(InputError, match=r"not a readable HDF5 file") as exc:
        read(p)
    assert exc.value.path == str(p)


@pytest.mark.parametrize("keep", [0.1, 0.5, 0.9])
def test_truncated_file(tmp_path, receptance_in_lbf, keep):
    p = tmp_path / "full.h5"
    write_hdf5(receptance_in_lbf, p)
    raw = p.read_bytes()
    cut = tmp_path / "cut.h5"
    cut.write_bytes(raw[:int(len(raw) * keep)])
    with pytest.raises(InputError, match=r"cut\.h5: ") as exc:
        read(cut)
    assert "Traceback" not in str(exc.value)


def test_damage_deep_inside_is_an_input_error(tmp_path, receptance_in_lbf):
    """Break the global heap holding the strings: the file opens, reading the attributes or names fails."""
    p = tmp_path / "d.h5"
    write_hdf5(receptance_in_lbf, p)
    raw = p.read_bytes()
    assert raw.count(b"GCOL") >= 1
    p.write_bytes(raw.replace(b"GCOL", b"XXXX"))
    with pytest.raises(InputError, match=r"d\.h5: .*bad global heap collection signature"):
        read(p)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_hdf5(tmp_path / "nope.h5")
    with pytest.raises(InputError, match="is a directory"):
        read_hdf5(tmp_path)
