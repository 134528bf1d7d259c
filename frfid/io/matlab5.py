"""MATLAB v5 / v7 .mat files (MATLAB's default ``save``; read): through :func:`scipy.io.loadmat`.

The variables scipy decodes (arrays in MATLAB's own axis order, char as text, cell arrays of char as lists,
structs as dicts) are laid into an in-memory HDF5 file — numbers as they are, text as fixed-length UTF-8, one
struct level as a group — and read by :class:`frfid.io.hdf5.NamedDatasetReader`, so a v5 file is found, decoded
and checked exactly like a v7.3 or generic HDF5 file: the same variable names (``H``/``frf``…, ``f``/``freq``…,
``dofs`` or ``responses`` + ``references``), struct fields as ``s.frf``, and metadata (``quantity``, ``units``,
``averages``). scipy is imported only here, when such a file is read.
"""

from __future__ import annotations

import io
import os
from typing import Any

import h5py
import numpy as np

from frfid.errors import InputError
from frfid.frf import FRFData
from frfid.io.h5common import damage_reported
from frfid.io.hdf5 import NamedDatasetReader
from frfid.io.matlab import MatlabNames
from frfid.io.source import read_bytes


class Matlab5Reader(MatlabNames, NamedDatasetReader):
    """:class:`NamedDatasetReader` over the variables of a v5 .mat file (already in MATLAB's axis order)."""

    format_name = "matlab-v5"

    def axis_hint(self) -> str:
        return ""


def _text(value: Any) -> bytes | None:
    if isinstance(value, str):
        return value.encode("utf-8")
    if isinstance(value, np.ndarray) and value.dtype.kind == "U" and value.size <= 1:
        return str(value.reshape(-1)[0]).rstrip().encode("utf-8") if value.size else b""
    return None


def _put(group: h5py.Group, name: str, value: Any, depth: int = 0) -> None:
    """One variable (or struct field) into ``group``; what frfid cannot use is left out."""
    if name.startswith("__"):
        return
    if isinstance(value, dict):
        if depth == 0:
            sub = group.create_group(name)
            for key, item in value.items():
                _put(sub, str(key), item, depth + 1)
        return
    text = _text(value)
    if text is not None:
        group.create_dataset(name, data=np.bytes_(text))
        return
    if isinstance(value, list | tuple) or (isinstance(value, np.ndarray) and value.dtype.kind in "OU"):
        items = list(np.asarray(value, dtype=object).reshape(-1)) if isinstance(value, np.ndarray) else list(value)
        texts = [_text(v.rstrip() if isinstance(v, str) else v) for v in items]  # char matrix rows are padded
        if items and all(t is not None for t in texts):
            group.create_dataset(name, data=np.array(texts, dtype=f"S{max(1, *(len(t or b'') for t in texts))}"))
        return
    arr = np.asarray(value)
    if arr.dtype.kind in "biufc" and arr.size:
        group.create_dataset(name, data=arr.astype(np.float64) if arr.dtype.kind == "b" else arr)


def read_matlab5(
    path: str | os.PathLike[str],
    *,
    quantity: str | None = None,
    frf: str | None = None,
    freq: str | None = None,
    dofs: str | None = None,
) -> FRFData:
    """Read FRFs from a MATLAB v5 / v7 .mat file (``save`` without ``-v7.3``).

    Parameters are those of :func:`frfid.io.matlab.read_matlab`; arrays are in MATLAB's order
    (``[n_lines, n_resp, n_ref]``), DOF names a cell array of char or a char matrix.

    Returns
    -------
    FRFData
        Values in SI units, ``format = "matlab-v5"``.

    Raises
    ------
    InputError
        When scipy cannot read the file, or for anything the HDF5 readers refuse, naming the variable.
    """
    source = os.fspath(path)
    try:
        from scipy.io import loadmat
    except ImportError:
        raise InputError("MATLAB v5/v7 .mat files are read with scipy, which is not installed: install scipy or "
                         "save the file with '-v7.3'", source) from None
    raw = read_bytes(source)
    try:
        variables = loadmat(io.BytesIO(raw), simplify_cells=True)
    except MemoryError:
        raise InputError("not enough memory to read the .mat file", source) from None
    except Exception as exc:  # scipy raises many types (ValueError, TypeError, MatReadError, zlib.error, ...)
        raise InputError(f"not a readable MATLAB v5/v7 file ({type(exc).__name__}: {exc})", source) from None
    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as f:
        for name, value in variables.items():
            _put(f, str(name), value)
        with damage_reported("MATLAB v5", source, describe=str):
            return Matlab5Reader(f, source).read(quantity=quantity, frf=frf, freq=freq, dofs=dofs)
