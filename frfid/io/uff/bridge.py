"""The bridge to pyuff: each dataset's bytes handed to pyuff's own parser, failures turned into messages."""

from __future__ import annotations

import contextlib
import os
import tempfile
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pyuff

from frfid.errors import InputError
from frfid.io.uff.codes import _D_EXPONENT
from frfid.io.uff.scan import _Block, _line_number, _next_line
from frfid.io.uff.values import dataset_values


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
        from pyuff.datasets.dataset_1858 import _extract1858
    except ImportError:
        return {58: _via_pyuff_file, 164: lambda data: _via_pyuff_file(data.encode("utf-8")),
                1858: lambda data: _via_pyuff_file(data.encode("utf-8"))}
    return {58: _extract58, 164: _extract164, 1858: _extract1858}


_EXTRACTORS = _pyuff_parsers()
"""Dataset type → pyuff's parser of one dataset's bytes (58: bytes, 164 and 1858: text). frfid delimits the datasets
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


def _read_fast(raw: bytes, block: _Block, header: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """pyuff's header of an ASCII dataset 58 (``header``, when the caller has it) with the data lines parsed
    vectorised, or None (then pyuff parses it)."""
    if block.binary:
        return None
    pos = block.data_start
    try:
        header = header or _pyuff_parse(block, raw[block.start:pos], header_only=True)
    except _PyuffFailure:  # parsed whole by pyuff next, which reports it
        return None
    with _quiet():  # a damaged header's nan/inf start or step, as in pyuff; checked by the caller
        return dataset_values(header, raw[pos:block.end - 4])


def _read_58(raw: bytes, block: _Block, path: str, notices: list[str],
             header: dict[str, Any] | None = None) -> dict[str, Any]:
    """The dict of one dataset 58 as pyuff gives it: its header from pyuff (``header``: the caller's header-only
    dict of it, for the fields of records 7–11), standard-layout ASCII data lines parsed vectorised
    (:mod:`frfid.io.uff.values`), everything else by pyuff, retried on a normalised copy for Fortran D exponents
    / padded lines."""
    fast = _read_fast(raw, block, header)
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
