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

import functools

import numpy as np

from frfid.io.source import Raw, release
from frfid.io.uff.blockcheck import all_e_form, check_pending, column_range
from frfid.io.uff.codes import _PYUFF_DELIM
from frfid.io.uff.samelayout import take_run
from frfid.io.uff.values import _LAYOUTS, _NUMBER_BYTES

ENABLED = True
"""False: never jump (the tests compare the jump with the general search)."""

JUMP_MIN = 1 << 18
"""Bytes (256 KiB) of an ASCII dataset's full data lines from which they are checked on their own, their pages
released after it; smaller blocks are checked many at a time (:func:`frfid.io.uff.blockcheck.check_pending`)."""

RUN_BACKOFF = 64
"""Most datasets passed one by one before a run of equally laid-out ones is looked for again, after looks that
found none or few (:func:`frfid.io.uff.samelayout.take_run`): a file whose layouts do not repeat costs a look
every so often, not one a dataset."""

RUN_WORTH = 8
"""Datasets a look must take for the next dataset to look again at once."""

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
        lo, hi = column_range(rows)
        del rows
        ending = np.frombuffer(eol, dtype=np.uint8)
        if not ((lo[width:] == ending).all() and (hi[width:] == ending).all() and all_e_form(lo, hi, widths)):
            return None
        release(raw, start, start + full * period)
    valid[start] = (start, start + full * period)
    return start + full * period


def payload_start(raw: Raw, type_line: bytes, pos: int) -> tuple[int, bytes] | None:
    """(offset of the payload, record 7) of a 58b whose ASCII header lines (as many as its type line says) start
    at ``pos``, right after the type line; None when that count is not an integer or the file ends first."""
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
    return pos, record7


def payload_lengths(type_line: bytes, record7: bytes) -> list[int]:
    """The lengths a 58b's payload may have, in the order to try them: from record 7's point count and data type
    (pyuff writes record 1's byte count as 8 bytes a point even for complex data), then record 1's byte count."""
    lengths = []
    r7 = _record7(record7)
    if r7 is not None and r7[0] in _VALUE_BYTES and r7[1] > 0:
        per_point = (2 if r7[0] in (5, 6) else 1) + (1 if r7[2] == 0 else 0)
        lengths.append(r7[1] * per_point * _VALUE_BYTES[r7[0]])
    try:
        lengths.append(int(type_line[31:43] or b"0"))
    except ValueError:
        pass
    return lengths


def after_payload(raw: Raw, end: int) -> int:
    """Where the line after a payload ending at ``end`` starts (its line end, if any, passed over)."""
    return end + (2 if raw[end:end + 2] == b"\r\n" else 1 if raw[end:end + 1] in (b"\n", b"\r") else 0)


def _binary_end(raw: Raw, type_line: bytes, pos: int, record7: bytes) -> int | None:
    """Where the closing delimiter line of a 58b whose payload starts at ``pos`` begins (the payload's length from
    record 7, else record 1's byte count, confirmed by the delimiter right after it), else None."""
    for length in payload_lengths(type_line, record7):
        end = pos + length
        if length <= 0 or end > len(raw):
            continue
        after = after_payload(raw, end)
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


_HEADER_GUESS = 1200
"""Bytes first looked at for the header: 13 lines of 80 characters and their line ends, and a little more."""
_HEADER_SPAN = 4096
"""Bytes looked at for the 13 header lines of an ASCII dataset 58 in one piece (80-character lines take 1,053)."""


def _dataset_end(raw: Raw, line_start: int, skipped: list[tuple[int, int]],
                 valid: dict[int, tuple[int, int]], pending: list[tuple[int, int, int, tuple[int, ...], bytes, int]],
                 headers: dict[int, tuple[list[bytes], int]]) -> int | None:
    """Start of the closing delimiter line of the dataset whose opening delimiter line starts at ``line_start``
    (the spans jumped over recorded in ``skipped``, small data blocks left to check in ``pending``, the header
    lines of an ASCII dataset 58 in ``headers``), or None when it cannot be found by jumping."""
    piece = raw[line_start:line_start + _HEADER_GUESS]
    lines = piece.split(b"\n", 13)
    if len(lines) < 14:
        piece = raw[line_start:line_start + _HEADER_SPAN]
        lines = piece.split(b"\n", 13)
    if len(lines) < 3:  # lines longer than any writer's: one at a time
        _, pos = _line(raw, line_start)
        type_line, after_type = _line(raw, pos)
    else:
        type_line, after_type = lines[1].rstrip(b"\r"), line_start + len(lines[0]) + len(lines[1]) + 2
    if type_line[:6].strip() != b"58":
        return _next_delimiter_line(raw, after_type)
    if type_line[6:7] in (b"b", b"B"):
        return _binary_dataset_end(raw, type_line, after_type, skipped)
    if len(lines) < 14:
        return _next_delimiter_line(raw, after_type)
    data_start = line_start + len(piece) - len(lines[13])
    headers[line_start] = lines[:13], data_start
    rec7 = _record7(lines[8].rstrip(b"\r"))
    eol = b"\r\n" if lines[12].endswith(b"\r") else b"\n"
    end = _exact_end(raw, data_start, rec7, eol, valid, pending) if rec7 is not None else None
    if end is None:
        return _other_end(raw, data_start, rec7, eol, skipped, valid)
    full_end, closing, last_clean = end
    # the header's lines are jumped over too when none holds a '-1' (no delimiter of either rule can be there)
    first = line_start + len(lines[0]) + 1
    if piece.find(b"-1", len(lines[0]), data_start - line_start) >= 0:
        first = data_start
    skipped.append((first, closing if last_clean else full_end))
    return closing


def _exact_end(raw: Raw, start: int, rec7: tuple[int, int, int], eol: bytes, valid: dict[int, tuple[int, int]],
               pending: list[tuple[int, int, int, tuple[int, ...], bytes, int]]) -> tuple[int, int, bool] | None:
    """(end of the full data lines, start of the closing delimiter line, whether the last line holds no ``-1``)
    of an ASCII dataset 58 in the standard layout at ``start``, when a pyuff-rule delimiter line starts right after
    its last data line; None otherwise.

    A block of :data:`JUMP_MIN` bytes or more is checked here (:func:`_ascii_data_end`); a smaller one is queued in
    ``pending`` for :func:`frfid.io.uff.blockcheck.check_pending`, which checks them many at a time. The checked
    span recorded in ``valid`` runs to the closing line when the last, shorter line holds only a number's bytes
    (then every data line is checked: :func:`frfid.io.uff.unread.looks_whole` has nothing left to look at)."""
    sizes = _sizes(rec7, eol)
    if sizes is None:
        return None
    widths, full, period, last = sizes
    full_end = start + full * period
    closing = full_end + last
    if closing + 6 > len(raw) or raw[closing - 1:closing] != b"\n":
        return None
    if raw[closing:closing + 7] != b"    -1\n" and not _PYUFF_DELIM.match(raw, closing):
        return None
    last_line = raw[full_end:closing]
    checked_to = full_end if last_line.translate(None, _NUMBER_BYTES) else closing
    if full * period >= JUMP_MIN:
        if _ascii_data_end(raw, start, rec7, eol, valid) != full_end:
            return None
        valid[start] = (start, checked_to)
    elif full:
        pending.append((start, full, period, widths, eol, checked_to))
    else:
        valid[start] = (start, checked_to)
    return full_end, closing, b"-1" not in last_line


@functools.lru_cache(maxsize=64)
def _sizes(rec7: tuple[int, int, int], eol: bytes) -> tuple[tuple[int, ...], int, int, int] | None:
    """(field widths, full data lines, bytes a full line, bytes of the last shorter line or 0) of an ASCII
    dataset 58 in the standard layout, from record 7; None for no standard layout."""
    ord_type, n, spacing = rec7
    layout = _LAYOUTS.get((ord_type, spacing))
    if layout is None or n < 1:
        return None
    widths = layout[0]
    full, rem = divmod(n * ((2 if ord_type in (5, 6) else 1) + (1 if spacing == 0 else 0)), len(widths))
    return widths, full, sum(widths) + len(eol), sum(widths[:rem]) + len(eol) if rem else 0


def _other_end(raw: Raw, start: int, rec7: tuple[int, int, int] | None, eol: bytes,
               skipped: list[tuple[int, int]], valid: dict[int, tuple[int, int]]) -> int | None:
    """The closing delimiter line of an ASCII dataset 58 whose last data line is not where the standard layout
    puts it (SDynPy's padded last line, another layout, damage): a large block's full lines are still checked and
    jumped over when they are in the layout, the rest is left to the general search."""
    if rec7 is not None:
        ord_type, n, spacing = rec7
        layout = _LAYOUTS.get((ord_type, spacing))
        if layout is not None and n >= 1:
            fields = n * ((2 if ord_type in (5, 6) else 1) + (1 if spacing == 0 else 0))
            if fields // len(layout[0]) * (sum(layout[0]) + len(eol)) >= JUMP_MIN:
                data_end = _ascii_data_end(raw, start, rec7, eol, valid)
                if data_end is not None:
                    skipped.append((start, data_end))
                    return _next_delimiter_line(raw, data_end)
    return _next_delimiter_line(raw, start)


def _binary_dataset_end(raw: Raw, type_line: bytes, pos: int, skipped: list[tuple[int, int]]) -> int | None:
    """Start of the closing delimiter line of a 58b whose type line ends at ``pos`` (its payload jumped over)."""
    head = payload_start(raw, type_line, pos)
    if head is None:
        return None
    pos, record7 = head
    end = _binary_end(raw, type_line, pos, record7)
    if end is not None:
        skipped.append((pos, end))
    return end


_PLAIN = (b"    -1", b"    -1\r", b"    -1" + b" " * 74, b"    -1" + b" " * 74 + b"\r")
"""A delimiter line as written (I6, or I6 blank-filled to 80 characters), without its ``\n``."""
_TWO = b"    -1\n    -1\n"


def _plain_delimiters(raw: Raw, lo: int, hi: int) -> list[int] | None:
    """The ``-1`` offsets of ``raw[lo:hi]`` when it is nothing but whole delimiter lines as written (what lies
    between two datasets jumped over: one's closing line and the next one's opening line), else None (the
    general search looks at it)."""
    if hi - lo > 256 or hi <= lo:
        return None
    piece = raw[lo:hi]
    if piece == _TWO:  # nearly every such piece: one dataset's closing line, the next one's opening line
        return [lo + 4, lo + 11]
    if piece[-1:] != b"\n":
        return None
    lines = piece[:-1].split(b"\n")
    if not all(x in _PLAIN for x in lines):
        return None
    out, at = [], lo
    for x in lines:
        out.append(at + 4)
        at += len(x) + 1
    return out


def jump_delimiters(raw: Raw, search: object) -> tuple[list[int], dict[int, tuple[int, int]],
                                                      dict[int, tuple[list[bytes], int]], dict[int, int]] | None:
    """The delimiters of :func:`frfid.io.uff.scan._delimiters` (offsets of their ``-1``), found by jumping, the
    data blocks checked on the way (data start → checked span) and the header lines of the ASCII datasets 58
    (opening delimiter line's offset → its 13 lines and the offset of the line after them) and where the line after
    each closing delimiter starts (its ``-1``'s offset → that line's; the scan need not look at those pages again);
    None when any check fails.

    ``search(raw, lo, hi)`` is the general search on ``raw[lo:hi]``: (pyuff-rule delimiters, non-standard ``-1``
    lines), absolute offsets.
    """
    if not ENABLED:
        return None
    n = len(raw)
    delims: list[int] = []
    skipped: list[tuple[int, int]] = []
    valid: dict[int, tuple[int, int]] = {}
    pending: list[tuple[int, int, int, tuple[int, ...], bytes, int]] = []
    headers: dict[int, tuple[list[bytes], int]] = {}
    inner: dict[int, list[int]] = {}
    after: dict[int, int] = {}
    pos = wait = backoff = 0
    previous: tuple[int, int] | None = None  # (start, next line) of the dataset before, when short ASCII 58
    while True:
        start = _next_delimiter_line(raw, pos)
        if start is None:
            break
        queued = len(pending)
        end = _dataset_end(raw, start, skipped, valid, pending, headers)
        if end is None:
            return None
        delims += [start + 4, end + 4]
        _, pos = _line(raw, end)
        after[end + 4] = pos
        small = len(pending) > queued  # a short ASCII dataset 58: those after it may repeat its layout
        pair = [previous, (start, pos)] if small and previous is not None and previous[1] == start else None
        previous = (start, pos) if small else None
        if small and wait:
            wait -= 1
        elif small:
            before = len(delims)
            pos = take_run(raw, [(start, pos)], delims, skipped, inner, pending, headers, after)
            if len(delims) == before and pair is not None:  # two layouts in turn (FRF, coherence): rows of two
                pos = take_run(raw, pair, delims, skipped, inner, pending, headers, after)
            # none or a few did: look again only after a while, longer each time, so that a look's numpy set-up
            # is paid for by the datasets it takes
            backoff = 0 if len(delims) - before >= 2 * RUN_WORTH else min(2 * backoff or 1, RUN_BACKOFF)
            wait = backoff
            if len(delims) > before:
                previous = None
    if not delims or not check_pending(raw, pending, valid):
        return None
    found: list[int] = []
    lo = 0
    for a, b in [*skipped, (n, n)]:
        plain = _plain_delimiters(raw, lo, a)
        if plain is None:
            pyuff_rule, odd = search(raw, lo, a)  # type: ignore[operator]
            if odd:
                return None
            plain = pyuff_rule
        found += plain
        found += inner.get(a, ())
        lo = b
    return (delims, valid, headers, after) if found == delims else None
