"""Datasets a selective read does not use, checked without parsing their values.

A run that reads some DOFs of a file (:func:`frfid.io.uff.read_uff`'s ``dofs``) or only its headers
(``frfid info``) still refuses a damaged file: a corrupt file must not pass because the damage sits in a channel
the run does not need (docs/bad-input.md: one error line naming the file and the dataset). Every unused dataset
is looked at cheaply: an ASCII dataset's data lines are counted against record 7's point count for the standard
layout and searched for bytes no number holds; a binary 58b's payload is decoded (no text to parse, as fast as
copying it) and checked. When the cheap look finds anything off, the dataset is parsed whole, so that the
message is exactly the one a full read gives (or the dataset passes: a layout the cheap look does not know).

What the cheap look cannot see in an unused ASCII dataset: a field that holds only number bytes but is not a
number (``1.2.3E+00``), or a number too large for a double (``1E+999``); ``--quality`` (``frfid info``) parses
every value.
"""

from __future__ import annotations

import numpy as np

from frfid.io.source import release
from frfid.io.uff.bridge import _read_58
from frfid.io.uff.headers import UFFScan
from frfid.io.uff.records import _Record, _record_values
from frfid.io.uff.values import _LAYOUTS, _NUMBER_BYTES


def _expected_lines(rec_header: tuple[int, int, int]) -> int | None:
    """Data lines of a dataset in the standard layout: (ordinate data type, abscissa spacing, points)."""
    ord_type, spacing, n = rec_header
    layout = _LAYOUTS.get((ord_type, spacing))
    if layout is None:
        return None
    per_point = (2 if ord_type in (5, 6) else 1) + (1 if spacing == 0 else 0)
    return -(-n * per_point // len(layout[0]))


def looks_whole(scan: UFFScan, rec: _Record) -> bool:
    """True when an unused ASCII dataset's data lines have the standard layout's count and only number bytes."""
    block = scan.blocks[rec.number - 1]
    raw = scan.raw
    if block.checked_end == block.end - 4 >= 0:  # the scan checked every data line, up to the closing line's start
        return True  # (the jump's datasets: a page this pass need not touch again)
    closing = raw.rfind(b"\n", 0, block.end) + 1
    want = _expected_lines((rec.ord_type, rec.spacing, rec.num_pts))
    if want is None:
        return False
    if block.checked_end == closing:  # the scan checked every data line
        return True
    if block.checked_end >= 0:  # the scan checked the full lines (every field a number): the last line is left
        data = raw[block.checked_end:closing]
        full = (block.checked_end - block.data_start) // max(1, _line_length(raw, block.data_start))
        return data.count(b"\n") == want - full and not data.translate(None, _NUMBER_BYTES)
    data = raw[block.data_start:closing]
    return data.count(b"\n") == want and not data.translate(None, _NUMBER_BYTES)


def _line_length(raw: object, start: int) -> int:
    """Bytes of the line starting at ``start``, its line end included."""
    return raw.find(b"\n", start) + 1 - start  # type: ignore[attr-defined]


def check_unread(scan: UFFScan, rec: _Record, vnotes: dict[int, list[str]]) -> None:
    """Check a dataset a read does not use; parse it whole (its error, if any) when the cheap look fails.

    Raises
    ------
    InputError
        As a full read would, for a dataset whose values are damaged.
    """
    block = scan.blocks[rec.number - 1]
    if block.binary or not looks_whole(scan, rec):
        dset = _read_58(scan.raw, block, scan.source, vnotes.setdefault(rec.number, []))
        x = rec.x
        _record_values(rec, dset, scan.source)
        rec.values, rec.x = np.empty(0), x
    if block.checked_end < 0 or block.binary:  # a checked block's pages were released by the scan
        release(scan.raw, block.start, block.end)
