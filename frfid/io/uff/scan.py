"""Finding the datasets of a universal file in its bytes: delimiters, type lines, dataset 58 headers."""

from __future__ import annotations

import bisect
import functools
import re
from dataclasses import dataclass, field

import numpy as np

from frfid.errors import InputError
from frfid.io.source import RELEASE_CHUNK, Raw, release
from frfid.io.uff.codes import _FIRST_LINE_DELIM, _LINE_DELIM, _NONE_LABELS, _PYUFF_DELIM, _RECORD6
from frfid.io.uff.jump import after_payload, jump_delimiters, payload_lengths, payload_start


@dataclass
class _Block:
    """One dataset as found in the raw file."""

    number: int
    """1-based position in the file."""
    start: int
    """Byte offset of the opening delimiter line."""
    end: int
    """Byte offset of the closing delimiter's ``-1``."""
    type: int
    binary: bool = False
    header: list[str] = field(default_factory=list)
    """For dataset 58: the 13 header lines (delimiter, type line, records 1–11), decoded."""
    func_type: int = -1
    data_start: int = -1
    """For dataset 58: byte offset of the line after the 13 header lines (the first data line)."""
    checked_end: int = -1
    """For an ASCII dataset 58 whose full data lines the scan checked (standard layout, every field a number in E
    form: :mod:`frfid.io.uff.jump`): where they end; -1 when not checked."""


@dataclass
class _Header58:
    """What frfid takes from the raw header of one dataset 58 (record 6 and the axis labels)."""

    rsp_node: int
    rsp_dir: int
    ref_node: int
    ref_dir: int
    abscissa_units: str | None
    ordinate_units: str | None
    denominator_units: str | None
    id_lines: list[str]


def _line_number(raw: Raw, pos: int) -> int:
    if isinstance(raw, bytes):
        return raw.count(b"\n", 0, pos) + 1
    count, at = 1, 0
    while at < pos:  # a memory map has no count(): piece by piece (only error messages need a line number)
        piece = raw[at:min(pos, at + RELEASE_CHUNK)]
        count += piece.count(b"\n")
        at += len(piece)
    return count


def _region_search(raw: Raw, lo: int, hi: int) -> tuple[list[int], list[int]]:
    """The general search of :func:`_delimiters` on ``raw[lo:hi]`` (no 58b payload inside): the pyuff-rule
    delimiters and the non-standard ``-1`` lines, absolute offsets."""
    if hi <= lo:
        return [], []
    end = min(hi + 1, len(raw))
    piece = raw[lo:end]
    if len(piece) < 1 << 16:  # a header: a regular expression costs less than numpy's set-up
        cands = [m.start() + lo for m in _MINUS_ONE.finditer(piece) if m.start() + lo < hi]
    else:
        cands = [p + lo for p in _minus_ones(piece) if p + lo < hi]
    if end < len(raw):  # _minus_ones took the piece's end for the file's: a '-1' there is followed by a byte
        cands = [p for p in cands if p + 2 < end or raw[p + 2:p + 3] in (b" ", b"\t", b"\n", b"\r")]
    pyuff_rule = [p for p in cands if p >= 4 and _PYUFF_DELIM.match(raw, p - 4)]
    line_rule = []
    standard = set(pyuff_rule)
    for p in cands:
        if p in standard:  # only a line-rule match that is not a pyuff-rule one matters (the odd ones)
            continue
        s = raw.rfind(b"\n", 0, p)
        m = _LINE_DELIM.match(raw, s) if s >= 0 else None
        if m and m.start(1) == p:
            line_rule.append(p)
    m0 = _FIRST_LINE_DELIM.match(raw) if lo == 0 else None
    if m0:
        line_rule.insert(0, m0.start(1))
    return pyuff_rule, sorted(set(line_rule) - set(pyuff_rule))


def _delimiters(raw: Raw, path: str) -> list[int]:
    """Byte offsets of the ``-1`` of every delimiter line (pyuff's rule), after checking no other form occurs.

    Inside a dataset 58b the payload may hold any bytes, ``    -1\n`` included: its end is taken from record 1's
    byte count (:func:`_binary_payloads`), and delimiter-like bytes inside it are not delimiters.

    Found by jumping over the data blocks where every dataset allows it (:func:`frfid.io.uff.jump.jump_delimiters`:
    the same delimiters, 6 times faster on a 200 MB file), else by the general search of the whole file.
    """
    fast = jump_delimiters(raw, _region_search)
    if fast is not None:
        _CHECKED[id(raw)] = fast[1], fast[2], fast[3]
        return fast[0]
    _CHECKED.pop(id(raw), None)
    candidates = _minus_ones(raw)
    by_rule = [p for p in candidates if p >= 4 and _PYUFF_DELIM.match(raw, p - 4)]
    pyuff_rule, payloads = _binary_payloads(raw, by_rule)
    line_rule = []
    standard = set(by_rule)
    for p in candidates:
        if p in standard:  # kept (not odd), or inside a 58b payload (not odd either): no line rule to test
            continue
        s = raw.rfind(b"\n", 0, p)
        m = _LINE_DELIM.match(raw, s) if s >= 0 else None
        if m and m.start(1) == p:
            line_rule.append(p)
    m0 = _FIRST_LINE_DELIM.match(raw)
    if m0:
        line_rule.insert(0, m0.start(1))
    odd = sorted(set(line_rule) - set(pyuff_rule))
    odd = [p for p in odd if not _inside(payloads, p)]
    if odd:
        line = _line_number(raw, odd[0])
        raise InputError(f"line {line}: a '-1' delimiter line not in the standard form (I6: four blanks, then "
                         "-1, then nothing or 74 blanks); pyuff would misread the file", path)
    return pyuff_rule


_MINUS_ONE = re.compile(rb"-1(?=[ \t\r\n]|\Z)")
"""What :func:`_minus_ones` finds, for short pieces."""

_CHECKED: dict[int, tuple[dict[int, tuple[int, int]], dict[int, tuple[list[bytes], int]], dict[int, int]]] = {}
"""Per file being scanned (``id`` of its bytes), the data blocks the jump checked, the header lines it split and
where the line after each closing delimiter starts (:func:`_delimiters` to :func:`_scan`)."""


def _minus_ones(raw: Raw) -> list[int]:
    """Offsets of every ``-1`` followed by a blank, a tab, a line end or the end of the file, in order.

    Both delimiter rules (:data:`_PYUFF_DELIM`, :data:`_LINE_DELIM`) match only at such a ``-1``; each candidate
    is then checked with the rule itself. Found by comparing the bytes two at a time (numpy, at both
    alignments): a regular expression looking for the rules stops at every ``-`` of the data lines' exponents.
    The file is looked at :data:`~frfid.io.source.RELEASE_CHUNK` bytes at a time, each piece's pages released
    after it (a memory-mapped file never becomes resident whole).
    """
    n = len(raw)
    if n < 2:
        return []
    out: list[int] = []
    for lo in range(0, n - 1, RELEASE_CHUNK):
        hi = min(n, lo + RELEASE_CHUNK + 2)  # two bytes more: a '-1' and the byte after it across the boundary
        piece = np.frombuffer(raw, dtype=np.uint8, count=hi - lo, offset=lo)
        found = []
        for off in (0, 1):
            m = (hi - lo - off) // 2
            pairs = piece[off:off + 2 * m].view("<u2")
            found.append(np.flatnonzero(pairs == 0x312D) * 2 + off)  # b"-1" read as a little-endian uint16
        at = np.sort(np.concatenate(found))
        at = at[at < RELEASE_CHUNK]  # the next piece finds the ones at its start
        after = at + 2
        nxt = piece[np.minimum(after, hi - lo - 1)]
        keep = (after + lo >= n) | (nxt == 32) | (nxt == 9) | (nxt == 10) | (nxt == 13)
        keep &= (after < hi - lo) | (after + lo >= n)
        out.extend((at[keep] + lo).tolist())
        del piece
        release(raw, lo, hi)
    return out


def _inside(payloads: list[tuple[int, int]], pos: int) -> bool:
    k = bisect.bisect_right(payloads, (pos, float("inf"))) - 1
    return k >= 0 and payloads[k][0] <= pos < payloads[k][1]


def _binary_payloads(raw: Raw, delims: list[int]) -> tuple[list[int], list[tuple[int, int]]]:
    """The delimiters outside 58b payloads, and the payloads' byte ranges.

    A 58b's payload starts after its 13 header lines (delimiter, type line and the 11 ASCII lines record 1
    announces). Its length is taken from the header — record 7's point count and data type (pyuff writes record
    1's byte count as 8 bytes a point even for complex data), else record 1's byte count — when a closing
    delimiter follows right after it. Otherwise the payload runs to the next delimiter (pyuff's rule), and the
    dataset's own checks report what is wrong.
    """
    kept: list[int] = []
    payloads: list[tuple[int, int]] = []
    delim_set = set(delims)
    k = 0
    while k < len(delims):
        opening = delims[k]
        kept.append(opening)
        k += 1
        if k >= len(delims):
            break
        start = raw.rfind(b"\n", 0, opening) + 1
        type_line, pos = _next_line(raw, _next_line(raw, start)[1])
        if type_line[6:7] in (b"b", b"B") and type_line[:6].strip() == b"58":
            span = _payload_span(raw, type_line, pos, delim_set)
            if span is not None:
                while k < len(delims) and delims[k] < span[1]:
                    k += 1  # delimiter-like bytes inside the payload
            payloads.append(span or (pos, delims[k]))
        if k < len(delims):
            kept.append(delims[k])
            k += 1
    return kept, payloads


def _payload_span(raw: Raw, type_line: bytes, after_type_line: int, delims: set[int]) -> tuple[int, int] | None:
    """(first, end) byte offsets of a 58b payload whose length the header gives and a closing delimiter confirms."""
    try:
        int(type_line[31:43] or b"0")  # a garbled byte count: no span (the dataset's own checks say what is wrong)
    except ValueError:
        return None
    head = payload_start(raw, type_line, after_type_line)
    if head is None:
        return None
    pos, record7 = head
    for length in payload_lengths(type_line, record7):
        end = pos + length
        if length <= 0 or end > len(raw):
            continue
        after = after_payload(raw, end)
        if after + 4 in delims and raw[after:after + 4] == b"    ":
            return pos, end
    return None


def _next_line(raw: Raw, pos: int) -> tuple[bytes, int]:
    """The line starting at ``pos`` (without its line end) and the offset of the line after it."""
    nl = raw.find(b"\n", pos)
    if nl < 0:
        return raw[pos:].rstrip(b"\r"), len(raw)
    return raw[pos:nl].rstrip(b"\r"), nl + 1


def _decode(line: bytes) -> str:
    """Header text: UTF-8 when valid, else Latin-1 (vendor files write ``²`` as one byte)."""
    try:
        return line.decode("utf-8")
    except UnicodeDecodeError:
        return line.decode("latin-1")


def _scan(raw: Raw, path: str) -> list[_Block]:
    """Find the datasets of a universal file and their types; check it is complete.

    Raises
    ------
    InputError
        If there is no delimiter, an odd number of them (truncated), or text outside the datasets.
    """
    delims = _delimiters(raw, path)
    checked, headers, next_line = _CHECKED.pop(id(raw), ({}, {}, {}))
    if not delims:
        raise InputError("not a universal file: no '-1' delimiter line found", path)
    blocks: list[_Block] = []
    previous_end = 0
    for k in range(0, len(delims), 2):
        start = delims[k] - 4 if delims[k] - 4 in headers else raw.rfind(b"\n", 0, delims[k]) + 1
        gap = raw[previous_end:start]
        if gap.strip():
            line = _line_number(raw, previous_end + len(gap) - len(gap.lstrip()))
            where = f"after dataset {len(blocks)}" if blocks else "before the first dataset"
            raise InputError(f"line {line}: text outside any dataset ({where}); a dataset lacks its opening or "
                             "closing '-1' line", path)
        number = len(blocks) + 1
        split = headers.get(start)
        if split is not None:  # the jump split its header lines
            type_line, after = split[0][1].rstrip(b"\r"), start + len(split[0][0]) + len(split[0][1]) + 2
        else:
            type_line, after = _next_line(raw, _next_line(raw, start)[1])
        if k + 1 >= len(delims):
            kind = type_line[:7].decode("latin-1").strip() or "?"
            raise InputError(f"the file ends inside dataset {number} (type {kind}): its closing '-1' line is "
                             "missing — the file is truncated", path)
        end = delims[k + 1]
        blocks.append(_make_block(raw, path, number, start, end, type_line, after, split))
        span = checked.get(blocks[-1].data_start)
        if span is not None and not blocks[-1].binary:
            blocks[-1].checked_end = span[1]
        previous_end = next_line.get(end, -1)  # the jump found it (a page this pass need not touch again)
        if previous_end < 0:
            previous_end = raw.find(b"\n", end)
            previous_end = len(raw) if previous_end < 0 else previous_end + 1
    if raw[previous_end:].strip():
        line = _line_number(raw, previous_end)
        raise InputError(f"line {line}: text after the closing '-1' of the last dataset ({len(blocks)}); the file "
                         "is truncated inside a dataset or has stray text at the end", path)
    return blocks


def _make_block(raw: Raw, path: str, number: int, start: int, end: int, type_line: bytes, after: int,
                lines: tuple[list[bytes], int] | None = None) -> _Block:
    """One dataset found between the delimiters at ``start`` and ``end``; ``lines``: a dataset 58's 13 header
    lines as the jump split them and the offset of its first data line (else read here)."""
    if after > end:
        raise InputError(f"dataset {number} is empty (no type line after its '-1')", path)
    try:
        dtype = int(type_line[:6])
    except ValueError:
        raise InputError(f"dataset {number}: type line {type_line[:20].decode('latin-1')!r} does not start with a "
                         "dataset number (I6)", path) from None
    block = _Block(number, start, end, dtype, binary=type_line[6:7] in (b"b", b"B"))
    if dtype == 58 and lines is not None and not block.binary:
        block.header = _decoded(lines[0])
        block.data_start = lines[1]
        block.func_type = _int_field(block, path, *_RECORD6[0])
    elif dtype == 58:
        pos, closing_line = start, raw.rfind(b"\n", 0, end) + 1
        for _ in range(13):
            if pos >= closing_line:
                raise InputError(f"dataset {number} (58): the header is incomplete ({len(block.header)} of 13 "
                                 "lines before the closing '-1')", path)
            line, pos = _next_line(raw, pos)
            block.header.append(_decode(line))
        block.data_start = pos
        block.func_type = _int_field(block, path, *_RECORD6[0])
    return block


def _decoded(lines: list[bytes]) -> list[str]:
    """Header lines decoded as :func:`_decode` decodes each (UTF-8 decodes line by line, so all at once when it
    can)."""
    try:
        text = b"\n".join(lines).decode("utf-8")
        return [x.rstrip("\r") for x in text.split("\n")] if "\r" in text else text.split("\n")
    except UnicodeDecodeError:
        return [_decode(x.rstrip(b"\r")) for x in lines]


def _int_field(block: _Block, path: str, what: str, a: int, b: int) -> int:
    """An integer field of record 6 (header line 8), checked: pyuff turns non-numbers into 0."""
    text = block.header[7][a:b].strip()  # a short line's missing columns are blank
    try:
        return int(text)
    except ValueError:
        shown = repr(text) if text else "blank"
        raise InputError(f"dataset {block.number} (58), record 6 (line 8): {what} is {shown}, not an integer",
                         path) from None


def _check_binary_header(block: _Block, path: str) -> None:
    """The 58b fields of the type line that pyuff acts on without checking (Format I6,1A1,I6,I6,I12,I12,...).

    pyuff reads a blank or garbled byte-ordering field as 0 and then decodes the payload big-endian, and decodes
    every floating-point format as IEEE 754: both would give wrong numbers, not an error.
    """
    line = block.header[1].ljust(43)
    fields = {"byte ordering": line[7:13].strip(), "floating-point format": line[13:19].strip()}
    allowed = {"byte ordering": ("1", "2"), "floating-point format": ("2",)}
    meaning = {"byte ordering": "1 little-endian or 2 big-endian", "floating-point format": "2 (IEEE 754)"}
    for what, text in fields.items():
        if text not in allowed[what]:
            shown = repr(text) if text else "blank"
            raise InputError(f"dataset {block.number} (58b), type line: {what} is {shown}, expected "
                             f"{meaning[what]}", path)


def _label(text: str) -> str | None:
    text = text.strip()
    return None if text.lower() in _NONE_LABELS else text


def _header58(block: _Block, path: str) -> _Header58:
    """Record 6 node/direction fields and the axis unit labels of a dataset 58, checked."""
    line = block.header[7]
    try:  # the fields of _RECORD6, read at once; any that is not an integer is named below
        rsp_node, rsp_dir, ref_node, ref_dir = int(line[41:51]), int(line[51:55]), int(line[66:76]), int(line[76:80])
    except ValueError:
        rsp_node, rsp_dir, ref_node, ref_dir = (_int_field(block, path, *f) for f in _RECORD6[1:])
    if -6 <= rsp_dir <= 6 and -6 <= ref_dir <= 6 and rsp_node >= 0 and ref_node >= 0:
        return _Header58(rsp_node, rsp_dir, ref_node, ref_dir, *_axis_labels(*block.header[9:12]),
                         id_lines=block.header[2:7])
    for what, code in (("response", rsp_dir), ("reference", ref_dir)):
        if not -6 <= code <= 6:
            raise InputError(f"dataset {block.number} (58), record 6: {what} direction {code} is not in -6..6", path)
    for what, node in (("response", rsp_node), ("reference", ref_node)):
        if node < 0:
            raise InputError(f"dataset {block.number} (58), record 6: {what} node {node} is negative", path)
    return _Header58(rsp_node, rsp_dir, ref_node, ref_dir, *_axis_labels(*block.header[9:12]),
                     id_lines=block.header[2:7])


@functools.lru_cache(maxsize=256)
def _axis_labels(*records: str) -> tuple[str | None, ...]:
    """The unit labels of records 8, 9 and 10 (abscissa, ordinate, ordinate denominator); Format(I10,3I5,
    2(1X,20A1)), which pyuff splits [10,5,5,5,21,21]. Cached: the records of one test share them."""
    return tuple(_label(r[46:67]) for r in records)
