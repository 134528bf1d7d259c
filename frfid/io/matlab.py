"""MATLAB v7.3 .mat files (read): HDF5 behind a 512-byte header, with MATLAB's conventions.

What MATLAB does when it saves with ``-v7.3``, and what this reader undoes:

- every variable is a dataset (structs are groups) with a ``MATLAB_class`` attribute (``double``, ``single``,
  ``char``, ``cell``, ``struct``, ``logical``, integer classes, ``string``);
- arrays are column-major, so HDF5 sees the axes reversed: ``H`` of size ``[n_lines, n_resp, n_ref]`` arrives
  as ``(n_ref, n_resp, n_lines)`` and is transposed back; MATLAB drops trailing singleton dimensions, so
  ``[n_lines, n_resp, 1]`` arrives 2-D;
- complex arrays are compound ``{real, imag}``;
- ``char`` arrays are uint16 UTF-16 code units (a ``k × L`` char matrix arrives as ``(L, k)``, rows padded with
  blanks); cell arrays are datasets of object references into ``#refs#``;
- empty arrays hold their dimensions and carry ``MATLAB_empty = 1``; ``string`` arrays are opaque objects.

Variable names and defaults are those of :mod:`frfid.io.hdf5` (``frf``/``FRF``/``H``…, ``freq``/``f``…,
``dofs``…); struct fields are named ``data.frf`` or ``data/frf``. Metadata are char or numeric variables next
to the FRFs: ``quantity``, ``units`` (``"in/lbf"``) or ``response_unit`` + ``force_unit``, ``averages``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import h5py
import numpy as np

from frfid.dof import DOF
from frfid.errors import InputError
from frfid.frf import FRFData
from frfid.io.h5common import H5_ERRORS, damage_reported, open_hdf5
from frfid.io.h5common import reason as _reason
from frfid.io.h5guard import attribute, object_name
from frfid.io.hdf5 import NamedDatasetReader

NUMERIC_CLASSES = frozenset({"double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
                             "uint64"})
"""MATLAB classes read as numbers."""


def read_matlab(
    path: str | os.PathLike[str],
    *,
    quantity: str | None = None,
    frf: str | None = None,
    freq: str | None = None,
    dofs: str | None = None,
    select: Sequence[DOF | str] | None = None,
) -> FRFData:
    """Read FRFs from a MATLAB v7.3 .mat file.

    Parameters
    ----------
    path
        The .mat file (saved with ``save(..., '-v7.3')``).
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"`` when the file has no ``quantity`` char variable;
        contradicting the file is an error.
    frf, freq, dofs
        Variable names (struct fields as ``s.frf`` or ``s/frf``) of the FRFs (``[n_lines, n_resp, n_ref]``, or
        ``[n_resp, n_ref, n_lines]``, or a vector for one FRF), the frequency vector (Hz) and the DOF names
        (cell array of char, char matrix, or ``[m, 2]`` node / direction-code numbers). ``dofs`` may name two
        variables, ``"responses,references"``.
    select
        Read only the FRFs between these DOFs (:meth:`FRFData.select_dofs` of the whole read): a 3-D FRF variable
        is read by hyperslabs, one selected response at a time; values outside the selection are not looked at.

    Returns
    -------
    FRFData
        Values in SI units, ``format = "matlab-v7.3"``.

    Raises
    ------
    InputError
        For anything that makes the file unusable, naming the file and the variable.
    """
    with open_hdf5(path) as f, damage_reported("MATLAB v7.3", path):
        data = MatlabReader(f, path).read(quantity=quantity, frf=frf, freq=freq, dofs=dofs, select=select)
        return data if select is None else data.select_dofs(select)


def matlab_class(obj: h5py.HLObject) -> str | None:
    """The ``MATLAB_class`` attribute as text (None when absent or unreadable)."""
    try:
        value = attribute(obj, "MATLAB_class", "", obj.file.filename)
    except (InputError, *H5_ERRORS):
        return None
    if isinstance(value, bytes | np.bytes_):
        return bytes(value).decode("ascii", errors="replace")
    return str(value) if value is not None else None


class MatlabNames:
    """MATLAB's names for what the HDF5 readers find: variables, ``struct.field`` paths (v7.3 and v5 alike)."""

    item = "variable"

    def h5path(self, name: str) -> str:
        return "/" + name.strip().strip("/").replace(".", "/")

    def label(self, obj_or_path: h5py.HLObject | str) -> str:
        name = obj_or_path if isinstance(obj_or_path, str) else object_name(obj_or_path)
        return f"variable '{name.strip('/').replace('/', '.')}'"


class MatlabReader(MatlabNames, NamedDatasetReader):
    """:class:`~frfid.io.hdf5.NamedDatasetReader` with MATLAB v7.3 conventions."""

    format_name = "matlab-v7.3"

    def describe(self, name: str, ds: h5py.Dataset) -> str:
        cls = matlab_class(ds) or "?"
        size = "×".join(str(s) for s in reversed(ds.shape)) or "1×1"
        try:
            compound = bool(self.dtype(ds).names)
        except InputError:
            return f"{name.replace('/', '.')} [{size} {cls}, unreadable type]"
        if compound and cls in NUMERIC_CLASSES:
            cls = f"complex {cls}"
        return f"{name.replace('/', '.')} [{size} {cls}]"

    def axis_hint(self) -> str:
        return ""

    # ------------------------------------------------------------------ decoding
    def check_class(self, ds: h5py.Dataset, wanted: str) -> str:
        """The variable's class; InputError for empty arrays and classes that cannot hold ``wanted``."""
        cls = matlab_class(ds)
        if self.empty_flag(ds):
            raise InputError(f"{self.label(ds)} is empty ([])", self.path)
        if cls == "string":
            raise InputError(f"{self.label(ds)} is a MATLAB string array, which v7.3 stores as an opaque object: "
                             "save it as a cell array of char (cellstr(x)) or a char matrix (char(x))", self.path)
        if wanted == "numbers" and cls is not None and cls not in NUMERIC_CLASSES:
            raise InputError(f"{self.label(ds)} is of class {cls}, expected a numeric array", self.path)
        if wanted == "text" and cls not in (None, "char", "cell", *NUMERIC_CLASSES):
            raise InputError(f"{self.label(ds)} is of class {cls}, expected a cell array of char or a char matrix",
                             self.path)
        return cls or ""

    def empty_flag(self, ds: h5py.Dataset) -> bool:
        """The ``MATLAB_empty`` attribute: absent or 0 means a normal array, 1 an empty one."""
        value = self.attr(ds, "MATLAB_empty")
        if value is None:
            return False
        flag = np.asarray(value).reshape(-1)
        if flag.size != 1 or flag.dtype.kind not in "biuf":
            raise InputError(f"{self.label(ds)} has a MATLAB_empty attribute that is not 0 or 1 ({value!r})",
                             self.path)
        return bool(flag[0])

    def numbers(self, ds: h5py.Dataset) -> np.ndarray:
        """Numbers in MATLAB's axis order (HDF5's reversed)."""
        self.check_class(ds, "numbers")
        return self.decode_numbers(self.raw(ds), ds).T

    def logical_shape(self, ds: h5py.Dataset) -> tuple[int, ...]:
        return tuple(ds.shape)[::-1]

    def logical_row(self, ds: h5py.Dataset, axis: int, i: int) -> np.ndarray:
        """The numbers at index ``i`` of MATLAB's axis ``axis`` of a 3-D variable (HDF5's axis ``2 - axis``)."""
        self.check_class(ds, "numbers")
        key: list[slice | int] = [slice(None)] * 3
        key[2 - axis] = i
        return self.decode_numbers(ds[tuple(key)], ds).T

    def strings(self, ds: h5py.Dataset) -> list[str]:
        """Text from a char row / matrix, a cell array of char, or ``[m, 2]`` numbers (node, direction code)."""
        cls = self.check_class(ds, "text")
        if cls == "char":
            return self.char_rows(ds, self.raw(ds))
        if cls == "cell":
            return self.cell_strings(ds)
        raw = np.asarray(self.raw(ds))
        if raw.dtype.kind in "SO":
            return super().strings(ds)
        return self.numeric_dofs(ds, self.decode_numbers(raw, ds).T)

    def char_rows(self, ds: h5py.Dataset, raw: Any) -> list[str]:
        """The rows of a char array (trailing blanks removed); a one-column array is one string."""
        arr = np.asarray(raw)
        if arr.dtype.kind not in "ui":
            raise InputError(f"{self.label(ds)} is char but holds {arr.dtype}", self.path)
        if arr.ndim > 2:
            raise InputError(f"{self.label(ds)} is a char array with {arr.ndim} dimensions", self.path)
        arr = arr.reshape(1, -1) if arr.ndim < 2 else arr.T  # MATLAB order: each row is a string
        if arr.shape[0] > 1 and arr.shape[1] == 1:  # a one-column char array (hdf5storage, oned_as='column')
            arr = arr.T  # is one string written downwards, as MATLAB's own readers (mat73) take it
        units = arr.astype("<u2")
        return [row.tobytes().decode("utf-16-le", errors="replace").rstrip(" \x00") for row in units]

    def cell_strings(self, ds: h5py.Dataset) -> list[str]:
        """The char elements of a cell vector, in MATLAB's linear order."""
        refs = np.asarray(self.raw(ds))
        if refs.dtype.kind != "O":
            raise InputError(f"{self.label(ds)} is a cell array without object references", self.path)
        cells = refs.T
        if sum(s > 1 for s in cells.shape) > 1:
            raise InputError(f"{self.label(ds)} is a {'×'.join(map(str, cells.shape))} cell array; DOF names must "
                             "be a cell vector", self.path)
        out = []
        for k, ref in enumerate(cells.reshape(-1, order="F")):
            out.append(self.cell_text(ds, k, ref))
        return out

    def cell_text(self, ds: h5py.Dataset, k: int, ref: Any) -> str:
        where = f"{self.label(ds)} element {k + 1}"
        try:
            target = self.f[ref] if ref else None
        except H5_ERRORS as exc:
            raise InputError(f"{where}: broken reference ({_reason(exc)})", self.path) from None
        if not isinstance(target, h5py.Dataset):
            raise InputError(f"{where}: broken reference", self.path)
        if self.empty_flag(target):
            return ""
        cls = matlab_class(target)
        if cls != "char":
            raise InputError(f"{where} is of class {cls}, expected char", self.path)
        rows = self.char_rows(ds, self.raw(target))
        if len(rows) != 1:
            raise InputError(f"{where} is a char matrix of {len(rows)} rows, expected one name", self.path)
        return rows[0]

    def meta_values(self, ds: h5py.Dataset) -> list[Any]:
        """A numeric variable's numbers, or the strings of a char / cell variable."""
        cls = matlab_class(ds)
        dt = self.dtype(ds)
        if cls in NUMERIC_CLASSES or (cls is None and (dt.kind in "fiuc" or dt.names)):
            return list(self.numbers(ds).reshape(-1))
        return list(self.strings(ds))
