"""Reading a universal file: records assembled into one :class:`~frfid.frf.FRFData`."""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from frfid import resources
from frfid.dof import DOF, parse_dof
from frfid.dofunits import dof_kind
from frfid.errors import InputError
from frfid.frf import FRFData, FRFHeader, check_quantity, no_dof_message
from frfid.io.source import RELEASE_CHUNK, Raw, map_bytes, release
from frfid.io.uff.bridge import _read_58
from frfid.io.uff.codes import COHERENCE_TYPE, FRF_TYPE, function_type_name
from frfid.io.uff.headers import UFFScan, _check_grid, header_dict, scan_headers
from frfid.io.uff.meta import uff_metadata
from frfid.io.uff.records import _Record, _record_values
from frfid.io.uff.scan import _Block
from frfid.io.uff.unread import check_unread
from frfid.units import FRFUnit, Units, make_units, parse_frf_unit, parse_unit, response_unit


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


def _read_raw(path: str) -> Raw:
    raw = map_bytes(path)
    at = 0
    while at < len(raw):  # isspace stops at the first other byte; strip() would copy the file
        if not raw[at:at + RELEASE_CHUNK].isspace():
            return raw
        at += RELEASE_CHUNK
    raise InputError("file is empty", path)


def read_uff(path: str | os.PathLike[str], *, quantity: str | None = None,
             dofs: Sequence[DOF | str] | None = None) -> FRFData:
    """Read FRFs (dataset 58 / 58b, function type 4) from a universal file.

    Parameters
    ----------
    path
        The file.
    quantity
        ``"receptance"``, ``"mobility"`` or ``"accelerance"``; needed when the file does not say (ordinate
        data type and unit labels), overrides the file (with a notice) when it does.
    dofs
        Read only the datasets between these DOFs (default: all). The result equals reading everything and then
        :meth:`FRFData.select_dofs`: the quantity, units and notices are the whole file's (from every header).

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
        unknown quantity, or no FRF at all (saying what the file holds instead). A dataset outside ``dofs`` is
        checked too (:func:`frfid.io.uff.unread.check_unread`): a damaged one is refused as in a full read.

    Notes
    -----
    Two passes: the headers (:func:`frfid.io.uff.headers.scan_headers`) give the DOFs, pairs, units and grid, so
    the arrays are allocated once at their final size, and each dataset's values are parsed straight into them,
    the dataset's bytes released after it. The whole text is never held: a memory-mapped file's resident part is
    the dataset being parsed.
    """
    source = os.fspath(path)
    if quantity is not None:
        check_quantity(quantity, source)
    raw = _read_raw(source)
    scan = scan_headers(raw, source)
    return read_scanned(scan, quantity, dofs)


def _file_level(scan: UFFScan, quantity: str | None) -> tuple[str, Units, list[float], list[list[int]], list[str]]:
    """Quantity, units, each FRF record's factor to SI and the repeated runs, from the headers; their notices."""
    post: list[str] = []
    frfs = scan.frfs
    _note_ignored(scan.blocks, scan.function_types, frfs, post)
    q = _resolve_quantity(frfs, quantity, scan.source, post)
    units, factors = _resolve_units(frfs, q, post, scan.source)
    runs = _runs(frfs, scan.source)
    return q, units, factors, runs, post


def _layout(scan: UFFScan, first: list[_Record], dofs: Sequence[DOF | str] | None
            ) -> tuple[tuple[DOF, ...], tuple[DOF, ...]]:
    """Responses and references of the result: the file's (first appearance), restricted to ``dofs``."""
    responses = tuple(dict.fromkeys(r.response for r in first))
    references = tuple(dict.fromkeys(r.reference for r in first))
    held = tuple(dict.fromkeys((*responses, *references)))
    if dofs is None:
        return responses, references
    keep = {parse_dof(d) for d in dofs}
    responses = tuple(d for d in responses if d in keep)
    references = tuple(d for d in references if d in keep)
    if not responses or not references:
        raise InputError(no_dof_message(keep, held), scan.source)
    return responses, references


def read_scanned(scan: UFFScan, quantity: str | None = None, dofs: Sequence[DOF | str] | None = None) -> FRFData:
    """The values of a scanned universal file (:func:`read_uff`'s second pass), only those between ``dofs``."""
    source, frfs = scan.source, scan.frfs
    q, units, factors, runs, post = _file_level(scan, quantity)
    first = [frfs[i] for i in runs[0]] if runs else frfs
    responses, references = _layout(scan, first, dofs)
    rows = {d: i for i, d in enumerate(responses)}
    cols = {d: j for j, d in enumerate(references)}
    cohs, orphans = _checked_pairs(first, scan.cohs, source)
    n = first[0].num_pts
    _refuse_oversized(scan, n, len(responses), len(references), max(1, len(runs)), len(cohs) > len(orphans))
    stack = np.full((max(1, len(runs)), n, len(responses), len(references)), np.nan, dtype=np.complex128)
    coherence = np.full(stack.shape[1:], np.nan) if len(cohs) > len(orphans) else None
    run_of = {i: k for k, run in enumerate(runs) for i in run} if runs else {}
    vnotes: dict[int, list[str]] = {}
    grid = _parse_into(scan, frfs[0], vnotes)  # the frequency axis: the first FRF record's, always parsed
    for i, r in enumerate(frfs):
        if r.response not in rows or r.reference not in cols:
            check_unread(scan, r, vnotes)
            continue
        if r.values.size == 0:
            _parse_into(scan, r, vnotes)
            _check_grid(r, grid, source)
        stack[run_of.get(i, 0), :, rows[r.response], cols[r.reference]] = r.values * (r.sign * factors[i])
        r.values = np.empty(0)  # parsed into the stack: the record's copies go (576 abscissae of 100,000
        r.x = grid.x  # lines kept were 0.46 GB)
    for c in scan.cohs:
        if coherence is None or c not in cohs or c in orphans or c.response not in rows or c.reference not in cols:
            check_unread(scan, c, vnotes)  # not used (outside the DOFs, a later run's, or without its FRF)
            continue
        _parse_into(scan, c, vnotes)
        _check_grid(c, grid, source)
        coherence[:, rows[c.response], cols[c.reference]] = c.values
        c.values, c.x = np.empty(0), grid.x
    if orphans:
        post.append(f"ignored {len(orphans)} coherence record(s) without a matching FRF (e.g. dataset "
                    f"{orphans[0].number}, {orphans[0].pair})")
    values, records = _mean_of_runs(stack, runs, frfs, source, post)
    notices = scan.notices(vnotes) + post
    window, tau, binary = _record_facts(frfs, notices)
    return FRFData(grid.x, values, responses, references, q, units, coherence, source,
                   "uff58b" if True in binary else "uff58", notices, _averages_of(frfs, notices),
                   dict(scan.function_types), window=window, window_tau=tau, records=records,
                   metadata=uff_metadata(scan.raw, scan.blocks, [list(r.id_lines) for r in frfs]))


def _parse_into(scan: UFFScan, rec: _Record, vnotes: dict[int, list[str]]) -> _Record:
    """Parse one record's dataset (``rec.x``, ``rec.values``), then release its bytes."""
    block = scan.blocks[rec.number - 1]
    header = header_dict(scan.raw, block, scan.source, scan.dicts)  # the scan's (pyuff's parse of it: 0.3 ms)
    dset = _read_58(scan.raw, block, scan.source, vnotes.setdefault(rec.number, []), header)
    _record_values(rec, dset, scan.source)
    release(scan.raw, block.start, block.end)
    return rec


def _mean_of_runs(stack: np.ndarray, runs: list[list[int]], frfs: list[_Record], source: str,
                  post: list[str]) -> tuple[np.ndarray, np.ndarray | None]:
    """The FRFs (the runs' mean when the file repeats every pair) and the runs' records (None for one run)."""
    if not runs:
        return stack[0], None
    if np.array_equal(stack[1:], np.broadcast_to(stack[:1], stack[1:].shape), equal_nan=True):
        again = frfs[runs[1][0]]
        raise InputError(f"dataset {again.number}: response/reference pair {again.pair} appears again with the "
                         f"same values, as every pair does (first in dataset {frfs[runs[0][0]].number}): the "
                         "records were written twice, not measured again", source)
    post.append(f"{len(runs)} repeated runs of every response/reference pair: their mean is used, their "
                "scatter gives the noise")
    return stack.mean(axis=0), stack


def _refuse_oversized(scan: UFFScan, n: int, rows: int, cols: int, runs: int, coherence: bool) -> None:
    """Refuse, before parsing any value, FRF arrays that would not fit in the memory available
    (:data:`frfid.resources.READ_SHARE` of it; the file itself is never held whole)."""
    need = n * rows * cols * (16 * runs + (16 if runs > 1 else 0) + (8 if coherence else 0))
    limit = resources.read_limit()
    if limit is not None and need > limit:
        avail = resources.available_memory() or 0
        raise InputError(f"the FRFs of this file ({n} lines x {rows} x {cols} pairs) need {need / 1e9:.1f} GB, "
                         f"more than the {avail / 1e9:.1f} GB of memory available; read fewer DOFs or split "
                         "the file", scan.source)


def _checked_pairs(first: list[_Record], all_cohs: list[_Record], source: str) -> tuple[list[_Record],
                                                                                       list[_Record]]:
    """The first run's coherence records and those without a matching FRF, after checking that no FRF or
    coherence pair appears twice."""
    _pair_numbers(first, source, "response/reference pair {pair} appears again (first in dataset {first}; "
                                 "negative directions count as positive)")
    cohs = _first_of_runs(all_cohs)
    _pair_numbers(cohs, source, "coherence for {pair} appears again (first in dataset {first})")
    pairs = {(r.response, r.reference) for r in first}
    return cohs, [c for c in cohs if (c.response, c.reference) not in pairs]


def _record_facts(frfs: list[_Record], notices: list[str]) -> tuple[str | None, float | None, set[bool]]:
    """The window the FRF records state, and whether they are binary (58b), ASCII or both; notices for a file
    that mixes the two and for scalar (node 0) DOFs."""
    window, tau = _window_of(frfs, notices)
    binary = {r.binary for r in frfs}
    if len(binary) > 1:
        notices.append("the file mixes ASCII 58 and binary 58b records")
    if any(r.scalar_node0 for r in frfs):
        notices.append("node 0 with direction 0 (scalar, unnamed point) in record 6: DOF named 0S")
    return window, tau, binary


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


def header_of(scan: UFFScan, quantity: str | None = None) -> FRFHeader:
    """What the headers of a scanned universal file say (``frfid info``'s default), every dataset checked
    (:func:`frfid.io.uff.unread.check_unread`) but no value parsed, beyond the first FRF's abscissa when it is
    unevenly spaced (the frequency lines are then data)."""
    source, frfs = scan.source, scan.frfs
    q, units, _, runs, post = _file_level(scan, quantity)
    first = [frfs[i] for i in runs[0]] if runs else frfs
    responses, references = _layout(scan, first, None)
    cohs, orphans = _checked_pairs(first, scan.cohs, source)
    vnotes: dict[int, list[str]] = {}
    x = scan.x if scan.x is not None else _parse_into(scan, frfs[0], vnotes).x
    for r in [*frfs, *scan.cohs]:
        check_unread(scan, r, vnotes)
    measured = np.zeros((len(responses), len(references)), dtype=bool)
    rows = {d: i for i, d in enumerate(responses)}
    cols = {d: j for j, d in enumerate(references)}
    for r in first:
        measured[rows[r.response], cols[r.reference]] = True
    if orphans:
        post.append(f"ignored {len(orphans)} coherence record(s) without a matching FRF (e.g. dataset "
                    f"{orphans[0].number}, {orphans[0].pair})")
    if runs:
        post.append(f"{len(runs)} repeated runs of every response/reference pair: their mean is used, their "
                    "scatter gives the noise")
    notices = scan.notices(vnotes) + post
    window, tau, binary = _record_facts(frfs, notices)
    datasets = [{"number": r.number, "response": r.response.name, "reference": r.reference.name,
                 "function_type": r.func_type, "id_lines": list(r.id_lines)} for r in [*frfs, *scan.cohs]]
    return FRFHeader(np.asarray(x, dtype=np.float64), responses, references, measured, q, units,
                     len(cohs) > len(orphans), source, "uff58b" if True in binary else "uff58", notices,
                     _averages_of(frfs, notices), dict(scan.function_types), window, tau, max(1, len(runs)),
                     sorted(datasets, key=lambda d: d["number"]),
                     uff_metadata(scan.raw, scan.blocks, [list(r.id_lines) for r in frfs]))


def read_uff_header(path: str | os.PathLike[str], *, quantity: str | None = None) -> FRFHeader:
    """The header-only description of a universal file (:func:`header_of`), without parsing its values."""
    source = os.fspath(path)
    if quantity is not None:
        check_quantity(quantity, source)
    return header_of(scan_headers(_read_raw(source), source), quantity)
