"""HDF5 FRF files: frfid's own layout (read and write) and generic HDF5 files with named datasets (read).

frfid layout (``docs/file-formats.md``): root attributes ``format = "frfid-frf"``, ``format_version = 1``,
``quantity``, ``response_unit``, ``force_unit`` (optional ``averages``); datasets ``frequency`` (Hz, ``[n]``),
``frf`` (complex, file units, ``[n, n_resp, n_ref]``, NaN where unmeasured), ``responses`` / ``references``
(UTF-8 DOF names) and optional ``coherence``.

Any other HDF5 file is read as *generic*: the FRF, frequency and DOF datasets are found by name (see
:data:`FRF_NAMES`, :data:`FREQ_NAMES`, :data:`DOF_NAMES`) or named by the caller. :class:`NamedDatasetReader`
does that work; :mod:`frfid.io.matlab` subclasses it for MATLAB v7.3 files, which are HDF5 with MATLAB's
conventions (reversed axes, ``char`` as uint16, cell arrays as object references).

No h5py exception escapes a reader: every failure becomes an :class:`~frfid.errors.InputError` naming the file
and the dataset.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

import h5py
import numpy as np

from frfid.dof import DOF, parse_dof
from frfid.dofunits import has_rotations, moment_unit, si_factors
from frfid.errors import InputError
from frfid.frf import FRFData, no_dof_message, normalize_quantity
from frfid.io.h5common import FORMAT, H5_ERRORS, damage_reported, flavour, open_hdf5
from frfid.io.h5common import SKIP_GROUPS as _SKIP_GROUPS
from frfid.io.h5common import as_text as _as_text
from frfid.io.h5common import attr_text as _attr_text
from frfid.io.h5common import reason as _reason
from frfid.io.h5common import shape_text as _shape_text
from frfid.io.h5guard import attribute, check_dataset, check_type, object_name
from frfid.io.h5meta import root_metadata
from frfid.io.output import commit, file_factors
from frfid.units import (
    FREQUENCY_UNITS_KNOWN,
    SI_RESPONSE,
    AmbiguousUnitError,
    Units,
    frequency_factor,
    make_units,
    parse_unit,
    split_frf_unit,
)
from frfid.windows import parse_window

FORMAT_VERSION = 1
"""The layout version this module writes and the highest it reads."""

FRF_NAMES: tuple[str, ...] = ("frf", "FRF", "H", "h", "Hxf")
"""Dataset names tried for the FRFs when none is given."""
FREQ_NAMES: tuple[str, ...] = ("freq", "f", "frequency", "Frequency", "freqs")
"""Dataset names tried for the frequency axis when none is given."""
DOF_NAMES: tuple[str, ...] = ("dofs", "DOFs", "dof")
"""Dataset names tried for one DOF list (responses = references) when none is given."""
COHERENCE_NAMES: tuple[str, ...] = ("coherence", "Coherence", "coh")
"""Dataset names tried for an optional coherence array next to the FRFs."""

_LIST_LIMIT = 20


# ---------------------------------------------------------------------- writing
def write_hdf5(data: FRFData, path: str | os.PathLike[str]) -> None:
    """Write FRFs in frfid's HDF5 layout, atomically (temporary file, then rename).

    The FRFs are stored in the file units of ``data.units`` (``response_unit`` / ``force_unit`` attributes)
    so the numbers in the file are the ones the engineer knows; :func:`read_hdf5` converts them back to SI.
    ``write_hdf5`` → ``read_hdf5`` is bit-exact for data whose SI values came from file-unit values (every
    reader, :func:`frfid.simulate.to_frfdata`); other SI values declared in non-SI units come back within one
    ulp. Datasets carry no time stamps, so the same data gives the same bytes.

    Parameters
    ----------
    data
        The FRFs (SI inside).
    path
        Output file (conventionally ``.h5``).
    """
    units = _units_for_file(data)
    to_si = file_factors(data, units, path)
    if data.variance is not None:  # written in the file's units squared, as the FRFs in the file's units
        data = replace(data, variance=data.variance / np.asarray(to_si) ** 2, notices=list(data.notices))
    image = _layout_image(data, units, _to_file_units(data.values, to_si))
    commit(path, lambda tmp: tmp.write_bytes(image))


def _units_for_file(data: FRFData) -> Units:
    """The units to declare in the file: the data's own when they fit its quantity, SI otherwise."""
    units = make_units(data.units.response, data.units.force, data.quantity)
    if data.units.known and not units.known:  # e.g. the default SI receptance units on accelerance data
        units = make_units(SI_RESPONSE[data.quantity], "N", data.quantity)
    elif units.known:  # the data's own units: their angle and moment units too
        units = replace(units, angle=data.units.angle, moment=data.units.moment)
    return units


def _to_file_units(values: np.ndarray, to_si: float | np.ndarray) -> np.ndarray:
    """File-unit values ``y = x / to_si``, real and imaginary parts separately (as the reader multiplies).

    For ``x = fl(v * to_si)`` (SI values that came from file units) ``fl(y * to_si) == x`` held for every one
    of 1.6 million values tried over eight unit pairs; ``x * (1 / to_si)`` fails for up to a quarter of them.
    """
    values = np.asarray(values, dtype=np.complex128)
    if np.all(np.asarray(to_si) == 1.0):  # per entry (``(n_resp, n_ref)``) with rotational DOFs
        return values.copy()
    out = np.empty_like(values)
    out.real = values.real / to_si
    out.imag = values.imag / to_si
    return out


def _layout_image(data: FRFData, units: Units, frf: np.ndarray) -> bytes:
    """The whole HDF5 file, built in memory: the HDF5 library never writes to disk itself, so a full disk or a
    file-size limit is one Python ``OSError`` on a plain write (the library can crash when its own writes fail)."""
    buffer = io.BytesIO()
    _write_layout(buffer, data, units, frf)
    return buffer.getvalue()


def _write_layout(target: Path | io.BytesIO, data: FRFData, units: Units, frf: np.ndarray) -> None:
    text = h5py.string_dtype("utf-8")
    with h5py.File(target, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = np.int64(FORMAT_VERSION)
        f.attrs["quantity"] = data.quantity
        f.attrs["response_unit"] = units.response
        f.attrs["force_unit"] = units.force
        if has_rotations(data.responses) or has_rotations(data.references):
            f.attrs["angle_unit"] = units.angle or "rad"
            f.attrs["moment_unit"] = moment_unit(units) or "N*m"
        if data.averages is not None:
            f.attrs["averages"] = np.int64(data.averages)
        if data.window is not None:
            f.attrs["window"] = data.window if data.window_tau is None else f"{data.window}:{data.window_tau!r}"
        freq = f.create_dataset("frequency", data=data.frequency, dtype=np.float64, track_times=False)
        freq.attrs["units"] = "Hz"
        f.create_dataset("frf", data=frf, dtype=np.complex128, track_times=False)
        for name, dofs in (("responses", data.responses), ("references", data.references)):
            f.create_dataset(name, data=np.array([d.name for d in dofs], dtype=object), dtype=text,
                             track_times=False)
        if data.coherence is not None:
            f.create_dataset("coherence", data=data.coherence, dtype=np.float64, track_times=False)
        if data.variance is not None:  # the entries' noise variances (virtual points), in file units squared
            f.create_dataset("variance", data=data.variance, dtype=np.float64, track_times=False)


# ---------------------------------------------------------------------- reading
def read_hdf5(
    path: str | os.PathLike[str],
    *,
    quantity: str | None = None,
    frf: str | None = None,
    freq: str | None = None,
    dofs: str | None = None,
    select: Sequence[DOF | str] | None = None,
) -> FRFData:
    """Read FRFs from an HDF5 file: frfid's layout, or any file with named FRF / frequency / DOF datasets.

    Parameters
    ----------
    path
        The file.
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"`` for files that do not say (no ``quantity``
        attribute). A file that says something else is an error, not overridden.
    frf, freq, dofs
        Dataset paths (e.g. ``"frf"`` or ``"test1/H"``) of the FRFs, frequency axis (Hz) and DOF names. ``dofs``
        names one list used for responses and references, or two comma-separated datasets
        ``"responses,references"``. Ignored for frfid-layout files. Defaults: :data:`FRF_NAMES`,
        :data:`FREQ_NAMES`, :data:`DOF_NAMES` or a ``responses`` + ``references`` pair.
    select
        Read only the FRFs between these DOFs (:meth:`FRFData.select_dofs` of the whole read, bit for bit): a
        3-D FRF dataset (frfid's layout, or another file's ``[lines, responses, references]`` or ``[responses,
        references, lines]``) is read by hyperslabs, one selected response row at a time; values outside the
        selection are not looked at. A 1-D or 2-D one is read whole and then selected.

    Returns
    -------
    FRFData
        Values in SI units; ``format`` is ``"frfid-hdf5"`` or ``"hdf5"``. A MATLAB v7.3 file without its
        header (variables with ``MATLAB_class``) is refused here; :func:`frfid.io.read` reads it as MATLAB.

    Raises
    ------
    InputError
        For anything that makes the file unusable, naming the file and the dataset.
    """
    with open_hdf5(path) as f, damage_reported("HDF5", path):
        kind = flavour(f, path)
        if kind == "frfid":
            data = NamedDatasetReader(f, path).read_layout(select)
            if any(o is not None for o in (frf, freq, dofs)):
                data.notices.append(f"{path}: frfid HDF5 layout: the dataset name options were not needed "
                                    "and are ignored")
            return _check_quantity(data, quantity)
        if kind == "matlab":
            raise InputError("variables carry MATLAB_class attributes: a MATLAB v7.3 file (axes reversed); read "
                             "it with frfid.io.read or frfid.io.matlab.read_matlab", path)
        data = NamedDatasetReader(f, path).read(quantity=quantity, frf=frf, freq=freq, dofs=dofs, select=select)
        return data if select is None else data.select_dofs(select)


def _check_quantity(data: FRFData, quantity: str | None) -> FRFData:
    if quantity is not None and normalize_quantity(quantity, data.source) != data.quantity:
        raise InputError(f"the file says its FRFs are {data.quantity}, but {quantity} was asked for (--quantity): "
                         "drop the option or correct the file's 'quantity' attribute", data.source)
    return data


def split_units(text: str) -> tuple[str, str]:
    """Split a combined unit such as ``"in/lbf"`` or ``"m/s^2/N"`` into response and force units
    (:func:`frfid.units.split_frf_unit`; ValueError when it is not a response over a force or moment, and
    :class:`~frfid.units.AmbiguousUnitError` for a label such as ``mn``)."""
    split = split_frf_unit(str(text))
    if split is None:
        raise ValueError(f"unit {text!r} is not a response unit over a force unit")
    return split


class NamedDatasetReader:
    """Read FRFs from datasets found by name in an open HDF5 file.

    Subclasses change the conventions (:mod:`frfid.io.matlab`): how a name maps to an HDF5 path, how numbers
    and text are decoded, what an object is called in messages.

    Parameters
    ----------
    f
        The open file.
    path
        The file's path (for messages and ``FRFData.source``).
    """

    format_name = "hdf5"
    item = "dataset"
    option_names: ClassVar[dict[str, str]] = {"frf": "--h5-frf", "freq": "--h5-freq", "dofs": "--h5-dofs"}

    def __init__(self, f: h5py.File, path: str | os.PathLike[str]) -> None:
        self.f = f
        self.path = os.fspath(path)
        self.notices: list[str] = []
        self.freq_label = ""

    # ------------------------------------------------------------------ conventions (overridden for MATLAB)
    def h5path(self, name: str) -> str:
        """The HDF5 path for a user-given name."""
        return "/" + name.strip().strip("/")

    def label(self, obj_or_path: h5py.HLObject | str) -> str:
        """How an object is named in messages, e.g. ``dataset '/frf'``."""
        name = obj_or_path if isinstance(obj_or_path, str) else object_name(obj_or_path)
        return f"{self.item} '{name}'"

    def describe(self, name: str, ds: h5py.Dataset) -> str:
        """One entry of the file listing shown when a dataset is missing."""
        try:
            dt = self.dtype(ds)
        except InputError:
            return f"{name} {_shape_text(ds.shape)} (unreadable type)"
        if h5py.check_string_dtype(dt) is not None:
            kind = "string"
        elif h5py.check_ref_dtype(dt) is not None:
            kind = "reference"
        else:
            kind = str(dt)
        return f"{name} {_shape_text(ds.shape)} {kind}"

    def dtype(self, ds: h5py.Dataset) -> np.dtype:
        """A dataset's numpy dtype, for a datatype frfid can read (h5py raises TypeError for some others)."""
        try:
            check_type(ds.id.get_type(), self.label(ds), self.path)
            return ds.dtype
        except H5_ERRORS as exc:
            raise InputError(f"cannot read the datatype of {self.label(ds)}: {_reason(exc)}", self.path) from None

    def numbers(self, ds: h5py.Dataset) -> np.ndarray:
        """A dataset's numbers as float64 or complex128 in the file's natural axis order."""
        return self.decode_numbers(self.raw(ds), ds)

    def strings(self, ds: h5py.Dataset) -> list[str]:
        """A dataset of text (variable- or fixed-length strings) as a flat list."""
        raw = self.raw(ds)
        if isinstance(raw, bytes | str):
            return [_as_text(raw) or ""]
        arr = np.asarray(raw)
        if arr.dtype.kind in "SO":
            flat = arr.reshape(-1)
            texts = [_as_text(v) for v in flat]
            if any(t is None for t in texts):
                raise InputError(f"{self.label(ds)} does not hold text", self.path)
            return [t for t in texts if t is not None]
        return self.numeric_dofs(ds, arr)

    # ------------------------------------------------------------------ h5py access, guarded
    def raw(self, ds: h5py.Dataset) -> Any:
        """``ds[()]`` with h5py failures turned into InputError."""
        try:
            check_dataset(ds, self.label(ds), self.path)
            value = ds[()]
        except H5_ERRORS as exc:
            raise InputError(f"cannot read {self.label(ds)}: {_reason(exc)}", self.path) from None
        if isinstance(value, h5py.Empty):
            raise InputError(f"{self.label(ds)} is empty", self.path)
        return value

    def get(self, h5path: str) -> h5py.HLObject | None:
        """The object at an HDF5 path, or None."""
        try:
            return self.f.get(h5path)
        except H5_ERRORS as exc:
            raise InputError(f"cannot open '{h5path}': {_reason(exc)}", self.path) from None

    def attr(self, obj: h5py.HLObject, name: str) -> Any:
        """An attribute value, or None."""
        try:
            return attribute(obj, name, self.label(obj), self.path)
        except H5_ERRORS as exc:
            raise InputError(f"damaged attributes on {self.label(obj)}: {_reason(exc)}", self.path) from None

    def listing(self) -> str:
        """The datasets the file holds, for messages (at most 20)."""
        found: list[str] = []

        def visit(name: str, obj: h5py.HLObject) -> None:
            if isinstance(obj, h5py.Dataset) and not name.startswith(_SKIP_GROUPS):
                found.append(self.describe(name, obj))

        try:
            self.f.visititems(visit)
        except H5_ERRORS:
            found.append("… (the rest is unreadable)")
        if not found:
            return "the file holds no datasets"
        more = f", … ({len(found) - _LIST_LIMIT} more)" if len(found) > _LIST_LIMIT else ""
        return "the file has: " + ", ".join(found[:_LIST_LIMIT]) + more

    def groups(self) -> list[h5py.Group]:
        """The root group and its direct subgroups (MATLAB structs), in name order."""
        out: list[h5py.Group] = [self.f]
        try:
            for name in sorted(self.f):
                obj = self.get("/" + name)
                if isinstance(obj, h5py.Group) and name not in _SKIP_GROUPS:
                    out.append(obj)
        except H5_ERRORS as exc:
            raise InputError(f"cannot list the root group: {_reason(exc)}", self.path) from None
        return out

    # ------------------------------------------------------------------ finding datasets
    def named(self, name: str, option: str) -> h5py.Dataset:
        """The dataset a user named; InputError listing the file's datasets if it is not there."""
        p = self.h5path(name)
        obj = self.get(p)
        if obj is None:
            raise InputError(f"no {self.label(p)} (named by {option}); {self.listing()}", self.path)
        if not isinstance(obj, h5py.Dataset):
            raise InputError(f"{self.label(p)} (named by {option}) is a group, not a {self.item}; "
                             f"{self.listing()}", self.path)
        return obj

    def lookup(self, names: Sequence[str], groups: Sequence[h5py.Group]) -> h5py.Dataset | None:
        """The first dataset called one of ``names`` in the first group that has one."""
        for g in groups:
            for n in names:
                obj = self.get(object_name(g).rstrip("/") + "/" + n)
                if isinstance(obj, h5py.Dataset):
                    return obj
        return None

    def find_frf(self, frf: str | None) -> h5py.Dataset:
        """The FRF dataset: the named one, else one of :data:`FRF_NAMES` at the root or in one top-level group."""
        if frf:
            return self.named(frf, self.option_names["frf"])
        root = self.lookup(FRF_NAMES, [self.f])
        if root is not None:
            others = [self.label(ds) for n in FRF_NAMES if isinstance(ds := self.get("/" + n), h5py.Dataset)
                      and ds.id != root.id]  # a soft link to the same dataset is no other candidate
            if others:
                self.notices.append(f"{self.path}: read {self.label(root)} as the FRFs; the file also has "
                                    f"{', '.join(others)} (name the one to read with {self.option_names['frf']})")
            return root
        hits = [ds for g in self.groups()[1:] if (ds := self.lookup(FRF_NAMES, [g])) is not None]
        if len(hits) == 1:
            return hits[0]
        opt = self.option_names["frf"]
        if hits:
            raise InputError(f"several FRF {self.item}s ({', '.join(self.label(h) for h in hits)}): name one with "
                             f"{opt}", self.path)
        raise InputError(f"no FRF {self.item}: looked for {', '.join(FRF_NAMES)} (name it with {opt}); "
                         f"{self.listing()}", self.path)

    def near(self, ds: h5py.Dataset) -> list[h5py.Group]:
        """Where to look for companions of ``ds``: its own group, then the root."""
        parent = ds.parent
        return [parent] if object_name(parent) == "/" else [parent, self.f]

    def find_freq(self, freq: str | None, frf_ds: h5py.Dataset) -> h5py.Dataset:
        if freq:
            return self.named(freq, self.option_names["freq"])
        ds = self.lookup(FREQ_NAMES, self.near(frf_ds))
        if ds is None:
            raise InputError(f"no frequency {self.item} next to {self.label(frf_ds)}: looked for "
                             f"{', '.join(FREQ_NAMES)} (name it with {self.option_names['freq']}); "
                             f"{self.listing()}", self.path)
        return ds

    def find_dofs(self, dofs: str | None, frf_ds: h5py.Dataset) -> tuple[h5py.Dataset, h5py.Dataset | None]:
        """``(one list, None)`` or ``(responses, references)``."""
        opt = self.option_names["dofs"]
        if dofs:
            parts = [p.strip() for p in dofs.split(",") if p.strip()]
            if len(parts) > 2:
                raise InputError(f"{opt} names {len(parts)} {self.item}s; give one (responses = references) or "
                                 "two ('responses,references')", self.path)
            found = [self.named(p, opt) for p in parts]
            return found[0], (found[1] if len(found) == 2 else None)
        groups = self.near(frf_ds)
        one = self.lookup(DOF_NAMES, groups)
        if one is not None:
            return one, None
        resp, ref = self.lookup(("responses",), groups), self.lookup(("references",), groups)
        if resp is not None and ref is not None:
            return resp, ref
        raise InputError(f"no DOF names next to {self.label(frf_ds)}: looked for {', '.join(DOF_NAMES)} or a "
                         f"'responses' + 'references' pair (name them with {opt}); {self.listing()}", self.path)

    # ------------------------------------------------------------------ decoding
    def layout_selection(self, select: Sequence[DOF | str] | None, responses: list[DOF], references: list[DOF],
                         ds: h5py.Dataset, n: int) -> tuple[list[int] | None, list[int] | None]:
        """:meth:`selection` in frfid's layout, or (None, None): read everything (no selection, or a dataset whose
        shape the DOFs do not fit: the whole read says so)."""
        if select is None or tuple(ds.shape) != (n, len(responses), len(references)):
            return None, None
        return self.selection(select, responses, references)

    def selection(self, select: Sequence[DOF | str], responses: list[DOF],
                  references: list[DOF]) -> tuple[list[int], list[int]]:
        """Rows and columns of the FRFs between the DOFs of ``select`` (directions as positive)."""
        keep = {parse_dof(d).positive() for d in select}
        rows = [i for i, d in enumerate(responses) if d.positive() in keep]
        cols = [j for j, d in enumerate(references) if d.positive() in keep]
        if not rows or not cols:
            raise InputError(no_dof_message(keep, list(dict.fromkeys(d.positive() for d in (*responses, *references)))),
                             self.path)
        return rows, cols

    def logical_shape(self, ds: h5py.Dataset) -> tuple[int, ...]:
        """A dataset's shape in the axis order :meth:`numbers` gives it."""
        return tuple(ds.shape)

    def logical_row(self, ds: h5py.Dataset, axis: int, i: int) -> np.ndarray:
        """The numbers at index ``i`` of axis ``axis`` of a 3-D dataset (in :meth:`numbers`' axis order): the
        other two axes, in order."""
        key: list[slice | int] = [slice(None)] * 3
        key[axis] = i
        return self.decode_numbers(ds[tuple(key)], ds)

    def numbers_at(self, ds: h5py.Dataset, rows: list[int] | None, cols: list[int] | None,
                   lines_first: bool = True) -> np.ndarray:
        """A ``[lines, rows, columns]`` (or ``[rows, columns, lines]``) dataset's numbers at some rows and columns
        (all: None) as ``[lines, rows, columns]``, read one row's hyperslab at a time into the result: memory for
        the selection, not the dataset."""
        if rows is None or cols is None:
            return self.numbers(ds)
        out: np.ndarray | None = None
        try:
            check_dataset(ds, self.label(ds), self.path)
            for k, i in enumerate(rows):
                if lines_first:
                    part = self.logical_row(ds, 1, i)[:, cols]
                else:
                    part = self.logical_row(ds, 0, i)[cols, :].T
                if out is None:
                    out = np.empty((part.shape[0], len(rows), len(cols)), dtype=part.dtype)
                out[:, k, :] = part
        except H5_ERRORS as exc:
            raise InputError(f"cannot read {self.label(ds)}: {_reason(exc)}", self.path) from None
        assert out is not None
        return out

    def decode_numbers(self, raw: Any, ds: h5py.Dataset) -> np.ndarray:
        """Numbers from a raw read: native complex, compound {real, imag} / {r, i} / {re, im}, or real."""
        arr = np.asarray(raw)
        dt = arr.dtype
        if dt.names:
            fields = {n.lower(): n for n in dt.names}
            for re_name, im_name in (("real", "imag"), ("r", "i"), ("re", "im")):
                if len(dt.names) == 2 and re_name in fields and im_name in fields:
                    try:
                        return arr[fields[re_name]].astype(np.float64) + 1j * arr[fields[im_name]].astype(
                            np.float64)
                    except (TypeError, ValueError):
                        break
            raise InputError(f"{self.label(ds)} has a compound type with fields ({', '.join(dt.names)}): expected "
                             "complex numbers as {real, imag} or {r, i}", self.path)
        if dt.kind == "c":
            return arr.astype(np.complex128, copy=False)  # h5py's fresh array: no second copy of it
        if dt.kind in "fiu":
            return arr.astype(np.float64, copy=False)
        what = {"O": "text or object references", "S": "text", "b": "booleans"}.get(dt.kind, f"type {dt}")
        raise InputError(f"{self.label(ds)} holds {what}, not numbers", self.path)

    def numeric_dofs(self, ds: h5py.Dataset, arr: np.ndarray) -> list[str]:
        """DOF names from a numeric ``[m, 2]`` array of (node, signed UFF direction code)."""
        if arr.dtype.kind not in "fiu" or arr.ndim != 2 or arr.shape[1] != 2 or not np.all(arr == np.round(arr)):
            raise InputError(f"{self.label(ds)} should hold DOF names (text, e.g. 101Z+) or an [m, 2] integer "
                             f"array of node and direction code; it holds {arr.dtype} {_shape_text(arr.shape)}",
                             self.path)
        try:
            return [DOF.from_uff(int(n), int(c)).name for n, c in arr]
        except ValueError as exc:
            raise InputError(f"{self.label(ds)}: {exc}", self.path) from None

    def frequency(self, ds: h5py.Dataset) -> np.ndarray:
        """The frequency axis in Hz: a real vector, finite, strictly increasing, from 0 Hz up."""
        f = self.numbers(ds)
        if np.iscomplexobj(f):
            raise InputError(f"{self.label(ds)} is complex; a frequency axis must be real (Hz)", self.path)
        if f.ndim > 1 and sum(s > 1 for s in f.shape) <= 1:
            f = f.reshape(-1)
        f = np.atleast_1d(f)
        if f.ndim != 1 or f.size == 0:
            raise InputError(f"{self.label(ds)} has shape {_shape_text(f.shape)}; a frequency axis must be a "
                             "non-empty vector", self.path)
        f = f * self.frequency_scale(ds)
        bad = np.flatnonzero(~np.isfinite(f))
        if bad.size:
            raise InputError(f"{self.label(ds)} has {bad.size} non-finite value(s) (first at index {bad[0]}: "
                             f"{f[bad[0]]})", self.path)
        step = np.diff(f)
        if np.any(step <= 0):
            i = int(np.flatnonzero(step <= 0)[0])
            raise InputError(f"{self.label(ds)} is not strictly increasing (index {i}: {f[i]:g} Hz, index {i + 1}: "
                             f"{f[i + 1]:g} Hz)", self.path)
        if f[0] < 0:
            raise InputError(f"{self.label(ds)} starts below 0 Hz ({f[0]:g} Hz)", self.path)
        return f

    def frequency_scale(self, ds: h5py.Dataset) -> float:
        """Factor to Hz from a ``units`` attribute on the frequency dataset (Hz when absent)."""
        unit = _as_text(self.attr(ds, "units")) or _as_text(self.attr(ds, "unit"))
        if unit is None or not unit.strip():
            return 1.0
        try:
            factor = frequency_factor(unit)
        except AmbiguousUnitError as exc:
            raise InputError(f"{self.label(ds)}: {exc}", self.path) from None
        if factor is None:
            raise InputError(f"{self.label(ds)} has units {unit!r}, not a frequency unit frfid knows "
                             f"({FREQUENCY_UNITS_KNOWN})", self.path)
        if factor != 1.0:
            self.notices.append(f"{self.path}: frequency {self.label(ds)} is in {unit.strip()}: converted to Hz")
        return factor

    # ------------------------------------------------------------------ FRF axes
    def frf_axes(self, shape: tuple[int, ...], n: int, ds: h5py.Dataset) -> Callable[[np.ndarray], np.ndarray]:
        """A function taking the FRF array (and a coherence array of the same shape) to ``[n, n_resp, n_ref]``."""
        where = self.label(ds)
        if len(shape) == 1 and shape[0] == n:
            return lambda a: a.reshape(n, 1, 1)
        if len(shape) == 2 and n in shape:
            if shape[0] == n:
                if shape[1] > 1:
                    self.notices.append(f"{self.path}: {where} is 2-D {_shape_text(shape)}: taken as [lines, "
                                        "responses] with one reference")
                return lambda a: a[:, :, None]
            if shape[0] > 1:
                self.notices.append(f"{self.path}: {where} is 2-D {_shape_text(shape)}: took the last axis as "
                                    "frequency, [responses, lines] with one reference")
            return lambda a: a.T[:, :, None]
        if len(shape) == 3 and n in (shape[0], shape[2]):
            if shape[0] == n:
                if shape[2] == n:
                    self.notices.append(f"{self.path}: {where} {_shape_text(shape)}: first and last axes both have "
                                        f"{n} entries; took the first as frequency")
                return lambda a: a
            self.notices.append(f"{self.path}: {where} {_shape_text(shape)}: took the last axis as frequency "
                                "([responses, references, lines])" + self.axis_hint())
            return lambda a: np.moveaxis(a, 2, 0)
        raise InputError(f"{where} has shape {_shape_text(shape)}; with {n} frequency lines{self.freq_label} expected "
                         f"[{n}, n_resp, n_ref], [n_resp, n_ref, {n}] or [{n}] for a single FRF", self.path)

    def axis_hint(self) -> str:
        return ("; if it was written column-major (MATLAB h5write, Fortran) rows and columns are swapped: "
                "store [lines, responses, references] as seen by h5py, or save a .mat v7.3 file")

    # ------------------------------------------------------------------ DOFs
    def dof_list(self, ds: h5py.Dataset) -> list[DOF]:
        out = []
        for i, text in enumerate(self.strings(ds)):
            try:
                out.append(parse_dof(text))
            except ValueError:
                raise InputError(f"{self.label(ds)}: entry {i + 1}, {text!r}, is not a DOF name (expected e.g. "
                                 "101Z+, 101Z or 7RX-)", self.path) from None
        return out

    def match_dofs(self, found: tuple[h5py.Dataset, h5py.Dataset | None], nr: int, nc: int,
                   frf_ds: h5py.Dataset) -> tuple[list[DOF], list[DOF]]:
        """Response and reference DOFs for an ``nr × nc`` FRF matrix."""
        first, second = found
        a = self.dof_list(first)
        shape = f"{self.label(frf_ds)} has {nr} response(s) × {nc} reference(s)"
        if second is not None:
            b = self.dof_list(second)
            if (len(a), len(b)) != (nr, nc):
                raise InputError(f"DOF count mismatch: {self.label(first)} has {len(a)} and {self.label(second)} "
                                 f"{len(b)} names, but {shape}", self.path)
            return a, b
        if len(a) == nr == nc:
            return a, list(a)
        if nr == nc == 1 and len(a) == 2:
            return [a[0]], [a[1]]
        extra = "" if nr == nc else f" (give separate responses and references {self.item}s)"
        raise InputError(f"DOF count mismatch: {self.label(first)} has {len(a)} names, but {shape}{extra}",
                         self.path)

    def fold_signs(self, values: np.ndarray, responses: list[DOF], references: list[DOF],
                   held: Sequence[DOF] | None = None) -> tuple[np.ndarray, list[DOF], list[DOF]]:
        """Store FRFs measured along a negative axis under the positive DOF (sign flipped); the notice names
        those of ``held`` (default: these DOFs; a selective read gives the file's, as the whole read says)."""
        neg = [d.name for d in (held if held is not None else (*responses, *references)) if d.sign < 0]
        if neg:
            self.notices.append(f"{self.path}: negative direction(s) {', '.join(dict.fromkeys(neg))}: FRFs "
                                "sign-flipped and stored under the positive direction")
        if not any(d.sign < 0 for d in (*responses, *references)):
            return values, responses, references
        r_sign = np.array([d.sign for d in responses], dtype=float)
        c_sign = np.array([d.sign for d in references], dtype=float)
        values = values * (r_sign[None, :, None] * c_sign[None, None, :])
        return values, [d.positive() for d in responses], [d.positive() for d in references]

    # ------------------------------------------------------------------ metadata
    def meta(self, name: str, frf_ds: h5py.Dataset) -> Any:
        """Metadata ``name``: an attribute of the FRF dataset, its group or the root, else a one-value dataset."""
        for obj in (frf_ds, *self.near(frf_ds)):
            value = self.attr(obj, name)
            if value is not None:
                return value
        ds = self.lookup((name,), self.near(frf_ds))
        if ds is None:
            return None
        values = self.meta_values(ds)
        if len(values) != 1:
            raise InputError(f"{self.label(ds)} should hold one value, it holds {len(values)}", self.path)
        return values[0]

    def meta_values(self, ds: h5py.Dataset) -> list[Any]:
        """The values of a metadata dataset: its strings, or its numbers."""
        dt = self.dtype(ds)
        if h5py.check_string_dtype(dt) is not None or dt.kind == "S":
            return list(self.strings(ds))
        return list(self.numbers(ds).reshape(-1))

    def meta_text(self, name: str, frf_ds: h5py.Dataset) -> str | None:
        value = self.meta(name, frf_ds)
        if value is None:
            return None
        text = _as_text(value)
        if text is None:
            raise InputError(f"'{name}' given with {self.label(frf_ds)} is not text ({value!r})", self.path)
        return text

    def quantity(self, frf_ds: h5py.Dataset, given: str | None) -> str:
        said = self.meta_text("quantity", frf_ds)
        if said is None:
            if given is None:
                raise InputError(f"the file does not say whether {self.label(frf_ds)} holds receptance, mobility or "
                                 "accelerance: give --quantity (or a 'quantity' attribute)", self.path)
            return normalize_quantity(given, self.path, "--quantity: ")
        q = normalize_quantity(said, self.path, f"'quantity' of {self.label(frf_ds)}: ")
        if given is not None and normalize_quantity(given, self.path, "--quantity: ") != q:
            raise InputError(f"the file says {self.label(frf_ds)} holds {q}, but --quantity says {given}: drop the "
                             "option or correct the file", self.path)
        return q

    def units(self, frf_ds: h5py.Dataset, quantity: str) -> Units:
        """File units from ``response_unit`` / ``force_unit`` or ``units`` metadata; SI when absent."""
        response, force = self.meta_text("response_unit", frf_ds), self.meta_text("force_unit", frf_ds)
        combined = self.meta_text("units", frf_ds)
        if combined is not None and response is None and force is None:
            try:
                response, force = split_units(combined)
            except ValueError as exc:  # AmbiguousUnitError too
                raise InputError(f"'units' of {self.label(frf_ds)}: {exc} (e.g. in/lbf, m/s^2/N)", self.path) from None
        si = SI_RESPONSE[quantity]
        if response is None and force is None:
            self.notices.append(f"{self.path}: no unit given with {self.label(frf_ds)}: SI assumed ({si}/N)")
            return make_units(si, "N", quantity)
        if response is None or force is None:
            self.notices.append(f"{self.path}: only one unit given with {self.label(frf_ds)}: "
                                f"{'response ' + si if response is None else 'force N'} assumed for the other")
        units = self.make_units(response or si, force or "N", quantity, f"units of {self.label(frf_ds)}")
        self.note_unknown(units, response or si, force or "N", quantity)
        return self.rotation_units(units, self.meta_text("angle_unit", frf_ds), self.meta_text("moment_unit", frf_ds))

    def note_unknown(self, units: Units, response: str, force: str, quantity: str) -> None:
        """A notice when the file's units are not recognised (the values are then used as they are)."""
        if not units.known:
            self.notices.append(f"{self.path}: units {response} / {force} not recognised for {quantity}: values used "
                                "as they are, not converted to SI")

    def rotation_units(self, units: Units, angle: str | None, moment: str | None) -> Units:
        """``units`` with the file's angle and moment units (radian and force × length when not given)."""
        for label, kind, name in ((angle, "angle", "angle_unit"), (moment, "moment", "moment_unit")):
            if label is None:
                continue
            try:
                m = parse_unit(label)
            except AmbiguousUnitError as exc:
                raise InputError(f"'{name}': {exc}", self.path) from None
            if m is None or m.kind != kind:
                raise InputError(f"'{name}' {label!r} is not {'an angle' if kind == 'angle' else 'a moment'} unit "
                                 f"frfid knows (e.g. {'rad, deg' if kind == 'angle' else 'N*m, lbf*in'})", self.path)
        return replace(units, angle=angle or "rad", moment=moment or "")

    def make_units(self, response: str, force: str, quantity: str, where: str) -> Units:
        """:func:`frfid.units.make_units`, an ambiguous label (``mn``: mN or MN) refused naming ``where``."""
        try:
            return make_units(response, force, quantity)
        except AmbiguousUnitError as exc:
            raise InputError(f"{where}: {exc}", self.path) from None

    def averages(self, frf_ds: h5py.Dataset) -> int | None:
        value = self.meta("averages", frf_ds)
        if value is None:
            return None
        try:
            n = float(np.asarray(value).reshape(-1)[0])
        except (TypeError, ValueError, IndexError):
            n = float("nan")
        if not (np.isfinite(n) and n >= 1 and n == int(n)):
            raise InputError(f"'averages' given with {self.label(frf_ds)} is not a positive integer ({value!r})",
                             self.path)
        return int(n)

    # ------------------------------------------------------------------ the pipeline
    def read(self, *, quantity: str | None = None, frf: str | None = None, freq: str | None = None,
             dofs: str | None = None, select: Sequence[DOF | str] | None = None) -> FRFData:
        """Find, decode and check everything; return SI FRFs (only those between the DOFs of ``select``, read by
        hyperslabs, when given and the FRFs are a 3-D array: :meth:`read_selected`)."""
        frf_ds = self.find_frf(frf)
        freq_ds = self.find_freq(freq, frf_ds)
        dof_ds = self.find_dofs(dofs, frf_ds)
        f = self.frequency(freq_ds)
        self.freq_label = f" (in {self.label(freq_ds)})"
        shape = self.logical_shape(frf_ds)
        if select is not None and len(shape) == 3 and f.size in (shape[0], shape[2]):
            return self.read_selected(f, frf_ds, dof_ds, select, quantity)
        raw = self.numbers(frf_ds)
        to_lines = self.frf_axes(raw.shape, f.size, frf_ds)
        values = to_lines(self.finite_or_nan(raw, frf_ds).astype(np.complex128, copy=False))
        if not np.iscomplexobj(raw):
            self.notices.append(f"{self.path}: {self.label(frf_ds)} is real-valued: imaginary parts taken as 0")
        responses, references = self.match_dofs(dof_ds, values.shape[1], values.shape[2], frf_ds)
        q = self.quantity(frf_ds, quantity)
        units = self.units(frf_ds, q)
        coherence = self.coherence(frf_ds, raw.shape, to_lines)
        values, responses, references = self.fold_signs(values, responses, references)
        window = self.window(self.meta_text("window", frf_ds), "'window' given with " + self.label(frf_ds))
        return replace(self.build(f, values, units, responses, references, q, coherence, self.averages(frf_ds)),
                       window=window[0], window_tau=window[1])

    def read_selected(self, f: np.ndarray, frf_ds: h5py.Dataset, dof_ds: tuple[h5py.Dataset, h5py.Dataset | None],
                      select: Sequence[DOF | str], quantity: str | None) -> FRFData:
        """:meth:`read` of the FRFs between the DOFs of ``select`` from a 3-D FRF array, one selected response's
        hyperslab at a time (memory for the selection, not the array): the same result as the whole read and
        :meth:`FRFData.select_dofs`, except that values outside the selection are not looked at."""
        shape = self.logical_shape(frf_ds)
        self.frf_axes(shape, f.size, frf_ds)  # its notices, as the whole read gives them
        lines_first = shape[0] == f.size
        nr, nc = (shape[1], shape[2]) if lines_first else (shape[0], shape[1])
        responses, references = self.match_dofs(dof_ds, nr, nc, frf_ds)
        rows, cols = self.selection(select, responses, references)
        held = [*responses, *references]
        raw = self.numbers_at(frf_ds, rows, cols, lines_first)
        values = self.finite_or_nan(raw, frf_ds).astype(np.complex128, copy=False)
        if not np.iscomplexobj(raw):
            self.notices.append(f"{self.path}: {self.label(frf_ds)} is real-valued: imaginary parts taken as 0")
        responses, references = [responses[i] for i in rows], [references[j] for j in cols]
        q = self.quantity(frf_ds, quantity)
        units = self.units(frf_ds, q)
        coherence = None
        coh_ds = self.lookup(COHERENCE_NAMES, self.near(frf_ds))
        if coh_ds is not None:
            if self.logical_shape(coh_ds) != shape:
                self.coherence(frf_ds, shape, lambda a: a)  # its error, as the whole read gives it
            coherence = self.numbers_at(coh_ds, rows, cols, lines_first)
            if np.iscomplexobj(coherence):
                raise InputError(f"{self.label(coh_ds)} is complex; coherence must be real", self.path)
        values, responses, references = self.fold_signs(values, responses, references, held)
        window = self.window(self.meta_text("window", frf_ds), "'window' given with " + self.label(frf_ds))
        return replace(self.build(f, values, units, responses, references, q, coherence, self.averages(frf_ds)),
                       window=window[0], window_tau=window[1])

    def window(self, text: str | None, where: str) -> tuple[str | None, float | None]:
        """The analysis window an attribute names (``hann``, ``flattop``, ``rect``, ``none``,
        ``exponential:TAU``; :mod:`frfid.windows`), or ``(None, None)``."""
        if text is None:
            return None, None
        try:
            return parse_window(text)
        except InputError as exc:
            raise InputError(f"{where}: {exc}", self.path) from None

    def finite_or_nan(self, values: np.ndarray, ds: h5py.Dataset) -> np.ndarray:
        """``values``, unless some are infinite (NaN marks an unmeasured pair and is fine)."""
        inf = np.isinf(values)
        if inf.any():
            where = tuple(int(i) for i in np.argwhere(inf)[0])
            raise InputError(f"{self.label(ds)} has {int(inf.sum())} infinite value(s) (first at index "
                             f"{list(where)}); mark unmeasured pairs with NaN", self.path)
        return values

    def coherence(self, frf_ds: h5py.Dataset, shape: tuple[int, ...],
                  to_lines: Callable[[np.ndarray], np.ndarray]) -> np.ndarray | None:
        ds = self.lookup(COHERENCE_NAMES, self.near(frf_ds))
        if ds is None:
            return None
        coh = self.numbers(ds)
        if np.iscomplexobj(coh):
            raise InputError(f"{self.label(ds)} is complex; coherence must be real", self.path)
        if coh.shape != shape:
            raise InputError(f"{self.label(ds)} has shape {_shape_text(coh.shape)}, but {self.label(frf_ds)} "
                             f"{_shape_text(shape)}", self.path)
        return to_lines(coh)

    def build(self, f: np.ndarray, file_values: np.ndarray, units: Units, responses: Sequence[DOF],
              references: Sequence[DOF], quantity: str, coherence: np.ndarray | None,
              averages: int | None, fmt: str | None = None) -> FRFData:
        """FRFData in SI from file-unit values (converted in place when ``file_values`` is a C-contiguous complex
        array of the reader's own: the HDF5 read, not a copy of it, which took the FRF array twice over)."""
        factor, problems = si_factors(units, responses, references, quantity)
        if problems:
            raise InputError(f"the units of entries at rotational DOFs ({', '.join(problems)}) are not recognised: "
                             "give 'angle_unit' (e.g. rad, deg) and 'moment_unit' (e.g. N*m, lbf*in) attributes",
                             self.path)
        if file_values.dtype == np.complex128 and file_values.flags.c_contiguous and file_values.flags.writeable:
            values = file_values
            values.real *= factor  # the same products as into a new array, without one
            values.imag *= factor
        else:
            values = np.empty(file_values.shape, dtype=np.complex128)
            values.real = file_values.real * factor
            values.imag = file_values.imag * factor
        return FRFData(f, values, tuple(responses), tuple(references), quantity, units, coherence, self.path,
                       fmt or self.format_name, self.notices, averages,
                       metadata=root_metadata(self.f, self.path, self.notices))

    # ------------------------------------------------------------------ frfid's own layout
    def read_layout(self, select: Sequence[DOF | str] | None = None) -> FRFData:
        """Read a file in frfid's layout (strict: every dataset and attribute where the layout puts it); only the
        FRFs between the DOFs of ``select`` when given (:meth:`numbers_at`)."""
        version = self.attr(self.f, "format_version")
        try:
            v = int(np.asarray(version).reshape(-1)[0])
        except (TypeError, ValueError, IndexError):
            raise InputError(f"frfid HDF5 file without a valid 'format_version' attribute ({version!r})",
                             self.path) from None
        if v > FORMAT_VERSION or v < 1:
            raise InputError(f"frfid HDF5 layout version {v}; this frfid reads version {FORMAT_VERSION}"
                             + (" (written by a newer frfid: upgrade)" if v > FORMAT_VERSION else ""), self.path)

        def required(name: str) -> h5py.Dataset:
            obj = self.get("/" + name)
            if not isinstance(obj, h5py.Dataset):
                raise InputError(f"frfid HDF5 file without the '{name}' dataset; {self.listing()}", self.path)
            return obj

        freq_ds, frf_ds = required("frequency"), required("frf")
        f = self.frequency(freq_ds)
        responses, references = self.dof_list(required("responses")), self.dof_list(required("references"))
        held = [*responses, *references]
        rows, cols = self.layout_selection(select, responses, references, frf_ds, f.size)
        values = self.finite_or_nan(self.numbers_at(frf_ds, rows, cols), frf_ds).astype(np.complex128, copy=False)
        if rows is not None:
            responses, references = [responses[i] for i in rows], [references[j] for j in cols]
        expected = (f.size, len(responses), len(references))
        if values.shape != expected:
            raise InputError(f"{self.label(frf_ds)} has shape {_shape_text(values.shape)}; the frequency, responses "
                             f"and references datasets call for {_shape_text(expected)}", self.path)
        attrs = {}
        for name in ("quantity", "response_unit", "force_unit"):
            attrs[name] = _attr_text(self.f, name, self.path)
            if attrs[name] is None:
                raise InputError(f"frfid HDF5 file without the root attribute '{name}'", self.path)
        q = normalize_quantity(attrs["quantity"] or "", self.path, "root attribute 'quantity': ")
        units = self.make_units(attrs["response_unit"] or "", attrs["force_unit"] or "", q, "root attribute units")
        units = self.rotation_units(units, _attr_text(self.f, "angle_unit", self.path),
                                    _attr_text(self.f, "moment_unit", self.path))
        self.note_unknown(units, attrs["response_unit"] or "", attrs["force_unit"] or "", q)
        coh_obj = self.get("/coherence")
        coherence = None
        if isinstance(coh_obj, h5py.Dataset):
            coherence = self.numbers_at(coh_obj, rows, cols) if rows is not None and coh_obj.shape == \
                tuple(frf_ds.shape) else self.numbers(coh_obj)
            if np.iscomplexobj(coherence) or coherence.shape != values.shape:
                raise InputError(f"{self.label(coh_obj)} must be real with the shape of 'frf' "
                                 f"{_shape_text(values.shape)}; it is {coherence.dtype} "
                                 f"{_shape_text(coherence.shape)}", self.path)
        variance = self.variance_layout(values.shape, rows, cols, tuple(frf_ds.shape))
        averages = self.averages_attr()
        values, responses, references = self.fold_signs(values, responses, references, held)
        window = self.window(_attr_text(self.f, "window", self.path), "root attribute 'window'")
        data = replace(self.build(f, values, units, responses, references, q, coherence, averages, "frfid-hdf5"),
                       window=window[0], window_tau=window[1])
        if variance is not None:
            factor, _ = si_factors(units, data.responses, data.references, q)
            data = replace(data, variance=variance * np.asarray(factor) ** 2, notices=list(data.notices))
        return data

    def variance_layout(self, shape: tuple[int, ...], rows: list[int] | None = None, cols: list[int] | None = None,
                        file_shape: tuple[int, ...] = ()) -> np.ndarray | None:
        """The optional ``/variance`` dataset: the entries' noise variances, real ≥ 0 (NaN: unknown), in the
        file's units squared, shaped like ``frf`` (its selected rows and columns)."""
        obj = self.get("/variance")
        if not isinstance(obj, h5py.Dataset):
            return None
        var = self.numbers_at(obj, rows, cols) if rows is not None and obj.shape == file_shape else self.numbers(obj)
        if np.iscomplexobj(var) or var.shape != shape:
            raise InputError(f"{self.label(obj)} must be real with the shape of 'frf' {_shape_text(shape)}; it is "
                             f"{var.dtype} {_shape_text(var.shape)}", self.path)
        return np.asarray(var, dtype=np.float64)

    def averages_attr(self) -> int | None:
        value = self.attr(self.f, "averages")
        if value is None:
            return None
        n = np.asarray(value).reshape(-1)
        if n.size != 1 or n.dtype.kind not in "iuf" or not n[0] >= 1 or n[0] != int(n[0]):
            raise InputError(f"root attribute 'averages' is not a positive integer ({value!r})", self.path)
        return int(n[0])
