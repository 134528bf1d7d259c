"""The headers of a universal file: every dataset's header checked into a record without its values.

:func:`scan_headers` is the first pass of :func:`frfid.io.uff.read_uff` and all of ``frfid info``'s default
reading: the datasets found in the file (:func:`frfid.io.uff.scan._scan`, which looks at the bytes a piece at a
time), each dataset 58's header parsed by pyuff (header only), dataset 164 (units) and 1858 (qualifiers) read,
and from them the DOFs, the pairs, the quantity, the units and their factors, the repeated runs and the frequency
grid — before any value is parsed. The second pass (:mod:`frfid.io.uff.assemble`) then parses only the datasets
a caller asks for, into arrays sized from this scan.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from frfid.dof import DOF
from frfid.errors import InputError
from frfid.frf import GRID_RTOL
from frfid.io.source import Raw
from frfid.io.uff.bridge import _block_bytes, _pyuff_parse, _PyuffFailure, _quiet, _read_58
from frfid.io.uff.codes import COHERENCE_TYPE, FRF_TYPE, FUNCTION_TYPES, function_type_name
from frfid.io.uff.records import _Record, _record_head, _unit_system, _UnitSystem, _window
from frfid.io.uff.scan import _Block, _check_binary_header, _header58, _scan


@dataclass
class UFFScan:
    """The headers of one universal file (:func:`scan_headers`).

    Attributes
    ----------
    raw
        The file's bytes (a memory map of a regular file).
    blocks
        Every dataset found, in file order.
    frfs, cohs
        The FRF (function type 4) and coherence (type 6) records, values not yet read.
    function_types
        Counts of the function types of the datasets 58.
    systems
        The datasets 164 (unit systems).
    notes
        Per dataset number, the notices its header gave; ``head``: notices before the first dataset.
    x
        The first FRF record's frequency lines from its header (Hz), or None for uneven spacing (they are data).
    """

    source: str
    raw: Raw
    blocks: list[_Block]
    frfs: list[_Record]
    cohs: list[_Record]
    function_types: Counter[str]
    systems: list[_UnitSystem]
    notes: dict[int, list[str]] = field(default_factory=dict)
    head: list[str] = field(default_factory=list)
    x: np.ndarray | None = None
    dicts: dict = field(default_factory=dict)
    """pyuff's header-only dicts by what frfid takes from them (:func:`header_dict`), for the values' pass."""

    def notices(self, values_notes: dict[int, list[str]] | None = None) -> list[str]:
        """The notices of the file in dataset order (each dataset's value notices first, as a one-pass read
        gives them)."""
        out = list(self.head)
        numbers = sorted(set(self.notes) | set(values_notes or {}))
        for n in numbers:
            out += (values_notes or {}).get(n, []) + self.notes.get(n, [])
        return out


def _describe_contents(blocks: list[_Block]) -> str:
    """What a file without FRFs holds, for the error message."""
    counted = Counter(str(b.type) + ("b" if b.binary else "") for b in blocks if b.type != 58)
    others = [t + (f" ×{c}" if c > 1 else "") for t, c in counted.items()]
    fifty8 = [b for b in blocks if b.type == 58]
    if not fifty8:
        return f"no dataset 58: the file holds dataset{'s' if len(others) > 1 else ''} {', '.join(others)}"
    counts = Counter(b.func_type for b in fifty8)
    n = len(fifty8)
    head = f"no FRF (dataset 58, function type 4): the file holds {n} dataset{'s' if n > 1 else ''} 58"
    if len(counts) == 1:
        t = next(iter(counts))
        text = f"{head} of function type {t} ({FUNCTION_TYPES.get(t, 'unknown')})"
    else:
        text = head + ": " + ", ".join(f"{c} of function type {t} ({FUNCTION_TYPES.get(t, 'unknown')})"
                                       for t, c in sorted(counts.items()))
    if others:
        text += f", and dataset{'s' if len(others) > 1 else ''} {', '.join(others)}"
    return text


def _grid_text(x: np.ndarray) -> str:
    if x.size > 1:
        return f"{x[0]:.6g}–{x[-1]:.6g} Hz, {x.size} lines"
    return f"{x[0]:.6g} Hz, 1 line" if x.size else "no lines"


def _check_grid(rec: _Record, first: _Record, path: str) -> None:
    x, x0 = rec.x, first.x
    if x is x0 or (x.shape == x0.shape and np.array_equal(x, x0)):  # nearly always: the same lines, bit for bit
        return
    step = float(np.median(np.diff(x0))) if x0.size > 1 else max(abs(float(x0[0])), 1.0)
    if x.size != x0.size or not np.allclose(x, x0, rtol=GRID_RTOL, atol=GRID_RTOL * step):
        raise InputError(f"dataset {rec.number} ({rec.pair}): frequency grid {_grid_text(x)} differs from dataset "
                         f"{first.number} ({_grid_text(x0)}); all records of a file must share one grid", path)


def header_dict(raw: Raw, block: _Block, path: str, seen: dict | None = None) -> dict:
    """pyuff's header-only dict of a dataset 58; a header pyuff cannot parse is parsed whole (pyuff's own error,
    as a one-pass read reports it).

    ``seen`` caches the dicts by what frfid takes from them — the type line's dataset field, record 6's function
    type and records 7-11 (header lines 9-13), which hold every field :func:`frfid.io.uff.records._record_head`
    reads (DOFs and ID lines come from frfid's own parse of the header, :func:`frfid.io.uff.scan._header58`): the
    datasets of one measurement share them, and pyuff's parse of each header was a third of a header scan. A
    cached dict is returned itself, not a copy: callers read it and never change it.
    """
    key = (block.binary, block.func_type, tuple(block.header[8:13]))
    if seen is not None and key in seen:
        return seen[key]  # shared by the datasets of this key: read it, never change it
    try:
        dset = _pyuff_parse(block, raw[block.start:block.data_start], header_only=True)
    except _PyuffFailure:
        return _read_58(raw, block, path, [])
    if seen is not None:
        seen[key] = dset
    return dset


def header_x(dset: dict, factor: float, seen: dict | None = None) -> np.ndarray | None:
    """Frequency lines (Hz) of an evenly spaced dataset from its header (start + k x step, as pyuff and
    :mod:`frfid.io.uff.values` compute them), None for uneven spacing; ``seen`` caches them by (start, step,
    points, unit factor), so that records on one grid share one array."""
    if dset.get("abscissa_spacing") != 1:
        return None
    key = (dset.get("abscissa_min"), dset.get("abscissa_inc"), dset.get("num_pts"), factor)
    if seen is not None:
        if key not in seen:
            seen[key] = header_x(dset, factor)
        return seen[key]
    with _quiet():
        x = dset["abscissa_min"] + np.arange(int(dset["num_pts"])) * dset["abscissa_inc"]
    x = np.asarray(x, dtype=np.float64)
    if not np.isfinite(x).all():
        return None  # a damaged start or step: the values' read reports it
    return x * factor if factor != 1.0 else x


def scan_headers(raw: Raw, source: str) -> UFFScan:
    """Every dataset's header of a universal file, checked; no value parsed.

    Raises
    ------
    InputError
        As :func:`frfid.io.uff.read_uff` for every problem a header shows (truncated file, bad record 6 or 7
        fields, unit labels, no FRF at all).
    """
    blocks = _scan(raw, source)
    if not any(b.type == 58 and b.func_type == FRF_TYPE for b in blocks):
        raise InputError(_describe_contents(blocks), source)
    scan = UFFScan(source, raw, blocks, [], [], Counter(), [])
    scan.systems = _unit_systems(raw, blocks, scan.head)
    qualifiers: dict | None = None  # the dataset 1858 in force (it qualifies the 58s after it)
    dicts = scan.dicts
    grids: dict = {}
    heads: dict = {}
    system = scan.systems[0] if scan.systems else None  # the one in force for every record when there is one
    counts: dict[int, int] = {}  # function type → datasets (named once each, after the loop)
    for b in blocks:
        if b.type == 1858:
            qualifiers = _qualifiers(raw, b, scan.notes.setdefault(b.number, []))
            continue
        if b.type != 58:
            continue
        counts[b.func_type] = counts.get(b.func_type, 0) + 1
        if b.func_type not in (FRF_TYPE, COHERENCE_TYPE):
            continue
        notes: list[str] = []  # kept only when a check said something (most datasets: nothing)
        hdr = _header58(b, source)
        if b.binary:
            _check_binary_header(b, source)
        dset = header_dict(raw, b, source, dicts)
        rec = _record_head(dset, b, hdr, source, _system_for(b, scan.systems) if len(scan.systems) > 1 else
                           system, notes, heads)
        rec.window, rec.window_tau = _window(hdr.id_lines, qualifiers, b.number, notes)
        if qualifiers is not None and int(qualifiers.get("measurement_run", 0) or 0) > 0:
            rec.run = int(qualifiers["measurement_run"])
        rec.x = header_x(dset, rec.x_factor, grids)  # type: ignore[assignment]
        (scan.frfs if b.func_type == FRF_TYPE else scan.cohs).append(rec)
        if notes:
            scan.notes[b.number] = notes
    for code, n in counts.items():
        scan.function_types[function_type_name(code)] += n
    _check_header_grids(scan, source)
    scan.x = scan.frfs[0].x
    return scan


def _check_header_grids(scan: UFFScan, source: str) -> None:
    """Every record's grid against the first FRF's, where both headers give it (even spacing); a record whose
    point count differs is refused whatever its spacing."""
    first = scan.frfs[0]
    for r in sorted(scan.frfs[1:] + scan.cohs, key=lambda r: r.number):
        if r.x is not None and first.x is not None:
            if r.x is not first.x:  # the same header grid: one array
                _check_grid(r, first, source)
        elif r.num_pts != first.num_pts:
            raise InputError(f"dataset {r.number} ({r.pair}): {r.num_pts} frequency lines, dataset {first.number} "
                             f"{first.num_pts}; all records of a file must share one grid", source)


def _qualifiers(raw: Raw, block: _Block, notices: list[str]) -> dict | None:
    """A dataset 1858 (the qualifiers of the datasets 58 after it: window, measurement run), or None when it
    cannot be read (a notice says so)."""
    try:
        return _pyuff_parse(block, _block_bytes(raw, block))
    except _PyuffFailure as failure:
        notices.append(f"dataset {block.number} (1858, qualifiers) could not be read and was ignored: {failure}")
        return None


def _unit_systems(raw: Raw, blocks: list[_Block], notices: list[str]) -> list[_UnitSystem]:
    systems = []
    for b in blocks:
        if b.type != 164:
            continue
        try:
            dset = _pyuff_parse(b, _block_bytes(raw, b))
        except _PyuffFailure as failure:
            notices.append(f"dataset {b.number} (164, units) could not be read and was ignored: {failure}")
            continue
        systems.append(_unit_system(dset, b.number))
    return systems


def _system_for(block: _Block, systems: list[_UnitSystem]) -> _UnitSystem | None:
    """The dataset 164 in force for a record: the last one before it, else the first in the file."""
    before = [s for s in systems if s.number < block.number]
    return before[-1] if before else (systems[0] if systems else None)


def pair_layout(records: list[_Record], dofs: set[DOF] | None) -> tuple[tuple[DOF, ...], tuple[DOF, ...]]:
    """Responses and references (file order) of the records whose DOFs are both in ``dofs`` (all: None)."""
    keep = [r for r in records if dofs is None or (r.response in dofs and r.reference in dofs)]
    return tuple(dict.fromkeys(r.response for r in keep)), tuple(dict.fromkeys(r.reference for r in keep))
