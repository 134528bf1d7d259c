"""Test geometry from a plain channel table: CSV (one row per channel or virtual point) or TOML.

CSV columns (header row required, names case-insensitive, order free; ``#`` starts a comment line):

==========  =======================================================================================
column      meaning
==========  =======================================================================================
kind        ``sensor``, ``impact`` or ``vp`` (required)
node        the channel's node number (its FRF DOFs are ``NODE`` + direction); for ``vp`` the virtual
            point's node number (required)
direction   ``X``, ``Y`` or ``Z`` — the FRF DOF's direction — optionally signed (``Z-``: the channel's
            positive reading points along −Z); ``XYZ`` for a tri-axial sensor (three channels X, Y, Z)
x, y, z     position (required)
dx, dy, dz  the channel's direction vector in global axes (optional; normalised)
xx … zz     a tri-axial sensor's local axes, row by row (``xx, xy, xz`` the local X axis in global
            axes, then ``yx … yz``, ``zx … zz``); ``direction`` picks the row (optional)
vp          node number of the virtual point the channel belongs to (optional)
radius      for ``vp`` rows: channels within this distance belong to it (optional)
members     for ``vp`` rows: node numbers of its channels, e.g. ``101-103 111-116`` (optional)
unit        length unit of the positions and the radius (default ``m``; ``mm``, ``in`` …)
==========  =======================================================================================

Without ``dx … dz`` or local axes, a channel's direction is the global axis its ``direction`` names.

TOML: top-level ``unit``; arrays of tables ``[[virtual_point]]`` (``node``, ``position``, ``radius``,
``members``), ``[[sensor]]`` (a tri-axial sensor: ``node``, ``position``, optional ``axes`` — three rows — and
``vp``) and ``[[channel]]`` (``kind``, ``node``, ``direction``, ``position``, optional ``vector`` or ``axes``,
``vp``); each may carry its own ``unit``.
"""

from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from frfid.dof import DOF
from frfid.errors import InputError
from frfid.vpt.geometry import Channel, Geometry, VirtualPoint, check_axes, unit_vector

AXES_COLUMNS = ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")


def _factor(unit: str | None, where: str, path: str) -> float:
    from frfid.units import length_factor

    if not unit:
        return 1.0
    f = length_factor(str(unit).strip())
    if f is None:
        raise InputError(f"{where}: length unit {unit!r} not recognised", path)
    return f


def _number(value: Any, what: str, where: str, path: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{where}: {what} {value!r} is not a number", path) from None
    if not np.isfinite(x):
        raise InputError(f"{where}: {what} is not finite", path)
    return x


def _int(value: Any, what: str, where: str, path: str) -> int:
    x = _number(value, what, where, path)
    if x != int(x) or x < 0:
        raise InputError(f"{where}: {what} {value!r} is not a node number", path)
    return int(x)


def _members(text: Any, where: str, path: str) -> frozenset[int] | None:
    if text is None or text == "":
        return None
    if isinstance(text, list | tuple):
        return frozenset(_int(v, "member", where, path) for v in text)
    out: set[int] = set()
    for part in re.split(r"[\s,;]+", str(text).strip()):
        if not part:
            continue
        m = re.fullmatch(r"(\d+)-(\d+)", part)
        if m:
            a, b = int(m.group(1)), int(m.group(2))
            if b < a:
                raise InputError(f"{where}: member range {part} runs backwards", path)
            out.update(range(a, b + 1))
        elif part.isdigit():
            out.add(int(part))
        else:
            raise InputError(f"{where}: members {text!r}: {part!r} is not a node number or range", path)
    return frozenset(out)


def _directions(text: str, where: str, path: str) -> list[tuple[str, float]]:
    t = str(text or "").strip().upper()
    if t == "XYZ":
        return [("X", 1.0), ("Y", 1.0), ("Z", 1.0)]
    m = re.fullmatch(r"([+-]?)([XYZ])([+-]?)", t)
    if not m or (m.group(1) and m.group(3)):
        raise InputError(f"{where}: direction {text!r} is not X, Y, Z (optionally signed) or XYZ", path)
    return [(m.group(2), -1.0 if "-" in (m.group(1) + m.group(3)) else 1.0)]


def add_record(geo: Geometry, rec: dict[str, Any], where: str, path: str, unit: str | None) -> None:
    """Add one table record (a CSV row or a TOML entry, keys lower-case) to ``geo``."""
    kind = str(rec.get("kind", "")).strip().lower()
    if kind not in ("sensor", "impact", "vp"):
        raise InputError(f"{where}: kind {rec.get('kind')!r} is not sensor, impact or vp", path)
    f = _factor(rec.get("unit") or unit, where, path)
    node = _int(rec.get("node"), "node", where, path)
    pos = rec.get("position")
    if pos is None:
        pos = [rec.get(k) for k in ("x", "y", "z")]
    if not isinstance(pos, list | tuple) or len(pos) != 3 or any(v is None or v == "" for v in pos):
        raise InputError(f"{where}: position needs x, y and z", path)
    p = np.array([_number(v, "coordinate", where, path) for v in pos]) * f
    if kind == "vp":
        r = rec.get("radius")
        radius = None if r is None or r == "" else _number(r, "radius", where, path) * f
        if radius is not None and radius <= 0:
            raise InputError(f"{where}: radius must be positive", path)
        geo.virtual_points.append(VirtualPoint(node, p, radius, str(rec.get("name") or ""),
                                               _members(rec.get("members"), where, path)))
        return
    vp_text = rec.get("vp")
    vp = None if vp_text is None or vp_text == "" else _int(vp_text, "vp", where, path)
    axes = rec.get("axes")
    if axes is None and any(rec.get(c) not in (None, "") for c in AXES_COLUMNS):
        axes = np.array([_number(rec.get(c), c, where, path) for c in AXES_COLUMNS]).reshape(3, 3)
    if axes is not None:
        axes = check_axes(np.asarray(axes, float), where, path)
    vec = rec.get("vector")
    if vec is None and any(rec.get(c) not in (None, "") for c in ("dx", "dy", "dz")):
        vec = [rec.get(c) for c in ("dx", "dy", "dz")]
    for axis, sign in _directions(rec.get("direction", "XYZ" if kind == "sensor" else ""), where, path):
        if vec is not None:
            e = unit_vector([_number(v, "direction", where, path) for v in vec], where, path)
        elif axes is not None:
            e = axes["XYZ".index(axis)]
        else:
            e = np.eye(3)["XYZ".index(axis)]
        dof = DOF(node, axis)
        if (kind, dof) in geo.channels:
            raise InputError(f"{where}: {kind} {dof.name} is defined twice", path)
        geo.channels[(kind, dof)] = Channel(dof, p, sign * e, kind, vp, where)


def read_geometry_csv(path: str | os.PathLike[str], text: str | None = None) -> Geometry:
    """Read a CSV channel table (see the module docstring)."""
    src = os.fspath(path)
    if text is None:
        try:
            text = Path(src).read_text(encoding="utf-8-sig")
        except FileNotFoundError:
            raise InputError("file not found", path) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read as a text table: {exc}", path) from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError("the channel table is empty", path)
    try:
        dialect: Any = csv.Sniffer().sniff(lines[0], delimiters=",;\t")
    except csv.Error:  # one column, or no delimiter the sniffer can tell: plain commas
        dialect = csv.excel
    reader = csv.DictReader(io.StringIO("\n".join(lines)), dialect=dialect)
    fields = [str(h or "").strip().lower() for h in (reader.fieldnames or [])]
    for need in ("kind", "node"):
        if need not in fields:
            raise InputError(f"the channel table has no {need!r} column (header: {', '.join(fields)})", path)
    geo = Geometry(source=src)
    for k, row in enumerate(reader, start=2):
        rec = {str(a or "").strip().lower(): (b.strip() if isinstance(b, str) else b) for a, b in row.items()}
        add_record(geo, rec, f"row {k}", src, None)
    return geo


def read_geometry_toml(path: str | os.PathLike[str]) -> Geometry:
    """Read a TOML channel table (see the module docstring)."""
    import tomllib

    src = os.fspath(path)
    try:
        with open(src, "rb") as fh:
            doc = tomllib.load(fh)
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"not a readable TOML file: {exc}", path) from None
    unit = doc.get("unit")
    geo = Geometry(source=src)
    known = {"unit", "virtual_point", "sensor", "channel"}
    extra = sorted(set(doc) - known)
    if extra:
        raise InputError(f"unknown key(s) {', '.join(extra)} (expected {', '.join(sorted(known))})", path)
    for section, kind in (("virtual_point", "vp"), ("sensor", "sensor"), ("channel", None)):
        entries = doc.get(section, [])
        if not isinstance(entries, list):
            raise InputError(f"{section} must be an array of tables ([[{section}]])", path)
        for k, entry in enumerate(entries, start=1):
            rec = {str(a).lower(): b for a, b in entry.items()}
            if kind is not None:
                rec.setdefault("kind", kind)
            if section == "sensor":
                rec.setdefault("direction", "XYZ")
            add_record(geo, rec, f"[[{section}]] {k}", src, unit)
    return geo


def table_csv(geometry: Geometry, sensors: list[DOF], impacts: list[DOF], unit: str = "m",
              source: str | None = None) -> str:
    """A CSV channel table of ``geometry``'s channels for these FRF DOFs (one row per channel, directions as
    vectors) and its virtual points, positions in ``unit``."""
    f = _factor(unit, "table", source or geometry.source)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["kind", "node", "direction", "x", "y", "z", "dx", "dy", "dz", "vp", "radius", "members", "unit"])
    for vp in geometry.virtual_points:
        members = " ".join(str(n) for n in sorted(vp.members)) if vp.members is not None else ""
        w.writerow(["vp", vp.node, "", *(f"{x / f:.12g}" for x in vp.position), "", "", "", "",
                    "" if vp.radius is None else f"{vp.radius / f:.12g}", members, unit])
    for kind, dofs in (("sensor", sensors), ("impact", impacts)):
        for d in dofs:
            ch = geometry.channel(d, kind, source)
            w.writerow([kind, d.node, d.direction, *(f"{x / f:.12g}" for x in ch.position),
                        *(f"{x:.15g}" for x in ch.direction), "" if ch.vp is None else ch.vp, "", "", unit])
    return buf.getvalue()
