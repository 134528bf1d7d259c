"""Writing FRFs as UFF dataset 58 / 58b through pyuff."""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pyuff

from frfid import __version__
from frfid.dof import DOF
from frfid.dofunits import dof_kind, excitation_label, response_label
from frfid.errors import InputError
from frfid.frf import GRID_RTOL, FRFData
from frfid.io.output import commit, file_factors
from frfid.io.uff.bridge import _pyuff_message
from frfid.io.uff.codes import (
    _CANONICAL_FORCES,
    _CANONICAL_LENGTHS,
    _CONTROL,
    _RESPONSE_LABEL,
    _UNIT_CODES,
    COHERENCE_TYPE,
    FRF_TYPE,
    QUANTITY_SPEC,
)
from frfid.io.uff.records import _match_unit
from frfid.units import FORCE_TO_N, LENGTH_TO_M, Units, force_factor


def _is_even(f: np.ndarray) -> bool:
    if f.size < 3:
        return True
    d = np.diff(f)
    step = (f[-1] - f[0]) / (f.size - 1)
    tol = 1e-9 * abs(step) + 8 * np.finfo(float).eps * float(np.max(np.abs(f)))
    return bool(np.all(np.abs(d - step) <= tol))


def _e13(v: np.ndarray | float) -> np.ndarray:
    """Values as UFF's E13.5 abscissa fields store them (6 significant digits)."""
    return np.asarray([float(f"{x:13.5e}") for x in np.atleast_1d(v)])


def _check_grid_representable(f: np.ndarray, even: bool, binary: bool, path: str) -> None:
    """Raise if UFF's 6-digit abscissa fields cannot carry the grid within :data:`GRID_RTOL`."""
    if even:
        step = (f[-1] - f[0]) / (f.size - 1)
        start, inc = _e13(np.array([f[0], step]))
        back = start + np.arange(f.size) * inc
    elif binary:
        return
    else:
        back = _e13(f)
        if not np.all(np.diff(back) > 0):
            raise InputError("the uneven frequency grid has lines closer than UFF58 ASCII's 6 significant digits "
                             "can tell apart; write binary 58b", path)
    scale = np.maximum(np.abs(f), abs(float(np.median(np.diff(f)))))
    if np.max(np.abs(back - f) / scale) > GRID_RTOL / 2:
        raise InputError("the frequency grid cannot be stored within UFF58's 6 significant digits for abscissa "
                         "start and step", path)


def _text_field(text: str, width: int) -> str:
    """Header text for a fixed-width field: no control characters (a newline would break the record)."""
    return _CONTROL.sub(" ", text)[:width]


MAX_NODE = 9_999_999_999
"""Largest node number record 6's I10 fields can hold."""
_MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")


def _date_line() -> str:
    """ID line 3 (by convention the date): ``SOURCE_DATE_EPOCH`` (UTC) when set, else ``NONE`` — never the
    current time, so converting the same data twice gives the same bytes."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    try:
        when = _dt.datetime.fromtimestamp(int(epoch), tz=_dt.UTC) if epoch else None
    except (ValueError, OverflowError, OSError):
        when = None
    if when is None:
        return "NONE"
    return f"{when.day:02d}-{_MONTHS[when.month - 1]}-{when.year % 100:02d} {when:%H:%M:%S}"


def _id_lines(data: FRFData, what: str, rsp: DOF, ref: DOF) -> dict[str, str]:
    return {"id1": _text_field(f"{what} {rsp.name}/{ref.name}", 80),
            "id2": _text_field(f"frfid {__version__} from {data.source}", 80),
            "id3": _date_line(),
            "id4": f"averages: {data.averages}" if data.averages else "NONE",
            "id5": _window_line(data)}


def _window_line(data: FRFData) -> str:
    """ID line 5: the analysis window when the data state one (``window: hann``, ``window: exponential:0.25``)."""
    if data.window is None:
        return "NONE"
    return f"window: {data.window}" + (f":{data.window_tau!r}" if data.window_tau is not None else "")


def _unit_labels(units: Units) -> tuple[str, str]:
    """Ordinate and denominator unit labels (20 characters each); unknown units keep the names they were read with."""
    resp, force = units.response, units.force
    if not units.known:
        resp = resp if resp and resp != "unknown" else "NONE"
        force = force if force and force != "unknown" else "NONE"
    return _text_field(resp, 20), _text_field(force, 20)


def _dataset_164(units: Units) -> dict[str, Any] | None:
    """A units dataset matching the file units when they have a length and force (none for ``g``)."""
    if not units.known or not units.length:
        return None
    lf, ff = LENGTH_TO_M.get(units.length), force_factor(units.force)
    if lf is None or ff is None:
        return None
    length = _match_unit(lf, LENGTH_TO_M, _CANONICAL_LENGTHS) or units.length
    force = _match_unit(ff, FORCE_TO_N, _CANONICAL_FORCES) or units.force
    code, description = _UNIT_CODES.get((length, force), (9, "USER_DEFINED"))
    return pyuff.prepare_164(units_code=code, units_description=description, temp_mode=1, length=1.0 / lf,
                             force=1.0 / ff, temp=1.0, temp_offset=273.15)


def _entry_labels(units: Units, rsp: DOF, ref: DOF, quantity: str) -> tuple[str, str]:
    """Unit labels of one entry: the file's own for translations, angle / moment at rotational DOFs."""
    if not units.known or (dof_kind(rsp) != "rotation" and dof_kind(ref) != "rotation"):
        return _unit_labels(units)
    resp = response_label(units, dof_kind(rsp), quantity) or "NONE"
    exc = excitation_label(units, dof_kind(ref)) or "NONE"
    return _text_field(resp.replace("·", "*"), 20), _text_field(exc.replace("·", "*"), 20)


def _frf_dataset(data: FRFData, values: np.ndarray, rsp: DOF, ref: DOF, common: dict[str, Any]) -> dict[str, Any]:
    resp_label, force_label = _entry_labels(data.units, rsp, ref, data.quantity)
    dset = pyuff.prepare_58(func_type=FRF_TYPE, data=np.ascontiguousarray(values, dtype=np.complex128),
                            ordinate_spec_data_type=QUANTITY_SPEC[data.quantity], ordinate_axis_units_lab=resp_label,
                            orddenom_spec_data_type=13, orddenom_axis_units_lab=force_label,
                            **_id_lines(data, data.quantity, rsp, ref), **common)
    dset.update(ordinate_axis_lab=_RESPONSE_LABEL[data.quantity], orddenom_axis_lab="Force",
                abscissa_axis_lab="Frequency")
    return dset


def _coherence_dataset(data: FRFData, values: np.ndarray, rsp: DOF, ref: DOF, common: dict[str, Any]
                       ) -> dict[str, Any]:
    dset = pyuff.prepare_58(func_type=COHERENCE_TYPE, data=np.ascontiguousarray(values, dtype=np.float64),
                            ordinate_spec_data_type=0, ordinate_axis_units_lab="NONE", orddenom_spec_data_type=0,
                            **_id_lines(data, "coherence", rsp, ref), **common)
    dset.update(ordinate_axis_lab="Coherence", abscissa_axis_lab="Frequency")
    return dset


def _datasets(data: FRFData, binary: bool, path: str) -> list[tuple[str, dict[str, Any]]]:
    """The datasets to write (file units), each with a name for messages."""
    f = data.frequency
    if f.size < 2:
        raise InputError("UFF58 (through pyuff) needs at least 2 frequency lines", path)
    even = _is_even(f)
    _check_grid_representable(f, even, binary, path)
    x = f[0] + np.arange(f.size) * ((f[-1] - f[0]) / (f.size - 1)) if even else f
    factors = np.broadcast_to(file_factors(data, data.units, path), (len(data.responses), len(data.references)))
    out: list[tuple[str, dict[str, Any]]] = []
    header = _dataset_164(data.units)
    if header is not None:
        out.append(("dataset 164 (units)", header))
    nan = np.isnan(data.values)
    coh = data.coherence
    for i, rsp in enumerate(data.responses):
        for j, ref in enumerate(data.references):
            if nan[:, i, j].all():
                continue
            pair = f"{rsp.name}/{ref.name}"
            for dof in (rsp, ref):
                if not 0 <= dof.node <= MAX_NODE:
                    raise InputError(f"node {dof.node} of {dof.name} does not fit UFF58's 10-digit node field "
                                     f"(record 6, I10: at most {MAX_NODE}); renumber the nodes or write HDF5",
                                     path)
            if nan[:, i, j].any():
                raise InputError(f"pair {pair} is NaN on some lines only; UFF58 cannot store missing lines", path)
            common = {"binary": int(binary), "x": np.asarray(x, dtype=np.float64), "abscissa_spacing": int(even),
                      "abscissa_spec_data_type": 18, "abscissa_axis_units_lab": "Hz", "rsp_node": int(rsp.node),
                      "rsp_dir": int(rsp.code), "ref_node": int(ref.node), "ref_dir": int(ref.code)}
            scale = 1.0 / factors[i, j] if data.units.known else 1.0
            out.append((f"the FRF {pair}", _frf_dataset(data, data.values[:, i, j] * scale, rsp, ref, common)))
            if coh is None or np.isnan(coh[:, i, j]).all():
                continue
            if np.isnan(coh[:, i, j]).any():
                raise InputError(f"coherence of pair {pair} is NaN on some lines only; UFF58 cannot store them", path)
            out.append((f"the coherence {pair}", _coherence_dataset(data, coh[:, i, j], rsp, ref, common)))
    if not any(name.startswith("the FRF") for name, _ in out):
        raise InputError("no measured response/reference pair to write (all NaN)", path)
    return out


def _write_sets(datasets: list[tuple[str, dict[str, Any]]], target: Path, path: str) -> None:
    """Write the datasets to ``target`` in order, each through pyuff on a scratch file then appended.

    pyuff re-reads the whole file after every dataset it writes (quadratic in the number of datasets); writing
    each to a scratch file keeps this linear. The scratch file is always removed.
    """
    fd, scratch_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    os.close(fd)
    scratch = Path(scratch_name)
    try:
        with target.open("ab") as out:
            for name, dset in datasets:
                scratch.write_bytes(b"")
                try:
                    pyuff.UFF(scratch_name).write_sets([dset], mode="add")
                except Exception as exc:  # pyuff raises bare Exception for every problem
                    raise InputError(f"pyuff cannot write {name}: {_pyuff_message(exc, True)}", path) from exc
                out.write(scratch.read_bytes())
    finally:
        with contextlib.suppress(FileNotFoundError):
            scratch.unlink()


def write_uff(data: FRFData, path: str | os.PathLike[str], *, binary: bool = False) -> None:
    """Write FRFs as UFF dataset 58 (ASCII) or 58b (binary), atomically.

    Every measured (non-NaN) response/reference pair becomes a function-type 4 record in the file units of
    ``data.units`` (values ÷ ``units.to_si``), with the quantity's ordinate data type (8 displacement,
    11 velocity, 12 acceleration) over force (13) and unit labels; coherence, where present, follows its FRF as
    a function-type 6 record. A dataset 164 (units) comes first when the units have a length and a force.
    Unknown units are written unchanged, labelled as they were read (or ``NONE``), so they stay unknown.

    Parameters
    ----------
    data
        The FRFs (SI inside).
    path
        Target file; replaced only when the whole file has been written.
    binary
        Binary 58b (IEEE doubles, exact) instead of ASCII (12 significant digits).

    Raises
    ------
    InputError
        If a pair is NaN on some lines only, the grid cannot be stored in UFF's 6-digit abscissa fields, or
        pyuff fails.
    """
    target = os.fspath(path)
    datasets = _datasets(data, binary, target)
    commit(target, lambda tmp: _write_sets(datasets, tmp, target))
