"""An input's bytes and its format: what every reader does before it parses anything.

:func:`read_bytes` reads a file (or stdin, a pipe, a FIFO) under the memory cap of :mod:`frfid.resources`;
:func:`sniff` names the format from the first bytes (:mod:`frfid.filekind`). The readers import this module,
not the :mod:`frfid.io` package that dispatches to them, so no reader sits in an import circle with the
dispatcher.
"""

from __future__ import annotations

import mmap
import os
import stat
import sys
from pathlib import Path
from typing import BinaryIO

from frfid import resources
from frfid.errors import InputError
from frfid.filekind import HEAD_BYTES, frf_format, is_matlab, starts_like_uff

_STREAMS: dict[str, bytes] = {}
"""Non-seekable inputs (stdin as ``-``, pipes such as ``<(gunzip -c x.uff.gz)``, FIFOs), read once and kept, so
that format detection and the reader see the same bytes."""

NOT_FOUND = "file not found"
IS_FOLDER = "is a directory, not a file"

STREAM_HEAD = 4096
"""Bytes of a stream looked at before it is read whole: only what starts like a universal file is read on (an
HDF5 or MATLAB stream is refused from its signature, ``/dev/zero`` from its first bytes)."""


def _gb(n: int) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.1f} MB"


def _too_big(size: int, what: str, path: str | os.PathLike[str]) -> InputError:
    avail = resources.available_memory() or 0
    return InputError(f"{what} {_gb(size)}: reading it would need more memory than the {_gb(avail)} available "
                      "(frfid reads a file whole); split it into smaller files", path)


def is_stream(path: str | os.PathLike[str]) -> bool:
    """True for an input read from a pipe or stdin (kept in memory; no seeking, no second open)."""
    return os.fspath(path) in _STREAMS


def _read_stream(fh: BinaryIO, path: str | os.PathLike[str]) -> bytes:
    limit = resources.read_limit()
    chunks: list[bytes] = []
    total, decided = 0, False
    while True:
        chunk = fh.read(1 << 16 if not decided else 1 << 20)
        if not chunk:
            break
        total += len(chunk)
        if limit is not None and total > limit:
            raise _too_big(total, "input from a pipe exceeds", path)
        chunks.append(chunk)
        if not decided and total >= STREAM_HEAD:
            head = b"".join(chunks)
            if not head.isspace():
                decided = True
                if not starts_like_uff(head):
                    break  # not UFF: its first bytes are all format detection needs to refuse it
    return b"".join(chunks)


def read_bytes(path: str | os.PathLike[str], limit: int | None = None) -> bytes:
    """The file's bytes (at most ``limit``), or :class:`InputError` saying why it cannot be read.

    ``-`` is standard input. Input that is not a regular file (a pipe, FIFO or character device) is read once,
    whole, and kept for the rest of the run. A regular file is read whole only if it fits in the memory
    available (:data:`frfid.resources.READ_SHARE`).
    """
    key = os.fspath(path)
    if key in _STREAMS:
        data = _STREAMS[key]
        return data if limit is None else data[:limit]
    try:
        if key == "-":
            data = _read_stream(sys.stdin.buffer, "-")
            _STREAMS[key] = data
            return data if limit is None else data[:limit]
        with Path(path).open("rb") as fh:
            st = os.fstat(fh.fileno())
            if not stat.S_ISREG(st.st_mode):
                data = _read_stream(fh, path)
                _STREAMS[key] = data
                return data if limit is None else data[:limit]
            if limit is None:
                cap = resources.read_limit()
                if cap is not None and st.st_size > cap:
                    raise _too_big(st.st_size, "the file is", path)
            return fh.read() if limit is None else fh.read(limit)
    except FileNotFoundError:
        raise InputError(NOT_FOUND, path) from None
    except IsADirectoryError:
        raise InputError(IS_FOLDER, path) from None
    except MemoryError:
        raise InputError("not enough memory to read the file", path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", path) from None


Raw = bytes | mmap.mmap
"""A universal file's bytes as the UFF reader scans them: the bytes of a stream, or a read-only memory map of a
regular file (:func:`map_bytes`)."""

RELEASE_CHUNK = 1 << 24
"""Bytes (16 MiB) a reader looks at before it hands the pages of a memory-mapped file back (:func:`release`)."""


def map_bytes(path: str | os.PathLike[str]) -> Raw:
    """The file's bytes for a reader that looks at them piece by piece: a read-only memory map of a regular file
    (no size limit: what is read stays in the page cache, and :func:`release` drops it from the process's
    resident memory once it is parsed), the bytes of a stream (read whole, as :func:`read_bytes` does).

    Raises
    ------
    InputError
        The file is missing, a folder, or cannot be read.

    Notes
    -----
    Reading a whole file (``fh.read()``) made the bytes of a 2.3 GB ASCII UFF (24 DOFs x 100,000 lines) resident
    on top of the 0.92 GB of FRF arrays parsed from them; through the map, with every parsed dataset's pages
    released, the reader's peak stays near the arrays themselves (``make bench``, the memory row).
    """
    key = os.fspath(path)
    if key in _STREAMS or key == "-":
        return read_bytes(path)
    try:
        with Path(path).open("rb") as fh:
            st = os.fstat(fh.fileno())
            if not stat.S_ISREG(st.st_mode) or st.st_size == 0:
                return read_bytes(path)
            return mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    except FileNotFoundError:
        raise InputError(NOT_FOUND, path) from None
    except IsADirectoryError:
        raise InputError(IS_FOLDER, path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", path) from None


def release(raw: Raw, start: int, end: int) -> None:
    """Drop the pages of ``raw[start:end]`` from this process's resident memory (a memory map only; the kernel
    keeps them in its page cache, so reading them again costs no disk access)."""
    if not isinstance(raw, mmap.mmap) or end <= start or not hasattr(mmap, "MADV_DONTNEED"):
        return
    page = mmap.PAGESIZE
    a = (start // page) * page
    b = min(-(-end // page) * page, len(raw))
    if b > a:
        raw.madvise(mmap.MADV_DONTNEED, a, b - a)


def existing_file(path: str | os.PathLike[str]) -> Path:
    """``path`` as a :class:`~pathlib.Path`, after checking it exists and is not a folder (a reader that opens the
    file itself, such as HDF5's, words these two as :func:`read_bytes` does)."""
    p = Path(path)
    if not p.exists():
        raise InputError(NOT_FOUND, path)
    if p.is_dir():
        raise InputError(IS_FOLDER, path)
    return p


def sniff(path: str | os.PathLike[str]) -> str:
    """Name the format of a file: ``"hdf5"``, ``"matlab"`` (v7.3), ``"matlab5"`` (v5 / v7) or ``"uff"``.

    Raises
    ------
    InputError
        If the file is missing, empty, or of no format frfid reads.
    """
    head = read_bytes(path, HEAD_BYTES)
    if not head:
        raise InputError("file is empty", path)
    if not head.strip() and not read_bytes(path).strip():
        raise InputError("file is empty (blank space only)", path)
    kind = frf_format(head)
    if kind is not None:
        return kind
    if is_matlab(head):
        raise InputError("MATLAB .mat file of a version frfid does not read: save it with '-v7.3' (HDF5 based)",
                         path)
    raise InputError("not a UFF58, HDF5 or MATLAB v7.3 file (unrecognised content at the start)", path)
