"""What the HDF5 and MATLAB v7.3 readers share: opening a file, h5py's errors, text attributes, the flavour.

:mod:`frfid.io.hdf5` (frfid's layout, generic named datasets) and :mod:`frfid.io.matlab` (MATLAB's conventions
on top of the generic reader) both use these; the choice between them is made in :func:`frfid.io.read` from
:func:`flavour`, so neither reader module imports the other's dispatch.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import h5py
import numpy as np

from frfid.errors import InputError
from frfid.io.h5guard import attribute, check_file, check_reach, object_name
from frfid.io.source import existing_file

FORMAT = "frfid-frf"
"""Value of the root attribute ``format`` that marks frfid's layout."""

H5_ERRORS: tuple[type[Exception], ...] = (OSError, KeyError, RuntimeError, TypeError, ValueError)
"""What h5py raises on damaged or unexpected files (caught only around h5py calls)."""

SKIP_GROUPS = ("#refs#", "#subsystem#")
"""MATLAB's internal groups (cell contents, class data): never variables."""


def open_hdf5(path: str | os.PathLike[str]) -> h5py.File:
    """Open an HDF5 (or MATLAB v7.3) file read-only; a missing, unreadable or non-HDF5 file is an InputError,
    and so is a file that points outside itself (:func:`frfid.io.h5guard.check_reach`)."""
    p = existing_file(path)
    check_file(p)  # damage the HDF5 library would hang or crash on
    try:
        f = h5py.File(p, "r", locking=False)
    except OSError as exc:
        raise InputError(f"not a readable HDF5 file ({reason(exc)})", path) from None
    try:
        check_reach(f, path)  # external links, external storage, virtual datasets: never followed
    except BaseException:
        f.close()
        raise
    return f


@contextlib.contextmanager
def damage_reported(what: str, path: str | os.PathLike[str],
                    describe: Callable[[BaseException], str] | None = None) -> Iterator[None]:
    """Damage the HDF5 library finds deeper than the guarded calls (an ``OSError`` or ``RuntimeError`` from h5py)
    becomes :class:`InputError` ``damaged {what} content: …`` naming the file; ``describe`` words the exception
    (default :func:`reason`)."""
    try:
        yield
    except (OSError, RuntimeError) as exc:
        raise InputError(f"damaged {what} content: {(describe or reason)(exc)}", path) from None


def reason(exc: BaseException) -> str:
    """The useful part of an h5py error message (the innermost parenthesis, when there is one)."""
    text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    m = re.search(r"\(([^()]+)\)\s*'?$", text)
    return m.group(1) if m else text


def as_text(value: Any) -> str | None:
    """An attribute or one-element value as ``str`` (None when it is not text)."""
    if isinstance(value, np.ndarray):
        if value.size != 1:
            return None
        value = value.reshape(-1)[0]
    if isinstance(value, bytes | np.bytes_):
        return bytes(value).decode("utf-8", errors="replace").rstrip("\x00")
    if isinstance(value, str):
        return value
    return None


def attr_text(obj: h5py.HLObject, name: str, path: str | os.PathLike[str]) -> str | None:
    """A text attribute as ``str`` (None when absent or not text)."""
    try:
        value = attribute(obj, name, f"'{object_name(obj)}'", path)
        if value is None:
            return None
    except H5_ERRORS as exc:
        raise InputError(f"damaged HDF5 attributes on '{object_name(obj)}': {reason(exc)}", path) from None
    return as_text(value)


def shape_text(shape: Sequence[int]) -> str:
    return "[" + ", ".join(str(s) for s in shape) + "]"


def looks_like_matlab(f: h5py.File) -> bool:
    """True when top-level objects carry ``MATLAB_class`` attributes (a .mat v7.3 file, header or not)."""
    try:
        return any("MATLAB_class" in f[name].attrs for name in f if name not in SKIP_GROUPS)
    except H5_ERRORS:
        return False


def flavour(f: h5py.File, path: str | os.PathLike[str]) -> str:
    """``"frfid"`` (frfid's layout), ``"matlab"`` (MATLAB_class attributes) or ``"generic"``."""
    if attr_text(f, "format", path) == FORMAT:
        return "frfid"
    return "matlab" if looks_like_matlab(f) else "generic"
