"""What ``frfid info`` says about a file: a JSON-ready description of an :class:`FRFData`."""

from __future__ import annotations

from typing import Any

from frfid.frf import FRFData


def describe(data: FRFData) -> dict[str, Any]:
    """Describe a dataset.

    Returns
    -------
    dict with ``format``, ``source``, ``dofs`` (names), ``responses``, ``references``, ``quantity``, ``units``
    (the file's, with the SI factor), ``lines``, ``frequency_hz`` ([min, max]), ``frequency_step_hz``,
    ``measured_pairs``, ``coherence``, ``averages``, ``function_types``, ``notices``, ``quality`` (the
    data-quality summary of :func:`frfid.quality.assess`); ``dof_units``: per DOF its kind (translation,
    rotation, scalar) and the units of its response and of the excitation there.
    """
    import numpy as np

    from frfid.quality import assess

    f = data.frequency
    step = float(np.median(np.diff(f))) if f.size > 1 else None
    measured = data.measured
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
        "coherence": data.coherence is not None and bool(np.isfinite(data.coherence).any()),
        "averages": data.averages,
        "function_types": dict(data.function_types),
        "notices": list(data.notices),
        "quality": assess(data),
    }


def _frf_unit(data: FRFData) -> str:
    u = data.units
    if not u.known:
        return "unknown"
    return f"{u.response}/{u.force}"


def _dof_units(data: FRFData) -> list[dict[str, Any]]:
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
