"""Master-curve checks: per-band estimates against a reference curve with a tolerance (end-of-line testing).

A master curve is a CSV file with a header row and the columns ``f`` (Hz), ``k`` (storage stiffness Re k) or
``magnitude`` (|k|), and optionally ``eta`` (loss factor), in the report's units; optional columns ``k_tol`` and
``eta_tol`` give a relative tolerance per row (interpolated like the curve). The curve is interpolated at each
band's exact centre, linearly in log f and log k (η linearly in log f); bands whose centre lies outside the curve
or the check's band range are not checked.

Verdict per band and parameter: the decision rule of every frfid check (:mod:`frfid.checks`): with the guarded
rule a band **passes** when its whole interval lies inside the tolerance band, **fails** when it lies wholly
outside, and is **inconclusive** otherwise (an estimate outside tolerance whose interval still reaches the
tolerance band never passes); a band without estimate (too few lines, not determined) is **not determined**, a
misfit band **unreliable**. ``max_rel_ci`` adds a per-band limit on the interval's relative half-width.
"""

from __future__ import annotations

import csv
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from frfid.errors import InputError


@dataclass(frozen=True)
class MasterCurve:
    """A master curve and its tolerance.

    Attributes
    ----------
    source
        The CSV file.
    frequency
        Hz, increasing.
    stiffness
        ``k`` or ``|k|`` values (``kind``), report units.
    kind
        ``"stiffness"`` (Re k) or ``"magnitude"`` (|k|).
    eta
        Loss factors, or empty.
    k_tol, eta_tol
        Relative tolerances per row (empty: the check's ``tolerance`` / ``eta_tolerance``).
    tolerance, tolerance_db, eta_tolerance
        Relative tolerance on k or |k| (or ± dB on the level of k or |k|), relative tolerance on η.
    f_range
        Band range: only bands with centres in ``[lo, hi]`` Hz are checked.
    connection
        The connection checked (None: every connection).
    max_rel_ci
        Per-band limit on the interval's relative half-width (None: none), for k (or |k|) and η alike.
    unit
        The unit of the curve's k or |k| column (None: the report's stiffness unit).
    """

    source: str
    frequency: tuple[float, ...]
    stiffness: tuple[float, ...]
    kind: str
    eta: tuple[float, ...] = ()
    k_tol: tuple[float, ...] = ()
    eta_tol: tuple[float, ...] = ()
    tolerance: float | None = None
    tolerance_db: float | None = None
    eta_tolerance: float | None = None
    f_range: tuple[float, float] = (0.0, math.inf)
    connection: str | None = None
    max_rel_ci: float | None = None
    unit: str | None = None


def load_curve(path: str | Path, **settings: Any) -> MasterCurve:
    """Read a master-curve CSV (see the module notes); ``settings`` are the other :class:`MasterCurve` fields.

    Raises
    ------
    InputError
        Naming the file: unreadable, missing columns, non-numeric or non-positive values, frequencies not
        increasing, no tolerance at all.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")  # a byte-order mark (Windows editors) is not part of column f
    except FileNotFoundError:
        raise InputError("master curve file not found", p) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read master curve: {exc}", p) from None
    rows = [r for r in csv.reader(ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#"))]
    if len(rows) < 3:
        raise InputError("master curve needs a header row and at least two rows of values", p)
    header = [h.strip().lower() for h in rows[0]]
    aliases = {"f": "f", "frequency": "f", "frequency_hz": "f", "f_hz": "f", "k": "stiffness",
               "stiffness": "stiffness", "storage_stiffness": "stiffness", "|k|": "magnitude",
               "magnitude": "magnitude", "eta": "eta", "loss_factor": "eta", "k_tol": "k_tol", "eta_tol": "eta_tol"}
    cols: dict[str, int] = {}
    for i, h in enumerate(header):
        if h in aliases:
            cols[aliases[h]] = i
    if "f" not in cols or not ({"stiffness", "magnitude"} & set(cols)):
        raise InputError("master curve needs columns f (Hz) and k (or magnitude); found: " + ", ".join(header), p)
    kind = "stiffness" if "stiffness" in cols else "magnitude"
    data: dict[str, list[float]] = {k: [] for k in cols}
    for n, row in enumerate(rows[1:], start=2):
        for key, i in cols.items():
            try:
                v = float(row[i])
            except (IndexError, ValueError):
                raise InputError(f"row {n}: column {header[i]!r} is not a number", p) from None
            if not math.isfinite(v) or (key in ("f", "stiffness", "magnitude") and v <= 0) or v < 0:
                raise InputError(f"row {n}: column {header[i]!r} must be a positive number, got {v:g}", p)
            data[key].append(v)
    f = data["f"]
    if any(b <= a for a, b in itertools.pairwise(f)):
        raise InputError("master curve frequencies must increase", p)
    curve = MasterCurve(str(p), tuple(f), tuple(data[kind]), kind, tuple(data.get("eta", ())),
                        tuple(data.get("k_tol", ())), tuple(data.get("eta_tol", ())), **settings)
    if curve.tolerance is None and curve.tolerance_db is None and not curve.k_tol:
        raise InputError("no tolerance for k: give tolerance (relative) or tolerance_db, or a k_tol column", p)
    return curve


def _interp_log(f: float, xs: tuple[float, ...], ys: tuple[float, ...], log_y: bool) -> float:
    import numpy as np

    lx = np.log(np.asarray(xs))
    y = np.log(np.asarray(ys)) if log_y else np.asarray(ys)
    v = float(np.interp(math.log(f), lx, y))
    return math.exp(v) if log_y else v


def evaluate_curve(report: dict[str, Any], curve: MasterCurve, rule: str = "guarded") -> list[dict[str, Any]]:
    """Check items (as in ``report["checks"]["items"]``): one per connection, band and parameter (and one more per
    band and parameter with ``max_rel_ci``), decided by :func:`frfid.checks.decide_range` under ``rule``.

    Each item: ``connection``, ``parameter`` (e.g. ``"stiffness @ 125 Hz"``), ``check = "master_curve"``,
    ``band`` (nominal centre, Hz), ``expected`` (the tolerance band ``[lo, hi]``), ``master`` (the curve's
    value), ``value`` and ``ci`` (the band estimate), ``passed``, ``verdict``, ``message`` and ``decision``.
    """
    from frfid.checks import decision_interval, range_item, width_item

    items: list[dict[str, Any]] = []
    conns = [c for c in report["connections"] if curve.connection in (None, c["name"])]
    if curve.connection is not None and not conns:
        return [{"connection": curve.connection, "parameter": "master curve", "check": "master_curve",
                 "expected": [None, None], "value": None, "passed": False, "verdict": "fail",
                 "message": f"no connection {curve.connection!r} in the report"}]
    f_lo, f_hi = curve.frequency[0], curve.frequency[-1]
    k_factor = _unit_factor(report, curve)
    params = [(curve.kind, tuple(v * k_factor for v in curve.stiffness), curve.k_tol, curve.tolerance)]
    if curve.eta:
        params.append(("loss_factor", curve.eta, curve.eta_tol,
                       curve.eta_tolerance if curve.eta_tolerance is not None else curve.tolerance))
    units = (report.get("bands") or {}).get("units") or {}
    for c in conns:
        for b in c.get("bands", []):
            fc = b["f_centre"]
            if not (curve.f_range[0] <= fc <= curve.f_range[1]) or not (f_lo <= fc <= f_hi):
                continue
            for key, ys, tols, tol in params:
                master = _interp_log(fc, curve.frequency, ys, log_y=key != "loss_factor" or min(ys) > 0)
                tol_here = _interp_log(fc, curve.frequency, tols, log_y=False) if tols else tol
                if key != "loss_factor" and curve.tolerance_db is not None and not tols:
                    lo, hi = master * 10 ** (-curve.tolerance_db / 20), master * 10 ** (curve.tolerance_db / 20)
                    what = f"{master:.5g} ±{curve.tolerance_db:g} dB"
                else:
                    t = tol_here if tol_here is not None else 0.0
                    lo, hi = master * (1 - t), master * (1 + t)
                    what = f"{master:.5g} ±{100 * t:g} %"
                est = b.get(key)
                label = f"{key} @ {b['f_nominal']:g} Hz"
                extra = [f"band {b['f_nominal']:g} Hz: {b['reason']}"] if b["status"] == "misfit" else []
                di = decision_interval(est if b["status"] not in ("too_few_lines", "not_determined") else None,
                                       None, key, extra)
                unit = units.get(key, "1")
                item = range_item(c, label, di, lo, hi, unit, rule, check="master_curve")
                if not di.determined:
                    item["message"] = (f"band {b['f_nominal']:g} Hz not determined: {b['reason']}"
                                       f"{'' if b['reason'] else ' (no estimate)'}")
                else:
                    item["message"] += f" (master curve {what})"
                item.update(band=b["f_nominal"], master=master, ci=(est or {}).get("ci"))
                items.append(item)
                if curve.max_rel_ci is not None:
                    wi = width_item(c["name"], label, di, curve.max_rel_ci, rule)
                    wi["band"] = b["f_nominal"]
                    items.append(wi)
    if not items:
        items.append({"connection": curve.connection or "", "parameter": "master curve", "check": "master_curve",
                      "expected": [None, None], "value": None, "passed": False, "verdict": "fail",
                      "message": "no band lies in both the master curve and the band range"})
    return items


def _unit_factor(report: dict[str, Any], curve: MasterCurve) -> float:
    """Factor from the curve's k unit to the report's band stiffness unit (1 without a ``unit``).

    Raises
    ------
    InputError
        The curve's unit is not a stiffness, or the report's unit cannot be converted to.
    """
    if curve.unit is None:
        return 1.0
    from frfid.checks import Expectation, to_report_units

    unit = ((report.get("bands") or {}).get("units") or {}).get("stiffness") or report["units"]["stiffness"]
    lo, _ = to_report_units(Expectation("stiffness", 1.0, 1.0, curve.connection, curve.unit), unit)
    return lo
