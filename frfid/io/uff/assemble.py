"""Reading a universal file: records assembled into one :class:`~frfid.frf.FRFData`."""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import replace

import numpy as np

from frfid.dof import DOF
from frfid.dofunits import dof_kind
from frfid.errors import InputError
from frfid.frf import GRID_RTOL, FRFData, check_quantity
from frfid.io.source import read_bytes
from frfid.io.uff.bridge import _block_bytes, _pyuff_parse, _PyuffFailure, _read_58
from frfid.io.uff.codes import COHERENCE_TYPE, FRF_TYPE, FUNCTION_TYPES, function_type_name
from frfid.io.uff.meta import uff_metadata
from frfid.io.uff.records import _Record, _record, _unit_system, _UnitSystem, _window
from frfid.io.uff.scan import _Block, _check_binary_header, _header58, _scan
from frfid.units import FRFUnit, Units, make_units, parse_frf_unit, parse_unit, response_unit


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
    step = float(np.median(np.diff(x0))) if x0.size > 1 else max(abs(float(x0[0])), 1.0)
    if x.size != x0.size or not np.allclose(x, x0, rtol=GRID_RTOL, atol=GRID_RTOL * step):
        raise InputError(f"dataset {rec.number} ({rec.pair}): frequency grid {_grid_text(x)} differs from dataset "
                         f"{first.number} ({_grid_text(x0)}); all records of a file must share one grid", path)


def _resolve_quantity(frfs: list[_Record], quantity: str | None, path: str, notices: list[str]) -> str:
    stated = [(r, r.spec_quantity or r.label_quantity) for r in frfs]
    known = [(r, q) for r, q in stated if q]
    for r, q in known:
        if q != known[0][1]:
            raise InputError(f"dataset {r.number} ({r.pair}) holds {q}, dataset {known[0][0].number} holds "
                             f"{known[0][1]}: one file must hold one quantity", path)
    file_q = known[0][1] if known and len(known) == len(frfs) else None
    if quantity is not None:
        if file_q and file_q != quantity:
            notices.append(f"the file says {file_q}; read as {quantity} as requested")
        return quantity
    if file_q is None:
        r = next(r for r, q in stated if not q)
        raise InputError(f"dataset {r.number} ({r.pair}) does not say whether it is receptance, mobility or "
                         f"accelerance (ordinate data type not 8/11/12 over force, unit label "
                         f"{r.resp_unit or 'NONE'!s}): give --quantity", path)
    if not frfs[0].spec_quantity:
        notices.append(f"quantity {file_q} taken from the unit labels ({frfs[0].resp_unit} over "
                       f"{frfs[0].force_unit}); the data type fields do not say")
    return file_q


def _resolve_units(frfs: list[_Record], quantity: str, notices: list[str],
                   path: str = "") -> tuple[Units, list[float]]:
    """The file's :class:`Units` and each record's factor to SI (all 1 when any record's units are unknown).

    Records between translational DOFs convert with their response and force units; a record at a rotational
    DOF has an angle response and/or a moment excitation (:mod:`frfid.dofunits`), checked against its DOFs.
    """
    rotational = [dof_kind(r.response) == "rotation" or dof_kind(r.reference) == "rotation" for r in frfs]
    per: list[Units | None] = []
    rot_units: dict[int, FRFUnit] = {}
    for k, (r, rot) in enumerate(zip(frfs, rotational, strict=True)):
        if not rot:
            per.append(make_units(r.resp_unit or "", r.force_unit or "", quantity)
                       if r.resp_unit and r.force_unit else None)
            continue
        per.append(None)
        fu = parse_frf_unit(r.resp_unit, r.force_unit) if r.resp_unit and r.force_unit else None
        if fu is not None:
            _check_kinds(r, fu, quantity, path)
            rot_units[k] = fu
    unknown = [r for k, (r, u) in enumerate(zip(frfs, per, strict=True))
               if (k not in rot_units) and (u is None or not u.known)]
    if unknown:
        r = unknown[0]
        label = f"{r.resp_unit or 'NONE'} over {r.force_unit or 'NONE'}"
        notices.append(f"units unknown (dataset {r.number}: {label}, no usable dataset 164"
                       f"{f'; {len(unknown)} records affected' if len(unknown) > 1 else ''}): values are left "
                       "as in the file, not converted to SI")
        return Units(r.resp_unit or "unknown", r.force_unit or "unknown", None, 1.0, False), [1.0] * len(frfs)
    units = [u for u in per if u is not None]
    if len({(u.response, u.force) for u in units}) > 1:
        names = sorted({f"{u.response} over {u.force}" for u in units})
        notices.append(f"records use different units ({'; '.join(names)}): each converted to SI; file units "
                       f"taken as {units[0].response} over {units[0].force}")
    file_units = units[0] if units else _units_from_rotational(list(rot_units.values()), quantity)
    file_units = _with_rotation_units(file_units, list(rot_units.values()))
    factors = [rot_units[k].to_si if k in rot_units else u.to_si  # type: ignore[union-attr]
               for k, u in enumerate(per)]
    return file_units, factors


def _check_kinds(r: _Record, fu: FRFUnit, quantity: str, path: str) -> None:
    """A rotational record's units must be an angle response at a rotation and a moment at a rotation."""
    want_r = "rotation" if dof_kind(r.response) == "rotation" else "translation"
    want_e = "rotation" if dof_kind(r.reference) == "rotation" else "translation"
    got_r, got_e = fu.dof_kinds
    if (got_r, got_e) != (want_r, want_e):
        what = {"translation": ("a length", "a force"), "rotation": ("an angle", "a moment")}
        raise InputError(f"dataset {r.number} ({r.pair}): units {fu.response} over {fu.excitation} do not fit its "
                         f"DOFs: the response at {r.response.name} must be {what[want_r][0]} and the excitation at "
                         f"{r.reference.name} {what[want_e][1]}", path)
    if fu.quantity != quantity:
        raise InputError(f"dataset {r.number} ({r.pair}): units {fu.response} over {fu.excitation} are "
                         f"{fu.quantity}, the file holds {quantity}", path)


def _units_from_rotational(units: list[FRFUnit], quantity: str) -> Units:
    """File units when every record involves a rotation: force and length from a moment (``lbf·in``)."""
    for fu in units:
        m = parse_unit(fu.excitation)
        if m is not None and m.kind == "moment":
            force, length = m.symbol_of("force"), m.symbol_of("length")
            if force and length:
                return make_units(response_unit(length, quantity), force, quantity)
    return Units("m", "N", "m", 1.0, True)


def _with_rotation_units(file_units: Units, units: list[FRFUnit]) -> Units:
    """Record the file's angle and moment units (the first rotational records'), for writing it back."""
    angle, moment = "rad", ""
    for fu in units:
        r = parse_unit(fu.response)
        if fu.response_kind == "angle" and r is not None and r.symbol_of("angle"):
            angle = r.symbol_of("angle") or "rad"
            break
    for fu in units:
        if fu.excitation_kind == "moment":
            derived = parse_unit(f"{file_units.force}*{file_units.length}") if file_units.length else None
            given = parse_unit(fu.excitation)
            if derived is None or given is None or derived.si != given.si:
                moment = fu.excitation
            break
    return replace(file_units, angle=angle, moment=moment)


def _assemble(frfs: list[_Record], cohs: list[_Record], path: str, notices: list[str]
              ) -> tuple[np.ndarray, tuple[DOF, ...], tuple[DOF, ...], np.ndarray | None]:
    responses = tuple(dict.fromkeys(r.response for r in frfs))
    references = tuple(dict.fromkeys(r.reference for r in frfs))
    rows = {d: i for i, d in enumerate(responses)}
    cols = {d: j for j, d in enumerate(references)}
    index = _pair_numbers(frfs, path, "response/reference pair {pair} appears again (first in dataset {first}; "
                                      "negative directions count as positive)")
    n = frfs[0].x.size
    values = np.full((n, len(responses), len(references)), np.nan, dtype=np.complex128)
    coherence = np.full(values.shape, np.nan) if cohs else None
    _pair_numbers(cohs, path, "coherence for {pair} appears again (first in dataset {first})")
    orphans = []
    for c in cohs:
        if (c.response, c.reference) not in index:
            orphans.append(c)
            continue
        coherence[:, rows[c.response], cols[c.reference]] = c.values  # type: ignore[index]
    if orphans:
        notices.append(f"ignored {len(orphans)} coherence record(s) without a matching FRF (e.g. dataset "
                       f"{orphans[0].number}, {orphans[0].pair})")
    if coherence is not None and np.isnan(coherence).all():
        coherence = None
    return values, responses, references, coherence


def _pair_numbers(records: list[_Record], path: str, again: str) -> dict[tuple[DOF, DOF], int]:
    """(response, reference) → dataset number of each record; a pair met twice is refused with ``again``
    (formatted with the ``pair`` and the ``first`` dataset that holds it), naming the second dataset."""
    index: dict[tuple[DOF, DOF], int] = {}
    for r in records:
        key = (r.response, r.reference)
        if key in index:
            raise InputError(f"dataset {r.number}: " + again.format(pair=r.pair, first=index[key]), path)
        index[key] = r.number
    return index


def _averages_of(frfs: list[_Record], notices: list[str]) -> int | None:
    found = {r.averages for r in frfs if r.averages}
    if not found:
        return None
    missing = any(r.averages is None for r in frfs)
    if len(found) > 1 or missing:
        notices.append(f"numbers of averages differ between records ({', '.join(map(str, sorted(found)))}"
                       f"{', not stated in some' if missing else ''}); using the smallest")
    return min(found)


def _read_raw(path: str) -> bytes:
    raw = read_bytes(path)
    if not raw or raw.isspace():  # isspace stops at the first other byte; strip() would copy the file
        raise InputError("file is empty", path)
    return raw


def read_uff(path: str | os.PathLike[str], *, quantity: str | None = None) -> FRFData:
    """Read FRFs (dataset 58 / 58b, function type 4) from a universal file.

    Parameters
    ----------
    path
        The file.
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"``; needed when the file does not say (ordinate
        data type and unit labels), overrides the file (with a notice) when it does.

    Returns
    -------
    FRFData
        Values in SI (m/N, m/s/N or m/s^2/N) when the file's units are known, else as in the file; frequency in
        Hz; negative directions folded to positive (values × sign(rsp)·sign(ref)); coherence (function type 6
        for the same pair) attached; other function types counted in ``function_types``.

    Raises
    ------
    InputError
        Naming the file and the dataset (1-based position in the file) for every problem: truncated file,
        non-numeric nodes/directions, missing data lines, non-finite values, differing grids, duplicate pairs,
        unknown quantity, or no FRF at all (saying what the file holds instead).
    """
    source = os.fspath(path)
    if quantity is not None:
        check_quantity(quantity, source)
    raw = _read_raw(source)
    blocks = _scan(raw, source)
    notices: list[str] = []
    if not any(b.type == 58 and b.func_type == FRF_TYPE for b in blocks):
        raise InputError(_describe_contents(blocks), source)
    systems = _unit_systems(raw, blocks, notices)
    frfs: list[_Record] = []
    cohs: list[_Record] = []
    function_types: Counter[str] = Counter()
    qualifiers: dict | None = None  # the dataset 1858 in force (it qualifies the 58s after it)
    id_lines: list[list[str]] = []
    for b in blocks:
        if b.type == 1858:
            qualifiers = _qualifiers(raw, b, notices)
            continue
        if b.type != 58:
            continue
        function_types[function_type_name(b.func_type)] += 1
        if b.func_type not in (FRF_TYPE, COHERENCE_TYPE):
            continue
        hdr = _header58(b, source)
        if b.binary:
            _check_binary_header(b, source)
        dset = _read_58(raw, b, source, notices)
        rec = _record(dset, b, hdr, source, _system_for(b, systems), notices)
        rec.window, rec.window_tau = _window(hdr.id_lines, qualifiers, b.number, notices)
        if qualifiers is not None and int(qualifiers.get("measurement_run", 0) or 0) > 0:
            rec.run = int(qualifiers["measurement_run"])
        (frfs if b.func_type == FRF_TYPE else cohs).append(rec)
        if b.func_type == FRF_TYPE:
            id_lines.append(hdr.id_lines)
    for r in sorted(frfs[1:] + cohs, key=lambda r: r.number):
        _check_grid(r, frfs[0], source)
    _note_ignored(blocks, function_types, frfs, notices)
    q = _resolve_quantity(frfs, quantity, source, notices)
    units, factors = _resolve_units(frfs, q, notices, source)
    runs = _runs(frfs, source)
    first = [frfs[i] for i in runs[0]] if runs else frfs
    values, responses, references, coherence = _assemble(first, _first_of_runs(cohs), source, notices)
    rows = {d: i for i, d in enumerate(responses)}
    cols = {d: j for j, d in enumerate(references)}
    records = None
    if runs:  # repeated runs of every pair: each run's FRFs kept, their mean as the FRFs
        records = np.full((len(runs), *values.shape), np.nan, dtype=np.complex128)
        for k, run in enumerate(runs):
            for i in run:
                r = frfs[i]
                records[k, :, rows[r.response], cols[r.reference]] = r.values * (r.sign * factors[i])
        if np.array_equal(records[1:], np.broadcast_to(records[:1], records[1:].shape), equal_nan=True):
            again = frfs[runs[1][0]]
            raise InputError(f"dataset {again.number}: response/reference pair {again.pair} appears again with the "
                             f"same values, as every pair does (first in dataset {frfs[runs[0][0]].number}): the "
                             "records were written twice, not measured again", source)
        values = records.mean(axis=0)
        notices.append(f"{len(runs)} repeated runs of every response/reference pair: their mean is used, their "
                       "scatter gives the noise")
    else:
        for r, factor in zip(frfs, factors, strict=True):
            values[:, rows[r.response], cols[r.reference]] = r.values * (r.sign * factor)
    window, tau = _window_of(frfs, notices)
    binary = {r.binary for r in frfs}
    if len(binary) > 1:
        notices.append("the file mixes ASCII 58 and binary 58b records")
    if any(r.scalar_node0 for r in frfs):
        notices.append("node 0 with direction 0 (scalar, unnamed point) in record 6: DOF named 0S")
    return FRFData(frfs[0].x, values, responses, references, q, units, coherence, source,
                   "uff58b" if True in binary else "uff58", notices, _averages_of(frfs, notices),
                   dict(function_types), window=window, window_tau=tau, records=records,
                   metadata=uff_metadata(raw, blocks, id_lines))


def _qualifiers(raw: bytes, block: _Block, notices: list[str]) -> dict | None:
    """A dataset 1858 (the qualifiers of the datasets 58 after it: window, measurement run), or None when it
    cannot be read (a notice says so)."""
    try:
        return _pyuff_parse(block, _block_bytes(raw, block))
    except _PyuffFailure as failure:
        notices.append(f"dataset {block.number} (1858, qualifiers) could not be read and was ignored: {failure}")
        return None


def _window_of(frfs: list[_Record], notices: list[str]) -> tuple[str | None, float | None]:
    """The window every FRF record states, or None (with a notice when records disagree)."""
    found = {(r.window, r.window_tau) for r in frfs}
    if len(found) == 1:
        return found.pop()
    named = sorted({w for w, _ in found if w})
    notices.append(f"the records state different analysis windows ({', '.join(named) or 'some none'}): the window "
                   "is taken as unknown")
    return None, None


def _runs(frfs: list[_Record], path: str) -> list[list[int]]:
    """Indices of the FRF records of each repeated run when every pair appears the same number of times (twice or
    more) — grouped by dataset 1858's run number where every record has one, else by order of appearance —;
    ``[]`` when every pair appears once. A pair met more often than others is refused."""
    count = Counter((r.response, r.reference) for r in frfs)
    if max(count.values()) == 1:
        return []
    if len(set(count.values())) != 1:
        pair, n = max(count.items(), key=lambda kv: kv[1])
        first = next(r for r in frfs if (r.response, r.reference) == pair)
        again = [r for r in frfs if (r.response, r.reference) == pair][1]
        raise InputError(f"dataset {again.number}: response/reference pair {first.pair} appears again (first in "
                         f"dataset {first.number}; {n} times, other pairs fewer: not a set of repeated runs; "
                         "negative directions count as positive)", path)
    if all(r.run is not None for r in frfs):
        keys = sorted({r.run for r in frfs})
        runs = [[i for i, r in enumerate(frfs) if r.run == k] for k in keys]
        if all(len(run) == len(count) for run in runs):
            return runs
    seen: Counter = Counter()
    by_order: dict[int, list[int]] = {}
    for i, r in enumerate(frfs):
        k = seen[(r.response, r.reference)]
        seen[(r.response, r.reference)] += 1
        by_order.setdefault(k, []).append(i)
    return [by_order[k] for k in sorted(by_order)]


def _first_of_runs(cohs: list[_Record]) -> list[_Record]:
    """The coherence records of the first run (a repeated file repeats them too)."""
    seen: set = set()
    out = []
    for c in cohs:
        if (c.response, c.reference) not in seen:
            seen.add((c.response, c.reference))
            out.append(c)
    return out


def _unit_systems(raw: bytes, blocks: list[_Block], notices: list[str]) -> list[_UnitSystem]:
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


GEOMETRY_TYPES = (15, 18, 2411, 2420)
"""UFF datasets that hold geometry (nodes, coordinate systems): read by :mod:`frfid.io.geometry_uff`."""


def _note_ignored(blocks: list[_Block], function_types: Counter[str], frfs: list[_Record],
                  notices: list[str]) -> None:
    skip = {function_type_name(FRF_TYPE), function_type_name(COHERENCE_TYPE)}
    for name, count in sorted(function_types.items()):
        if name not in skip:
            notices.append(f"ignored {count} dataset(s) 58 of function type {name}")
    geometry = Counter(b.type for b in blocks if b.type in GEOMETRY_TYPES)
    others = Counter(b.type for b in blocks if b.type not in (58, 164, 1858, *GEOMETRY_TYPES))
    if geometry:
        notices.append("geometry in dataset(s) " + ", ".join(str(t) for t in sorted(geometry)) + " (nodes and "
                       "coordinate systems: read by --geometry for virtual points, not part of the FRFs)")
    if others:
        notices.append("ignored dataset(s) " + ", ".join(f"{t}" + (f" ×{c}" if c > 1 else "")
                                                           for t, c in others.items()))
