"""What an HDF5 (or MATLAB v7.3) file says about the test: its root attributes, as text.

For traceability only (reports carry it under ``inputs``); nothing is computed from it.
"""

from __future__ import annotations

import os
from typing import Any

import h5py
import numpy as np

from frfid.errors import InputError
from frfid.io.h5common import H5_ERRORS, as_text
from frfid.io.h5guard import attribute

LAYOUT_ATTRIBUTES = frozenset({"format", "format_version", "quantity", "response_unit", "force_unit", "angle_unit",
                               "moment_unit", "averages", "window"})
"""Root attributes of frfid's own layout that the report states already (quantity, units, averages, window)."""

MAX_ATTRIBUTES = 100
"""Root attributes read at most (a file with thousands is not describing a test)."""

MAX_VALUE = 200
"""Characters kept of a value."""


def _value_text(value: Any) -> str | None:
    """A scalar text or number attribute as text; None for arrays, references and other kinds."""
    text = as_text(value)
    if text is not None:
        return " ".join(text.split())[:MAX_VALUE] or None
    arr = np.asarray(value)
    if arr.size != 1 or arr.dtype.kind not in "biuf":
        return None
    item = arr.reshape(-1)[0].item()
    return repr(item) if isinstance(item, float) else str(item)


def root_metadata(f: h5py.File, path: str | os.PathLike[str], notices: list[str]) -> dict[str, str]:
    """The root attributes that are one text or one number, as ``h5.NAME`` → text.

    frfid's own layout attributes (:data:`LAYOUT_ATTRIBUTES`) and MATLAB's bookkeeping (``MATLAB_*``) are left
    out; so are arrays. An attribute frfid cannot read safely is skipped with a notice (the FRFs do not depend on
    it).
    """
    out: dict[str, str] = {}
    try:
        names = list(f.attrs)
    except H5_ERRORS:
        notices.append("the file's root attributes could not be listed: no test metadata taken from them")
        return out
    for name in names[:MAX_ATTRIBUTES]:
        if name in LAYOUT_ATTRIBUTES or name.startswith("MATLAB_"):
            continue
        try:
            value = attribute(f, name, "'/'", path)
        except (InputError, *H5_ERRORS):
            notices.append(f"root attribute {name!r} skipped: not a plain text or number")
            continue
        text = _value_text(value)
        if text is not None:
            out[f"h5.{name}"] = text
    if len(names) > MAX_ATTRIBUTES:
        notices.append(f"{len(names)} root attributes: the first {MAX_ATTRIBUTES} read as test metadata")
    return out
