"""Readers and writers, one module per format, all returning :class:`frfid.frf.FRFData`.

:func:`read` recognises the format from the file's first bytes: HDF5 (frfid's own layout or named datasets),
MATLAB v7.3 (HDF5 behind a 512-byte header), MATLAB v5 / v7 (through scipy) and UFF dataset 58 / 58b;
:func:`write` picks the writer from the extension. This package only dispatches; the work is done below it,
each module with one job:

- :mod:`~frfid.io.source` — an input's bytes (files, stdin, pipes; under the memory cap) and its format;
- :mod:`~frfid.io.output` — what both writers share: file-unit factors, the atomic commit;
- :mod:`~frfid.io.hdf5` — frfid's HDF5 layout (read, write) and generic HDF5 files with named datasets;
- :mod:`~frfid.io.matlab` — MATLAB v7.3 files, :mod:`~frfid.io.matlab5` — MATLAB v5 / v7 files;
- :mod:`~frfid.io.h5common` — opening HDF5 files, h5py's errors, text attributes, the file's flavour;
- :mod:`~frfid.io.h5guard` — checks that keep damaged HDF5 files from hanging or crashing the library;
- :mod:`~frfid.io.uff` — universal files (its own modules listed there).

Every module below this one imports :mod:`~frfid.io.source` or :mod:`~frfid.io.output`, never this package,
and the output commit point :mod:`frfid.atomic` imports nothing of ``frfid.io`` (what it needs to know about
an FRF file comes from :mod:`frfid.filekind`): no import circle.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from frfid.dof import DOF
from frfid.errors import InputError
from frfid.filekind import HDF5_SIGNATURE
from frfid.frf import FRFData, FRFHeader
from frfid.io.source import STREAM_HEAD, is_stream, read_bytes, sniff

__all__ = ["HDF5_SIGNATURE", "STREAM_HEAD", "is_stream", "read", "read_bytes", "read_header", "sniff", "write"]


def read(
    path: str | os.PathLike[str],
    *,
    quantity: str | None = None,
    h5_frf: str | None = None,
    h5_freq: str | None = None,
    h5_dofs: str | None = None,
    dofs: Sequence[DOF | str] | None = None,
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
    dofs
        Read only the FRFs between these DOFs (default: all): equal to reading all and then
        :meth:`FRFData.select_dofs`. A universal file's other datasets are not parsed (only checked); an
        frfid-layout HDF5 file is read by hyperslabs (the selected rows); other HDF5 and MATLAB files are read whole
        and then selected.

    Returns
    -------
    FRFData in SI units.
    """
    try:
        return _read(path, quantity, h5_frf, h5_freq, h5_dofs, dofs)
    except MemoryError:
        raise InputError("not enough memory to read the file", path) from None


def _read(path: str | os.PathLike[str], quantity: str | None, h5_frf: str | None, h5_freq: str | None,
          h5_dofs: str | None, dofs: Sequence[DOF | str] | None = None) -> FRFData:
    kind = sniff(path)
    if kind != "uff" and is_stream(path):
        name = {"hdf5": "HDF5", "matlab": "MATLAB v7.3", "matlab5": "MATLAB v5"}[kind]
        raise InputError(f"{name} input from a pipe or stdin: frfid reads {name} files only from a regular file "
                         "(they are read by seeking); save it to a file first", path)
    if kind == "uff":
        from frfid.io.uff import read_uff

        return read_uff(path, quantity=quantity, dofs=dofs)
    names = {"quantity": quantity, "frf": h5_frf, "freq": h5_freq, "dofs": h5_dofs}
    if kind == "matlab5":
        from frfid.io.matlab5 import read_matlab5

        data = read_matlab5(path, **names)
        return data if dofs is None else data.select_dofs(dofs)
    from frfid.io.h5common import H5_ERRORS, flavour, open_hdf5

    if kind == "hdf5":
        with open_hdf5(path) as f:
            try:
                matlab = flavour(f, path) == "matlab"
            except H5_ERRORS:  # the reader reports the damage
                matlab = False
        if not matlab:
            from frfid.io.hdf5 import read_hdf5

            return read_hdf5(path, **names, select=dofs)
    from frfid.io.matlab import read_matlab

    data = read_matlab(path, **names, select=dofs)
    if kind == "hdf5":
        data.notices.insert(0, f"{os.fspath(path)}: variables carry MATLAB_class attributes: read as a MATLAB "
                               "v7.3 file (axes reversed)")
    return data


def read_header(
    path: str | os.PathLike[str],
    *,
    quantity: str | None = None,
    h5_frf: str | None = None,
    h5_freq: str | None = None,
    h5_dofs: str | None = None,
) -> FRFHeader:
    """What a file says about its FRFs — DOFs, pairs, quantity, units, grid, coherence present, function types —
    without parsing its values where the format allows.

    Parameters are those of :func:`read`. A universal file's datasets are scanned header by header (every dataset
    still checked for damage: :mod:`frfid.io.uff.unread`), in memory independent of the file's size; an HDF5 or
    MATLAB file is read (its values are one binary read, the floor of any reading) and described.

    Returns
    -------
    FRFHeader
        Equal, on every field it has, to ``read(path).header()``.
    """
    try:
        if sniff(path) == "uff":
            from frfid.io.uff import read_uff_header

            return read_uff_header(path, quantity=quantity)
        return _read(path, quantity, h5_frf, h5_freq, h5_dofs).header()
    except MemoryError:
        raise InputError("not enough memory to read the file", path) from None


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
