"""Inputs the engine cannot use give an InputError with a clear one-line message naming the file(s)."""

from __future__ import annotations

import numpy as np
import pytest

from frfid.engine import Connection, identify
from frfid.errors import InputError
from frfid.frf import FRFData
from frfid.simulate import Structure, to_frfdata
from tests.engine_cases import steel_bar


@pytest.fixture(scope="module")
def pair() -> tuple[FRFData, FRFData]:
    s = Structure([steel_bar()]).ground("3Z+", 2e5, 40.0).ground("11Z+", 1e6, 100.0)
    f = np.linspace(5, 805, 200)
    d = ["3Z+", "11Z+"]
    return (to_frfdata(f, s.receptance(f, d), d, source="conn.uff"),
            to_frfdata(f, s.without_connections().receptance(f, d), d, source="free.uff"))


def _one_line(message: str) -> None:
    assert "\n" not in message and message.strip() == message


def test_connection_dof_not_measured(pair: tuple[FRFData, FRFData]) -> None:
    conn, free = pair
    with pytest.raises(InputError) as exc:
        identify(conn, free, [Connection.ground("7Z+")])
    assert str(exc.value) == ("conn.uff: connection 7Z+: DOF 7Z+ is not measured in the connected state "
                              "(measured: 3Z+, 11Z+)")
    only_conn = to_frfdata(conn.frequency, np.ones((200, 1, 1)), ["3Z+"], source="free1.uff")
    with pytest.raises(InputError) as exc:
        identify(conn, only_conn, [Connection.pair("3Z+", "11Z+")])
    assert str(exc.value) == ("free1.uff: connection 3Z+:11Z+: DOF 11Z+ is not measured in the free state "
                              "(measured: 3Z+)")
    _one_line(str(exc.value))


def test_no_common_dof(pair: tuple[FRFData, FRFData]) -> None:
    conn, _ = pair
    other = to_frfdata(conn.frequency, np.ones((200, 1, 1)), ["99Z+"], source="other.uff")
    with pytest.raises(InputError) as exc:
        identify(conn, other)
    msg = str(exc.value)
    assert msg.startswith("conn.uff: no DOF is measured in both states")
    assert "3Z+, 11Z+" in msg and "other.uff: 99Z+" in msg
    _one_line(msg)


def test_band_leaving_no_lines(pair: tuple[FRFData, FRFData]) -> None:
    conn, free = pair
    with pytest.raises(InputError, match=r"band 900–1000 Hz leaves no frequency line \(the data cover 5–805 Hz\)"):
        identify(conn, free, band=(900.0, 1000.0))
    with pytest.raises(InputError, match="band 50–10 Hz is empty"):
        identify(conn, free, band=(50.0, 10.0))
    with pytest.raises(InputError, match="the band and exclude options leave no frequency line"):
        identify(conn, free, band=(100.0, 200.0), exclude=[(50.0, 300.0)])


def test_grid_mismatch_names_both_files(pair: tuple[FRFData, FRFData]) -> None:
    conn, free = pair
    other = FRFData(free.frequency * 1.01, free.values, free.responses, free.references, source="free.uff")
    with pytest.raises(InputError) as exc:
        identify(conn, other)
    msg = str(exc.value)
    assert msg.startswith("conn.uff: frequency grid differs from free.uff")
    # no line in common: --common-lines could not help, so it is not suggested
    assert "--common-lines" not in msg and "they share only 0 line(s), too few" in msg
    _one_line(msg)
    # every other line of the same grid: 100 lines in common, and --common-lines is the way
    half = FRFData(free.frequency[::2], free.values[::2], free.responses, free.references, source="half.uff")
    with pytest.raises(InputError, match="use --common-lines to keep the 100 lines both share"):
        identify(conn, half)
    # ranges that do not overlap: unrelated files
    far = FRFData(free.frequency + 5000.0, free.values, free.responses, free.references, source="far.uff")
    with pytest.raises(InputError) as exc:
        identify(conn, far)
    assert "--common-lines" not in str(exc.value) and "ranges do not overlap" in str(exc.value)


def test_connection_listed_twice_says_which(pair: tuple[FRFData, FRFData]) -> None:
    conn, free = pair
    with pytest.raises(InputError, match=r"^connection 3Z\+ is listed twice$"):
        identify(conn, free, [Connection.ground("3Z+"), Connection.ground("11Z+"), Connection.ground("3Z+")])
    with pytest.raises(InputError, match=r"connection 11Z\+:3Z\+ is listed twice \(as 3Z\+:11Z\+ and as "
                                         r"11Z\+:3Z\+: the same connection\)"):
        identify(conn, free, [Connection.pair("3Z+", "11Z+"), Connection.pair("11Z+", "3Z+")])


def test_no_shared_line_with_common_lines(pair: tuple[FRFData, FRFData]) -> None:
    conn, free = pair
    shifted = FRFData(free.frequency + 1000.0, free.values, free.responses, free.references, source="free.uff")
    with pytest.raises(InputError, match=r"no frequency line is shared with free\.uff"):
        identify(conn, shifted, common_lines=True)


def test_all_lines_singular(pair: tuple[FRFData, FRFData]) -> None:
    conn, free = pair
    flat = FRFData(conn.frequency, np.ones_like(conn.values), conn.responses, conn.references, source="conn.uff")
    with pytest.raises(InputError) as exc:
        identify(flat, free)
    assert str(exc.value) == ("conn.uff: the FRF matrix over 3Z+, 11Z+ is singular or not finite on every line "
                              "used (with free.uff)")


def test_incomplete_matrix_names_the_missing_pairs(pair: tuple[FRFData, FRFData]) -> None:
    conn, free = pair
    values = conn.values.copy()
    values[:, 0, 1] = values[:, 1, 0] = np.nan
    holey = FRFData(conn.frequency, values, conn.responses, conn.references, source="conn.uff")
    with pytest.raises(InputError, match=r"conn\.uff: cannot complete the FRF matrix over 3Z\+, 11Z\+"):
        identify(holey, free)


def test_options_are_checked(pair: tuple[FRFData, FRFData]) -> None:
    conn, free = pair
    with pytest.raises(InputError, match="unknown model 'kdx'"):
        identify(conn, free, model="kdx")
    with pytest.raises(InputError, match="unknown noise model"):
        identify(conn, free, noise="white")
    with pytest.raises(InputError, match="confidence must lie between 0 and 1"):
        identify(conn, free, confidence=95)
    with pytest.raises(InputError, match="noise model 'coherence' needs coherence"):
        identify(conn, free, noise="coherence")
    with pytest.raises(InputError, match="listed twice"):
        identify(conn, free, [Connection.ground("3Z+"), Connection.ground("3Z+")])
    with pytest.raises(InputError, match="no free-state data given"):
        identify(conn, [])
