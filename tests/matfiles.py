"""Write MATLAB v7.3 .mat files the way MATLAB does, without MATLAB (test helper).

Conventions replicated (checked against ``hdf5storage`` and ``mat73`` in ``tests/test_matlab.py``):

- a 512-byte user block starting with ``MATLAB 7.3 MAT-file, Platform: …`` (116 text bytes, 8 bytes subsystem
  offset, version ``0x0200``, endian ``IM``);
- a ``MATLAB_class`` attribute (fixed-length ASCII) on every variable;
- arrays are given in MATLAB's axis order and written with the axes reversed (column-major); numpy 1-D arrays
  become row vectors ``1×n`` (like ``linspace``) unless ``oned_as="column"``; trailing singleton dimensions
  beyond the second are dropped, as MATLAB does;
- complex arrays as compound ``{real, imag}``; logical as uint8;
- ``char`` as uint16 with ``MATLAB_int_decode = 2``; a :class:`CharMatrix` pads rows with blanks;
- cell arrays of char (:class:`Cell` or a list of ``str``) as object references into ``#refs#`` (whose ``a`` is
  MATLAB's canonical empty array);
- structs (``dict``) as groups with ``MATLAB_class = "struct"`` and ``MATLAB_fields``;
- empty arrays as their dimensions with ``MATLAB_empty = 1``; :class:`MatString` as the opaque object MATLAB
  writes for ``string`` arrays.

Example
-------
>>> write_mat73(tmp / "x.mat", {"H": H, "f": f, "dofs": ["1Z+", "2Z+"], "quantity": "receptance"})
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import h5py
import numpy as np

HEADER = "MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 ."


@dataclass
class CharMatrix:
    """A MATLAB char matrix: one row per name, padded with blanks (``char({'1Z+', '101Z+'})``)."""

    rows: Sequence[str]


@dataclass
class Cell:
    """A MATLAB cell array of char; ``column=True`` for ``{'a'; 'b'}`` (m×1), else ``{'a', 'b'}`` (1×m)."""

    items: Sequence[str]
    column: bool = False


@dataclass
class MatString:
    """A MATLAB ``string`` array (``["1Z+", "2Z+"]``), stored by v7.3 as an opaque object."""

    items: Sequence[str]


@dataclass
class Empty:
    """An empty MATLAB array ``[]`` (``zeros(0, 0)``)."""

    cls: str = "double"


def write_mat73(path: str | os.PathLike[str], variables: Mapping[str, Any], *, oned_as: str = "row",
                compress: bool = False, header: bool = True) -> None:
    """Write ``variables`` as a MATLAB v7.3 .mat file.

    Parameters
    ----------
    path
        Output file.
    variables
        Name → value: numpy arrays / numbers (MATLAB axis order), ``str``, lists of ``str`` (cell row),
        :class:`Cell`, :class:`CharMatrix`, :class:`MatString`, :class:`Empty`, or ``dict`` (struct).
    oned_as
        ``"row"`` or ``"column"``: what a 1-D numpy array becomes.
    compress
        Store numeric arrays chunked and deflated, as MATLAB does for larger variables.
    header
        False: leave out the 512-byte header (a plain HDF5 file with MATLAB's variables inside).
    """
    with h5py.File(path, "w", userblock_size=512 if header else 0, libver="earliest") as f:
        writer = _Writer(f, oned_as, compress)
        for name, value in variables.items():
            writer.put(f, name, value)
    if header:
        with open(path, "r+b") as fh:
            fh.write(HEADER.encode("ascii").ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM")


class _Writer:
    def __init__(self, f: h5py.File, oned_as: str, compress: bool) -> None:
        self.f = f
        self.oned_as = oned_as
        self.compress = compress
        self.refs: h5py.Group | None = None
        self.n_refs = 0

    # ------------------------------------------------------------------ values
    def put(self, group: h5py.Group, name: str, value: Any) -> None:
        if isinstance(value, dict):
            self.put_struct(group, name, value)
        elif isinstance(value, str):
            self.put_char(group, name, _char_array([value]))
        elif isinstance(value, CharMatrix):
            self.put_char(group, name, _char_array(value.rows))
        elif isinstance(value, Cell):
            self.put_cell(group, name, value.items, value.column)
        elif isinstance(value, list | tuple) and all(isinstance(v, str) for v in value):
            self.put_cell(group, name, value, False)
        elif isinstance(value, MatString):
            ds = group.create_dataset(name, data=np.array([[0xDD000000, 2, 1, 1, len(value.items), 1]],
                                                          dtype=np.uint32).T)
            _set_class(ds, "string")
            ds.attrs.create("MATLAB_object_decode", np.int32(3))
        elif isinstance(value, Empty):
            ds = group.create_dataset(name, data=np.zeros(2, dtype=np.uint64))
            _set_class(ds, value.cls)
            ds.attrs.create("MATLAB_empty", np.uint8(1))
        else:
            self.put_numeric(group, name, np.asarray(value))

    def matlab_shape(self, arr: np.ndarray) -> np.ndarray:
        if arr.ndim == 0:
            return arr.reshape(1, 1)
        if arr.ndim == 1:
            return arr.reshape(1, -1) if self.oned_as == "row" else arr.reshape(-1, 1)
        while arr.ndim > 2 and arr.shape[-1] == 1:
            arr = arr[..., 0]
        return arr

    def put_numeric(self, group: h5py.Group, name: str, arr: np.ndarray) -> None:
        arr = self.matlab_shape(arr)
        cls = {"f8": "double", "f4": "single", "b1": "logical", "i1": "int8", "u1": "uint8", "i2": "int16",
               "u2": "uint16", "i4": "int32", "u4": "uint32", "i8": "int64", "u8": "uint64",
               "c16": "double", "c8": "single"}[arr.dtype.str[1:]]
        data = arr.T  # column-major: HDF5 sees the axes reversed
        if arr.dtype.kind == "c":
            part = np.float64 if arr.dtype == np.complex128 else np.float32
            ctype = np.dtype([("real", part), ("imag", part)])
            comp = np.empty(data.shape, dtype=ctype)
            comp["real"], comp["imag"] = data.real, data.imag
            data = comp
        elif arr.dtype.kind == "b":
            data = data.astype(np.uint8)
        kw: dict[str, Any] = {"compression": "gzip", "compression_opts": 3} if self.compress and data.size > 1 else {}
        ds = group.create_dataset(name, data=np.ascontiguousarray(data), **kw)
        _set_class(ds, cls)
        if cls == "logical":
            ds.attrs.create("MATLAB_int_decode", np.int32(1))

    def put_char(self, group: h5py.Group, name: str, chars: np.ndarray) -> h5py.Dataset:
        ds = group.create_dataset(name, data=np.ascontiguousarray(chars.T))
        _set_class(ds, "char")
        ds.attrs.create("MATLAB_int_decode", np.int32(2))
        return ds

    def put_cell(self, group: h5py.Group, name: str, items: Sequence[str], column: bool) -> None:
        refs = [self.put_ref(_char_array([s])) for s in items]
        shape = (len(refs), 1) if column else (1, len(refs))  # MATLAB order
        arr = np.empty(shape, dtype=h5py.ref_dtype)
        for k, r in enumerate(refs):
            arr[(k, 0) if column else (0, k)] = r
        ds = group.create_dataset(name, data=arr.T, dtype=h5py.ref_dtype)
        _set_class(ds, "cell")

    def put_ref(self, chars: np.ndarray) -> h5py.Reference:
        if self.refs is None:
            self.refs = self.f.create_group("#refs#")
            empty = self.refs.create_dataset("a", data=np.zeros(2, dtype=np.uint64))
            _set_class(empty, "canonical empty")
            empty.attrs.create("MATLAB_empty", np.uint8(1))
        self.n_refs += 1
        name = _ref_name(self.n_refs)
        ds = self.put_char(self.refs, name, chars)
        ds.attrs.create("H5PATH", np.bytes_(b"/#refs#"))
        return ds.ref

    def put_struct(self, group: h5py.Group, name: str, fields: dict[str, Any]) -> None:
        g = group.create_group(name)
        _set_class(g, "struct")
        names = np.empty(len(fields), dtype=h5py.vlen_dtype(np.dtype("S1")))
        for k, field in enumerate(fields):
            names[k] = np.array(list(field.encode("ascii")), dtype=np.uint8).view("S1")
        g.attrs.create("MATLAB_fields", names, dtype=h5py.vlen_dtype(np.dtype("S1")))
        for field, value in fields.items():
            self.put(g, field, value)


def _set_class(obj: h5py.HLObject, cls: str) -> None:
    obj.attrs.create("MATLAB_class", np.bytes_(cls.encode("ascii")))


def _char_array(rows: Sequence[str]) -> np.ndarray:
    """A ``k × L`` uint16 array (MATLAB order) of UTF-16 code units, rows padded with blanks."""
    width = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), width), ord(" "), dtype=np.uint16)
    for i, r in enumerate(rows):
        units = np.frombuffer(r.encode("utf-16-le"), dtype="<u2")
        out[i, :units.size] = units
    return out


def _ref_name(k: int) -> str:
    """MATLAB's ``#refs#`` names after the canonical empty ``a``: b, c, …, z, ba, bb, …"""
    letters = "abcdefghijklmnopqrstuvwxyz"
    out = ""
    while True:
        out = letters[k % 26] + out
        k //= 26
        if k == 0:
            return out
