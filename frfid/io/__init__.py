"""Readers and writers, one module per format, all returning :class:`frfid.frf.FRFData`.

:func:`read` recognises the format from the file's first bytes: HDF5 (frfid's own layout or named datasets),
MATLAB v7.3 (HDF5 behind a 512-byte header), MATLAB v5 / v7 (through scipy) and UFF dataset 58 / 58b.
"""

from __future__ import annotations

import os
import stat
import sys
from pathlib import Path
from typing import BinaryIO

from frfid.errors import InputError
from frfid.frf import FRFData

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


MEMORY_SHARE = 0.5
"""A file is read into memory only when it needs at most this share of the memory available: parsing takes a
few times its size again, and a MemoryError half-way (a 6 GB sparse file) helps nobody."""

_STREAMS: dict[str, bytes] = {}
"""Non-seekable inputs (stdin as ``-``, pipes such as ``<(gunzip -c x.uff.gz)``, FIFOs), read once and kept, so
that format detection and the reader see the same bytes."""


def available_memory() -> int | None:
    """Bytes of memory available to this process: Linux ``MemAvailable``, bounded by the control group's limit
    (a container's ``memory.max``) when one is set; else free physical pages; None when nothing says."""
    found: list[int] = []
    try:
        with open("/proc/meminfo", "rb") as fh:
            for line in fh:
                if line.startswith(b"MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    for limit_file, usage_file in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                                   ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                    "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            with open(limit_file, "rb") as fh:
                text = fh.read().strip()
            if text and text != b"max" and int(text) < 1 << 60:
                with open(usage_file, "rb") as fh:
                    found.append(max(0, int(text) - int(fh.read().strip())))
                break
        except (OSError, ValueError):
            continue
    if found:
        return min(found)
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, AttributeError):
        return None


def _gb(n: int) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.1f} MB"


def _memory_limit() -> int | None:
    avail = available_memory()
    return None if avail is None else int(avail * MEMORY_SHARE)


def _too_big(size: int, what: str, path: str | os.PathLike[str]) -> InputError:
    avail = available_memory() or 0
    return InputError(f"{what} {_gb(size)}: reading it would need more memory than the {_gb(avail)} available "
                      "(frfid reads a file whole); split it into smaller files", path)


def is_stream(path: str | os.PathLike[str]) -> bool:
    """True for an input read from a pipe or stdin (kept in memory; no seeking, no second open)."""
    return os.fspath(path) in _STREAMS


STREAM_HEAD = 4096
"""Bytes of a stream looked at before it is read whole: only what starts like a universal file is read on (an
HDF5 or MATLAB stream is refused from its signature, ``/dev/zero`` from its first bytes)."""


def _read_stream(fh: BinaryIO, path: str | os.PathLike[str]) -> bytes:
    limit = _memory_limit()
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
                if not head.lstrip(b" \t\r\n").startswith(b"-1"):
                    break  # not UFF: its first bytes are all format detection needs to refuse it
    return b"".join(chunks)


def read_bytes(path: str | os.PathLike[str], limit: int | None = None) -> bytes:
    """The file's bytes (at most ``limit``), or :class:`InputError` saying why it cannot be read.

    ``-`` is standard input. Input that is not a regular file (a pipe, FIFO or character device) is read once,
    whole, and kept for the rest of the run. A regular file is read whole only if it fits in the memory
    available (:data:`MEMORY_SHARE`).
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
                cap = _memory_limit()
                if cap is not None and st.st_size > cap:
                    raise _too_big(st.st_size, "the file is", path)
            return fh.read() if limit is None else fh.read(limit)
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a file", path) from None
    except MemoryError:
        raise InputError("not enough memory to read the file", path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", path) from None


def sniff(path: str | os.PathLike[str]) -> str:
    """Name the format of a file: ``"hdf5"``, ``"matlab"`` (v7.3), ``"matlab5"`` (v5 / v7) or ``"uff"``.

    Raises
    ------
    InputError
        If the file is missing, empty, or of no format frfid reads.
    """
    head = read_bytes(path, 1024)
    if not head:
        raise InputError("file is empty", path)
    if not head.strip() and not read_bytes(path).strip():
        raise InputError("file is empty (blank space only)", path)
    if head.startswith(HDF5_SIGNATURE):
        return "hdf5"
    if head.startswith(b"MATLAB 7.3 MAT-file") or head[512:520] == HDF5_SIGNATURE:
        return "matlab"
    if head.startswith(b"MATLAB 5.0 MAT-file") or (head.startswith(b"MATLAB") and head[126:128] in (b"IM", b"MI")):
        return "matlab5"
    if head.startswith(b"MATLAB"):
        raise InputError("MATLAB .mat file of a version frfid does not read: save it with '-v7.3' (HDF5 based)",
                         path)
    first = head.lstrip(b" \t\r\n")
    if first.startswith(b"-1"):
        return "uff"
    raise InputError("not a UFF58, HDF5 or MATLAB v7.3 file (unrecognised content at the start)", path)


def read(
    path: str | os.PathLike[str],
    *,
    quantity: str | None = None,
    h5_frf: str | None = None,
    h5_freq: str | None = None,
    h5_dofs: str | None = None,
) -> FRFData:
    """Read FRFs from a UFF58, HDF5 or MATLAB v7.3 file.

    Parameters
    ----------
    path
        The file.
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"`` when the file does not say (HDF5 without the
        attribute, MATLAB); overrides what a UFF file says.
    h5_frf, h5_freq, h5_dofs
        Names of the FRF, frequency and DOF datasets in HDF5 / MATLAB files (defaults try common names).

    Returns
    -------
    FRFData in SI units.
    """
    try:
        return _read(path, quantity, h5_frf, h5_freq, h5_dofs)
    except MemoryError:
        raise InputError("not enough memory to read the file", path) from None


def _read(path: str | os.PathLike[str], quantity: str | None, h5_frf: str | None, h5_freq: str | None,
          h5_dofs: str | None) -> FRFData:
    kind = sniff(path)
    if kind != "uff" and is_stream(path):
        name = {"hdf5": "HDF5", "matlab": "MATLAB v7.3", "matlab5": "MATLAB v5"}[kind]
        raise InputError(f"{name} input from a pipe or stdin: frfid reads {name} files only from a regular file "
                         "(they are read by seeking); save it to a file first", path)
    if kind == "uff":
        from frfid.io.uff import read_uff

        return read_uff(path, quantity=quantity)
    if kind == "matlab5":
        from frfid.io.matlab5 import read_matlab5

        return read_matlab5(path, quantity=quantity, frf=h5_frf, freq=h5_freq, dofs=h5_dofs)
    if kind == "matlab":
        from frfid.io.matlab import read_matlab

        return read_matlab(path, quantity=quantity, frf=h5_frf, freq=h5_freq, dofs=h5_dofs)
    from frfid.io.h5common import H5_ERRORS, flavour, open_hdf5

    with open_hdf5(path) as f:
        try:
            matlab = flavour(f, path) == "matlab"
        except H5_ERRORS:  # the reader reports the damage
            matlab = False
    if matlab:
        from frfid.io.matlab import read_matlab

        data = read_matlab(path, quantity=quantity, frf=h5_frf, freq=h5_freq, dofs=h5_dofs)
        data.notices.insert(0, f"{os.fspath(path)}: variables carry MATLAB_class attributes: read as a MATLAB "
                               "v7.3 file (axes reversed)")
        return data
    from frfid.io.hdf5 import read_hdf5

    return read_hdf5(path, quantity=quantity, frf=h5_frf, freq=h5_freq, dofs=h5_dofs)


def write(data: FRFData, path: str | os.PathLike[str], *, format: str | None = None) -> None:
    """Write FRFs to ``path`` atomically; the format follows the extension (``.uff``/``.unv`` UFF58 ASCII,
    ``.h5``/``.hdf5`` frfid HDF5) unless ``format`` is ``"uff58"``, ``"uff58b"`` or ``"hdf5"``."""
    fmt = format or {".uff": "uff58", ".unv": "uff58", ".h5": "hdf5", ".hdf5": "hdf5"}.get(Path(path).suffix.lower())
    if fmt in ("uff58", "uff58b"):
        from frfid.io.uff import write_uff

        write_uff(data, path, binary=fmt == "uff58b")
    elif fmt == "hdf5":
        from frfid.io.hdf5 import write_hdf5

        write_hdf5(data, path)
    else:
        raise InputError("cannot tell the output format from the extension (use .uff, .unv, .h5 or .hdf5)", path)
