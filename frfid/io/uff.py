"""Universal File Format dataset 58 / 58b (function at nodal DOF): read FRFs into :class:`FRFData`, write them.

Reading goes through pyuff's dataset parsers, but pyuff is not trusted on its own: it raises a bare ``Exception``
for every problem, and hides others, as listed below.
frfid scans the raw file for its ``    -1`` delimiter lines itself (pyuff's rule, plus a check for non-standard
``-1`` lines pyuff would misread) and the header lines of every dataset 58, so that this module can

* detect a truncated file (an odd number of delimiters, or text after the last one), which pyuff drops silently;
* tell ASCII 58 from binary 58b itself (pyuff's messages say "58b" for both);
* check node and direction fields of record 6, which pyuff turns into 0 when they are not numbers;
* decode header text that is not UTF-8 (Latin-1 ``²`` in unit labels) instead of pyuff's replacement characters.

Only the function-type 4 (FRF) and 6 (coherence) records and dataset 164 (units) are handed to pyuff — each
dataset's bytes to the parser ``pyuff.UFF.read_sets`` would call on them, so pyuff does not scan the file a
second time — one dataset at a time, so that a failure names its dataset and a malformed record of a kind frfid
ignores does not stop the read. pyuff parses every header; the data lines of ASCII datasets in the standard
fixed-width layout are parsed vectorised by :mod:`frfid.io.uff_values` (bit-identical to pyuff's values), all
others by pyuff.

Precision of the files written here (pyuff 2.5.8, measured): ASCII values are written ``%20.11e`` — 12
significant digits, relative error <= 5e-12 per real/imaginary part; binary 58b stores IEEE doubles, exact in
file units. The abscissa start and step (and, for uneven spacing in ASCII, every abscissa value) are written
``%13.5e`` — 6 significant digits — so frequency lines come back within ~5e-6 relative; compare grids with
:data:`frfid.frf.GRID_RTOL`.
"""

from __future__ import annotations

import bisect
import contextlib
import datetime as _dt
import os
import re
import tempfile
import warnings
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyuff

from frfid import __version__
from frfid.atomic import write_with
from frfid.dof import DOF
from frfid.errors import InputError
from frfid.frf import GRID_RTOL, QUANTITIES, FRFData
from frfid.io.uff_values import dataset_values
from frfid.units import FORCE_TO_N, LENGTH_TO_M, Units, force_factor, make_units, parse_response_unit

__all__ = ["FUNCTION_TYPES", "function_type_name", "read_uff", "split_frf_unit_label", "write_uff"]

FUNCTION_TYPES: dict[int, str] = {
    0: "general", 1: "time response", 2: "auto spectrum", 3: "cross spectrum", 4: "frequency response function",
    5: "transmissibility", 6: "coherence", 7: "auto correlation", 8: "cross correlation",
    9: "power spectral density", 10: "energy spectral density", 11: "probability density function",
    12: "spectrum", 13: "cumulative frequency distribution", 14: "peaks valley", 15: "stress/cycles",
    16: "strain/cycles", 17: "orbit", 18: "mode indicator function", 19: "force pattern", 20: "partial power",
    21: "partial coherence", 22: "eigenvalue", 23: "eigenvector", 24: "shock response spectrum",
    25: "finite impulse response filter", 26: "multiple coherence", 27: "order function",
    28: "phase compensation",
}
"""UFF dataset 58 function types (record 6, field 1)."""

FRF_TYPE = 4
COHERENCE_TYPE = 6

SPEC_QUANTITY: dict[int, str] = {8: "receptance", 11: "mobility", 12: "accelerance"}
"""Ordinate specific data type (record 9) → quantity, over a force denominator."""
QUANTITY_SPEC: dict[str, int] = {q: s for s, q in SPEC_QUANTITY.items()}
FORCE_SPECS = frozenset({9, 13})
"""Ordinate-denominator specific data types that mean force (9 reaction force, 13 excitation force)."""
SPEC_NAMES: dict[int, str] = {
    0: "unknown", 1: "general", 2: "stress", 3: "strain", 5: "temperature", 6: "heat flux", 8: "displacement",
    9: "reaction force", 11: "velocity", 12: "acceleration", 13: "excitation force", 15: "pressure", 16: "mass",
    17: "time", 18: "frequency", 19: "rpm", 20: "order", 21: "pressure",
}
_RESPONSE_LABEL = {"receptance": "Displacement", "mobility": "Velocity", "accelerance": "Acceleration"}
_TIME_SUFFIX = {"receptance": "", "mobility": "/s", "accelerance": "/s^2"}

# Delimiters: pyuff's own rule (``    -1`` followed by a line end, the end of the file or 74 blanks, anywhere),
# and a line-based rule that also catches non-standard ``-1`` lines pyuff would miss.
_PYUFF_DELIM = re.compile(rb"    -1(?=\r|\n|\Z| {74})")
_LINE_DELIM = re.compile(rb"\n[ \t]*(-1)[ \t]*(?=\r|\n|\Z)")
_FIRST_LINE_DELIM = re.compile(rb"[ \t]*(-1)[ \t]*(?=\r|\n|\Z)")
_D_EXPONENT = re.compile(rb"(?<=[0-9.])[dD](?=[+-]?[0-9])")
_AVERAGES = (re.compile(r"\b(?:averages?|avgs?|n_?avg|navg|number of averages)\s*[:=]?\s*(\d+)", re.IGNORECASE),
             re.compile(r"\b(\d+)\s+averages\b", re.IGNORECASE))
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_NONE_LABELS = frozenset({"", "none", "null", "n/a", "-", "unknown"})

# Record 6: Format(2(I5,I10),2(1X,10A1,I10,I4)) — (name, start, end) in characters.
_RECORD6 = (("function type", 0, 5), ("response node", 41, 51), ("response direction", 51, 55),
            ("reference node", 66, 76), ("reference direction", 76, 80))
_UNIT_CODES = {("m", "N"): (1, "SI: Meter (newton)"), ("ft", "lbf"): (2, "BG: Foot (pound f)"),
               ("m", "kgf"): (3, "MG: Meter (kilogram f)"), ("mm", "mN"): (5, "MM: mm (milli newton)"),
               ("in", "lbf"): (7, "IN: Inch (pound f)"), ("mm", "kgf"): (8, "GM: mm (kilogram f)")}
_CANONICAL_LENGTHS = ("m", "mm", "cm", "um", "in", "ft", "mil")
_CANONICAL_FORCES = ("N", "kN", "mN", "lbf", "kgf", "kip", "ozf")


def function_type_name(code: int) -> str:
    """``"4 frequency response function"`` style name of a dataset 58 function type."""
    return f"{code} {FUNCTION_TYPES.get(code, 'unknown')}"


# ====================================================================== raw scan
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


def _line_number(raw: bytes, pos: int) -> int:
    return raw.count(b"\n", 0, pos) + 1


def _delimiters(raw: bytes, path: str) -> list[int]:
    """Byte offsets of the ``-1`` of every delimiter line (pyuff's rule), after checking no other form occurs."""
    pyuff_rule = [m.start() + 4 for m in _PYUFF_DELIM.finditer(raw)]
    line_rule = [m.start(1) for m in _LINE_DELIM.finditer(raw)]
    m0 = _FIRST_LINE_DELIM.match(raw)
    if m0:
        line_rule.insert(0, m0.start(1))
    odd = sorted(set(line_rule) - set(pyuff_rule))
    odd = [p for p in odd if not _inside_binary_payload(raw, pyuff_rule, p)]
    if odd:
        line = _line_number(raw, odd[0])
        raise InputError(f"line {line}: a '-1' delimiter line not in the standard form (I6: four blanks, then "
                         "-1, then nothing or 74 blanks); pyuff would misread the file", path)
    return pyuff_rule


def _inside_binary_payload(raw: bytes, delims: list[int], pos: int) -> bool:
    """True when ``pos`` lies inside a dataset 58b (between pyuff-rule delimiters), where any byte may occur."""
    k = bisect.bisect_left(delims, pos)
    if k % 2 == 0:  # not after an opening delimiter
        return False
    type_line = _next_line(raw, _next_line(raw, raw.rfind(b"\n", 0, delims[k - 1]) + 1)[1])[0]
    return type_line[6:7] in (b"b", b"B")


def _next_line(raw: bytes, pos: int) -> tuple[bytes, int]:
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


def _scan(raw: bytes, path: str) -> list[_Block]:
    """Find the datasets of a universal file and their types; check it is complete.

    Raises
    ------
    InputError
        If there is no delimiter, an odd number of them (truncated), or text outside the datasets.
    """
    delims = _delimiters(raw, path)
    if not delims:
        raise InputError("not a universal file: no '-1' delimiter line found", path)
    blocks: list[_Block] = []
    previous_end = 0
    for k in range(0, len(delims), 2):
        start = raw.rfind(b"\n", 0, delims[k]) + 1
        gap = raw[previous_end:start]
        if gap.strip():
            line = _line_number(raw, previous_end + len(gap) - len(gap.lstrip()))
            where = f"after dataset {len(blocks)}" if blocks else "before the first dataset"
            raise InputError(f"line {line}: text outside any dataset ({where}); a dataset lacks its opening or "
                             "closing '-1' line", path)
        number = len(blocks) + 1
        type_line, after = _next_line(raw, _next_line(raw, start)[1])
        if k + 1 >= len(delims):
            kind = type_line[:7].decode("latin-1").strip() or "?"
            raise InputError(f"the file ends inside dataset {number} (type {kind}): its closing '-1' line is "
                             "missing — the file is truncated", path)
        end = delims[k + 1]
        blocks.append(_make_block(raw, path, number, start, end, type_line, after))
        previous_end = raw.find(b"\n", end)
        previous_end = len(raw) if previous_end < 0 else previous_end + 1
    if raw[previous_end:].strip():
        line = _line_number(raw, previous_end)
        raise InputError(f"line {line}: text after the closing '-1' of the last dataset ({len(blocks)}); the file "
                         "is truncated inside a dataset or has stray text at the end", path)
    return blocks


def _make_block(raw: bytes, path: str, number: int, start: int, end: int, type_line: bytes, after: int) -> _Block:
    if after > end:
        raise InputError(f"dataset {number} is empty (no type line after its '-1')", path)
    try:
        dtype = int(type_line[:6])
    except ValueError:
        raise InputError(f"dataset {number}: type line {type_line[:20].decode('latin-1')!r} does not start with a "
                         "dataset number (I6)", path) from None
    block = _Block(number, start, end, dtype, binary=type_line[6:7] in (b"b", b"B"))
    if dtype == 58:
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


def _int_field(block: _Block, path: str, what: str, a: int, b: int) -> int:
    """An integer field of record 6 (header line 8), checked: pyuff turns non-numbers into 0."""
    text = block.header[7].ljust(80)[a:b].strip()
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
    rsp_node, rsp_dir, ref_node, ref_dir = (_int_field(block, path, *f) for f in _RECORD6[1:])
    for what, code in (("response", rsp_dir), ("reference", ref_dir)):
        if not -6 <= code <= 6:
            raise InputError(f"dataset {block.number} (58), record 6: {what} direction {code} is not in -6..6", path)
    for what, node in (("response", rsp_node), ("reference", ref_node)):
        if node < 0:
            raise InputError(f"dataset {block.number} (58), record 6: {what} node {node} is negative", path)
    # Records 8-11: Format(I10,3I5,2(1X,20A1)); pyuff splits them [10,5,5,5,21,21].
    units = [_label(block.header[i].ljust(67)[46:67]) for i in (9, 10, 11)]
    return _Header58(rsp_node, rsp_dir, ref_node, ref_dir, *units, id_lines=block.header[2:7])


# ====================================================================== pyuff
def _pyuff_message(exc: BaseException, binary: bool) -> str:
    """pyuff's message with the messages of the exceptions behind it (pyuff re-raises bare ``Exception``)."""
    parts: list[str] = []
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        text = str(e).strip()
        if text and text not in parts:
            parts.append(text)
        e = e.__cause__ or e.__context__
    message = "; ".join(parts) or type(exc).__name__
    if not binary:  # pyuff says "#58b" for every dataset 58
        message = message.replace("data-set #58b", "data-set #58")
    return message


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """pyuff computes with whatever a damaged header holds (``nan + arange(n) * inf``) and numpy warns on
    stderr; the results are checked right after, so the warnings would only add lines to frfid's message."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


class _PyuffFailure(Exception):
    """pyuff could not parse a dataset (internal; turned into InputError with the dataset named)."""


def _via_pyuff_file(block_data: bytes, header_only: bool = False) -> dict[str, Any]:
    """pyuff's parse of one dataset through ``pyuff.UFF`` (a temporary one-dataset file), for a pyuff whose
    per-dataset parsers are not where :data:`_EXTRACTORS` looks."""
    fd, tmp = tempfile.mkstemp(suffix=".uff")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(block_data + b"    -1\n")
        result = pyuff.UFF(tmp).read_sets(0, header_only=header_only)
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
    return result[0] if isinstance(result, list) else result


def _pyuff_parsers() -> dict[int, Callable[..., Any]]:
    try:  # what pyuff.UFF.read_sets calls on each dataset's bytes (pyuff 2.x)
        from pyuff.datasets.dataset_58 import _extract58
        from pyuff.datasets.dataset_164 import _extract164
    except ImportError:
        return {58: _via_pyuff_file, 164: lambda data: _via_pyuff_file(data.encode("utf-8"))}
    return {58: _extract58, 164: _extract164}


_EXTRACTORS = _pyuff_parsers()
"""Dataset type → pyuff's parser of one dataset's bytes (58: bytes, 164: text). frfid delimits the datasets
itself (:func:`_scan`, with pyuff's delimiter rule), so pyuff does not scan the file a second time."""


def _block_bytes(raw: bytes, block: _Block) -> bytes:
    """A dataset as pyuff hands it to its parsers: from the opening ``    -1`` up to the closing one."""
    return raw[block.start:block.end - 4]


def _pyuff_parse(block: _Block, data: bytes, header_only: bool = False) -> dict[str, Any]:
    """Have pyuff parse one dataset (``data`` as :func:`_block_bytes` gives it)."""
    try:
        with _quiet():
            if block.type == 58:
                result = _EXTRACTORS[58](data, header_only=header_only)
            else:
                result = _EXTRACTORS[block.type](data.decode("utf-8", errors="replace"))
    except Exception as exc:  # pyuff raises bare Exception for every problem
        raise _PyuffFailure(_pyuff_message(exc, block.binary)) from exc
    if not isinstance(result, dict):
        raise _PyuffFailure(f"pyuff returned {type(result).__name__} instead of a dataset")
    return result


def _normalised_ascii_block(raw: bytes, block: _Block) -> bytes | None:
    """A copy of an ASCII dataset 58 with Fortran ``D`` exponents as ``E`` and data lines right-stripped.

    Returns None when neither applies (then there is nothing to retry).
    """
    lines = _block_bytes(raw, block).split(b"\n")
    changed = False
    for i in [8, *range(13, len(lines))]:
        if i >= len(lines):
            continue
        new = _D_EXPONENT.sub(b"E", lines[i])
        if i >= 13:
            ending = b"\r" if new.endswith(b"\r") else b""
            new = new.rstrip(b" \t\r") + ending
        if new != lines[i]:
            changed = True
            lines[i] = new
    return b"\n".join(lines) if changed else None


def _bad_number(raw: bytes, block: _Block) -> str | None:
    """``line N: 'x' is not a number`` for the first data field of an ASCII dataset 58 that does not parse."""
    pos = block.data_start
    closing = raw.rfind(b"\n", 0, block.end) + 1
    while pos < closing:
        line, after = _next_line(raw, pos)
        for token in line.split():
            try:
                float(_D_EXPONENT.sub(b"E", token))
            except ValueError:
                shown = token[:20].decode("latin-1")
                return f"line {_line_number(raw, pos)}: data field {shown!r} is not a number"
        pos = after
    return None


def _read_fast(raw: bytes, block: _Block) -> dict[str, Any] | None:
    """pyuff's header of an ASCII dataset 58 with the data lines parsed vectorised, or None (then pyuff parses it)."""
    if block.binary:
        return None
    pos = block.data_start
    try:
        header = _pyuff_parse(block, raw[block.start:pos], header_only=True)
    except _PyuffFailure:  # parsed whole by pyuff next, which reports it
        return None
    with _quiet():  # a damaged header's nan/inf start or step, as in pyuff; checked by the caller
        return dataset_values(header, raw[pos:block.end - 4])


def _read_58(raw: bytes, block: _Block, path: str, notices: list[str]) -> dict[str, Any]:
    """The dict of one dataset 58 as pyuff gives it: its header from pyuff, standard-layout ASCII data lines
    parsed vectorised (:mod:`frfid.io.uff_values`), everything else by pyuff, retried on a normalised copy for
    Fortran D exponents / padded lines."""
    fast = _read_fast(raw, block)
    if fast is not None:
        return fast
    try:
        return _pyuff_parse(block, _block_bytes(raw, block))
    except _PyuffFailure as failure:
        bad = None if block.binary else _bad_number(raw, block)
        if bad:
            raise InputError(f"dataset {block.number} (58): pyuff cannot read it: {bad}", path) from None
        fixed = None if block.binary else _normalised_ascii_block(raw, block)
        if fixed is None:
            raise InputError(f"dataset {block.number} (58): pyuff cannot read it: {failure}", path) from None
        try:
            dset = _pyuff_parse(block, fixed)
        except _PyuffFailure:
            raise InputError(f"dataset {block.number} (58): pyuff cannot read it: {failure}", path) from None
    notices.append(f"dataset {block.number}: read after normalising Fortran 'D' exponents / padded data lines "
                   "that pyuff cannot parse")
    return dset


# ====================================================================== units
def _strip_parens(text: str) -> str:
    while text.startswith("(") and text.endswith(")") and _balanced(text[1:-1]):
        text = text[1:-1]
    return text


def _balanced(text: str) -> bool:
    depth = 0
    for ch in text:
        depth += (ch == "(") - (ch == ")")
        if depth < 0:
            return False
    return depth == 0


def split_frf_unit_label(label: str) -> tuple[str, str] | None:
    """Split a combined FRF unit label into response and force units.

    ``"(m/s^2)/N"`` → ``("m/s^2", "N")``, ``"in/lbf"`` → ``("in", "lbf")``, ``"g/N"``, ``"mm/s/N"``,
    ``"(1/N)*(m/s²)"`` → ``("m/s²", "N")``. Returns None when the label has no recognised force denominator.
    """
    s = _strip_parens(label.replace(" ", ""))
    m = re.fullmatch(r"\(?1/([^()*/]+)\)?\*(.+)", s) or re.fullmatch(r"(.+)\*\(?1/([^()*/]+)\)?", s)
    if m:
        force, resp = (m.group(1), m.group(2)) if s.startswith(("1/", "(1/")) else (m.group(2), m.group(1))
        return (_strip_parens(resp), force) if force_factor(force) is not None else None
    if "/" in s:
        left, right = s.rsplit("/", 1)
        right = _strip_parens(right)
        if left and force_factor(right) is not None:
            return _strip_parens(left), right
    return None


def _label_units(hdr: _Header58) -> tuple[str | None, str | None]:
    """Response and force unit names from the ordinate / denominator unit labels (None where absent)."""
    ordinate, denominator = hdr.ordinate_units, hdr.denominator_units
    if ordinate:
        split = split_frf_unit_label(ordinate)
        if split and (denominator is None or _same_unit(denominator, split[1])):
            return split
    return ordinate, denominator


def _same_unit(a: str, b: str) -> bool:
    return a.strip().lower().replace(" ", "") == b.strip().lower().replace(" ", "")


@dataclass(frozen=True)
class _UnitSystem:
    """A dataset 164: the file's length and force units (canonical names, None if not recognised)."""

    number: int
    length: str | None
    force: str | None
    description: str


def _match_unit(metres_or_newtons: float, table: dict[str, float], names: Iterable[str]) -> str | None:
    for name in names:
        if np.isclose(table[name.lower()], metres_or_newtons, rtol=1e-6, atol=0.0):
            return name
    return None


def _unit_system(dset: dict[str, Any], number: int) -> _UnitSystem:
    """From pyuff's dataset 164: factors convert file units to SI by *division* (1 m = factor file units)."""
    length = force = None
    lf, ff = dset.get("length"), dset.get("force")
    if isinstance(lf, float) and lf > 0:
        length = _match_unit(1.0 / lf, LENGTH_TO_M, _CANONICAL_LENGTHS)
    if isinstance(ff, float) and ff > 0:
        force = _match_unit(1.0 / ff, FORCE_TO_N, _CANONICAL_FORCES)
    return _UnitSystem(number, length, force, str(dset.get("units_description", "")).strip())


def _system_units(dset: dict[str, Any], hdr: _Header58, system: _UnitSystem | None
                  ) -> tuple[str | None, str | None]:
    """Response and force units implied by dataset 164 and the specific data types (translational DOFs only)."""
    if system is None:
        return None, None
    resp = force = None
    spec = int(dset.get("ordinate_spec_data_type", 0))
    if spec in SPEC_QUANTITY and 1 <= abs(hdr.rsp_dir) <= 3 and system.length:
        resp = system.length + _TIME_SUFFIX[SPEC_QUANTITY[spec]]
    if int(dset.get("orddenom_spec_data_type", 0)) in FORCE_SPECS and 1 <= abs(hdr.ref_dir) <= 3:
        force = system.force
    return resp, force


# ====================================================================== records
@dataclass
class _Record:
    """One FRF or coherence dataset, checked and in file units."""

    number: int
    func_type: int
    response: DOF
    reference: DOF
    sign: int
    x: np.ndarray
    values: np.ndarray
    binary: bool
    spec_quantity: str | None = None
    label_quantity: str | None = None
    resp_unit: str | None = None
    force_unit: str | None = None
    averages: int | None = None
    scalar_node0: bool = False

    @property
    def pair(self) -> str:
        return f"{self.response.name}/{self.reference.name}"


def _check_abscissa(dset: dict[str, Any], number: int, path: str, hdr: _Header58,
                    notices: list[str]) -> np.ndarray:
    """The frequency lines of a record in Hz, checked: finite, >= 0, strictly increasing."""
    spec = int(dset.get("abscissa_spec_data_type", 0))
    if spec not in (0, 18):
        raise InputError(f"dataset {number}: abscissa is {SPEC_NAMES.get(spec, 'type ' + str(spec))} "
                         f"(specific data type {spec}), not frequency", path)
    x = np.asarray(dset["x"], dtype=np.float64)
    if int(dset.get("abscissa_spacing", 1)) == 1 and x.size > 1 and not float(dset.get("abscissa_inc", 0.0)) > 0:
        raise InputError(f"dataset {number}: even abscissa with increment {dset.get('abscissa_inc')} (must be > 0)",
                         path)
    if not np.all(np.isfinite(x)):
        raise InputError(f"dataset {number}: abscissa (frequency) values are not all finite", path)
    if x.size > 1 and not np.all(np.diff(x) > 0):
        i = int(np.argmin(np.diff(x) > 0))
        raise InputError(f"dataset {number}: abscissa values are not strictly increasing ({x[i]:g} then "
                         f"{x[i + 1]:g} at points {i + 1}, {i + 2})", path)
    units = (hdr.abscissa_units or "").lower().replace(" ", "")
    if units in ("rad/s", "rad/sec"):
        notices.append(f"dataset {number}: abscissa in rad/s converted to Hz")
        x = x / (2.0 * np.pi)
    if x.size and x[0] < 0:
        raise InputError(f"dataset {number}: abscissa starts below 0 ({x[0]:g} Hz)", path)
    return x


_ORD_DATA_TYPES = {2: "real single", 4: "real double", 5: "complex single", 6: "complex double"}
"""Record 7, field 1: the ordinate data types pyuff (and the standard) know."""


def _check_record7(dset: dict[str, Any], number: int, path: str) -> None:
    """Record 7 fields pyuff acts on without checking (it then returns a dataset without data)."""
    ord_type = dset.get("ord_data_type")
    if ord_type not in _ORD_DATA_TYPES:
        raise InputError(f"dataset {number}: record 7 (line 9): ordinate data type {ord_type!r} is not one of "
                         f"2, 4, 5, 6 ({', '.join(_ORD_DATA_TYPES.values())})", path)
    spacing = dset.get("abscissa_spacing")
    if spacing not in (0, 1):
        raise InputError(f"dataset {number}: record 7 (line 9): abscissa spacing {spacing!r} is not 0 (uneven) or "
                         "1 (even)", path)
    if not isinstance(dset.get("num_pts"), int) or dset["num_pts"] < 1:
        raise InputError(f"dataset {number}: record 7 (line 9): number of points {dset.get('num_pts')!r} is not a "
                         "positive integer", path)
    if "data" not in dset or "x" not in dset or dset["data"] is None or dset["x"] is None:
        raise InputError(f"dataset {number}: pyuff found no data values", path)


def _check_values(dset: dict[str, Any], number: int, path: str) -> np.ndarray:
    """pyuff's data array, checked against the header's point count and for finite values."""
    _check_record7(dset, number, path)
    data = np.asarray(dset["data"])
    num_pts = int(dset.get("num_pts", -1))
    if data.ndim != 1 or data.size != num_pts:
        raise InputError(f"dataset {number}: the header (record 7) says {num_pts} points, the data hold "
                         f"{data.size} — data lines are missing or extra", path)
    if np.asarray(dset["x"]).size != data.size:
        raise InputError(f"dataset {number}: {np.asarray(dset['x']).size} abscissa values for {data.size} points",
                         path)
    bad = ~np.isfinite(data)
    if bad.any():
        i = int(np.argmax(bad))
        kind = "NaN" if np.isnan(data[i]) else "infinite"
        raise InputError(f"dataset {number}: non-finite value ({kind}) at point {i + 1} of {data.size}; UFF58 "
                         "cannot mark a missing value", path)
    return data


def _averages(id_lines: list[str]) -> int | None:
    for line in id_lines:
        for pattern in _AVERAGES:
            m = pattern.search(line)
            if m and int(m.group(1)) > 0:
                return int(m.group(1))
    return None


def _record(dset: dict[str, Any], block: _Block, hdr: _Header58, path: str, system: _UnitSystem | None,
            notices: list[str]) -> _Record:
    number = block.number
    if int(dset.get("type", -1)) != 58 or int(dset.get("func_type", -1)) != block.func_type:
        raise InputError(f"dataset {number}: pyuff read type {dset.get('type')} / function type "
                         f"{dset.get('func_type')}, the header says 58 / {block.func_type}", path)
    values = _check_values(dset, number, path)
    x = _check_abscissa(dset, number, path, hdr, notices)
    rsp, ref = DOF.from_uff(hdr.rsp_node, hdr.rsp_dir), DOF.from_uff(hdr.ref_node, hdr.ref_dir)
    rec = _Record(number, block.func_type, rsp.positive(), ref.positive(), rsp.sign * ref.sign, x, values,
                  block.binary, averages=_averages(hdr.id_lines),
                  scalar_node0=(hdr.rsp_node == 0 and hdr.rsp_dir == 0) or (hdr.ref_node == 0 and hdr.ref_dir == 0))
    if block.func_type == COHERENCE_TYPE:
        rec.values = _coherence_values(values, number, path)
        return rec
    if not np.iscomplexobj(values):
        notices.append(f"dataset {number} ({rec.pair}): real FRF values (no phase); imaginary parts set to 0")
    _record_units(rec, dset, hdr, system, notices)
    return rec


def _record_units(rec: _Record, dset: dict[str, Any], hdr: _Header58, system: _UnitSystem | None,
                  notices: list[str]) -> None:
    """Set the record's unit names and the quantity its data types / unit labels state.

    Unit labels come first (the spec gives them precedence); dataset 164 fills what they leave out.
    """
    rec.resp_unit, rec.force_unit = _label_units(hdr)
    sys_resp, sys_force = _system_units(dset, hdr, system)
    if system is not None and rec.resp_unit and sys_resp:
        label_length = _length_of(rec.resp_unit)
        if label_length and label_length != system.length:
            notices.append(f"dataset {rec.number}: unit label {rec.resp_unit!r} differs from the unit system of "
                           f"dataset {system.number} ({sys_resp}); the label was used")
    rec.resp_unit = rec.resp_unit or sys_resp
    rec.force_unit = rec.force_unit or sys_force
    spec, den = int(dset.get("ordinate_spec_data_type", 0)), int(dset.get("orddenom_spec_data_type", 0))
    force_known = rec.force_unit is not None and force_factor(rec.force_unit) is not None
    if spec in SPEC_QUANTITY and (den in FORCE_SPECS or (den == 0 and force_known)):
        rec.spec_quantity = SPEC_QUANTITY[spec]
    rec.label_quantity = _label_quantity(rec.resp_unit, rec.force_unit)


def _length_of(unit: str) -> str | None:
    """Canonical length unit inside a response unit (``in`` for ``in/s^2``), None for ``g`` or unknown."""
    for q in QUANTITIES:
        parsed = parse_response_unit(unit, q)
        if parsed and parsed[1]:
            return _match_unit(LENGTH_TO_M[parsed[1].lower()], LENGTH_TO_M, _CANONICAL_LENGTHS) or parsed[1]
    return None


def _label_quantity(resp: str | None, force: str | None) -> str | None:
    """The one quantity the unit names fit (e.g. ``g`` over ``N`` → accelerance), or None."""
    if not resp or not force or force_factor(force) is None:
        return None
    fits = [q for q in QUANTITIES if parse_response_unit(resp, q) is not None]
    return fits[0] if len(fits) == 1 else None


def _coherence_values(values: np.ndarray, number: int, path: str) -> np.ndarray:
    if np.iscomplexobj(values):
        if np.any(values.imag != 0):
            raise InputError(f"dataset {number}: coherence with non-zero imaginary parts", path)
        values = values.real
    values = np.asarray(values, dtype=np.float64)
    if values.size and (values.min() < -1e-6 or values.max() > 1.0 + 1e-6):
        raise InputError(f"dataset {number}: coherence outside [0, 1] ({values.min():g} … {values.max():g})", path)
    return np.clip(values, 0.0, 1.0)


# ====================================================================== assembly
def _describe_contents(blocks: list[_Block]) -> str:
    """What a file without FRFs holds, for the error message."""
    counted = Counter(str(b.type) + ("b" if b.binary else "") for b in blocks if b.type != 58)
    others = [t + (f" ×{c}" if c > 1 else "") for t, c in counted.items()]
    fifty8 = [b for b in blocks if b.type == 58]
    if not fifty8:
        return f"no dataset 58: the file holds dataset{'s' if len(others) > 1 else ''} {', '.join(others)}"
    counts = Counter(b.func_type for b in fifty8)
    n = len(fifty8)
    head = f"no FRF (dataset 58, function type 4): the file holds {n} dataset{'s' if n > 1 else ''} 58"
    if len(counts) == 1:
        t = next(iter(counts))
        text = f"{head} of function type {t} ({FUNCTION_TYPES.get(t, 'unknown')})"
    else:
        text = head + ": " + ", ".join(f"{c} of function type {t} ({FUNCTION_TYPES.get(t, 'unknown')})"
                                       for t, c in sorted(counts.items()))
    if others:
        text += f", and dataset{'s' if len(others) > 1 else ''} {', '.join(others)}"
    return text


def _grid_text(x: np.ndarray) -> str:
    if x.size > 1:
        return f"{x[0]:.6g}–{x[-1]:.6g} Hz, {x.size} lines"
    return f"{x[0]:.6g} Hz, 1 line" if x.size else "no lines"


def _check_grid(rec: _Record, first: _Record, path: str) -> None:
    x, x0 = rec.x, first.x
    step = float(np.median(np.diff(x0))) if x0.size > 1 else max(abs(float(x0[0])), 1.0)
    if x.size != x0.size or not np.allclose(x, x0, rtol=GRID_RTOL, atol=GRID_RTOL * step):
        raise InputError(f"dataset {rec.number} ({rec.pair}): frequency grid {_grid_text(x)} differs from dataset "
                         f"{first.number} ({_grid_text(x0)}); all records of a file must share one grid", path)


def _resolve_quantity(frfs: list[_Record], quantity: str | None, path: str, notices: list[str]) -> str:
    stated = [(r, r.spec_quantity or r.label_quantity) for r in frfs]
    known = [(r, q) for r, q in stated if q]
    for r, q in known:
        if q != known[0][1]:
            raise InputError(f"dataset {r.number} ({r.pair}) holds {q}, dataset {known[0][0].number} holds "
                             f"{known[0][1]}: one file must hold one quantity", path)
    file_q = known[0][1] if known and len(known) == len(frfs) else None
    if quantity is not None:
        if file_q and file_q != quantity:
            notices.append(f"the file says {file_q}; read as {quantity} as requested")
        return quantity
    if file_q is None:
        r = next(r for r, q in stated if not q)
        raise InputError(f"dataset {r.number} ({r.pair}) does not say whether it is receptance, mobility or "
                         f"accelerance (ordinate data type not 8/11/12 over force, unit label "
                         f"{r.resp_unit or 'NONE'!s}): give --quantity", path)
    if not frfs[0].spec_quantity:
        notices.append(f"quantity {file_q} taken from the unit labels ({frfs[0].resp_unit} over "
                       f"{frfs[0].force_unit}); the data type fields do not say")
    return file_q


def _resolve_units(frfs: list[_Record], quantity: str, notices: list[str]) -> tuple[Units, list[float]]:
    """The file's :class:`Units` and each record's factor to SI (all 1 when any record's units are unknown)."""
    per = [make_units(r.resp_unit or "", r.force_unit or "", quantity) if r.resp_unit and r.force_unit else None
           for r in frfs]
    unknown = [r for r, u in zip(frfs, per, strict=True) if u is None or not u.known]
    if unknown:
        r = unknown[0]
        label = f"{r.resp_unit or 'NONE'} over {r.force_unit or 'NONE'}"
        notices.append(f"units unknown (dataset {r.number}: {label}, no usable dataset 164"
                       f"{f'; {len(unknown)} records affected' if len(unknown) > 1 else ''}): values are left "
                       "as in the file, not converted to SI")
        return Units(r.resp_unit or "unknown", r.force_unit or "unknown", None, 1.0, False), [1.0] * len(frfs)
    units = [u for u in per if u is not None]
    if len({(u.response, u.force) for u in units}) > 1:
        names = sorted({f"{u.response} over {u.force}" for u in units})
        notices.append(f"records use different units ({'; '.join(names)}): each converted to SI; file units "
                       f"taken as {units[0].response} over {units[0].force}")
    return units[0], [u.to_si for u in units]


def _assemble(frfs: list[_Record], cohs: list[_Record], path: str, notices: list[str]
              ) -> tuple[np.ndarray, tuple[DOF, ...], tuple[DOF, ...], np.ndarray | None]:
    responses = tuple(dict.fromkeys(r.response for r in frfs))
    references = tuple(dict.fromkeys(r.reference for r in frfs))
    rows = {d: i for i, d in enumerate(responses)}
    cols = {d: j for j, d in enumerate(references)}
    index: dict[tuple[DOF, DOF], int] = {}
    for r in frfs:
        key = (r.response, r.reference)
        if key in index:
            raise InputError(f"dataset {r.number}: response/reference pair {r.pair} appears again (first in "
                             f"dataset {index[key]}; negative directions count as positive)", path)
        index[key] = r.number
    n = frfs[0].x.size
    values = np.full((n, len(responses), len(references)), np.nan, dtype=np.complex128)
    coherence = np.full(values.shape, np.nan) if cohs else None
    seen: dict[tuple[DOF, DOF], int] = {}
    orphans = []
    for c in cohs:
        key = (c.response, c.reference)
        if key in seen:
            raise InputError(f"dataset {c.number}: coherence for {c.pair} appears again (first in dataset "
                             f"{seen[key]})", path)
        seen[key] = c.number
        if key not in index:
            orphans.append(c)
            continue
        coherence[:, rows[c.response], cols[c.reference]] = c.values  # type: ignore[index]
    if orphans:
        notices.append(f"ignored {len(orphans)} coherence record(s) without a matching FRF (e.g. dataset "
                       f"{orphans[0].number}, {orphans[0].pair})")
    if coherence is not None and np.isnan(coherence).all():
        coherence = None
    return values, responses, references, coherence


def _averages_of(frfs: list[_Record], notices: list[str]) -> int | None:
    found = {r.averages for r in frfs if r.averages}
    if not found:
        return None
    missing = any(r.averages is None for r in frfs)
    if len(found) > 1 or missing:
        notices.append(f"numbers of averages differ between records ({', '.join(map(str, sorted(found)))}"
                       f"{', not stated in some' if missing else ''}); using the smallest")
    return min(found)


# ====================================================================== reader
def _read_raw(path: str) -> bytes:
    from frfid.io import read_bytes

    raw = read_bytes(path)
    if not raw or raw.isspace():  # isspace stops at the first other byte; strip() would copy the file
        raise InputError("file is empty", path)
    return raw


def read_uff(path: str | os.PathLike[str], *, quantity: str | None = None) -> FRFData:
    """Read FRFs (dataset 58 / 58b, function type 4) from a universal file.

    Parameters
    ----------
    path
        The file.
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"``; needed when the file does not say (ordinate
        data type and unit labels), overrides the file (with a notice) when it does.

    Returns
    -------
    FRFData
        Values in SI (m/N, m/s/N or m/s^2/N) when the file's units are known, else as in the file; frequency in
        Hz; negative directions folded to positive (values × sign(rsp)·sign(ref)); coherence (function type 6
        for the same pair) attached; other function types counted in ``function_types``.

    Raises
    ------
    InputError
        Naming the file and the dataset (1-based position in the file) for every problem: truncated file,
        non-numeric nodes/directions, missing data lines, non-finite values, differing grids, duplicate pairs,
        unknown quantity, or no FRF at all (saying what the file holds instead).
    """
    source = os.fspath(path)
    if quantity is not None and quantity not in QUANTITIES:
        raise InputError(f"unknown quantity {quantity!r} (expected one of {', '.join(QUANTITIES)})", source)
    raw = _read_raw(source)
    blocks = _scan(raw, source)
    notices: list[str] = []
    if not any(b.type == 58 and b.func_type == FRF_TYPE for b in blocks):
        raise InputError(_describe_contents(blocks), source)
    systems = _unit_systems(raw, blocks, notices)
    frfs: list[_Record] = []
    cohs: list[_Record] = []
    function_types: Counter[str] = Counter()
    for b in blocks:
        if b.type != 58:
            continue
        function_types[function_type_name(b.func_type)] += 1
        if b.func_type not in (FRF_TYPE, COHERENCE_TYPE):
            continue
        hdr = _header58(b, source)
        if b.binary:
            _check_binary_header(b, source)
        dset = _read_58(raw, b, source, notices)
        rec = _record(dset, b, hdr, source, _system_for(b, systems), notices)
        (frfs if b.func_type == FRF_TYPE else cohs).append(rec)
    for r in sorted(frfs[1:] + cohs, key=lambda r: r.number):
        _check_grid(r, frfs[0], source)
    _note_ignored(blocks, function_types, frfs, notices)
    q = _resolve_quantity(frfs, quantity, source, notices)
    units, factors = _resolve_units(frfs, q, notices)
    values, responses, references, coherence = _assemble(frfs, cohs, source, notices)
    rows = {d: i for i, d in enumerate(responses)}
    cols = {d: j for j, d in enumerate(references)}
    for r, factor in zip(frfs, factors, strict=True):
        values[:, rows[r.response], cols[r.reference]] = r.values * (r.sign * factor)
    binary = {r.binary for r in frfs}
    if len(binary) > 1:
        notices.append("the file mixes ASCII 58 and binary 58b records")
    if any(r.scalar_node0 for r in frfs):
        notices.append("node 0 with direction 0 (scalar, unnamed point) in record 6: DOF named 0S")
    return FRFData(frfs[0].x, values, responses, references, q, units, coherence, source,
                   "uff58b" if True in binary else "uff58", notices, _averages_of(frfs, notices),
                   dict(function_types))


def _unit_systems(raw: bytes, blocks: list[_Block], notices: list[str]) -> list[_UnitSystem]:
    systems = []
    for b in blocks:
        if b.type != 164:
            continue
        try:
            dset = _pyuff_parse(b, _block_bytes(raw, b))
        except _PyuffFailure as failure:
            notices.append(f"dataset {b.number} (164, units) could not be read and was ignored: {failure}")
            continue
        systems.append(_unit_system(dset, b.number))
    return systems


def _system_for(block: _Block, systems: list[_UnitSystem]) -> _UnitSystem | None:
    """The dataset 164 in force for a record: the last one before it, else the first in the file."""
    before = [s for s in systems if s.number < block.number]
    return before[-1] if before else (systems[0] if systems else None)


def _note_ignored(blocks: list[_Block], function_types: Counter[str], frfs: list[_Record],
                  notices: list[str]) -> None:
    skip = {function_type_name(FRF_TYPE), function_type_name(COHERENCE_TYPE)}
    for name, count in sorted(function_types.items()):
        if name not in skip:
            notices.append(f"ignored {count} dataset(s) 58 of function type {name}")
    others = Counter(b.type for b in blocks if b.type not in (58, 164))
    if others:
        notices.append("ignored dataset(s) " + ", ".join(f"{t}" + (f" ×{c}" if c > 1 else "")
                                                           for t, c in others.items()))


# ====================================================================== writer
def _is_even(f: np.ndarray) -> bool:
    if f.size < 3:
        return True
    d = np.diff(f)
    step = (f[-1] - f[0]) / (f.size - 1)
    tol = 1e-9 * abs(step) + 8 * np.finfo(float).eps * float(np.max(np.abs(f)))
    return bool(np.all(np.abs(d - step) <= tol))


def _e13(v: np.ndarray | float) -> np.ndarray:
    """Values as UFF's E13.5 abscissa fields store them (6 significant digits)."""
    return np.asarray([float(f"{x:13.5e}") for x in np.atleast_1d(v)])


def _check_grid_representable(f: np.ndarray, even: bool, binary: bool, path: str) -> None:
    """Raise if UFF's 6-digit abscissa fields cannot carry the grid within :data:`GRID_RTOL`."""
    if even:
        step = (f[-1] - f[0]) / (f.size - 1)
        start, inc = _e13(np.array([f[0], step]))
        back = start + np.arange(f.size) * inc
    elif binary:
        return
    else:
        back = _e13(f)
        if not np.all(np.diff(back) > 0):
            raise InputError("the uneven frequency grid has lines closer than UFF58 ASCII's 6 significant digits "
                             "can tell apart; write binary 58b", path)
    scale = np.maximum(np.abs(f), abs(float(np.median(np.diff(f)))))
    if np.max(np.abs(back - f) / scale) > GRID_RTOL / 2:
        raise InputError("the frequency grid cannot be stored within UFF58's 6 significant digits for abscissa "
                         "start and step", path)


def _text_field(text: str, width: int) -> str:
    """Header text for a fixed-width field: no control characters (a newline would break the record)."""
    return _CONTROL.sub(" ", text)[:width]


def _id_lines(data: FRFData, what: str, rsp: DOF, ref: DOF) -> dict[str, str]:
    now = _dt.datetime.now()
    return {"id1": _text_field(f"{what} {rsp.name}/{ref.name}", 80),
            "id2": _text_field(f"frfid {__version__} from {data.source}", 80),
            "id3": now.strftime("%d-%b-%y %H:%M:%S"),
            "id4": f"averages: {data.averages}" if data.averages else "NONE",
            "id5": "NONE"}


def _unit_labels(units: Units) -> tuple[str, str]:
    """Ordinate and denominator unit labels (20 characters each); unknown units keep the names they were read with."""
    resp, force = units.response, units.force
    if not units.known:
        resp = resp if resp and resp != "unknown" else "NONE"
        force = force if force and force != "unknown" else "NONE"
    return _text_field(resp, 20), _text_field(force, 20)


def _dataset_164(units: Units) -> dict[str, Any] | None:
    """A units dataset matching the file units when they have a length and force (none for ``g``)."""
    if not units.known or not units.length:
        return None
    lf, ff = LENGTH_TO_M.get(units.length.lower()), force_factor(units.force)
    if lf is None or ff is None:
        return None
    length = _match_unit(lf, LENGTH_TO_M, _CANONICAL_LENGTHS) or units.length
    force = _match_unit(ff, FORCE_TO_N, _CANONICAL_FORCES) or units.force
    code, description = _UNIT_CODES.get((length, force), (9, "USER_DEFINED"))
    return pyuff.prepare_164(units_code=code, units_description=description, temp_mode=1, length=1.0 / lf,
                             force=1.0 / ff, temp=1.0, temp_offset=273.15)


def _frf_dataset(data: FRFData, values: np.ndarray, rsp: DOF, ref: DOF, common: dict[str, Any]) -> dict[str, Any]:
    resp_label, force_label = _unit_labels(data.units)
    dset = pyuff.prepare_58(func_type=FRF_TYPE, data=np.ascontiguousarray(values, dtype=np.complex128),
                            ordinate_spec_data_type=QUANTITY_SPEC[data.quantity], ordinate_axis_units_lab=resp_label,
                            orddenom_spec_data_type=13, orddenom_axis_units_lab=force_label,
                            **_id_lines(data, data.quantity, rsp, ref), **common)
    dset.update(ordinate_axis_lab=_RESPONSE_LABEL[data.quantity], orddenom_axis_lab="Force",
                abscissa_axis_lab="Frequency")
    return dset


def _coherence_dataset(data: FRFData, values: np.ndarray, rsp: DOF, ref: DOF, common: dict[str, Any]
                       ) -> dict[str, Any]:
    dset = pyuff.prepare_58(func_type=COHERENCE_TYPE, data=np.ascontiguousarray(values, dtype=np.float64),
                            ordinate_spec_data_type=0, ordinate_axis_units_lab="NONE", orddenom_spec_data_type=0,
                            **_id_lines(data, "coherence", rsp, ref), **common)
    dset.update(ordinate_axis_lab="Coherence", abscissa_axis_lab="Frequency")
    return dset


def _datasets(data: FRFData, binary: bool, path: str) -> list[tuple[str, dict[str, Any]]]:
    """The datasets to write (file units), each with a name for messages."""
    f = data.frequency
    if f.size < 2:
        raise InputError("UFF58 (through pyuff) needs at least 2 frequency lines", path)
    even = _is_even(f)
    _check_grid_representable(f, even, binary, path)
    x = f[0] + np.arange(f.size) * ((f[-1] - f[0]) / (f.size - 1)) if even else f
    scale = 1.0 / data.units.to_si if data.units.known else 1.0
    out: list[tuple[str, dict[str, Any]]] = []
    header = _dataset_164(data.units)
    if header is not None:
        out.append(("dataset 164 (units)", header))
    nan = np.isnan(data.values)
    coh = data.coherence
    for i, rsp in enumerate(data.responses):
        for j, ref in enumerate(data.references):
            if nan[:, i, j].all():
                continue
            pair = f"{rsp.name}/{ref.name}"
            if nan[:, i, j].any():
                raise InputError(f"pair {pair} is NaN on some lines only; UFF58 cannot store missing lines", path)
            common = {"binary": int(binary), "x": np.asarray(x, dtype=np.float64), "abscissa_spacing": int(even),
                      "abscissa_spec_data_type": 18, "abscissa_axis_units_lab": "Hz", "rsp_node": int(rsp.node),
                      "rsp_dir": int(rsp.code), "ref_node": int(ref.node), "ref_dir": int(ref.code)}
            out.append((f"the FRF {pair}", _frf_dataset(data, data.values[:, i, j] * scale, rsp, ref, common)))
            if coh is None or np.isnan(coh[:, i, j]).all():
                continue
            if np.isnan(coh[:, i, j]).any():
                raise InputError(f"coherence of pair {pair} is NaN on some lines only; UFF58 cannot store them", path)
            out.append((f"the coherence {pair}", _coherence_dataset(data, coh[:, i, j], rsp, ref, common)))
    if not any(name.startswith("the FRF") for name, _ in out):
        raise InputError("no measured response/reference pair to write (all NaN)", path)
    return out


def _write_sets(datasets: list[tuple[str, dict[str, Any]]], target: Path, path: str) -> None:
    """Write the datasets to ``target`` in order, each through pyuff on a scratch file then appended.

    pyuff re-reads the whole file after every dataset it writes (quadratic in the number of datasets); writing
    each to a scratch file keeps this linear. The scratch file is always removed.
    """
    fd, scratch_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    os.close(fd)
    scratch = Path(scratch_name)
    try:
        with target.open("ab") as out:
            for name, dset in datasets:
                scratch.write_bytes(b"")
                try:
                    pyuff.UFF(scratch_name).write_sets([dset], mode="add")
                except Exception as exc:  # pyuff raises bare Exception for every problem
                    raise InputError(f"pyuff cannot write {name}: {_pyuff_message(exc, True)}", path) from exc
                out.write(scratch.read_bytes())
    finally:
        with contextlib.suppress(FileNotFoundError):
            scratch.unlink()


def write_uff(data: FRFData, path: str | os.PathLike[str], *, binary: bool = False) -> None:
    """Write FRFs as UFF dataset 58 (ASCII) or 58b (binary), atomically.

    Every measured (non-NaN) response/reference pair becomes a function-type 4 record in the file units of
    ``data.units`` (values ÷ ``units.to_si``), with the quantity's ordinate data type (8 displacement,
    11 velocity, 12 acceleration) over force (13) and unit labels; coherence, where present, follows its FRF as
    a function-type 6 record. A dataset 164 (units) comes first when the units have a length and a force.
    Unknown units are written unchanged, labelled as they were read (or ``NONE``), so they stay unknown.

    Parameters
    ----------
    data
        The FRFs (SI inside).
    path
        Target file; replaced only when the whole file has been written.
    binary
        Binary 58b (IEEE doubles, exact) instead of ASCII (12 significant digits).

    Raises
    ------
    InputError
        If a pair is NaN on some lines only, the grid cannot be stored in UFF's 6-digit abscissa fields, or
        pyuff fails.
    """
    target = os.fspath(path)
    datasets = _datasets(data, binary, target)
    write_with(target, lambda tmp: _write_sets(datasets, tmp, target))
