"""Runs of ASCII datasets 58 laid out byte for byte like the one before them, found with numpy, not one by one.

One writer's file of many short datasets (a test of hundreds of channels, a few thousand lines each) repeats one
layout: the same header line lengths, the same records 7–11 (data type, points, spacing, units), the same data
lines, one dataset right after the other. Only the ID lines (records 1–5), the DOFs (record 6) and the numbers
differ. :func:`follow_run` takes the dataset the jump (:mod:`frfid.io.uff.jump`) has just passed over as a
template and looks at the bytes after it as a matrix of rows one dataset long: each row that has the template's
bytes where they must be the same, its line ends where the template has them, no ``-1`` in its header and only a
number's bytes in its last, shorter line is a dataset the jump would have found, with the same delimiters, the
same header lines and the same data span to check. The run ends at the first row that differs; the jump goes on
from there one dataset at a time, so a row this check does not take is never lost, only looked at as before.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.lib.stride_tricks import as_strided

from frfid.io.source import Raw
from frfid.io.uff.values import _NUMBER_BYTES

_CLOSE_OPEN = b"    -1\n"
"""A delimiter line as pyuff writes it: the run's datasets are joined by two (closing, opening)."""

_ROWS = 4096
"""Most datasets compared at a time (a few MB of byte columns)."""
_FIRST_ROWS = 8
"""Datasets compared first; each further block is 8 times larger, up to :data:`_ROWS`: a run that ends soon (a
file whose layouts alternate, FRF and coherence) costs little, and one that does not is soon compared in large
blocks. (Comparing 4,096 rows whatever came first made a file of 1,800 alternating datasets 36 times slower.)"""

_NUMBERS = np.zeros(256, dtype=bool)
_NUMBERS[list(_NUMBER_BYTES)] = True


def follow_run(raw: Raw, start: int, nxt: int, header: tuple[list[bytes], int],
               entry: tuple[int, int, int, tuple[int, ...], bytes, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The opening delimiter lines' offsets of the datasets after the one at ``start`` that have its layout.

    Parameters
    ----------
    raw : bytes or mmap
        The file.
    start, nxt : int
        Offsets of the template dataset's opening delimiter line and of the line after its closing one.
    header : (list of bytes, int)
        Its 13 header lines as the jump split them and the offset of its first data line.
    entry : tuple
        Its data block as the jump queued it for checking (data start, full lines, bytes a line, field widths,
        line end, checked span's end).

    Returns
    -------
    starts, clean_ids, clean_last : ndarray
        For each following dataset, in order: the offset of its opening delimiter line, whether its header holds
        no ``-1`` and whether its last line holds none (what the jump passes over, as for the template: its ID
        lines and its last line are searched when they hold one). Empty when the template is not one a run can
        follow (a last line not all number bytes, a delimiter line not as pyuff writes it) or the next dataset
        differs.
    """
    lines, data_start = header
    stride = nxt - start
    d_start, full, period, _, _, checked_to = entry
    full_end = d_start + full * period
    closing = nxt - len(_CLOSE_OPEN)
    n_rows = (len(raw) - nxt) // stride
    if (raw[start:start + 7] != _CLOSE_OPEN or raw[closing:nxt] != _CLOSE_OPEN or checked_to != closing
            or n_rows < 1):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)
    ends = list(itertools.accumulate(len(x) + 1 for x in lines))  # from start: just after each header line
    a, b = ends[1], ends[7]  # records 1–6 (ID lines, DOFs): the bytes that may differ
    fixed = [slice(0, a), slice(b, data_start - start), slice(closing - start - 1, stride)]
    if any(raw[nxt + f.start:nxt + f.stop] != raw[start + f.start:start + f.stop] for f in fixed):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)  # the next differs
    template = np.frombuffer(raw, dtype=np.uint8, count=stride, offset=start)
    last = slice(full_end - start, closing - start)
    fixed_clean = b"-1" not in raw[start + 6:start + a] + b"\n" + raw[start + b:data_start]
    data = np.frombuffer(raw, dtype=np.uint8)
    found: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    k, size = 0, _FIRST_ROWS
    while k < n_rows:
        rows = min(size, n_rows - k)
        at = nxt + k * stride
        k, size = k + rows, min(size * 8, _ROWS)
        view = as_strided(data[at:], shape=(rows, stride), strides=(stride, 1), writeable=False)
        ids = view[:, a:b]
        ok = np.logical_and.reduce([(view[:, f] == template[f]).all(axis=1) for f in fixed])
        ok &= (ids == 10).sum(axis=1) == 6  # records 1-6 on six lines (each row's header is split on its own)
        tail = view[:, last]
        ok &= _NUMBERS[tail].all(axis=1)
        good = rows if ok.all() else int(np.argmin(ok))
        clean_ids = ~_minus_one(ids[:good]) & fixed_clean
        found.append((at + stride * np.arange(good, dtype=np.int64), clean_ids, ~_minus_one(tail[:good])))
        if good < rows:
            break
    starts, clean_ids, clean_last = zip(*found, strict=True)
    return np.concatenate(starts), np.concatenate(clean_ids), np.concatenate(clean_last)


def _minus_one(rows: np.ndarray) -> np.ndarray:
    """Rows of a byte matrix holding ``-1`` somewhere."""
    return ((rows[:, :-1] == ord("-")) & (rows[:, 1:] == ord("1"))).any(axis=1)
