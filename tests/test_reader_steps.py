"""The steps every reader and writer shares, each in its one home (frf.py, units.py, dofunits.py, resources.py),
checked against values known by construction; and that the readers give the same answers through them."""

from __future__ import annotations

import numpy as np
import pytest

from frfid.dof import DOF
from frfid.dofunits import si_factors
from frfid.errors import InputError
from frfid.frf import COHERENCE_TOL, FRFData, check_quantity, checked_coherence, normalize_quantity
from frfid.units import INCH, LBF, SI_RESPONSE, make_units, response_unit


# ---------------------------------------------------------------------- quantities
@pytest.mark.parametrize(("text", "quantity"), [
    ("receptance", "receptance"), ("Mobility", "mobility"), ("  ACCELERANCE ", "accelerance"),
    ("inertance", "accelerance"), ("Compliance", "receptance"), ("dynamic   compliance", "receptance"),
])
def test_quantity_names_and_synonyms(text, quantity):
    assert normalize_quantity(text, "f.h5") == quantity


def test_an_unknown_quantity_name_says_where_it_came_from():
    with pytest.raises(InputError) as err:
        normalize_quantity("strain", "f.h5", "--quantity: ")
    assert str(err.value) == ("f.h5: --quantity: unknown quantity 'strain' (expected receptance, mobility or "
                              "accelerance)")


def test_check_quantity_takes_the_exact_names_only():
    assert check_quantity("mobility", "f.uff") == "mobility"
    with pytest.raises(InputError) as err:
        check_quantity("Mobility", "f.uff")
    assert str(err.value) == "f.uff: unknown quantity 'Mobility' (expected one of receptance, mobility, accelerance)"


# ---------------------------------------------------------------------- coherence
def test_coherence_round_off_is_clipped_and_nan_kept():
    c = np.array([0.5, 1.0 + COHERENCE_TOL / 2, -COHERENCE_TOL / 2, np.nan])
    out = checked_coherence(c, "f.uff", "dataset 3: ")
    assert out[:3].tolist() == [0.5, 1.0, 0.0] and np.isnan(out[3])


def test_coherence_in_range_is_returned_as_it_is():
    c = np.array([0.0, 0.25, 1.0])
    assert checked_coherence(c, "f.uff") is c


def test_coherence_beyond_round_off_is_refused_naming_the_record():
    with pytest.raises(InputError) as err:
        checked_coherence(np.array([0.2, 1.5]), "f.uff", "dataset 3: ")
    assert str(err.value) == "f.uff: dataset 3: coherence outside [0, 1] (0.2 … 1.5)"


def test_frfdata_and_the_shared_check_agree_on_coherence():
    """FRFData's own check (in __post_init__) and checked_coherence take the same values to the same result."""
    rng = np.random.default_rng(3)
    c = rng.uniform(-0.5e-6, 1 + 0.5e-6, (4, 1, 1))
    c[1] = np.nan
    data = FRFData(np.arange(1.0, 5.0), np.ones((4, 1, 1)), ("1Z+",), ("1Z+",), coherence=c)
    np.testing.assert_array_equal(data.coherence, checked_coherence(c, None))


# ---------------------------------------------------------------------- units
def test_response_units_of_each_quantity():
    assert SI_RESPONSE == {"receptance": "m", "mobility": "m/s", "accelerance": "m/s^2"}
    assert response_unit("in", "mobility") == "in/s"
    assert response_unit("rad", "accelerance") == "rad/s^2"


def test_si_factors_uniform_and_per_entry():
    units = make_units("in", "lbf", "receptance")
    z, ry = DOF(1, "Z"), DOF(1, "RY")
    factor, problems = si_factors(units, [z], [z], "receptance")
    assert problems == [] and factor == pytest.approx(INCH / LBF, rel=1e-15)
    matrix, problems = si_factors(units, [z, ry], [z, ry], "receptance")
    assert problems == []
    expected = np.array([[INCH / LBF, INCH / (LBF * INCH)], [1 / LBF, 1 / (LBF * INCH)]])
    np.testing.assert_allclose(matrix, expected, rtol=1e-14)


# ---------------------------------------------------------------------- memory
def test_read_limit_is_the_share_of_available_memory(monkeypatch):
    import frfid.resources as resources

    monkeypatch.setattr(resources, "available_memory", lambda: 3 * 10**9)
    assert resources.read_limit() == int(3 * 10**9 * resources.READ_SHARE) == 1_500_000_000
    monkeypatch.setattr(resources, "available_memory", lambda: None)
    assert resources.read_limit() is None


def test_available_memory_is_a_positive_byte_count_here():
    """On Linux /proc/meminfo says; the figure is bounded by physical memory."""
    import os

    from frfid.resources import available_memory

    avail = available_memory()
    assert avail is not None and 0 < avail <= os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
