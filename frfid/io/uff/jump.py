"""Finding a universal file's delimiters by jumping over its data blocks, as their headers size them.

The general search (:func:`frfid.io.uff.scan._minus_ones`) looks at every pair of bytes of the file for a ``-1``;
on this machine it reads about 0.5 GB/s, a third of a header scan's time. The datasets of nearly every file
say where they end: an ASCII dataset 58 in the standard fixed-width layout (:mod:`frfid.io.uff.values`) holds
exactly the data lines record 7's point count, data type and spacing give, a binary 58b the bytes of its
header. :func:`jump_delimiters` goes from dataset to dataset on those sizes and checks each jump:

* an ASCII data block must be whole lines of the layout's width with the right line end, every field a
  number in Fortran's E form (decided per column from the block's smallest and largest byte, one pass at memory
  speed, :func:`frfid.io.uff.values._e_form`) — so no delimiter of either rule can hide inside it, and the block
  holds finite numbers only (the check a selective read relies on for the datasets it does not parse,
  :mod:`frfid.io.uff.unread`);
* the closing delimiter must follow right after the data (a 58b's payload: as
  :func:`frfid.io.uff.scan._payload_span`);
* everything not jumped over (headers, last data lines, other datasets) is searched with the general rules, and
  must hold exactly the delimiters found and no non-standard ``-1`` line.

Whenever a check fails — another layout, a damaged block, a stray line — it returns None and the caller runs
the general search on the whole file, which gives the very same delimiters and every message it gives today.
"""

from __future__ import annotations

import numpy as np

from frfid.io.source import Raw, release
from frfid.io.uff.codes import _PYUFF_DELIM
from frfid.io.uff.values import _LAYOUTS, _e_form

JUMP_MIN = 1 << 18
"""Bytes (256 KiB) of an ASCII dataset below which it is not jumped over: the general search reads ~0.5 GB/s,
and on small datasets the jump's per-dataset checks cost more (measured: 2,400 datasets of 33 kB, 80 MB, took
0.9 s by jumping, 0.17 s by the general search)."""

_VALUE_BYTES = {2: 4, 4: 8, 5: 4, 6: 8}
"""Record 7 ordinate data type → bytes per value (58b payloads)."""


def _line(raw: Raw, pos: int) -> tuple[bytes, int]:
    nl = raw.find(b"\n", pos)
    if nl < 0:
        return raw[pos:].rstrip(b"\r"), len(raw)
    return raw[pos:nl].rstrip(b"\r"), nl + 1


def _record7(line: bytes) -> tuple[int, int, int] | None:
    """(ordinate data type, points, abscissa spacing) of record 7, None when they are not integers."""
    try:
        return int(line[0:10]), int(line[10:20]), int(line[20:30])
    except ValueError:
        return None


def _column_range(rows: np.ndarray, fold: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest byte of each column of a ``(lines, period)`` byte matrix.

    Reduced over ``fold`` lines side by side (``(lines / fold, fold x period)``) and then over the fold: numpy's
    reduction along the first axis runs 7 times faster over rows that wide than over 81-byte ones (measured).
    """
    n, period = rows.shape
    k = (n // fold) * fold
    parts = []
    if k:
        wide = rows[:k].reshape(k // fold, fold * period)
        parts.append((wide.min(axis=0).reshape(fold, period).min(axis=0),
                      wide.max(axis=0).reshape(fold, period).max(axis=0)))
    if k < n:
        parts.append((rows[k:].min(axis=0), rows[k:].max(axis=0)))
    lo = np.minimum.reduce([p[0] for p in parts])
    hi = np.maximum.reduce([p[1] for p in parts])
    return lo, hi


_FORMS: dict[tuple[bytes, bytes, tuple[int, ...]], bool] = {}
"""Column byte ranges already decided (the datasets of one file share them): (lo, hi, widths) → all E form."""


def _all_e_form(lo: np.ndarray, hi: np.ndarray, widths: tuple[int, ...]) -> bool:
    """Every field column of a data block in Fortran's E form (:func:`frfid.io.uff.values._e_form`)."""
    key = (lo.tobytes(), hi.tobytes(), widths)
    if key not in _FORMS:
        if len(_FORMS) > 4096:
            _FORMS.clear()
        ends = np.cumsum(widths)
        _FORMS[key] = all(_e_form(lo[e - w:e], hi[e - w:e]) is not None for e, w in zip(ends, widths, strict=True))
    return _FORMS[key]


def _ascii_data_end(raw: Raw, start: int, rec7: tuple[int, int, int], eol: bytes,
                    valid: dict[int, tuple[int, int]]) -> int | None:
    """End of the full data lines of an ASCII dataset 58 at ``start`` when they are in the standard layout (the
    last, shorter line is left to the general search), else None. ``valid[start]`` records the checked span."""
    ord_type, n, spacing = rec7
    layout = _LAYOUTS.get((ord_type, spacing))
    if layout is None or n < 1:
        return None
    widths = layout[0]
    per_point = (2 if ord_type in (5, 6) else 1) + (1 if spacing == 0 else 0)
    full = n * per_point // len(widths)
    width = sum(widths)
    period = width + len(eol)
    if start + full * period > len(raw):
        return None
    if full:
        rows = np.frombuffer(raw, dtype=np.uint8, count=full * period, offset=start).reshape(full, period)
        lo, hi = _column_range(rows)
        del rows
        ending = np.frombuffer(eol, dtype=np.uint8)
        if not ((lo[width:] == ending).all() and (hi[width:] == ending).all() and _all_e_form(lo, hi, widths)):
            return None
        release(raw, start, start + full * period)
    valid[start] = (start, start + full * period)
    return start + full * period


def _binary_end(raw: Raw, type_line: bytes, pos: int, record7: bytes) -> int | None:
    """Where the closing delimiter line of a 58b whose payload starts at ``pos`` begins (the payload's length from
    record 7, else record 1's byte count, confirmed by the delimiter right after it), else None."""
    lengths = []
    r7 = _record7(record7)
    if r7 is not None and r7[0] in _VALUE_BYTES and r7[1] > 0:
        per_point = (2 if r7[0] in (5, 6) else 1) + (1 if r7[2] == 0 else 0)
        lengths.append(r7[1] * per_point * _VALUE_BYTES[r7[0]])
    try:
        lengths.append(int(type_line[31:43] or b"0"))
    except ValueError:
        pass
    for length in lengths:
        end = pos + length
        if length <= 0 or end > len(raw):
            continue
        after = end + (2 if raw[end:end + 2] == b"\r\n" else 1 if raw[end:end + 1] in (b"\n", b"\r") else 0)
        if raw[after:after + 4] == b"    " and _PYUFF_DELIM.match(raw, after):
            return after
    return None


def _next_delimiter_line(raw: Raw, pos: int, end: int | None = None) -> int | None:
    """Start of the first line at or after ``pos`` (and before ``end``) that is a delimiter by pyuff's rule
    (``    -1`` at its start)."""
    at = pos
    stop = len(raw) if end is None else min(end, len(raw))
    while True:
        k = raw.find(b"    -1", at, stop)
        if k < 0:
            return None
        if (k == 0 or raw[k - 1:k] == b"\n") and _PYUFF_DELIM.match(raw, k):
            return k
        at = k + 1


def _dataset_end(raw: Raw, line_start: int, skipped: list[tuple[int, int]],
                 valid: dict[int, tuple[int, int]]) -> int | None:
    """Start of the closing delimiter line of the dataset whose opening delimiter line starts at ``line_start``
    (data blocks jumped over recorded in ``skipped``), or None when it cannot be found by jumping."""
    _, pos = _line(raw, line_start)
    type_line, pos = _line(raw, pos)
    if type_line[:6].strip() != b"58":
        return _next_delimiter_line(raw, pos)
    binary = type_line[6:7] in (b"b", b"B")
    n_lines = 11
    if binary:
        try:
            n_lines = int(type_line[19:31])
        except ValueError:
            return None
    record7 = b""
    for i in range(n_lines):
        line, nxt = _line(raw, pos)
        if nxt >= len(raw):
            return None
        if i == 6:
            record7 = line
        pos = nxt
    if binary:
        end = _binary_end(raw, type_line, pos, record7)
        if end is not None:
            skipped.append((pos, end))
        return end
    rec7 = _record7(record7)
    eol = b"\r\n" if raw[pos - 2:pos] == b"\r\n" else b"\n"
    if rec7 is not None and _full_lines_bytes(rec7, eol) >= JUMP_MIN:
        data_end = _ascii_data_end(raw, pos, rec7, eol, valid)
        if data_end is not None:
            skipped.append((pos, data_end))
            return _next_delimiter_line(raw, data_end)
    # a small dataset, another layout or a block the jump's checks refuse: the general search checks it whole
    return _next_delimiter_line(raw, pos)


def _full_lines_bytes(rec7: tuple[int, int, int], eol: bytes) -> int:
    """Bytes of the full data lines record 7 announces in the standard layout (0: no standard layout)."""
    ord_type, n, spacing = rec7
    layout = _LAYOUTS.get((ord_type, spacing))
    if layout is None or n < 1:
        return 0
    per_point = (2 if ord_type in (5, 6) else 1) + (1 if spacing == 0 else 0)
    return n * per_point // len(layout[0]) * (sum(layout[0]) + len(eol))


def jump_delimiters(raw: Raw, search: object) -> tuple[list[int], dict[int, tuple[int, int]]] | None:
    """The delimiters of :func:`frfid.io.uff.scan._delimiters` (offsets of their ``-1``), found by jumping, and
    the data blocks checked on the way (data start → checked span); None when any check fails.

    ``search(raw, lo, hi)`` is the general search on ``raw[lo:hi]``: (pyuff-rule delimiters, non-standard ``-1``
    lines), absolute offsets.
    """
    n = len(raw)
    delims: list[int] = []
    skipped: list[tuple[int, int]] = []
    valid: dict[int, tuple[int, int]] = {}
    pos = 0
    while True:
        start = _next_delimiter_line(raw, pos)
        if start is None:
            break
        end = _dataset_end(raw, start, skipped, valid)
        if end is None:
            return None
        delims += [start + 4, end + 4]
        _, pos = _line(raw, end)
    if not delims:
        return None
    found: list[int] = []
    lo = 0
    for a, b in [*skipped, (n, n)]:
        pyuff_rule, odd = search(raw, lo, a)  # type: ignore[operator]
        if odd:
            return None
        found += pyuff_rule
        lo = b
    return (delims, valid) if found == delims else None
