"""DOF names, units and the FRF data model."""

from __future__ import annotations

import numpy as np
import pytest

from frfid.dof import DOF, parse_dof
from frfid.errors import InputError
from frfid.frf import FRFData, block_diagonal, check_same_grid, common_lines, same_grid
from frfid.units import G0, make_units, parse_response_unit


@pytest.mark.parametrize(("text", "expected"), [
    ("101Z+", DOF(101, "Z", 1)), ("101Z", DOF(101, "Z", 1)), ("101+Z", DOF(101, "Z", 1)),
    ("101-RX", DOF(101, "RX", -1)), ("7RX-", DOF(7, "RX", -1)), ("3:y+", DOF(3, "Y", 1)),
    ("12.-3", DOF(12, "Z", -1)), ("12.4", DOF(12, "RX", 1)), ("5S", DOF(5, "", 1)), ("5", DOF(5, "", 1)),
])
def test_parse_dof(text: str, expected: DOF) -> None:
    assert parse_dof(text) == expected


def test_dof_names_and_codes() -> None:
    assert DOF(101, "Z").name == "101Z+"
    assert DOF(7, "RX", -1).name == "7RX-"
    assert DOF.from_uff(3, -2) == DOF(3, "Y", -1)
    assert DOF.from_uff(3, -2).code == -2
    assert DOF(3, "Y", -1).positive().name == "3Y+"
    for bad in ("Z+", "101Q", "101+Z+", "", "1.9"):
        with pytest.raises(ValueError):
            parse_dof(bad)


def test_units() -> None:
    u = make_units("in", "lbf", "receptance")
    assert u.known and u.stiffness == "lbf/in"
    assert u.to_si == pytest.approx(0.0254 / 4.4482216152605)
    assert u.stiffness_to_si == pytest.approx(4.4482216152605 / 0.0254)  # 175.1268 N/m per lbf/in
    assert make_units("g", "N", "accelerance").to_si == G0
    assert make_units("g", "N", "accelerance").stiffness == "N/m"  # no length unit in g: SI
    assert make_units("mm/s", "N", "mobility").to_si == pytest.approx(1e-3)
    assert parse_response_unit("m/s^2", "accelerance") == (1.0, "m")
    assert parse_response_unit("m/s2", "accelerance") == (1.0, "m")
    assert parse_response_unit("m/s", "accelerance") is None  # wrong time power for the quantity
    unknown = make_units("furlong", "N", "receptance")
    assert not unknown.known and unknown.to_si == 1.0


def _data(f: np.ndarray, quantity: str = "receptance", **kw: object) -> FRFData:
    H = np.ones((f.size, 1, 1), complex) * (2.0 + 1.0j)
    return FRFData(f, H, ["1Z+"], ["1Z+"], quantity, **kw)  # type: ignore[arg-type]


def test_quantity_conversion_drops_0hz() -> None:
    f = np.array([0.0, 1.0, 2.0])
    acc = _data(f, "accelerance").to_receptance()
    assert acc.n_lines == 2 and any("0 Hz" in n for n in acc.notices)
    w = 2 * np.pi * np.array([1.0, 2.0])
    np.testing.assert_allclose(acc.values[:, 0, 0], -(2 + 1j) / w**2)
    mob = _data(f, "mobility").to_receptance()
    np.testing.assert_allclose(mob.values[:, 0, 0], (2 + 1j) / (1j * w))


def test_model_validation() -> None:
    with pytest.raises(InputError, match="strictly increasing"):
        _data(np.array([1.0, 1.0, 2.0]))
    with pytest.raises(InputError, match="shape"):
        FRFData(np.arange(1.0, 4.0), np.zeros((3, 2, 1)), ["1Z+"], ["1Z+"])
    with pytest.raises(InputError, match="infinities"):
        FRFData(np.arange(1.0, 3.0), np.array([[[np.inf]], [[1.0]]]), ["1Z+"], ["1Z+"])


def test_matrix_reciprocity_fill_and_missing() -> None:
    f = np.arange(1.0, 4.0)
    # responses 1Z, 2Z; reference 1Z only: H_21 measured, H_12 by reciprocity, H_22 missing
    v = np.array([[[1.0], [2.0]]] * 3, complex)
    d = FRFData(f, v, ["1Z+", "2Z+"], ["1Z+"], source="x.uff")
    m, notes = d.matrix(["1Z+"])
    assert m.shape == (3, 1, 1) and not notes
    with pytest.raises(InputError, match=r"2Z\+/2Z\+"):
        d.matrix(["1Z+", "2Z+"])
    v2 = np.array([[[1.0, np.nan], [2.0, 5.0]]] * 3, complex)
    d2 = FRFData(f, v2, ["1Z+", "2Z+"], ["1Z+", "2Z+"], source="y.uff")
    m2, notes2 = d2.matrix(["1Z+", "2Z+"])
    assert m2[0, 0, 1] == 2.0 and m2[0, 1, 0] == 2.0 and "reciprocity" in notes2[0]


def test_grid_tolerance() -> None:
    f = 0.5 + 0.15625 * np.arange(6400)
    rounded = float(f"{0.5:.5e}") + float(f"{0.15625 * 1.000001:.5e}") * np.arange(6400)
    a, b = _data(f, source="a"), _data(rounded, source="b")
    assert same_grid(a, b)
    c = _data(f * 1.001, source="c.uff")
    assert not same_grid(a, c)
    with pytest.raises(InputError, match=r"c\.uff.*grid differs"):
        check_same_grid(c, a)
    ia, ib = common_lines(_data(np.arange(1.0, 11.0)), _data(np.arange(5.0, 21.0)))
    np.testing.assert_array_equal(ia, np.arange(4, 10))
    np.testing.assert_array_equal(ib, np.arange(0, 6))


def test_block_diagonal() -> None:
    f = np.arange(1.0, 4.0)
    a = FRFData(f, np.full((3, 1, 1), 1.0 + 0j), ["1Z+"], ["1Z+"], source="a")
    b = FRFData(f, np.full((3, 1, 1), 2.0 + 0j), ["101Z+"], ["101Z+"], source="b")
    ab = block_diagonal([a, b])
    m, _ = ab.matrix(["1Z+", "101Z+"])
    np.testing.assert_array_equal(m[0], [[1, 0], [0, 2]])
    with pytest.raises(InputError, match="distinct DOFs"):
        block_diagonal([a, a])
