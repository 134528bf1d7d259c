"""The data lines of an ASCII dataset 58, parsed vectorised (numpy) instead of one Python ``float()`` per field.

pyuff parses every field of the data block with its own ``float()`` call — most of the time frfid spends reading
a large ASCII file. Files in the standard layout (every data line the same fixed-width fields, the last line a
shorter run of whole fields), and in the same layout with every line blank-filled to 80 characters (SDynPy's
writer; pyuff cannot read the padded last line of double-precision data), are parsed here by slicing the
fixed-width columns out of one byte matrix and converting each column with numpy. The result is bit-identical
to pyuff's (``tests/test_uff.py`` compares them on every UFF file the tests know); anything outside these
layouts returns None, and the caller hands the dataset to pyuff, so that non-standard files keep pyuff's
reading and frfid's error messages about it.

The layouts (record 7: ordinate data type, abscissa spacing), as pyuff reads them:

======================  ================  =========================
data type, spacing      Fortran format    fields per line (widths)
======================  ================  =========================
2, 5 (single), any      6E13.5            13 13 13 13 13 13
4, 6 (double), even     4E20.12           20 20 20 20
4 (real double), uneven 2(E13.5,E20.12)   13 20 13 20
6 (complex double), un. 1E13.5,2E20.12    13 20 20
======================  ================  =========================
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["dataset_values", "fixed_width_values"]

_LAYOUTS: dict[tuple[int, int], tuple[tuple[int, ...], int]] = {
    (2, 0): ((13,) * 6, 1), (2, 1): ((13,) * 6, 1), (5, 0): ((13,) * 6, 1), (5, 1): ((13,) * 6, 1),
    (4, 1): ((20,) * 4, 1), (6, 1): ((20,) * 4, 1),
    (4, 0): ((13, 20, 13, 20), 2),
    (6, 0): ((13, 20, 20), 3),
}
"""(ord_data_type, abscissa_spacing) → (field widths of a full line, fields per group: the last line holds whole
groups)."""

_NUMBER_BYTES = b"0123456789+-.eE \r\n"
"""All a data block in the standard layout holds; anything else (``D`` exponents, tabs, NUL, ``nan``, non-ASCII)
goes to pyuff."""


def fixed_width_values(data: bytes, widths: tuple[int, ...], group: int = 1) -> np.ndarray | None:
    """The numbers of fixed-width data lines, in reading order, or None when the lines are not in that layout.

    Two layouts are read: the standard one (every line ``sum(widths)`` characters, the last a shorter run of whole
    fields), and the padded one SDynPy writes (every line, the last included, filled with blanks to one common
    length, 80 characters, beyond its fields).

    Parameters
    ----------
    data
        The data lines (each ended by ``\\n`` or ``\\r\\n``), nothing else.
    widths
        Field widths of a full line, characters.
    group
        The last line must hold a whole number of groups of this many fields (1: any number of fields).

    Returns
    -------
    numpy.ndarray or None
        float64 values (in the file's units), or None if the lines are in neither layout, a byte other than
        digits, sign, point, ``e``/``E``, blank or line end occurs, or a field does not parse.
    """
    if not data or data.translate(None, _NUMBER_BYTES):
        return None
    ending = b"\r\n" if data.endswith(b"\r\n") else b"\n"
    if not data.endswith(ending):
        return None
    split = data.rfind(b"\n", 0, len(data) - 1) + 1  # start of the last line
    # a number ends in a digit: a last line ending in a blank is padded (and the standard layout cannot fit it)
    cut = _padded(data, widths, ending) if data[:-len(ending)].endswith(b" ") else \
        _standard(data, widths, ending, split)
    return None if cut is None else _parse(*cut, widths, group)


def _standard(data: bytes, widths: tuple[int, ...], ending: bytes, split: int
              ) -> tuple[np.ndarray, bytes] | None:
    """(full lines as a byte matrix, the last line) in the standard layout, else None."""
    width, period = sum(widths), sum(widths) + len(ending)
    full, last = data[:split], data[split:]
    if len(full) % period:
        return None
    rows = np.frombuffer(full, dtype=np.uint8).reshape(len(full) // period, period)
    if not (rows[:, width:] == np.frombuffer(ending, dtype=np.uint8)).all():
        return None  # a line longer or shorter than the layout, or mixed line ends
    block = rows[:, :width]
    if (block == 10).any() or (block == 13).any():
        return None
    return block, last[:-len(ending)]


def _padded(data: bytes, widths: tuple[int, ...], ending: bytes) -> tuple[np.ndarray, bytes] | None:
    """(full lines, the last line without its padding) when every line is blank-filled to one length."""
    width = sum(widths)
    length = data.find(ending)
    period = length + len(ending)
    if length < width or len(data) % period:
        return None
    rows = np.frombuffer(data, dtype=np.uint8).reshape(len(data) // period, period)
    if not (rows[:, length:] == np.frombuffer(ending, dtype=np.uint8)).all():
        return None
    body = rows[:, :length]
    if (body == 10).any() or (body == 13).any() or not (rows[:-1, width:length] == 32).all():
        return None
    return rows[:-1, :width], rows[-1, :length].tobytes().rstrip(b" ")


def _parse(block: np.ndarray, last: bytes, widths: tuple[int, ...], group: int) -> np.ndarray | None:
    ends = np.cumsum(widths)
    n_last = int(np.searchsorted(ends, len(last), side="left")) + 1 if last else 0
    if n_last == 0 or n_last > len(widths) or ends[n_last - 1] != len(last) or n_last % group or b"\r" in last:
        return None
    try:
        columns = []
        if len(block):
            for start, w in zip(ends - widths, widths, strict=True):
                column = np.ascontiguousarray(block[:, start:start + w]).view(f"S{w}")[:, 0]
                columns.append(column.astype(np.float64))  # numpy's parser: the same doubles as float()
        head = np.column_stack(columns).ravel() if columns else np.empty(0)
        tail = [float(last[a:a + w]) for a, w in zip(ends[:n_last] - widths[:n_last], widths[:n_last], strict=True)]
    except ValueError:  # a blank or garbled field
        return None
    return np.concatenate([head, np.asarray(tail, dtype=np.float64)])


def dataset_values(header: dict[str, Any], data: bytes) -> dict[str, Any] | None:
    """pyuff's ``x`` and ``data`` of one dataset 58 from its header fields and data lines, computed as pyuff does.

    Parameters
    ----------
    header
        pyuff's header-only dict of the dataset (``ord_data_type``, ``abscissa_spacing``, ``abscissa_min``,
        ``abscissa_inc``).
    data
        The data lines (after the 13 header lines, before the closing delimiter line).

    Returns
    -------
    dict or None
        ``header`` with ``x`` and ``data`` filled in, or None when the data lines are not in the standard layout
        for the header's data type and spacing (then pyuff must parse the dataset).
    """
    key = (header.get("ord_data_type"), header.get("abscissa_spacing"))
    if key not in _LAYOUTS:
        return None
    if not all(isinstance(header.get(k), int | float) for k in ("abscissa_min", "abscissa_inc")):
        return None
    widths, group = _LAYOUTS[key]  # type: ignore[index]
    values = fixed_width_values(data, widths, group)
    if values is None:
        return None
    ord_type, even = key[0], key[1] == 1
    out = dict(header)
    if ord_type in (2, 4):  # real
        if even:
            out["x"] = header["abscissa_min"] + np.arange(len(values)) * header["abscissa_inc"]
            out["data"] = values.copy()
        else:
            out["x"], out["data"] = values[:-1:2].copy(), values[1::2].copy()
    elif even:  # complex, even abscissa
        out["x"] = header["abscissa_min"] + np.arange(len(values) / 2) * header["abscissa_inc"]
        out["data"] = values[0:-1:2] + 1.0j * values[1::2]
    else:
        out["x"] = values[:-2:3].copy()
        out["data"] = values[1:-1:3] + 1.0j * values[2::3]
    return out
