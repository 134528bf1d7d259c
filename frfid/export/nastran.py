"""A Nastran bulk-data deck of the identified connections: CBUSH/PBUSH(T)/TABLED1, and DMIG for full joints.

What becomes which card:

- a connection to ground (one DOF) or between two DOFs of the same direction at two nodes (``--pair``, the
  entries of a diagonal ``--joint``): one ``CBUSH`` per connection (GA the first node, GB the second or blank
  for ground) with its own ``PBUSH``: the stiffness in ``Kc`` and the viscous damping in ``Bc`` (c = 1…6 for
  X, Y, Z, RX, RY, RZ) or, with structural damping, the loss factor in ``GE1`` (the element's; it has only the
  one stiffness). One element per connection keeps each direction's damping its own;
- frequency-dependent values (the report's bands, or the fractional model on a frequency grid): the same, plus
  a ``PBUSHT`` with the same PID pointing at ``TABLED1`` tables of K(f) and B(f) or GE(f) (actual values, not
  scale factors). The PBUSH holds the nominal values Nastran uses outside frequency response (normal modes):
  the whole-band estimate for bands, the model's value at the reference frequency for the fractional model;
- a full joint matrix (``--joint-matrix full``: couplings such as k_z,θ) or any connection a CBUSH cannot hold:
  ``DMIG`` matrices over the joint's grid components, symmetric (IFO = 6, each off-diagonal term once, TIN = 2):
  stiffness ``FRFIDK`` (for ``K2GG``) and viscous damping ``FRFIDB`` (for ``B2GG``), or with structural damping
  the loss stiffness ``FRFIDK4`` (for ``K4GG``). The element matrix is ``[[K, −K], [−K, K]]`` over (side a,
  side b) with ``K`` the joint's matrix on ``x_a − x_b``, as frfid fits it. A DMIG is frequency-independent: a
  full joint is exported from its whole-band estimate (``source="constant"``), its band values go to the table.

Notes
-----
**Why DMIG, not CBUSH or GENEL, for a full joint.** A CBUSH stiffness is diagonal in its element axes; the
joint's coupling k_z,θ (between a translation and a rotation) is not a diagonal term in any element system that
frfid could name from the test geometry. GENEL holds a flexibility or stiffness matrix too, but only as an
unconstrained element with its own conventions (UD/UI sets) that few engineers check; a DMIG stiffness/damping
pair is the usual way to add a measured matrix to a model, reads in every Nastran dialect and in pyNastran,
and needs two lines of case control (``K2GG = FRFIDK``, ``B2GG = FRFIDB``), stated in the header.

**Statuses.** A value whose report status is ``undetermined``, ``zero`` (consistent with 0) or ``negative`` is
left out (blank field or no matrix term) with a ``$ LEFT OUT`` comment giving its value, interval and why; a
``weak`` one, an unreliable interval, or a band value marked weakly determined is written with a ``$ WARNING``
comment. When nothing usable is left the export is refused (:class:`~frfid.errors.InputError`). A band that is
not estimated (too few lines, not determined, misfit) is not a table point.

**Orientation.** CID = 0 on every CBUSH: the element axes are the basic coordinate system (a blank CID would
take them from GA→GB and an orientation vector, which coincident or grounded test nodes do not define). The test
directions X…RZ are taken as the basic axes' components 1…6 of the GRID with the test node's number (or the one
``grid_map`` gives): the deck is for a model whose grids at the connections carry the test's node numbers and
axes; GRID cards are not written.

**Precision.** Small field (8 characters) when every real round-trips to 1e-9 in it, else large field (16;
≤ 5e-12 relative error); measured round-trip errors are in docs/exports.md.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from frfid import __version__
from frfid.dof import DIRECTIONS
from frfid.errors import InputError
from frfid.export.bulkdata import card, fits_small
from frfid.export.common import (
    LEFT_OUT,
    MATRIX_NAMES,
    MAX_ID,
    ascii_text,
    comment_lines,
    damping_dims,
    describe,
    flag_notes,
    fmt,
    grid_id,
)
from frfid.export.curves import POINTS_PER_OCTAVE, Curve, band_curve, choose_source, fractional_curve, log_grid
from frfid.export.dmig import dmig_cards
from frfid.export.report_input import Conn, Param, ReportInput, read_report
from frfid.units import UnitSystem, unit_system

DAMPING = ("viscous", "structural")
FIELDS = ("auto", "small", "large")


@dataclass(frozen=True)
class DeckOptions:
    """Options of :func:`nastran_deck` (see its parameters)."""

    units: str = "SI"
    damping: str | None = None
    source: str = "auto"
    eid_start: int | None = None
    pid_start: int | None = None
    tid_start: int | None = None
    grid_map: Mapping[int, int] = field(default_factory=dict)
    reference_frequency: float | None = None
    frequencies: tuple[float, float] | None = None
    points_per_octave: int = POINTS_PER_OCTAVE
    field: str = "auto"


@dataclass
class _Element:
    """One CBUSH to write: its connection, component, grids, values (target units) and comments."""

    conn: Conn
    component: int
    ga: int
    gb: int | None
    nominal: dict[str, float]
    """``K``, ``B``, ``GE`` → value (target units), the ones written."""
    tables: dict[str, tuple[list[float], list[float]]]
    """``K``, ``B``, ``GE`` → (frequencies Hz, values target units)."""
    comments: list[str]
    eid: int = 0
    pid: int = 0
    tids: dict[str, int] = field(default_factory=dict)


def nastran_deck(report: dict[str, Any] | ReportInput, **options: Any) -> str:
    """The Nastran bulk-data deck of a report's connections (text, newline-ended).

    Parameters
    ----------
    report
        The JSON report (``Run.to_dict()``, a parsed ``-o`` file) or :func:`~frfid.export.load_report`'s result.
    **options
        The deck's options (the fields of this module's options dataclass), below.

    Other Parameters
    ----------------
    units : str
        ``SI`` (N, m, s, rad), ``mm-t-s`` (N, mm, s) or ``in-lbf-s`` (lbf, in, s).
    damping : str | None
        ``viscous`` (B, N·s/m …) or ``structural`` (GE, loss factor); default the report model's own: viscous
        for kd and kdm (and their band values), structural for the hysteretic and fractional models.
    source : str
        ``auto``, ``constant``, ``bands`` or ``fractional`` (:func:`frfid.export.curves.choose_source`).
    eid_start, pid_start, tid_start : int | None
        First element, property and table ID, numbered on; default derived from the node numbers:
        EID = PID = 10·node + component of the connection's first DOF, table IDs 10·PID + 1 (K), 2 (B), 3 (GE).
    grid_map : Mapping[int, int]
        Test node → FE grid ID (default: the node number itself).
    reference_frequency : float | None
        Hz: where a constant viscous damping becomes a loss factor (GE = 2πf·d/k) and back, and where a
        fractional model's nominal PBUSH values are taken (default the geometric mean of its frequency range).
    frequencies, points_per_octave : tuple[float, float] | None, int
        The fractional model's grid (default its fit's range, 12 points per octave).
    field : str
        ``auto``, ``small`` or ``large``.

    Raises
    ------
    InputError
        Bad options, a report without usable values, IDs out of range or colliding (one line, names the file).
    """
    opts = DeckOptions(**options)
    rep = report if isinstance(report, ReportInput) else read_report(report)
    where = None if rep.source == "<report>" else rep.source
    try:
        system = unit_system(opts.units)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    if opts.field not in FIELDS:
        raise InputError(f"unknown field format {opts.field!r} (expected {', '.join(FIELDS)})")
    damping = opts.damping or ("structural" if rep.model in ("hysteretic", "fractional") else "viscous")
    if damping not in DAMPING:
        raise InputError(f"unknown damping {damping!r} (expected viscous or structural)")
    source = choose_source(rep, opts.source)
    elements, groups, skipped = _partition(rep)
    if groups and source != "constant":
        raise InputError(f"holds a full joint matrix ({', '.join(sorted(groups))}), which a DMIG holds only as a "
                         "constant: export it with --source constant (its band values go to --to csv/json)", where)
    built = [_element(rep, c, system, damping, source, opts) for c in elements]
    dmig = dmig_cards(rep, groups, system, damping, opts.grid_map, opts.reference_frequency) if groups else (
        "", [], 0)
    usable = [e for e in built if e.nominal or e.tables]
    if not usable and not dmig[2]:
        raise InputError("leaves nothing to export: every value is not determined, consistent with 0 or not "
                         "positive (see the report's warnings)", where)
    _number(usable, opts, where)
    reals = [v for e in usable for v in (*e.nominal.values(), *(y for t in e.tables.values() for y in (*t[0],
                                                                                                       *t[1])))]
    large = opts.field == "large" or bool(dmig[2]) or (opts.field == "auto" and not fits_small(reals))
    body = [_element_text(e, system, damping, large) for e in built]
    header = _header(rep, system, damping, source, large, opts, [*skipped, *dmig[1]], bool(dmig[2]))
    return ascii_text("".join([header, *body, dmig[0]]))


def _partition(rep: ReportInput) -> tuple[list[Conn], dict[str, list[Conn]], list[str]]:
    """CBUSH connections, DMIG groups (a full joint's entries, or one connection a CBUSH cannot hold), and
    comments on connections that cannot be written at all."""
    elements: list[Conn] = []
    groups: dict[str, list[Conn]] = {}
    skipped: list[str] = []
    for c in rep.conns:
        if any(not d.direction for d in c.dofs):
            skipped.append(f"LEFT OUT {c.name}: a scalar DOF has no Nastran component")
            continue
        if c.joint:
            groups.setdefault(c.joint, []).append(c)
        elif c.kind == "ground" or (c.kind == "pair" and c.dofs[0].direction == c.dofs[1].direction
                                    and c.dofs[0].node != c.dofs[1].node):
            elements.append(c)
        else:
            groups.setdefault(c.name, []).append(c)
    return elements, groups, skipped


def _element(rep: ReportInput, c: Conn, system: UnitSystem, damping: str, source: str,
             opts: DeckOptions) -> _Element:
    """The CBUSH of one connection: nominal values and (frequency-dependent sources) tables, with comments."""
    comp = DIRECTIONS.index(c.dofs[0].direction)
    ga = grid_id(c.dofs[0].node, opts.grid_map)
    gb = grid_id(c.dofs[1].node, opts.grid_map) if c.kind == "pair" else None
    el = _Element(c, comp, ga, gb, {}, {}, [f"---- {c.name} ({c.kind}; {' '.join(d.name for d in c.dofs)})"])
    if source == "constant":
        _constant_values(el, c, system, damping, opts.reference_frequency)
    else:
        _curve_values(el, rep, c, system, damping, source, opts)
    if not (el.nominal or el.tables):
        el.comments.append(f"LEFT OUT {c.name}: no value of it is usable (no card)")
    return el


def _constant_values(el: _Element, c: Conn, system: UnitSystem, damping: str, f_ref: float | None) -> None:
    """K and B (or GE) of a constant connection from its whole-band estimates."""
    p = c.params
    if "stiffness" not in p:
        raise InputError(f"connection {c.name} has no stiffness (model without one?)")
    k = p["stiffness"]
    c_name = f"K{el.component}"
    _value(el, "K", k, k.value * system.factor(k.dims), c_name, system)
    if "mass" in p:
        el.comments.append(f"WARNING {c.name}: its mass term {fmt(p['mass'].value)} kg (kdm model) is NOT in the "
                           "CBUSH (no mass field): add it to the model (e.g. a DMIG M2GG) or fit without it")
    if "loss_factor" in p:
        eta = p["loss_factor"]
        if damping == "structural":
            _value(el, "GE", eta, eta.value, "GE1 (the element's loss factor)", system)
        else:
            w = _need_reference(f_ref, c.name, "a loss factor as viscous damping")
            b_si = eta.value * k.value / w
            _value(el, "B", eta, b_si * system.factor(damping_dims(k.dims)),
                   f"B{el.component} = eta*k/(2 pi {fmt(f_ref or 0)} Hz) from", system, k)
        return
    d = p["damping"]
    if damping == "viscous":
        _value(el, "B", d, d.value * system.factor(d.dims), f"B{el.component}", system)
    else:
        w = _need_reference(f_ref, c.name, "viscous damping as a loss factor")
        _value(el, "GE", d, w * d.value / k.value, f"GE1 = 2 pi {fmt(f_ref or 0)} Hz * d/k from", system, k)


def _need_reference(f_ref: float | None, name: str, what: str) -> float:
    if f_ref is None or not (f_ref > 0 and math.isfinite(f_ref)):
        raise InputError(f"connection {name}: writing {what} needs a frequency: give --reference-frequency HZ")
    return 2.0 * math.pi * f_ref


def _value(el: _Element, card_key: str, p: Param, value: float, what: str, system: UnitSystem,
           also: Param | None = None) -> None:
    """Record one nominal value (or leave it out, saying why)."""
    for q in (p, also) if also is not None else (p,):
        if q.status in LEFT_OUT:
            el.comments.append(f"LEFT OUT {what}: {describe(q, system)}: " + "; ".join(q.notes or ("-",)))
            return
    el.nominal[card_key] = value
    el.comments.append(f"{what} = {fmt(value)} <- {describe(p, system)}")
    for q in (p, also) if also is not None else (p,):
        el.comments.extend(flag_notes(q))


def _curve_values(el: _Element, rep: ReportInput, c: Conn, system: UnitSystem, damping: str, source: str,
                  opts: DeckOptions) -> None:
    """Tables of K(f) and B(f) or GE(f), and the nominal values, from bands or the fractional model."""
    import numpy as np

    if source == "bands":
        if c.bands is None:
            el.comments.append(f"LEFT OUT {c.name}: no band values")
            return
        cv: Curve = band_curve(c)
    else:
        rng = opts.frequencies or tuple((rep.fractional or {})["frequency_range_hz"])
        cv = fractional_curve(rep, c, log_grid(float(rng[0]), float(rng[1]), opts.points_per_octave))
    k_dims = c.params["stiffness"].dims if "stiffness" in c.params else c.params["k0"].dims
    fk, fb = system.factor(k_dims), system.factor(damping_dims(k_dims))
    ok = cv.usable & np.isfinite(cv.storage) & np.isfinite(cv.loss)
    for s in sorted({s for s in cv.status if s.startswith("excluded")}):
        n = sum(1 for x in cv.status if x == s)
        el.comments.append(f"LEFT OUT {n} point(s), {s}")
    if source == "fractional":  # where the curve comes from: each parameter, its interval and status
        for key in ("k0", "k_inf", "tau", "alpha"):
            q = c.params[key]
            el.comments.append(f"model parameter {describe(q, system)}")
            el.comments.extend(flag_notes(q))
    weak = [f"{f:.4g}" for f, s in zip(cv.frequency, cv.status, strict=True) if s == "weakly_determined"]
    if weak and source == "bands":
        el.comments.append(f"WARNING weakly determined band values written at {', '.join(weak)} Hz")
    if any(s == "unreliable" for s in cv.status):
        el.comments.append(f"WARNING {c.name}: the model's intervals are not reliable: " + "; ".join(c.reasons))
    if int(ok.sum()) < 2:
        el.comments.append(f"LEFT OUT {c.name}: fewer than 2 usable frequencies for a table")
        return
    f = cv.frequency[ok]
    el.tables["K"] = (f.tolist(), (cv.storage[ok] * fk).tolist())
    if damping == "viscous":
        el.tables["B"] = (f.tolist(), (cv.damping[ok] * fb).tolist())
    else:
        el.tables["GE"] = (f.tolist(), cv.loss_factor[ok].tolist())
    el.comments.append(f"tables: {cv.source} {'band centres' if source == 'bands' else 'grid'} {fmt(f[0])}-"
                       f"{fmt(f[-1])} Hz, {f.size} points; K [{system.label(k_dims)}] = Re k(f)"
                       + (f", B [{system.label(damping_dims(k_dims))}] = Im k(f)/(2 pi f)" if damping == "viscous"
                          else ", GE = Im k(f)/Re k(f)") + "; outside that range Nastran extrapolates: do not use")
    _nominal_of_curve(el, rep, c, system, damping, source, opts, cv, f)


def _nominal_of_curve(el: _Element, rep: ReportInput, c: Conn, system: UnitSystem, damping: str, source: str,
                      opts: DeckOptions, cv: Curve, f: Any) -> None:
    """The PBUSH nominal values of a frequency-dependent connection (the whole-band estimate for bands, the
    model at the reference frequency for the fractional model)."""
    import numpy as np

    if source == "bands" and "stiffness" in c.params:
        saved = list(el.comments)
        _constant_values(el, c, system, damping, opts.reference_frequency
                         or float(np.sqrt(f[0] * f[-1])))
        el.comments[len(saved):] = [x.replace(" <- ", " (nominal, whole-band estimate) <- ")
                                    for x in el.comments[len(saved):]]
        return
    f_ref = opts.reference_frequency or float(np.sqrt(f[0] * f[-1]))
    one = fractional_curve(rep, c, np.array([f_ref]))
    k_dims = c.params["k0"].dims
    el.nominal["K"] = float(one.storage[0]) * system.factor(k_dims)
    if damping == "viscous":
        el.nominal["B"] = float(one.damping[0]) * system.factor(damping_dims(k_dims))
    else:
        el.nominal["GE"] = float(one.loss_factor[0])
    el.comments.append(f"nominal PBUSH values: the fractional model at {fmt(f_ref)} Hz: K{el.component} = "
                       f"{fmt(el.nominal['K'])}" + "".join(f", {key} = {fmt(el.nominal[key])}" for key in ("B", "GE")
                                                            if key in el.nominal))


def _number(elements: list[_Element], opts: DeckOptions, where: str | None) -> None:
    """Element, property and table IDs (see :func:`nastran_deck`); collisions and overflows refused."""
    for i, e in enumerate(elements):
        derived = 10 * e.conn.dofs[0].node + e.component
        e.eid = opts.eid_start + i if opts.eid_start is not None else derived
        e.pid = opts.pid_start + i if opts.pid_start is not None else (
            e.eid if opts.eid_start is None else derived)
    tid = opts.tid_start
    for e in elements:
        for j, key in enumerate(("K", "B", "GE"), start=1):
            if key in e.tables:
                e.tids[key] = tid if tid is not None else 10 * e.pid + j
                tid = tid + 1 if tid is not None else None
    for what, ids in (("element", [e.eid for e in elements]), ("property", [e.pid for e in elements]),
                      ("table", [t for e in elements for t in e.tids.values()])):
        if len(set(ids)) != len(ids):
            raise InputError(f"the {what} IDs derived from the node numbers collide: give --{what[0]}id-start N",
                             where)
        bad = [i for i in ids if not 0 < i <= MAX_ID]
        if bad:
            raise InputError(f"{what} ID {bad[0]} is not in 1..{MAX_ID}: give --{what[0]}id-start N", where)


def _element_text(e: _Element, system: UnitSystem, damping: str, large: bool) -> str:
    """The comments and cards of one element."""
    out = comment_lines(e.comments)
    if not (e.nominal or e.tables):
        return out
    c = e.component
    out += card("CBUSH", [e.eid, e.pid, e.ga, e.gb, None, None, None, 0], large)
    fields: list[Any] = [e.pid]
    for key, n in (("K", 6), ("B", 6), ("GE", 6)):
        if key in e.nominal:
            row: list[Any] = [None] * n
            row[(c - 1) if key != "GE" else 0] = float(e.nominal[key])
            fields += ([] if len(fields) == 1 else [None]) + [key, *row]
    out += card("PBUSH", fields, large)
    if e.tables:
        fields = [e.pid]
        for key in ("K", "B", "GE"):
            if key in e.tids:
                row = [None] * 6
                row[(c - 1) if key != "GE" else 0] = e.tids[key]
                fields += ([] if len(fields) == 1 else [None]) + [key, *row]
        out += card("PBUSHT", fields, large)
        for key in ("K", "B", "GE"):
            if key in e.tids:
                xs, ys = e.tables[key]
                pts = [float(v) for xy in zip(xs, ys, strict=True) for v in xy]
                out += card("TABLED1", [e.tids[key], "LINEAR", "LINEAR", None, None, None, None, None, *pts, "ENDT"],
                            large)
    return out


def _header(rep: ReportInput, system: UnitSystem, damping: str, source: str, large: bool, opts: DeckOptions,
            extra: list[str], has_dmig: bool) -> str:
    """The ``$`` header: provenance, units, format, orientation, what was left out and the run's warnings."""
    when = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(int(os.environ.get("SOURCE_DATE_EPOCH", time.time()))))
    lines = [f"frfid export: Nastran bulk data of {len(rep.conns)} identified connection(s)",
             f"written by frfid {__version__} on {when} from {rep.source}"
             + (f" (sha256 {rep.sha256})" if rep.sha256 else ""),
             f"report: {rep.schema}, frfid {rep.version}, model {rep.model}, {rep.confidence:.3g} intervals"]
    lines += [f"FRF input ({role}): {path} sha256 {sha}" for role, path, sha in rep.inputs]
    k, kr, kc = ((-1, 0, 1, 0, 0), (1, -1, 1, 0, 0), (0, -1, 1, 0, 0))
    lines += [f"units: {system.name} (force {system.force}, length {system.length}, time s, angle rad, mass "
              f"{system.mass}); stiffness {system.label(k)}, rotational {system.label(kr)}, coupling "
              f"{system.label(kc)}; viscous damping {system.label(damping_dims(k))}, rotational "
              f"{system.label(damping_dims(kr))}; GE and loss factors 1; table x: frequency Hz",
              "format: " + ("large field (16 characters, * continuation): 8 characters would not keep the values "
                            "to 1e-9" if large else "small field (8 characters): every value fits exactly to 1e-9"),
              "orientation: CBUSH CID = 0, the basic coordinate system; test directions X Y Z RX RY RZ = components "
              "1-6 of the GRID with the test node's number" + (" (mapped by --grid)" if opts.grid_map else "")
              + "; GRID cards are not written (the model's own)",
              f"source: {_source_words(rep, source)}; damping: " + ("viscous (B)" if damping == "viscous" else
                                                                    "structural (GE, loss factor)"),
              "IDs: " + ("EID = PID = 10*node + component of the first DOF" if opts.eid_start is None else
                         f"EID from {opts.eid_start}") + "; TABLED1 IDs 10*PID + 1 (K), 2 (B), 3 (GE)"
              + ("" if opts.tid_start is None else f" (from {opts.tid_start})"),
              "values not determined, consistent with 0 or not positive are LEFT OUT (blank field); weakly "
              "determined ones and unreliable intervals are written with a WARNING comment"]
    if has_dmig:
        lines.append(f"case control for the joint matrices: K2GG = {MATRIX_NAMES['stiffness']}, "
                     + (f"B2GG = {MATRIX_NAMES['viscous']}" if damping == "viscous" else
                        f"K4GG = {MATRIX_NAMES['structural']}"))
    if not rep.checks_passed:
        lines.append("WARNING the report's checks (--expect, --max-rel-ci) FAILED")
    lines += [f"WARNING (run) {w}" for w in rep.run_warnings]
    return comment_lines(lines + extra) + "$\n"


def _source_words(rep: ReportInput, source: str) -> str:
    if source == "bands":
        return f"band values ({rep.band_kind}) in PBUSHT tables, the whole-band estimate as nominal"
    if source == "fractional":
        return "the fractional Zener model on a frequency grid in PBUSHT tables"
    return f"the whole-band (constant) {rep.model} estimate"

