"""What a universal file says about the test: its header (dataset 151) and the ID lines its FRF records share.

Text only, for traceability (reports carry it under ``inputs``); nothing is computed from it.
"""

from __future__ import annotations

from collections.abc import Sequence

from frfid.io.uff.scan import _Block, _decode

HEADER_151 = ("model", "description", "db_program", "db_created", "db_saved", "program", "written")
"""Keys of dataset 151's seven records: model file name, model file description, program that created the
database, date/time it was created, date/time it was last saved, program that wrote the universal file, date/time
the file was written (the date records' version and file-type integers after column 20 are left out)."""

MAX_VALUE = 200
"""Characters kept of a value (the records are 80 characters wide; a longer value is a malformed record)."""


def _text(value: str) -> str:
    value = " ".join(value.split())
    return value[:MAX_VALUE]


def _empty(value: str) -> bool:
    return not value or value.upper() == "NONE"


def header_151(raw: bytes, block: _Block) -> dict[str, str]:
    """The records of one dataset 151 that hold something, by :data:`HEADER_151` key (``uff.`` prefixed)."""
    lines = raw[block.start:block.end].split(b"\n")[2:]  # after the opening delimiter and the type line
    out: dict[str, str] = {}
    for key, line in zip(HEADER_151, lines, strict=False):
        text = _decode(line.rstrip(b"\r"))
        if key in ("db_created", "db_saved", "written"):
            text = text[:20]  # date (A10) and time (A10); the version numbers after them are not the test's
        text = _text(text)
        if not _empty(text):
            out[f"uff.{key}"] = text
    return out


def uff_metadata(raw: bytes, blocks: Sequence[_Block], id_lines: Sequence[Sequence[str]]) -> dict[str, str]:
    """A universal file's test metadata.

    Parameters
    ----------
    raw
        The file's bytes.
    blocks
        Its datasets (:func:`frfid.io.uff.scan._scan`).
    id_lines
        The five ID lines (records 1–5) of every FRF record read, in file order.

    Returns
    -------
    ``uff.model``, ``uff.description``, … from the first dataset 151 (:data:`HEADER_151`); ``uff.id1`` …
    ``uff.id5`` for an ID line every FRF record has the same (a test-level line: project, rig, date of the
    test); a line that differs from record to record names the record (its channel), not the test, and is left
    out — except ID line 3, the record's date and time by the format's convention: ``uff.id3.first`` is the
    first FRF record's. Lines that say ``NONE`` or nothing are left out.
    """
    out: dict[str, str] = {}
    first_151 = next((b for b in blocks if b.type == 151), None)
    if first_151 is not None:
        out.update(header_151(raw, first_151))
    if id_lines:
        for k in range(5):
            written = [lines[k] if k < len(lines) else "" for lines in id_lines]
            first = _text(written[0])
            if _empty(first):
                continue
            # as written first: thousands of records of one test share their lines byte for byte
            same = all(v == written[0] for v in written) or all(_text(v) == first for v in written)
            if same:
                out[f"uff.id{k + 1}"] = first
            elif k == 2:  # ID line 3 is the record's date and time: the first record's dates the test
                out["uff.id3.first"] = first
    return out
