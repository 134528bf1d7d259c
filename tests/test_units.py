"""The one unit table (frfid/units.py): case-sensitive symbols, compound FRF units, abscissa units, in every reader."""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
import pyuff

from frfid.errors import InputError
from frfid.io import read
from frfid.units import (
    DOF_EXCITATION_KIND,
    DOF_RESPONSE_KIND,
    G0,
    AmbiguousUnitError,
    frequency_factor,
    make_units,
    parse_frf_unit,
    parse_unit,
    split_frf_unit,
)

LBF, INCH = 4.4482216152605, 0.0254


@pytest.mark.parametrize(("label", "kind", "si"), [
    ("MN", "force", 1e6), ("mN", "force", 1e-3), ("kN", "force", 1e3), ("N", "force", 1.0), ("lbf", "force", LBF),
    ("LBF", "force", LBF), ("KN", "force", 1e3), ("mm", "length", 1e-3), ("MM", "length", 1e-3),
    ("in", "length", INCH), ("µm", "length", 1e-6), ("nm", "length", 1e-9), ("g", "acceleration", G0),
    ("G", "acceleration", G0), ("m/s^2", "acceleration", 1.0), ("m/s2", "acceleration", 1.0),
    ("m/s²", "acceleration", 1.0), ("m s^-2", "acceleration", 1.0), ("in/s", "velocity", INCH),
    ("N·m", "moment", 1.0), ("N*m", "moment", 1.0), ("N-m", "moment", 1.0), ("Nm", "moment", 1.0),
    ("kNm", "moment", 1e3), ("lbf·in", "moment", LBF * INCH), ("in-lbf", "moment", LBF * INCH),
    ("rad", "angle", 1.0), ("mrad", "angle", 1e-3), ("deg", "angle", math.pi / 180),
    ("kHz", "frequency", 1e3), ("Hz", "frequency", 1.0), ("CPM", "frequency", 1 / 60),
    ("rad/s", "angular frequency", 1.0), ("kg", "mass", 1.0),
])
def test_table_kinds_and_factors(label, kind, si):
    m = parse_unit(label)
    assert m is not None and m.kind == kind
    assert m.si == pytest.approx(si, rel=1e-15)


@pytest.mark.parametrize(("label", "meanings"), [
    ("mn", ["MN (meganewton)", "mN (millinewton)"]), ("Mn", ["MN (meganewton)", "mN (millinewton)"]),
    ("MHZ", ["MHz (megahertz)", "mHz (millihertz)"]), ("NM", ["nm (nanometre)", "N·m"]),
])
def test_ambiguous_labels_are_refused_with_what_they_could_mean(label, meanings):
    with pytest.raises(AmbiguousUnitError) as exc:
        parse_unit(label)
    for text in meanings:
        assert text in str(exc.value)


def test_unknown_labels_are_none_not_guessed():
    for label in ("inches", "Pa", "foo", "m/s^3", "", "2 m"):
        assert parse_unit(label) is None or (label == "m/s^3" and parse_unit(label).kind is None)


@pytest.mark.parametrize(("label", "split", "kinds", "quantity", "to_si"), [
    ("m/N", ("m", "N"), ("translation", "translation"), "receptance", 1.0),
    ("mm/s/N", ("mm/s", "N"), ("translation", "translation"), "mobility", 1e-3),
    ("g/lbf", ("g", "lbf"), ("translation", "translation"), "accelerance", G0 / LBF),
    ("in/s/lbf", ("in/s", "lbf"), ("translation", "translation"), "mobility", INCH / LBF),
    ("(m/s^2)/N", ("m/s^2", "N"), ("translation", "translation"), "accelerance", 1.0),
    ("(1/N)*(m/s²)", ("m/s²", "N"), ("translation", "translation"), "accelerance", 1.0),
    ("m/MN", ("m", "MN"), ("translation", "translation"), "receptance", 1e-6),
    ("rad/N", ("rad", "N"), ("rotation", "translation"), "receptance", 1.0),
    ("rad/(N·m)", ("rad", "N·m"), ("rotation", "rotation"), "receptance", 1.0),
    ("m/(N·m)", ("m", "N·m"), ("translation", "rotation"), "receptance", 1.0),
    ("rad/s^2/(lbf·in)", ("rad/s^2", "lbf·in"), ("rotation", "rotation"), "accelerance", 1 / (LBF * INCH)),
])
def test_compound_frf_units(label, split, kinds, quantity, to_si):
    assert split_frf_unit(label) == split
    unit = parse_frf_unit(*split)
    assert unit is not None and unit.dof_kinds == kinds and unit.quantity == quantity
    assert unit.to_si == pytest.approx(to_si, rel=1e-15)
    assert DOF_RESPONSE_KIND[kinds[0]] == unit.response_kind and DOF_EXCITATION_KIND[kinds[1]] == unit.excitation_kind


def test_dof_kinds_key_into_the_table():
    from frfid.dof import parse_dof

    assert [parse_dof(t).kind for t in ("1Z+", "7RY-", "3S")] == ["translation", "rotation", "scalar"]
    rotation = parse_frf_unit("rad", "N·m")
    assert rotation is not None
    assert rotation.response_kind == DOF_RESPONSE_KIND[parse_dof("7RY+").kind]
    assert rotation.excitation_kind == DOF_EXCITATION_KIND[parse_dof("7RY+").kind]


def test_make_units_is_case_sensitive():
    """k from a file in m/s^2 over MN is 1e9 times k from one in m/s^2 over mN (was read as the same)."""
    assert make_units("m/s^2", "MN", "accelerance").to_si == pytest.approx(1e-6, rel=1e-15)
    assert make_units("m/s^2", "mN", "accelerance").to_si == pytest.approx(1e3, rel=1e-15)
    assert make_units("mm", "MN", "receptance").stiffness_to_si == pytest.approx(1e9, rel=1e-15)
    with pytest.raises(AmbiguousUnitError):
        make_units("m", "mn", "receptance")


@pytest.mark.parametrize(("label", "hz"), [
    ("Hz", 1.0), ("hz", 1.0), ("kHz", 1e3), ("KHZ", 1e3), ("MHz", 1e6), ("1/s", 1.0), ("cps", 1.0),
    ("rad/s", 1 / (2 * math.pi)), ("rad/sec", 1 / (2 * math.pi)), ("RPM", 1 / 60), ("rpm", 1 / 60),
    ("CPM", 1 / 60), ("rev/min", 1 / 60), ("[Hz]", 1.0), ("(kHz)", 1e3), ("Hertz", 1.0),
    ("cycles/s", 1.0), ("cycles/min", 1 / 60), ("rps", 1.0),
])
def test_abscissa_units(label, hz):
    assert frequency_factor(label) == pytest.approx(hz, rel=1e-15)


@pytest.mark.parametrize("label", ["s", "ms", "m", "order", "Hz/s", "banana"])
def test_abscissa_units_not_frequency(label):
    assert frequency_factor(label) is None


# ---------------------------------------------------------------------- in the readers
F = np.arange(1, 41) * 2.5
H = (1.0 / (1e4 - (2 * np.pi * F) ** 2 * 1e-2 + 1j * 2 * np.pi * F)).astype(complex)


def uff_file(path, *, x_label="Hz", resp="m", force="N", x=F):
    d = pyuff.prepare_58(func_type=4, rsp_node=1, rsp_dir=3, ref_node=1, ref_dir=3, data=H, x=x,
                         abscissa_spacing=1, abscissa_spec_data_type=18, abscissa_axis_units_lab=x_label,
                         ordinate_spec_data_type=8, orddenom_spec_data_type=13, ordinate_axis_units_lab=resp,
                         orddenom_axis_units_lab=force)
    pyuff.UFF(str(path)).write_sets([d], mode="add")
    return path


@pytest.mark.parametrize(("label", "factor"), [("kHz", 1e3), ("KHZ", 1e3), ("RPM", 1 / 60), ("CPM", 1 / 60),
                                               ("rad/s", 1 / (2 * math.pi)), ("Hz", 1.0)])
def test_uff_abscissa_units_converted(tmp_path, label, factor):
    d = read(uff_file(tmp_path / "x.uff", x_label=label))
    np.testing.assert_allclose(d.frequency, F * factor, rtol=1e-9)
    np.testing.assert_allclose(d.values[:, 0, 0], H, rtol=1e-11)


@pytest.mark.parametrize(("label", "message"), [("s", "abscissa unit 's' .* not a frequency unit"),
                                                ("banana", "abscissa unit 'banana'"),
                                                ("MHZ", "could be MHz .megahertz. or mHz")])
def test_uff_unknown_abscissa_refused(tmp_path, label, message):
    with pytest.raises(InputError, match=message):
        read(uff_file(tmp_path / "x.uff", x_label=label))


@pytest.mark.parametrize(("force", "scale"), [("MN", 1e-6), ("mN", 1e3), ("kN", 1e-3), ("N", 1.0)])
def test_uff_force_prefixes_case_sensitive(tmp_path, force, scale):
    d = read(uff_file(tmp_path / "x.uff", force=force))
    np.testing.assert_allclose(d.values[:, 0, 0], H * scale, rtol=1e-11)
    d = read(uff_file(tmp_path / "y.uff", resp=f"m/{force}", force="NONE"))
    np.testing.assert_allclose(d.values[:, 0, 0], H * scale, rtol=1e-11)


def test_uff_ambiguous_force_refused(tmp_path):
    with pytest.raises(InputError, match=r"dataset 1 .*'mn' could be MN \(meganewton\) or mN \(millinewton\)"):
        read(uff_file(tmp_path / "x.uff", force="mn"))


def h5_file(path, freq_units, units="m/N"):
    with h5py.File(path, "w") as f:
        f["frf"] = H
        f["frf"].attrs["quantity"] = "receptance"
        f["frf"].attrs["units"] = units
        f["freq"] = F
        f["freq"].attrs["units"] = freq_units
        f["dofs"] = np.array([b"1Z+", b"2Z+"])
    return path


@pytest.mark.parametrize(("label", "factor"), [("kHz", 1e3), ("KHZ", 1e3), ("RPM", 1 / 60), ("Hz", 1.0)])
def test_hdf5_abscissa_units_from_the_same_table(tmp_path, label, factor):
    d = read(h5_file(tmp_path / "x.h5", label))
    np.testing.assert_allclose(d.frequency, F * factor, rtol=1e-15)


@pytest.mark.parametrize(("units", "scale"), [("m/MN", 1e-6), ("m/mN", 1e3), ("in/lbf", INCH / LBF)])
def test_hdf5_units_case_sensitive(tmp_path, units, scale):
    d = read(h5_file(tmp_path / "x.h5", "Hz", units))
    np.testing.assert_allclose(d.values[:, 0, 0], H * scale, rtol=1e-14)


def test_hdf5_ambiguous_units_refused(tmp_path):
    with pytest.raises(InputError, match="'mn' could be"):
        read(h5_file(tmp_path / "x.h5", "Hz", "m/mn"))
