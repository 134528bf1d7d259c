"""Data quality at a glance: what decides, before any identification, whether a result can be trusted.

:func:`assess` summarises one :class:`frfid.frf.FRFData`:

- **coherence** per measured FRF: minimum, median and the share of lines below :data:`COHERENCE_LIMIT`;
- **reciprocity**: ``|H_ij − H_ji| / |H|`` per line where both directions were measured (``|H|`` the mean of the
  two magnitudes), as median and 95th percentile over the lines — a linear, reciprocal structure measured with
  consistent sensors gives noise-level values; tens of per cent mean a sensor, sign or calibration problem;
- **noise floor** per response channel, from line-to-line roughness: the second difference
  ``r = H[n−1] − 2 H[n] + H[n+1]`` of a smooth FRF is tiny, while independent noise of RMS σ on each line gives
  ``E|r|² = 6σ²``; with circular noise ``|r|²`` is exponential, so ``σ ≈ median|r| / √(6 ln 2)`` (the median
  ignores the few lines where a resonance bends the curve). The floor is compared with the channel's median
  ``|H|``, and the share of lines within :data:`FLOOR_MARGIN` × the floor says how much of the band is buried;
- **matrix**: whether every pair of the square matrix over the file's DOFs is measured, which pairs would be
  filled by reciprocity (``H_ij = H_ji``) and which are missing;
- **resolution** against the narrowest resonance: resonances are peaks of ``Σ|H_ij|²`` that fall to half power
  (``1/√2`` in magnitude) on both sides before anything rises above them; the half-power bandwidth ``B``
  (interpolated) against the line spacing ``Δf``. With fewer than :data:`MIN_LINES_PER_BANDWIDTH` lines in
  ``B`` the peak is under-resolved and windowed FRFs are biased near it (leakage; for a Hann window the peak's
  bias is about ``(1.5 Δf / B)² / 3``).

Everything is vectorised over frequency lines and resonances; loops run over DOF pairs only.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from frfid.frf import FRFData

COHERENCE_LIMIT = 0.9
"""Coherence below this is counted as poor."""
FLOOR_MARGIN = 10.0
"""Lines with ``|H|`` below this many times the noise floor count as near the floor (SNR under 20 dB)."""
MIN_LINES_PER_BANDWIDTH = 4.0
"""Fewer lines than this in the narrowest half-power bandwidth: leakage risk."""
_ROUGHNESS = math.sqrt(6.0 * math.log(2.0))
SI_UNITS = {"receptance": "m/N", "mobility": "m/s/N", "accelerance": "m/s^2/N"}


def _pair(data: FRFData, i: int, j: int) -> str:
    return f"{data.responses[i].name}/{data.references[j].name}"


def coherence_summary(data: FRFData) -> list[dict[str, Any]] | None:
    """Per measured FRF with coherence: ``pair``, ``min``, ``median``, ``below_limit`` (share of lines)."""
    c = data.coherence
    if c is None or not np.isfinite(c).any():
        return None
    measured = data.measured
    out = []
    for i in range(c.shape[1]):  # one response row at a time: no temporary the size of the whole file
        row = c[:, i, :]
        has = np.isfinite(row).all(axis=0) & measured[i]
        if not has.any():
            continue
        sub = row[:, has]
        mins, meds, below = np.min(sub, axis=0), np.median(sub, axis=0), np.mean(sub < COHERENCE_LIMIT, axis=0)
        for k, j in enumerate(np.nonzero(has)[0]):
            out.append({"pair": _pair(data, i, int(j)), "min": float(mins[k]), "median": float(meds[k]),
                        "below_limit": float(below[k])})
    return out


def reciprocity_summary(data: FRFData) -> list[dict[str, Any]]:
    """Per DOF pair measured both ways: ``pair`` (``a/b``), ``median`` and ``p95`` of the relative difference."""
    rows = {d: i for i, d in enumerate(data.responses)}
    cols = {d: j for j, d in enumerate(data.references)}
    measured = data.measured
    pairs = []
    dofs = data.dofs
    for a in range(len(dofs)):
        for b in range(a + 1, len(dofs)):
            da, db = dofs[a], dofs[b]
            ij = (rows.get(da), cols.get(db))
            ji = (rows.get(db), cols.get(da))
            if None in ij or None in ji or not (measured[ij] and measured[ji]):
                continue
            pairs.append((f"{da.name}/{db.name}", ij, ji))
    if not pairs:
        return []
    v = data.values
    h1 = v[:, [p[1][0] for p in pairs], [p[1][1] for p in pairs]]  # (lines, pairs)
    h2 = v[:, [p[2][0] for p in pairs], [p[2][1] for p in pairs]]
    scale = 0.5 * (np.abs(h1) + np.abs(h2))
    ok = scale > 0
    whole = ok.all(axis=0)  # pairs with every line usable: their statistics at once, column by column
    med = np.full(len(pairs), np.nan)
    p95 = np.full(len(pairs), np.nan)
    if whole.any():
        rel = np.abs(h1[:, whole] - h2[:, whole]) / scale[:, whole]
        med[whole], p95[whole] = np.median(rel, axis=0), np.percentile(rel, 95, axis=0)
    out = []
    for k, (name, _, _) in enumerate(pairs):
        if not whole[k]:
            if not ok[:, k].any():
                continue
            rel_k = np.abs(h1[:, k] - h2[:, k])[ok[:, k]] / scale[ok[:, k], k]
            med[k], p95[k] = np.median(rel_k), np.percentile(rel_k, 95)
        out.append({"pair": name, "median": float(med[k]), "p95": float(p95[k])})
    return out


def noise_floor(data: FRFData) -> list[dict[str, Any]]:
    """Per response channel: ``channel``, ``floor`` in the channel's own file unit ``unit`` (``m/s^2/N``;
    ``rad/s^2/N`` at a rotation, ``m/s^2/(N·m)`` over moment excitations), ``floor_si``, ``relative`` (to the
    median |H|) and ``near_floor`` (share of measured FRF values within :data:`FLOOR_MARGIN` × the floor).

    A channel excited by forces and by moments (a rotation measured or a virtual point) has one entry per kind
    of excitation (``excitation``: ``force`` or ``moment``): their FRFs are in different units. Needs at least 3
    lines; an empty list otherwise.
    """
    from frfid.dofunits import dof_kind, entry_factor, entry_label

    v = data.values
    if v.shape[0] < 3:
        return []
    measured = data.measured
    ref_kinds = np.array([dof_kind(d) for d in data.references])
    kinds = [k for k in ("translation", "rotation") if (ref_kinds == k).any()]
    out = []
    for i, dof in enumerate(data.responses):  # one channel at a time: temporaries of one row of the matrix
        for kind in kinds:
            cols = measured[i] & (ref_kinds == kind)
            if not cols.any():
                continue
            h = v[:, i, cols]
            sigma = float(np.median(np.abs(h[:-2] - 2.0 * h[1:-1] + h[2:]))) / _ROUGHNESS
            mag = np.abs(h)
            med = float(np.median(mag))
            # values are SI when the file's units are known (as the file's, factor 1, when they are not)
            factor = entry_factor(data.units, dof_kind(dof), kind, data.quantity) if data.units.known else None
            entry = {"channel": dof.name, "floor": sigma / factor if factor else sigma, "floor_si": sigma,
                     "unit": entry_label(data.units, dof_kind(dof), kind, data.quantity) if factor
                     else _file_unit(data),
                     "relative": sigma / med if med > 0 else None,
                     "near_floor": float(np.mean(mag < FLOOR_MARGIN * sigma))}
            if len(kinds) > 1:
                entry["excitation"] = "moment" if kind == "rotation" else "force"
            out.append(entry)
    return out


def matrix_summary(data: FRFData) -> dict[str, Any]:
    """Completeness of the square matrix over the file's DOFs: ``complete``, ``measured`` (pairs),
    ``size`` (pairs needed), ``filled_by_reciprocity`` and ``missing`` (``resp/ref`` names)."""
    rows = {d: i for i, d in enumerate(data.responses)}
    cols = {d: j for j, d in enumerate(data.references)}
    measured = data.measured
    if not set(rows) & set(cols):  # sensor channels × impacts elsewhere: no square matrix to complete
        n = int(measured.sum())
        return {"complete": bool(measured.all()), "rectangular": True, "size": int(measured.size), "measured": n,
                "filled_by_reciprocity": [], "missing": [f"{r.name}/{c.name}" for r in data.responses
                                                         for c in data.references if not measured[rows[r], cols[c]]]}
    filled, missing = [], []
    direct = 0

    def has(r: Any, c: Any) -> bool:
        i, j = rows.get(r), cols.get(c)
        return i is not None and j is not None and bool(measured[i, j])

    dofs = data.dofs
    for a in dofs:
        for b in dofs:
            if has(a, b):
                direct += 1
            elif has(b, a):
                filled.append(f"{a.name}/{b.name}")
            else:
                missing.append(f"{a.name}/{b.name}")
    return {"complete": not missing, "size": len(dofs) ** 2, "measured": direct,
            "filled_by_reciprocity": filled, "missing": missing}


def resolution_summary(data: FRFData) -> dict[str, Any]:
    """Line spacing against the narrowest resonance's half-power bandwidth.

    Returns ``step_hz``, ``resonances`` (count found), and for the narrowest: ``frequency_hz``,
    ``bandwidth_hz``, ``lines_per_bandwidth``, ``peak_bias`` (Hann-window estimate, fraction; None below 2 lines
    per bandwidth, where the estimate does not hold) and
    ``leakage_risk`` (bool); the narrowest-resonance keys are None when no resonance is found.
    """
    f = data.frequency
    out: dict[str, Any] = {"step_hz": None, "resonances": 0, "frequency_hz": None, "bandwidth_hz": None,
                           "lines_per_bandwidth": None, "peak_bias": None, "leakage_risk": False}
    if f.size < 3:
        return out
    step = float(np.median(np.diff(f)))
    out["step_hz"] = step
    power = np.zeros(f.size)
    for i in range(data.values.shape[1]):  # row by row: no temporary the size of the whole file
        power += np.nansum(np.abs(data.values[:, i, :]) ** 2, axis=1)
    mag = np.sqrt(power)
    peaks = np.nonzero((mag[1:-1] > mag[:-2]) & (mag[1:-1] >= mag[2:]))[0] + 1
    half = mag[peaks] / math.sqrt(2.0)
    lo, lo_ok = _half_power_crossings(f, mag, peaks, half, -1)
    hi, hi_ok = _half_power_crossings(f, mag, peaks, half, +1)
    both = lo_ok & hi_ok
    bw = hi[both] - lo[both]
    out["resonances"] = int(bw.size)
    if bw.size:
        # the first narrowest (a bandwidth that is NaN from overflowing values never wins, unless it comes first)
        b = 0 if np.isnan(bw[0]) else int(np.nanargmin(bw))
        lines = float(bw[b]) / step
        # the bias estimate is a small-ratio expansion: meaningless below 2 lines per bandwidth
        out.update(frequency_hz=float(f[peaks[both][b]]), bandwidth_hz=float(bw[b]), lines_per_bandwidth=lines,
                   peak_bias=(1.5 / lines) ** 2 / 3.0 if lines >= 2 else None,
                   leakage_risk=bool(lines < MIN_LINES_PER_BANDWIDTH))
    return out


def _first_beyond(x: np.ndarray, start: np.ndarray, limit: np.ndarray, above: bool) -> np.ndarray:
    """Per query, the first index ``i >= start`` with ``x[i] > limit`` (``above``) or ``x[i] < limit``, or
    ``x.size`` when there is none.

    Binary lifting over a table of running maxima (minima) of ``x`` over windows of 1, 2, 4, … lines: about
    ``log2(n)`` vectorised steps over all queries, however far each has to look.
    """
    n = x.size
    pad = -np.inf if above else np.inf
    levels = max(int(n).bit_length(), 1)
    reduce = np.maximum if above else np.minimum
    table = [np.concatenate([x, np.full((1 << levels) + 1, pad)])]
    for k in range(1, levels + 1):  # table[k][i]: max (min) of x[i : i + 2**k]
        prev, h = table[-1], 1 << (k - 1)
        table.append(reduce(prev[:-h], prev[h:]))
    pos = start.copy()
    for k in range(levels, -1, -1):
        t = table[k]
        inside = pos < t.size
        blk = t[np.minimum(pos, t.size - 1)]
        # the whole window [pos, pos + 2**k) stays on this side of the limit: jump over it
        jump = inside & ((blk <= limit) if above else (blk >= limit))
        pos = np.where(jump, pos + (1 << k), pos)
    return np.minimum(pos, n)


def _half_power_crossings(f: np.ndarray, mag: np.ndarray, peaks: np.ndarray, half: np.ndarray,
                          direction: int) -> tuple[np.ndarray, np.ndarray]:
    """Per peak, the frequency (Hz) where ``mag`` first falls below ``half`` going from the peak in
    ``direction`` (interpolated between the two lines around the crossing), and whether there is one: not when
    the curve rises above the peak first or the data end (not a resonance that stands out).

    Vectorised over peaks (:func:`_first_beyond`: no scan per peak).
    """
    n = mag.size
    x = mag if direction > 0 else mag[::-1]
    p = peaks if direction > 0 else n - 1 - peaks
    below = _first_beyond(x, p + 1, half, above=False)
    rise = _first_beyond(x, p + 1, x[p], above=True)
    ok = (below < n) & (below < rise)
    k = below[ok] - p[ok] - 1  # lines from the peak to the first one below half power
    out = np.full(peaks.size, np.nan)
    i_out = peaks[ok] + direction * (k + 1)
    i_in = i_out - direction
    m_in, m_out = mag[i_in], mag[i_out]
    h = half[ok]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(m_in != m_out, (m_in - h) / (m_in - m_out), 0.0)
    out[ok] = f[i_in] + t * (f[i_out] - f[i_in])
    return out, ok


def assess(data: FRFData) -> dict[str, Any]:
    """The data-quality summary of one file (JSON-ready; see the module docstring for each part)."""
    return {
        "coherence": coherence_summary(data),
        "reciprocity": reciprocity_summary(data),
        "noise_floor": noise_floor(data),
        "noise_floor_unit": _file_unit(data),
        "matrix": matrix_summary(data),
        "resolution": resolution_summary(data),
    }


def _file_unit(data: FRFData) -> str:
    u = data.units
    return f"{u.response}/{u.force}" if u.known else "file units (not recognised)"


def _worst(items: list[dict[str, Any]], key: str, limit: int | None, what: str) -> tuple[list[dict[str, Any]],
                                                                                        str | None]:
    """At most ``limit`` items, the worst by ``key`` first when some are left out, and a line saying so."""
    if limit is None or len(items) <= limit:
        return items, None
    worst = sorted(items, key=lambda x: -(x[key] if x[key] is not None else 0.0))[:limit]
    return worst, f"the {limit} worst of {len(items)} {what} shown; all in frfid info --json"


def summary_lines(q: dict[str, Any], limit: int | None = None) -> list[tuple[str, str]]:
    """The summary as (label, text) rows for people (``frfid info``, the HTML report).

    ``limit``: at most this many coherence, reciprocity and noise-floor rows each (the worst ones, with a row
    saying how many there are); None shows all.
    """
    rows: list[tuple[str, str]] = []
    coh = q["coherence"]
    if coh is None:
        rows.append(("coherence", "not in the file"))
    else:
        shown, note = _worst(coh, "below_limit", limit, "FRFs")
        for c in shown:
            rows.append((f"coherence {c['pair']}", f"min {c['min']:.3f}, median {c['median']:.3f}, "
                                                   f"{_pct(c['below_limit'])} of lines < {COHERENCE_LIMIT}"))
        if note:
            rows.append(("coherence", note))
    if not q["reciprocity"]:
        rows.append(("reciprocity", "no pair measured both ways"))
    shown, note = _worst(q["reciprocity"], "median", limit, "pairs")
    for r in shown:
        rows.append((f"reciprocity {r['pair']}", f"|Hij − Hji|/|H| median {_pct(r['median'])}, "
                                                 f"95th percentile {_pct(r['p95'])}"))
    if note:
        rows.append(("reciprocity", note))
    shown, note = _worst(q["noise_floor"], "relative", limit, "channels")
    for n in shown:
        rel = "" if n["relative"] is None else f" ({_pct(n['relative'])} of the median |H|)"
        label = f"noise floor {n['channel']}" + (f" ({n['excitation']} excitation)" if "excitation" in n else "")
        rows.append((label, f"{n['floor']:.2g} {n.get('unit', q['noise_floor_unit'])}{rel}, "
                                                    f"{_pct(n['near_floor'])} of values within "
                                                    f"{FLOOR_MARGIN:g}× of it"))
    if note:
        rows.append(("noise floor", note))
    m = q["matrix"]
    if m.get("rectangular"):
        rows.append(("matrix", f"rectangular (responses and references at different DOFs, e.g. sensor channels "
                               f"× impacts): {m['measured']} of {m['size']} pairs measured; a square matrix for "
                               "identification needs virtual points (--geometry)"
                               + (f", missing {_some(m['missing'])}" if m["missing"] else "")))
    elif m["complete"] and not m["filled_by_reciprocity"]:
        text = f"complete: all {m['size']} pair{'s' if m['size'] > 1 else ''} measured"
    elif m["complete"]:
        text = (f"complete with reciprocity: {m['measured']} of {m['size']} pairs measured, "
                f"{_some(m['filled_by_reciprocity'])} filled by H_ij = H_ji")
    else:
        text = f"incomplete: {m['measured']} of {m['size']} pairs measured, missing {_some(m['missing'])}"
        if m["filled_by_reciprocity"]:
            text += f"; {_some(m['filled_by_reciprocity'])} filled by reciprocity"
    if not m.get("rectangular"):
        rows.append(("matrix", text))
    res = q["resolution"]
    if res["step_hz"] is None:
        rows.append(("resolution", "too few lines to judge"))
    elif res["bandwidth_hz"] is None:
        rows.append(("resolution", f"step {res['step_hz']:.4g} Hz; no resonance peak found in the band"))
    else:
        verdict = "leakage risk: the peak is under-resolved" if res["leakage_risk"] else "resolved"
        if res["peak_bias"] is not None:
            verdict += f"; Hann-window peak bias ≈ {_pct(res['peak_bias'])}"
        rows.append(("resolution", f"step {res['step_hz']:.4g} Hz; narrowest resonance at "
                                   f"{res['frequency_hz']:.4g} Hz, half-power bandwidth {res['bandwidth_hz']:.3g} Hz "
                                   f"= {res['lines_per_bandwidth']:.2g} lines ({verdict})"))
    return rows


def _pct(x: float) -> str:
    p = 100.0 * x
    return f"{p:.2g} %" if p < 10 else f"{p:.0f} %"


LIST_MAX = 12
"""Most names a summary line lists (the JSON has them all)."""


def _some(names: list[str]) -> str:
    """Up to :data:`LIST_MAX` names, and how many more."""
    if len(names) <= LIST_MAX:
        return ", ".join(names)
    return f"{', '.join(names[:LIST_MAX])} and {len(names) - LIST_MAX} more"
