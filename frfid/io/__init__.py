"""Readers and writers, one module per format, all returning :class:`frfid.frf.FRFData`.

:func:`read` recognises the format from the file's first bytes: HDF5 (frfid's own layout or named datasets),
MATLAB v7.3 (HDF5 behind a 512-byte header) and UFF dataset 58 / 58b.
"""

from __future__ import annotations

import os
from pathlib import Path

from frfid.errors import InputError
from frfid.frf import FRFData

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def read_bytes(path: str | os.PathLike[str], limit: int | None = None) -> bytes:
    """The file's bytes (at most ``limit``), or :class:`InputError` saying why it cannot be read."""
    try:
        with Path(path).open("rb") as fh:
            return fh.read() if limit is None else fh.read(limit)
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a file", path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", path) from None


def sniff(path: str | os.PathLike[str]) -> str:
    """Name the format of a file: ``"hdf5"``, ``"matlab"`` or ``"uff"``.

    Raises
    ------
    InputError
        If the file is missing, empty, or of no format frfid reads.
    """
    p = Path(path)
    head = read_bytes(path, 1024)
    if not head:
        raise InputError("file is empty", path)
    if not head.strip() and not p.read_bytes().strip():
        raise InputError("file is empty (blank space only)", path)
    if head.startswith(HDF5_SIGNATURE):
        return "hdf5"
    if head.startswith(b"MATLAB 7.3 MAT-file") or head[512:520] == HDF5_SIGNATURE:
        return "matlab"
    if head.startswith(b"MATLAB"):
        raise InputError("MATLAB .mat file older than v7.3: save it with '-v7.3' (HDF5 based)", path)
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
    kind = sniff(path)
    if kind == "uff":
        from frfid.io.uff import read_uff

        return read_uff(path, quantity=quantity)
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
