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

A file that alternates two layouts (each FRF followed by its coherence) repeats no dataset's layout in the next
one but repeats each pair: its rows are two datasets long, each compared with its own template. The jump looks
for rows of one, then of two (:func:`frfid.io.uff.jump.jump_delimiters`), and after looks that take few
datasets waits longer before the next.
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


def follow_run(raw: Raw, templates: list[tuple[int, int, tuple[list[bytes], int],
                                              tuple[int, int, int, tuple[int, ...], bytes, int]]]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows after ``templates`` that repeat their layout: each row as many datasets as the templates (one;
    two for files that alternate two layouts, FRF and coherence), each like its template.

    Parameters
    ----------
    raw : bytes or mmap
        The file.
    templates : list of (start, nxt, header, entry)
        Consecutive datasets the jump has just passed over: the offsets of a dataset's opening delimiter line and
        of the line after its closing one, its 13 header lines as the jump split them with the offset of its first
        data line, and its data block as the jump queued it for checking (data start, full lines, bytes a line,
        field widths, line end, checked span's end).

    Returns
    -------
    starts : ndarray
        The offset of each following row's first opening delimiter line, in order.
    clean_ids, clean_last : ndarray
        ``(rows, len(templates))``: whether each dataset's header, and its last line, hold no ``-1`` (what the jump
        passes over, as for its template: its ID lines and its last line are searched when they hold one). Empty
        when a template is not one a run can follow (a last line not all number bytes, a delimiter line not as
        pyuff writes it) or the next row differs.
    """
    none = np.zeros(0, dtype=np.int64), np.zeros((0, len(templates)), dtype=bool), np.zeros((0, len(templates)),
                                                                                             dtype=bool)
    first, nxt = templates[0][0], templates[-1][1]
    stride = nxt - first
    n_rows = (len(raw) - nxt) // stride
    if n_rows < 1:
        return none
    parts = []  # per template: (fixed slices, ID-line slice, last-line slice), from the row's start
    for start, end, (lines, data_start), (d_start, full, period, _, _, checked_to) in templates:
        closing = end - len(_CLOSE_OPEN)
        if raw[start:start + 7] != _CLOSE_OPEN or raw[closing:end] != _CLOSE_OPEN or checked_to != closing:
            return none
        o = start - first
        ends = list(itertools.accumulate(len(x) + 1 for x in lines))  # from start: just after each header line
        a, b = o + ends[1], o + ends[7]  # records 1–6 (ID lines, DOFs): the bytes that may differ
        fixed = [slice(o, a), slice(b, data_start - first), slice(closing - first - 1, end - first)]
        if any(raw[nxt + f.start:nxt + f.stop] != raw[first + f.start:first + f.stop] for f in fixed):
            return none  # the next row differs: a byte check, before any array is set up
        clean = b"-1" not in raw[start + 6:first + a] + b"\n" + raw[first + b:data_start]
        parts.append((fixed, slice(a, b), slice(d_start + full * period - first, closing - first), clean))
    template = np.frombuffer(raw, dtype=np.uint8, count=stride, offset=first)
    data = np.frombuffer(raw, dtype=np.uint8)
    found: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    k, size = 0, _FIRST_ROWS
    while k < n_rows:
        rows = min(size, n_rows - k)
        at = nxt + k * stride
        k, size = k + rows, min(size * 8, _ROWS)
        view = as_strided(data[at:], shape=(rows, stride), strides=(stride, 1), writeable=False)
        ok = np.ones(rows, dtype=bool)
        for fixed, ids, last, _ in parts:
            ok &= np.logical_and.reduce([(view[:, f] == template[f]).all(axis=1) for f in fixed])
            ok &= (view[:, ids] == 10).sum(axis=1) == 6  # records 1-6 on six lines (each header split on its own)
            ok &= _NUMBERS[view[:, last]].all(axis=1)
        good = rows if ok.all() else int(np.argmin(ok))
        clean_ids = np.column_stack([~_minus_one(view[:good, ids]) & clean for _, ids, _, clean in parts])
        clean_last = np.column_stack([~_minus_one(view[:good, last]) for _, _, last, _ in parts])
        found.append((at + stride * np.arange(good, dtype=np.int64), clean_ids, clean_last))
        if good < rows:
            break
    starts, clean_ids, clean_last = zip(*found, strict=True)
    return np.concatenate(starts), np.concatenate(clean_ids), np.concatenate(clean_last)


def _minus_one(rows: np.ndarray) -> np.ndarray:
    """Rows of a byte matrix holding ``-1`` somewhere."""
    return ((rows[:, :-1] == ord("-")) & (rows[:, 1:] == ord("1"))).any(axis=1)


def take_run(raw: Raw, templates: list[tuple[int, int]], delims: list[int], skipped: list[tuple[int, int]],
              inner: dict[int, list[int]], pending: list[tuple[int, int, int, tuple[int, ...], bytes, int]],
              headers: dict[int, tuple[list[bytes], int]], after: dict[int, int]) -> int:
    """Record the datasets after ``templates`` (``(start, nxt)`` of the last one or two datasets passed over, the
    last queued in ``pending``) that repeat their layout (:func:`follow_run`) as the jump
    (:func:`frfid.io.uff.jump._dataset_end`) records each; the offset to go on from.

    A dataset whose header holds no ``-1``, after one whose last line holds none, continues the span passed
    over before it: the two delimiter lines between them (checked byte for byte by the run) are recorded in
    ``inner`` under the span's start, not searched."""
    entries = pending[-len(templates):]
    rows, clean_ids, clean_last = follow_run(raw, [(s, n, headers[s], e) for (s, n), e in
                                                   zip(templates, entries, strict=True)])
    nxt = templates[-1][1]
    if not len(rows):
        return nxt
    first = templates[0][0]
    offset = np.array([s - first for s, _ in templates])
    head = np.array([headers[s][1] - s for s, _ in templates])
    closing = np.array([e[5] - s for (s, _), e in zip(templates, entries, strict=True)])
    full_end = np.array([e[0] + e[1] * e[2] - s for (s, _), e in zip(templates, entries, strict=True)])
    ats = (rows[:, None] + offset[None, :]).ravel()  # every dataset of the run, in file order
    k = len(templates)
    head, closing, full_end = np.tile(head, rows.size), np.tile(closing, rows.size), np.tile(full_end, rows.size)
    clean_ids, clean_last = clean_ids.ravel(), clean_last.ravel()
    delims += np.column_stack([ats + 4, ats + closing + 4]).ravel().tolist()
    firsts = np.where(clean_ids, ats + 7, ats + head).tolist()
    ends = np.where(clean_last, ats + closing, ats + full_end).tolist()
    joins = clean_ids & np.r_[skipped[-1][1] == templates[-1][1] - 7, clean_last[:-1]]
    if joins.all():  # the usual file: one span from the template's to the run's last closing line
        skipped[-1] = skipped[-1][0], ends[-1]
        inner.setdefault(skipped[-1][0], []).extend(np.column_stack([ats - 3, ats + 4]).ravel().tolist())
    else:
        between = np.column_stack([ats - 3, ats + 4]).tolist()  # a joined row's predecessor's closing, its opening
        for i, join in enumerate(joins.tolist()):
            if join:
                skipped[-1] = skipped[-1][0], ends[i]
                inner.setdefault(skipped[-1][0], []).extend(between[i])
            else:
                skipped.append((firsts[i], ends[i]))
    at_list, heads, closings = ats.tolist(), head.tolist(), closing.tolist()
    for i, at in enumerate(at_list):
        e = entries[i % k]
        pending.append((at + heads[i], e[1], e[2], e[3], e[4], at + closings[i]))
        headers[at] = raw[at:at + heads[i]].split(b"\n")[:13], at + heads[i]
        after[at + closings[i] + 4] = at + closings[i] + 7
    return int(rows[-1]) + nxt - first
