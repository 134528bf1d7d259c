"""The data lines of an ASCII dataset 58, parsed vectorised (numpy) instead of one Python ``float()`` per field.

pyuff parses every field of the data block with its own ``float()`` call — most of the time frfid spends reading
a large ASCII file. Files in the standard layout (every data line the same fixed-width fields, the last line a
shorter run of whole fields), and in the same layout with every line blank-filled to 80 characters (SDynPy's
writer; pyuff cannot read the padded last line of double-precision data), are parsed here by slicing the
fixed-width columns out of one byte matrix and converting them with numpy: columns in Fortran's E form (what
pyuff, frfid and most analysers write) with exact integer arithmetic and one correctly rounded multiply or
divide per number (:func:`_block_floats`), others with numpy's string parser. The result is bit-identical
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
_POW10 = np.array([10.0**k for k in range(23)])
"""The powers of ten a double holds exactly (10**22 is the last)."""
_DIGIT, _SPACE, _POINT, _MINUS, _PLUS = ord("0"), ord(" "), ord("."), ord("-"), ord("+")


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
    n = len(full) // period
    rows = np.frombuffer(full, dtype=np.uint8).reshape(n, period)
    if not (rows[:, width:] == np.frombuffer(ending, dtype=np.uint8)).all():
        return None  # a line longer or shorter than the layout, or mixed line ends
    block = rows[:, :width]
    if n and block.min() < _SPACE:  # a line end inside a line: the only bytes below blank a data block may hold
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
        head = _block_floats(block, widths) if len(block) else np.empty(0)
        tail = [float(last[a:a + w]) for a, w in zip(ends[:n_last] - widths[:n_last], widths[:n_last], strict=True)]
    except ValueError:  # a blank or garbled field
        return None
    return np.concatenate([head, np.asarray(tail, dtype=np.float64)])


def _block_floats(block: np.ndarray, widths: tuple[int, ...]) -> np.ndarray:
    """The numbers of full data lines (a ``(lines, sum(widths))`` byte matrix of the bytes ``0-9+-.eE`` and blank
    only, as :func:`fixed_width_values` makes sure), in reading order, as ``float()`` reads them.

    A column of fields in Fortran's E form, right-aligned in the same places on every line
    (``[blanks][sign]d.ddd…e±dd``, at most 15 significant digits: what pyuff, frfid and most analysers write), is
    converted with exact arithmetic: the digits as an integer ``m`` (< 2**53, summed exactly in doubles) and the
    value ``m × 10**q`` or ``m / 10**-q`` — one correctly rounded operation on two exact doubles while
    ``|q| <= 22`` (Clinger's fast path, which C's ``strtod`` and Python's ``float()`` take too): the very double
    ``float()`` gives, at a fraction of the cost. Fields with larger exponents, and columns in any other form, go
    through numpy's string parser (the same doubles as ``float()``).

    Raises
    ------
    ValueError
        A field that is not a number (from numpy's parser).
    """
    n = len(block)
    lo, hi = block.min(axis=0), block.max(axis=0)
    starts = np.cumsum(widths) - widths
    forms = [_e_form(lo[a:a + w], hi[a:a + w]) for a, w in zip(starts, widths, strict=True)]
    if len(set(widths)) == 1 and len(set(forms)) == 1 and forms[0] is not None:  # every column alike: at once
        return _e_values(block.reshape(n, len(widths), widths[0]), *forms[0]).ravel()
    columns = []
    for a, w, form in zip(starts, widths, forms, strict=True):
        col = block[:, a:a + w]
        columns.append(_e_values(col[:, None, :], *form)[:, 0] if form is not None else _text_floats(col))
    return np.column_stack(columns).ravel()


def _text_floats(fields: np.ndarray) -> np.ndarray:
    """numpy's string parser on fixed-width fields (``(..., width)`` bytes): the same doubles as ``float()``."""
    return np.ascontiguousarray(fields).view(f"S{fields.shape[-1]}")[..., 0].astype(np.float64)


def _e_values(fields: np.ndarray, point: int, k: int) -> np.ndarray:
    """The values of fields ``(lines, columns, width)`` in the E form :func:`_e_form` found (decimal point at
    ``point``, ``k`` fraction digits)."""
    w = fields.shape[-1]
    weight = np.zeros(k + 2)  # over the digit before the point, the point (weight 0) and the fraction digits
    weight[0] = 10.0**k
    weight[2:] = 10.0 ** np.arange(k - 1, -1, -1)
    # the digits' bytes weighted and summed: integers below 2**53 throughout, so exact in any order
    digits = fields[..., point - 1:point + 1 + k].astype(np.float64)
    m = np.einsum("ncw,w->nc", digits, weight) - _DIGIT * float(weight.sum())
    e = (fields[..., w - 2].astype(np.int64) - _DIGIT) * 10 + (fields[..., w - 1].astype(np.int64) - _DIGIT)
    q = np.where(fields[..., w - 3] == _MINUS, -e, e) - k
    qa = np.minimum(np.abs(q), 22)
    out = np.where(q >= 0, m * _POW10[qa], m / _POW10[qa])
    if point >= 2:
        out = np.where(fields[..., point - 2] == _MINUS, -out, out)
    slow = np.abs(q) > 22
    if slow.any():
        out[slow] = _text_floats(fields[slow])
    return out


def _e_form(lo: np.ndarray, hi: np.ndarray) -> tuple[int, int] | None:
    """(decimal point's place, number of fraction digits) when every field of a column is
    ``[blanks][sign]d.ddd…[eE][+-]dd`` with its point and exponent in the same places, else None.

    Decided from the smallest (``lo``) and largest (``hi``) byte at each place of the column's fields: among the
    bytes a data line may hold, a range ``'0'…'9'`` holds digits only, ``' '…'-'`` only blank, ``+`` and ``-``,
    ``'+'…'-'`` only signs and ``'E'…'e'`` only the exponent letters.
    """
    w = lo.size
    if w < 6:
        return None
    where = np.nonzero((lo == _POINT) & (hi == _POINT))[0]
    if where.size != 1:
        return None
    point = int(where[0])
    k = w - 5 - point  # fraction digits, between the point and the exponent letter
    if point < 1 or k < 1 or k > 14:  # at most 15 digits: the integer of the digits stays below 2**53
        return None
    digit = (lo >= _DIGIT) & (hi <= _DIGIT + 9)
    if not (digit[point - 1] and digit[point + 1:w - 4].all() and digit[w - 2:].all()):
        return None
    if not (lo[w - 4] >= ord("E") and hi[w - 4] <= ord("e") and lo[w - 3] >= _PLUS and hi[w - 3] <= _MINUS):
        return None
    if point >= 2 and not (lo[point - 2] >= _SPACE and hi[point - 2] <= _MINUS
                           and (lo[:point - 2] == _SPACE).all() and (hi[:point - 2] == _SPACE).all()):
        return None
    return point, k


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
