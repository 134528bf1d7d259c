"""The data lines of ASCII datasets 58 checked by their columns' byte ranges, one block or many at a time.

A block in the standard fixed-width layout (:mod:`frfid.io.uff.values`) is whole lines of the layout's width
with the right line end, every field a number in Fortran's E form, when the smallest and largest byte of each
column say so (:func:`frfid.io.uff.values._e_form`): one pass at memory speed, no number parsed. The jump over a
file's data blocks (:mod:`frfid.io.uff.jump`) relies on it: no delimiter of either rule can hide inside such a
block, and it holds finite numbers only.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.lib.stride_tricks import as_strided

from frfid.io.source import Raw, release
from frfid.io.uff.values import _e_form


def column_range(rows: np.ndarray, fold: int = 16) -> tuple[np.ndarray, np.ndarray]:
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


def all_e_form(lo: np.ndarray, hi: np.ndarray, widths: tuple[int, ...]) -> bool:
    """Every field column of a data block in Fortran's E form (:func:`frfid.io.uff.values._e_form`)."""
    key = (lo.tobytes(), hi.tobytes(), widths)
    if key not in _FORMS:
        if len(_FORMS) > 4096:
            _FORMS.clear()
        ends = np.cumsum(widths)
        _FORMS[key] = all(_e_form(lo[e - w:e], hi[e - w:e]) is not None for e, w in zip(ends, widths, strict=True))
    return _FORMS[key]


def lines_ok(rows: np.ndarray, ending: np.ndarray, widths: tuple[int, ...]) -> bool:
    """Every row of a ``(lines, period)`` byte matrix ends in ``ending`` and holds fields in E form."""
    lo, hi = column_range(rows)
    return range_ok(lo, hi, ending, widths)


def range_ok(lo: np.ndarray, hi: np.ndarray, ending: np.ndarray, widths: tuple[int, ...]) -> bool:
    """Lines whose columns' smallest and largest bytes are ``lo`` and ``hi`` end in ``ending`` and hold fields in
    E form."""
    width = sum(widths)
    return bool((lo[width:] == ending).all() and (hi[width:] == ending).all() and all_e_form(lo, hi, widths))


_BATCH_BYTES = 1 << 24
"""Bytes (16 MiB) of small data blocks copied side by side and checked at once (:func:`_check_pending`)."""


def check_pending(raw: Raw, pending: list[tuple[int, int, int, tuple[int, ...], bytes, int]],
                   valid: dict[int, tuple[int, int]]) -> bool:
    """Check the queued small data blocks as :func:`frfid.io.uff.jump._ascii_data_end` checks one, many at a
    time: blocks of one line layout are taken side by side (:data:`_BATCH_BYTES` at a time) and their columns'
    byte ranges taken together. A batch that fails is checked block by block (two blocks may pass alone and not
    together: one column's decimal point in another place); False when any block fails.

    Notes
    -----
    On 2,400 datasets of 33 kB (80 MB) the check of each block on its own took 54 ms, numpy's set-up per call
    most of it; copied side by side 25 ms; as one strided view where the datasets are equally long (one writer's
    file: the usual case), 11 ms.
    """
    data = np.frombuffer(raw, dtype=np.uint8)
    groups: dict[tuple[int, int, tuple[int, ...], bytes], list[int]] = {}
    checked_to: dict[int, int] = {}
    for start, full, period, widths, eol, to in pending:
        groups.setdefault((full, period, widths, eol), []).append(start)
        checked_to[start] = to
    for (full, period, widths, eol), starts in groups.items():
        ending = np.frombuffer(eol, dtype=np.uint8)
        size = full * period
        step = max(1, _BATCH_BYTES // size)
        for k in range(0, len(starts), step):
            batch = starts[k:k + step]
            if not batch_ok(data, batch, full, period, widths, ending):
                for s in batch:
                    if not lines_ok(data[s:s + size].reshape(full, period), ending, widths):
                        return False
            for s in batch:
                valid[s] = (s, checked_to[s])
            release(raw, batch[0], batch[-1] + size)
    return True


def batch_ok(data: np.ndarray, starts: list[int], full: int, period: int, widths: tuple[int, ...],
              ending: np.ndarray) -> bool:
    """:func:`_lines_ok` of equally laid-out data blocks at ``starts`` (each ``full`` lines) taken together."""
    size = full * period
    strides = {b - a for a, b in itertools.pairwise(starts)}
    if len(strides) == 1 and (stride := strides.pop()) >= size:  # equally spaced: one view, no copy
        view = as_strided(data[starts[0]:], shape=(len(starts), size), strides=(stride, 1), writeable=False)
        lo, hi = view.min(axis=0).reshape(full, period), view.max(axis=0).reshape(full, period)
        return range_ok(lo.min(axis=0), hi.max(axis=0), ending, widths)
    rows = np.concatenate([data[s:s + size] for s in starts]).reshape(-1, period)
    return lines_ok(rows, ending, widths)
