"""One dataset 58 checked into a record: abscissa, values, record 7, unit labels and dataset 164 units."""

from __future__ import annotations

import functools
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from frfid.dof import DOF
from frfid.errors import InputError
from frfid.frf import QUANTITIES, checked_coherence
from frfid.io.uff.codes import (
    _AVERAGES,
    _CANONICAL_FORCES,
    _CANONICAL_LENGTHS,
    _WINDOW,
    COHERENCE_TYPE,
    FORCE_SPECS,
    SPEC_NAMES,
    SPEC_QUANTITY,
    WINDOW_1858,
)
from frfid.io.uff.scan import _Block, _Header58
from frfid.units import (
    FORCE_TO_N,
    FREQUENCY_UNITS_KNOWN,
    LENGTH_TO_M,
    AmbiguousUnitError,
    force_factor,
    frequency_factor,
    parse_frf_unit,
    parse_response_unit,
    parse_unit,
    response_unit,
    split_frf_unit,
)
from frfid.windows import parse_window


def split_frf_unit_label(label: str) -> tuple[str, str] | None:
    """Split a combined FRF unit label into response and excitation units (:func:`frfid.units.split_frf_unit`).

    ``"(m/s^2)/N"`` → ``("m/s^2", "N")``, ``"in/lbf"`` → ``("in", "lbf")``, ``"g/N"``, ``"mm/s/N"``,
    ``"(1/N)*(m/s²)"`` → ``("m/s²", "N")``. Returns None when the label has no recognised force denominator.
    """
    return split_frf_unit(label)


def _label_units(hdr: _Header58) -> tuple[str | None, str | None]:
    """Response and force unit names from the ordinate / denominator unit labels (None where absent)."""
    ordinate, denominator = hdr.ordinate_units, hdr.denominator_units
    if ordinate:
        split = split_frf_unit_label(ordinate)
        if split and (denominator is None or _same_unit(denominator, split[1])):
            return split
    return ordinate, denominator


def _same_unit(a: str, b: str) -> bool:
    """The same unit (case-sensitive symbols: ``MN`` is not ``mN``), however it is written."""
    ma, mb = parse_unit(a), parse_unit(b)
    if ma is not None and mb is not None:
        return ma.dims == mb.dims and bool(np.isclose(ma.si, mb.si, rtol=1e-12, atol=0.0))
    return a.strip().replace(" ", "") == b.strip().replace(" ", "")


@dataclass(frozen=True)
class _UnitSystem:
    """A dataset 164: the file's length and force units (canonical names, None if not recognised)."""

    number: int
    length: str | None
    force: str | None
    description: str


def _match_unit(metres_or_newtons: float, table: dict[str, float], names: Iterable[str]) -> str | None:
    for name in names:
        if np.isclose(table[name], metres_or_newtons, rtol=1e-6, atol=0.0):
            return name
    return None


def _unit_system(dset: dict[str, Any], number: int) -> _UnitSystem:
    """From pyuff's dataset 164: factors convert file units to SI by *division* (1 m = factor file units)."""
    length = force = None
    lf, ff = dset.get("length"), dset.get("force")
    if isinstance(lf, float) and lf > 0:
        length = _match_unit(1.0 / lf, LENGTH_TO_M, _CANONICAL_LENGTHS)
    if isinstance(ff, float) and ff > 0:
        force = _match_unit(1.0 / ff, FORCE_TO_N, _CANONICAL_FORCES)
    return _UnitSystem(number, length, force, str(dset.get("units_description", "")).strip())


def _system_units(dset: dict[str, Any], hdr: _Header58, system: _UnitSystem | None
                  ) -> tuple[str | None, str | None]:
    """Response and force units implied by dataset 164 and the specific data types (translational DOFs only)."""
    if system is None:
        return None, None
    resp = force = None
    spec = int(dset.get("ordinate_spec_data_type", 0))
    if spec in SPEC_QUANTITY and 1 <= abs(hdr.rsp_dir) <= 3 and system.length:
        resp = response_unit(system.length, SPEC_QUANTITY[spec])
    if spec in SPEC_QUANTITY and 4 <= abs(hdr.rsp_dir) <= 6:  # a rotation: the standard's unit is the radian
        resp = response_unit("rad", SPEC_QUANTITY[spec])
    if int(dset.get("orddenom_spec_data_type", 0)) in FORCE_SPECS and 1 <= abs(hdr.ref_dir) <= 3:
        force = system.force
    if int(dset.get("orddenom_spec_data_type", 0)) in FORCE_SPECS and 4 <= abs(hdr.ref_dir) <= 6 and \
            system.force and system.length:  # a force at a rotational DOF is a moment: force x length
        force = f"{system.force}*{system.length}"
    return resp, force


@dataclass
class _Record:
    """One FRF or coherence dataset, checked and in file units."""

    number: int
    func_type: int
    response: DOF
    reference: DOF
    sign: int
    x: np.ndarray
    values: np.ndarray
    binary: bool
    spec_quantity: str | None = None
    label_quantity: str | None = None
    resp_unit: str | None = None
    force_unit: str | None = None
    averages: int | None = None
    scalar_node0: bool = False
    window: str | None = None
    window_tau: float | None = None
    run: int | None = None
    """Measurement run number (dataset 1858), when a file says."""
    num_pts: int = 0
    """Points record 7 announces (the frequency lines of the dataset)."""
    x_factor: float = 1.0
    """Abscissa unit to Hz (record 8's label)."""
    ord_type: int = 0
    """Record 7's ordinate data type (2, 4 real; 5, 6 complex)."""
    spacing: int = 1
    """Record 7's abscissa spacing (1 even, 0 uneven)."""
    id_lines: tuple[str, ...] = ()
    """Records 1-5 (ID lines 1-4 and the date line, pyuff's ``id1``-``id5``), as written."""

    @property
    def pair(self) -> str:
        return f"{self.response.name}/{self.reference.name}"


def _abscissa_factor(dset: dict[str, Any], number: int, path: str, hdr: _Header58, notices: list[str]) -> float:
    """Record 8's abscissa unit to Hz, checked from the header alone: the abscissa is a frequency (specific data
    type 0 or 18), an even abscissa's increment is > 0, the unit label is a frequency unit."""
    spec = int(dset.get("abscissa_spec_data_type", 0))
    if spec not in (0, 18):
        raise InputError(f"dataset {number}: abscissa is {SPEC_NAMES.get(spec, 'type ' + str(spec))} "
                         f"(specific data type {spec}), not frequency", path)
    n = dset.get("num_pts")
    if int(dset.get("abscissa_spacing", 1)) == 1 and isinstance(n, int) and n > 1 and \
            not float(dset.get("abscissa_inc", 0.0)) > 0:
        raise InputError(f"dataset {number}: even abscissa with increment {dset.get('abscissa_inc')} (must be > 0)",
                         path)
    label = hdr.abscissa_units
    if not label:
        return 1.0
    try:
        factor = frequency_factor(label)
    except AmbiguousUnitError as exc:
        raise InputError(f"dataset {number}: abscissa (record 8) {exc}", path) from None
    if factor is None:
        raise InputError(f"dataset {number}: abscissa unit {label!r} (record 8) is not a frequency unit frfid "
                         f"knows ({FREQUENCY_UNITS_KNOWN}); it is not read as Hz", path)
    if factor != 1.0:
        notices.append(f"dataset {number}: abscissa in {label} converted to Hz (× {factor:.10g})")
    return factor


def _check_abscissa(dset: dict[str, Any], number: int, path: str, factor: float) -> np.ndarray:
    """The frequency lines of a record in Hz (``factor``: :func:`_abscissa_factor`), checked: finite, >= 0,
    strictly increasing."""
    x = np.asarray(dset["x"], dtype=np.float64)
    if not np.all(np.isfinite(x)):
        raise InputError(f"dataset {number}: abscissa (frequency) values are not all finite", path)
    if x.size > 1 and not np.all(np.diff(x) > 0):
        i = int(np.argmin(np.diff(x) > 0))
        raise InputError(f"dataset {number}: abscissa values are not strictly increasing ({x[i]:g} then "
                         f"{x[i + 1]:g} at points {i + 1}, {i + 2})", path)
    if factor != 1.0:
        x = x * factor
    if x.size and x[0] < 0:
        raise InputError(f"dataset {number}: abscissa starts below 0 ({x[0]:g} Hz)", path)
    return x


_ORD_DATA_TYPES = {2: "real single", 4: "real double", 5: "complex single", 6: "complex double"}
"""Record 7, field 1: the ordinate data types pyuff (and the standard) know."""


def _check_record7(dset: dict[str, Any], number: int, path: str, with_data: bool = True) -> None:
    """Record 7 fields pyuff acts on without checking (it then returns a dataset without data)."""
    ord_type = dset.get("ord_data_type")
    if ord_type not in _ORD_DATA_TYPES:
        raise InputError(f"dataset {number}: record 7 (line 9): ordinate data type {ord_type!r} is not one of "
                         f"2, 4, 5, 6 ({', '.join(_ORD_DATA_TYPES.values())})", path)
    spacing = dset.get("abscissa_spacing")
    if spacing not in (0, 1):
        raise InputError(f"dataset {number}: record 7 (line 9): abscissa spacing {spacing!r} is not 0 (uneven) or "
                         "1 (even)", path)
    if not isinstance(dset.get("num_pts"), int) or dset["num_pts"] < 1:
        raise InputError(f"dataset {number}: record 7 (line 9): number of points {dset.get('num_pts')!r} is not a "
                         "positive integer", path)
    if with_data and ("data" not in dset or "x" not in dset or dset["data"] is None or dset["x"] is None):
        raise InputError(f"dataset {number}: pyuff found no data values", path)


def _check_values(dset: dict[str, Any], number: int, path: str) -> np.ndarray:
    """pyuff's data array, checked against the header's point count and for finite values."""
    _check_record7(dset, number, path)
    data = np.asarray(dset["data"])
    num_pts = int(dset.get("num_pts", -1))
    if data.ndim != 1 or data.size != num_pts:
        raise InputError(f"dataset {number}: the header (record 7) says {num_pts} points, the data hold "
                         f"{data.size} — data lines are missing or extra", path)
    if np.asarray(dset["x"]).size != data.size:
        raise InputError(f"dataset {number}: {np.asarray(dset['x']).size} abscissa values for {data.size} points",
                         path)
    bad = ~np.isfinite(data)
    if bad.any():
        i = int(np.argmax(bad))
        kind = "NaN" if np.isnan(data[i]) else "infinite"
        raise InputError(f"dataset {number}: non-finite value ({kind}) at point {i + 1} of {data.size}; UFF58 "
                         "cannot mark a missing value", path)
    return data


def _averages(id_lines: list[str]) -> int | None:
    if "av" not in "\n".join(id_lines).lower():  # every pattern holds "av": most records are passed over at once
        return None
    for line in id_lines:
        if "av" not in line.lower():
            continue
        for pattern in _AVERAGES:
            m = pattern.search(line)
            if m and int(m.group(1)) > 0:
                return int(m.group(1))
    return None


def _window(id_lines: list[str], qualifiers: dict[str, Any] | None, number: int,
            notices: list[str]) -> tuple[str | None, float | None]:
    """The analysis window of a record: dataset 1858's window type when one qualifies it, else an ID line's
    ``window: NAME`` (:data:`frfid.io.uff.codes._WINDOW`); ``(None, None)`` when neither says."""
    if qualifiers is not None:
        code = int(qualifiers.get("window_type", 0) or 0)
        name = WINDOW_1858.get(code)
        if name is not None and name != "exponential":
            return name, None
    for line in id_lines if "window" in "\n".join(id_lines).lower() else ():
        m = _WINDOW.search(line) if "window" in line.lower() else None
        if m:
            try:
                return parse_window(m.group(1))
            except InputError:
                notices.append(f"dataset {number}: window {m.group(1)!r} in an ID line is not one frfid knows "
                               "(hann, flattop, rect, exponential:TAU): taken as unknown")
                return None, None
    if qualifiers is not None and WINDOW_1858.get(int(qualifiers.get("window_type", 0) or 0)) == "exponential":
        notices.append(f"dataset {number}: exponential window (dataset 1858) without a time constant frfid can "
                       "read: taken as unknown; give --window exponential:TAU")
    return None, None


def _record_head(dset: dict[str, Any], block: _Block, hdr: _Header58, path: str, system: _UnitSystem | None,
                 notices: list[str], seen: dict | None = None) -> _Record:
    """A record from its header alone (``dset``: pyuff's header-only dict): DOFs, units, quantity, averages,
    abscissa unit; ``x`` and ``values`` empty until :func:`_record_values` fills them.

    ``seen`` caches, by records 7–11, the function type, the unit system and the kinds of the two directions
    (translation, rotation), what a record takes from them alone
    (data types, points, units, quantity) when their checks gave no notice: the datasets of one measurement share
    them, and each record then costs only its DOFs and ID lines (on 2,400 datasets, 33 of 35 µs a record were
    these checks, repeated).
    """
    key = (block.binary, block.func_type, tuple(block.header[8:13]), system, _dir_kind(hdr.rsp_dir),
           _dir_kind(hdr.ref_dir))
    template = seen.get(key) if seen is not None else None
    if template is not None:
        rec = object.__new__(_Record)  # a shallow copy (copy.copy took 10 µs a record)
        rec.__dict__.update(template.__dict__)
        rec.number = block.number
        rec.response, rec.reference, rec.sign = _pair(hdr.rsp_node, hdr.rsp_dir, hdr.ref_node, hdr.ref_dir)
        rec.averages, rec.id_lines = _averages(hdr.id_lines), tuple(hdr.id_lines)
        rec.scalar_node0 = (hdr.rsp_node == 0 and hdr.rsp_dir == 0) or (hdr.ref_node == 0 and hdr.ref_dir == 0)
        return rec
    before = len(notices)
    rec = _checked_head(dset, block, hdr, path, system, notices)
    if seen is not None and len(notices) == before and len(seen) < 1024:
        seen[key] = rec
    return rec


def _pair(rsp_node: int, rsp_dir: int, ref_node: int, ref_dir: int) -> tuple[DOF, DOF, int]:
    """(response, reference, sign) of record 6's fields: the DOFs along their positive directions and the sign
    their directions give the values."""
    rsp, rsp_sign = _positive(rsp_node, rsp_dir)
    ref, ref_sign = _positive(ref_node, ref_dir)
    return rsp, ref, rsp_sign * ref_sign


@functools.lru_cache(maxsize=8192)
def _positive(node: int, code: int) -> tuple[DOF, int]:
    """A UFF node and signed direction code as the DOF along the positive direction and the sign."""
    dof = DOF.from_uff(node, code)
    return dof.positive(), dof.sign


def _checked_head(dset: dict[str, Any], block: _Block, hdr: _Header58, path: str, system: _UnitSystem | None,
                  notices: list[str]) -> _Record:
    """:func:`_record_head` of a record whose records 7–11 were not seen before: every check made."""
    number = block.number
    if int(dset.get("type", -1)) != 58 or int(dset.get("func_type", -1)) != block.func_type:
        raise InputError(f"dataset {number}: pyuff read type {dset.get('type')} / function type "
                         f"{dset.get('func_type')}, the header says 58 / {block.func_type}", path)
    _check_record7(dset, number, path, with_data=False)
    factor = _abscissa_factor(dset, number, path, hdr, notices)
    rsp, ref = DOF.from_uff(hdr.rsp_node, hdr.rsp_dir), DOF.from_uff(hdr.ref_node, hdr.ref_dir)
    empty = np.empty(0)
    rec = _Record(number, block.func_type, rsp.positive(), ref.positive(), rsp.sign * ref.sign, empty, empty,
                  block.binary, averages=_averages(hdr.id_lines),
                  scalar_node0=(hdr.rsp_node == 0 and hdr.rsp_dir == 0) or (hdr.ref_node == 0 and hdr.ref_dir == 0),
                  num_pts=int(dset["num_pts"]), x_factor=factor, ord_type=int(dset["ord_data_type"]),
                  spacing=int(dset["abscissa_spacing"]), id_lines=tuple(hdr.id_lines))
    if block.func_type == COHERENCE_TYPE:
        return rec
    if dset.get("ord_data_type") in (2, 4):
        notices.append(f"dataset {number} ({rec.pair}): real FRF values (no phase); imaginary parts set to 0")
    try:
        _record_units(rec, dset, hdr, system, notices)
        for label in (rec.resp_unit, rec.force_unit):
            if label:
                parse_unit(label)
    except AmbiguousUnitError as exc:
        raise InputError(f"dataset {number} ({rec.pair}), unit labels (records 9, 10): {exc}", path) from None
    return rec


def _record_values(rec: _Record, dset: dict[str, Any], path: str) -> None:
    """Fill ``rec.x`` (Hz) and ``rec.values`` (file units) from pyuff's full dict of its dataset, checked."""
    values = _check_values(dset, rec.number, path)
    rec.x = _check_abscissa(dset, rec.number, path, rec.x_factor)
    rec.values = _coherence_values(values, rec.number, path) if rec.func_type == COHERENCE_TYPE else values


def _record_units(rec: _Record, dset: dict[str, Any], hdr: _Header58, system: _UnitSystem | None,
                  notices: list[str]) -> None:
    """Set the record's unit names and the quantity its data types / unit labels state.

    Unit labels come first (the spec gives them precedence); dataset 164 fills what they leave out.

    Notes
    -----
    Worked out once per distinct (labels, data types, direction kinds, unit system) (:func:`_units_of`): a file
    of 2,400 datasets has a handful of distinct ones, and parsing the unit labels of every dataset took a third of
    its header scan.
    """
    spec, den = int(dset.get("ordinate_spec_data_type", 0)), int(dset.get("orddenom_spec_data_type", 0))
    found = _units_of(hdr.ordinate_units, hdr.denominator_units, spec, den, _dir_kind(hdr.rsp_dir),
                      _dir_kind(hdr.ref_dir), system)
    rec.resp_unit, rec.force_unit, rec.spec_quantity, rec.label_quantity, differs = found
    if differs:
        notices.append(f"dataset {rec.number}: {differs}")


def _dir_kind(code: int) -> int:
    """1 for a translational direction code, 4 for a rotational one, 0 otherwise (what the units depend on)."""
    return 1 if 1 <= abs(code) <= 3 else 4 if 4 <= abs(code) <= 6 else 0


@functools.lru_cache(maxsize=256)
def _units_of(ordinate: str | None, denominator: str | None, spec: int, den: int, rsp_kind: int, ref_kind: int,
              system: _UnitSystem | None) -> tuple[str | None, str | None, str | None, str | None, str | None]:
    """(response unit, force unit, quantity from the data types, quantity from the labels, the label-differs
    notice without its dataset number) of a record with these header fields."""
    hdr = _Header58(0, rsp_kind, 0, ref_kind, None, ordinate, denominator, [])
    resp, force = _label_units(hdr)
    sys_resp, sys_force = _system_units({"ordinate_spec_data_type": spec, "orddenom_spec_data_type": den}, hdr,
                                        system)
    differs = None
    if system is not None and resp and sys_resp:
        label_length = _length_of(resp)
        if label_length and label_length != system.length:
            differs = (f"unit label {resp!r} differs from the unit system of dataset {system.number} ({sys_resp}); "
                       "the label was used")
    resp = resp or sys_resp
    force = force or sys_force
    force_known = force is not None and _excitation_factor(force) is not None
    spec_quantity = SPEC_QUANTITY[spec] if spec in SPEC_QUANTITY and (den in FORCE_SPECS or (den == 0 and
                                                                                                force_known)) else None
    label_quantity = _label_quantity(resp, force)
    if label_quantity is None and resp and force:  # an angle, or over a moment
        fu = parse_frf_unit(resp, force)
        label_quantity = fu.quantity if fu is not None else None
    return resp, force, spec_quantity, label_quantity, differs


def _excitation_factor(label: str) -> float | None:
    """SI factor of a force or moment label (None for anything else)."""
    m = parse_unit(label)
    return m.si if m is not None and m.kind in ("force", "moment") else None


def _length_of(unit: str) -> str | None:
    """Canonical length unit inside a response unit (``in`` for ``in/s^2``), None for ``g`` or unknown."""
    for q in QUANTITIES:
        parsed = parse_response_unit(unit, q)
        if parsed and parsed[1]:
            return _match_unit(LENGTH_TO_M[parsed[1]], LENGTH_TO_M, _CANONICAL_LENGTHS) or parsed[1]
    return None


def _label_quantity(resp: str | None, force: str | None) -> str | None:
    """The one quantity the unit names fit (e.g. ``g`` over ``N`` → accelerance), or None."""
    if not resp or not force or force_factor(force) is None:
        return None
    fits = [q for q in QUANTITIES if parse_response_unit(resp, q) is not None]
    return fits[0] if len(fits) == 1 else None


def _coherence_values(values: np.ndarray, number: int, path: str) -> np.ndarray:
    if np.iscomplexobj(values):
        if np.any(values.imag != 0):
            raise InputError(f"dataset {number}: coherence with non-zero imaginary parts", path)
        values = values.real
    return checked_coherence(values, path, f"dataset {number}: ")
