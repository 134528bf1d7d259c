"""What ``frfid info`` says about a file: a JSON-ready description of an :class:`FRFData`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from frfid.frf import FRFData, FRFHeader


def describe(data: FRFData | FRFHeader, quality: bool = True) -> dict[str, Any]:
    """Describe a dataset, from its values or from its file's headers alone.

    Returns
    -------
    dict with ``format``, ``source``, ``dofs`` (names), ``responses``, ``references``, ``quantity``, ``units``
    (the file's, with the SI factor), ``lines``, ``frequency_hz`` ([min, max]), ``frequency_step_hz``,
    ``measured_pairs``, ``coherence``, ``averages``, ``function_types``, ``metadata`` (what the file says about
    the test: :attr:`frfid.frf.FRFData.metadata`), ``notices``, ``quality`` (the
    data-quality summary of :func:`frfid.quality.assess`); ``dof_units``: per DOF its kind (translation,
    rotation, scalar) and the units of its response and of the excitation there. ``quality`` is None for an
    :class:`FRFHeader` or with ``quality=False`` (the summary needs every value).
    """
    import numpy as np

    head = data.header() if isinstance(data, FRFData) else data
    f = head.frequency
    step = float(np.median(np.diff(f))) if f.size > 1 else None
    measured = head.measured
    summary = None
    if quality and isinstance(data, FRFData):
        from frfid.quality import assess

        summary = assess(data)
    data = head
    return {
        "format": data.format,
        "source": data.source,
        "dofs": [d.name for d in data.dofs],
        "responses": [d.name for d in data.responses],
        "references": [d.name for d in data.references],
        "quantity": data.quantity,
        "units": {**data.units.as_dict(), "frf": _frf_unit(data)},
        "dof_units": _dof_units(data),
        "lines": data.n_lines,
        "frequency_hz": [float(f[0]), float(f[-1])],
        "frequency_step_hz": step,
        "measured_pairs": int(measured.sum()),
        "coherence": bool(data.coherence),
        "averages": data.averages,
        "function_types": dict(data.function_types),
        "metadata": dict(data.metadata),
        "notices": list(data.notices),
        "quality": summary,
    }


def _frf_unit(data: FRFHeader) -> str:
    u = data.units
    if not u.known:
        return "unknown"
    return f"{u.response}/{u.force}"


def _dof_units(data: FRFHeader) -> list[dict[str, Any]]:
    from frfid.dofunits import dof_kind, excitation_label, response_label

    u = data.units
    out = []
    for d in data.dofs:
        kind = dof_kind(d)
        known = u.known
        out.append({"dof": d.name, "kind": kind,
                    "response": (response_label(u, kind, data.quantity) if known else None) or "unknown",
                    "excitation": (excitation_label(u, kind) if known else None) or "unknown"})
    return out


def describe_geometry(data: FRFData | Callable[[], FRFData], path: str, geometry: list[str], vps: list[str],
                      length_unit: str | None = None) -> dict[str, Any]:
    """The geometry ``frfid info`` finds (in the file itself, or in the ``geometry`` files) and, when it defines
    virtual points the file's channels reach, their consistency (:mod:`frfid.vpt`).

    Returns
    -------
    ``{"geometry": summary or None, "virtual_points": {"summary", "consistency"} or None}``; ``data`` may be a
    function that reads the data: it is called only when there are virtual points (their consistency needs the
    values).
    """
    from frfid.io.geometry import find_geometry, read_geometry
    from frfid.vpt.command import parse_vp
    from frfid.vpt.transformation import transform

    geo = read_geometry(*geometry, length_unit=length_unit) if geometry else find_geometry(path)
    if geo is None:
        return {"geometry": None, "virtual_points": None}
    points = [parse_vp(t, length_unit) for t in vps] or None
    out: dict[str, Any] = {"geometry": geo.summary(), "virtual_points": None}
    if points or geo.virtual_points:
        r = transform(data if isinstance(data, FRFData) else data(), geo, points)
        out["virtual_points"] = {"transformation": r.summary(), "consistency": r.consistency.to_dict()}
    return out


def geometry_lines(desc: dict[str, Any]) -> list[tuple[str, str]]:
    """``(label, text)`` rows of :func:`describe_geometry`'s output for the terminal."""
    g, vp = desc.get("geometry"), desc.get("virtual_points")
    if g is None:
        return []
    rows = [("geometry", f"{g['nodes']} nodes, {g['explicit_channels']} channels, {g['coordinate_systems']} "
                         f"coordinate systems, {len(g['virtual_points'])} virtual point(s) ({g['source']})")]
    if vp is None:
        return rows
    c = vp["consistency"]
    for kind in ("sensors", "impacts"):
        for node, side in c[kind].items():
            sysr = side["systematic_residual"]
            rows.append((f"VP {node} {kind}", f"{' '.join(side['directions'])}; consistency median "
                         f"{side['overall_median']:.6f}; systematic residual {100 * (sysr['share'] or 0):.2g} % "
                         f"(z = {sysr['z'] or 0:.2g}){'' if sysr['rigid'] else ': NOT RIGID'}"))
    for f in c["findings"]:
        rows.append(("channel", f["detail"]))
    return rows
