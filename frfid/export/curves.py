"""A connection's dynamic stiffness versus frequency, from a report: band values, the fractional model, or the
constant model — the one axis both the Nastran tables (PBUSHT/TABLED1) and the joint table are written on.

Every point is ``k(f) = k'(f) + i k''(f)`` in SI: storage stiffness ``k'``, loss stiffness ``k''``, with the
viscous equivalent ``d = k'' / ω`` and the loss factor ``η = k'' / k'``, each with its interval where the
report gives one (band values; the fractional model's by first-order propagation of its covariance), and a
status: the band's own (``ok``, ``weakly_determined``; other bands are excluded: ``too_few_lines``,
``not_determined``, ``misfit``), or for a model curve the parameters' (``ok``, ``weak``, ``unreliable``).

Notes
-----
Sources (``source=``): ``bands`` — one point per band at its exact centre; ``fractional`` — the Zener law
``k(ω) = (k0 + k∞ (iωτ)^α) / (1 + (iωτ)^α)`` on a logarithmic grid of ``points_per_octave`` points (12, as
``--stiffness-table``) over the lines the fit used (``diagnostics.fractional.frequency_range_hz``); ``constant``
— the whole-band model (kd: ``k' = k``, ``k'' = ωd``; kdm: ``k' = k − ω²m``; hysteretic: ``k'' = ηk``) on the
same kind of grid over frequencies the caller gives (a constant-model report holds no frequency axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from frfid.errors import InputError
from frfid.export.report_input import Conn, ReportInput

if TYPE_CHECKING:
    import numpy as np

SOURCES = ("auto", "constant", "bands", "fractional")
POINTS_PER_OCTAVE = 12
"""Default density of a model curve's logarithmic grid (the same as ``--stiffness-table``)."""
EXCLUDED_BAND = ("too_few_lines", "not_determined", "misfit")
"""Band statuses whose values are not exported (``ok`` and ``weakly_determined`` are)."""


@dataclass(frozen=True)
class Curve:
    """One connection's ``k(f)`` (SI; arrays over frequency, NaN where excluded).

    Attributes
    ----------
    frequency
        Hz.
    storage, loss
        ``k'``, ``k''`` in the connection's stiffness unit (N/m, N·m/rad, N/rad).
    storage_ci, loss_ci
        ``(low, high)`` arrays, or None where the source gives no interval.
    status
        Per point: ``ok``, ``weakly_determined``, ``unreliable``, or ``excluded: <why>``.
    """

    conn: Conn
    source: str
    frequency: np.ndarray
    storage: np.ndarray
    loss: np.ndarray
    storage_ci: tuple[np.ndarray, np.ndarray] | None
    loss_ci: tuple[np.ndarray, np.ndarray] | None
    status: tuple[str, ...]

    @property
    def damping(self) -> np.ndarray:
        """Viscous equivalent ``d = k'' / ω`` (N·s/m, N·m·s/rad, …)."""
        import numpy as np

        return self.loss / (2.0 * np.pi * self.frequency)

    @property
    def loss_factor(self) -> np.ndarray:
        """``η = k'' / k'`` (1)."""
        import numpy as np

        with np.errstate(divide="ignore", invalid="ignore"):
            return self.loss / self.storage

    @property
    def usable(self) -> np.ndarray:
        """Points with a value (not excluded)."""
        import numpy as np

        return np.array([not s.startswith("excluded") for s in self.status], dtype=bool)


def choose_source(rep: ReportInput, source: str = "auto") -> str:
    """The curve source for a report: ``auto`` is ``fractional`` for a fractional-model report, else ``bands``
    when the report has band values, else ``constant``.

    Raises
    ------
    InputError
        When the report lacks what the requested source needs.
    """
    where = None if rep.source == "<report>" else rep.source
    has_bands = any(c.bands for c in rep.conns)
    if source == "auto":
        return "fractional" if rep.fractional is not None else "bands" if has_bands else "constant"
    if source == "bands" and not has_bands:
        raise InputError("has no band values (re-run identify with --bands third-octave, or use --source constant)",
                         where)
    if source == "fractional" and rep.fractional is None:
        raise InputError("is not a fractional-model report (identify --model fractional)", where)
    if source == "constant" and rep.model == "fractional":
        raise InputError("holds the fractional model, which has no constant value: use --source fractional", where)
    if source not in SOURCES:
        raise InputError(f"unknown source {source!r} (expected {', '.join(SOURCES)})")
    return source


def log_grid(fmin: float, fmax: float, points_per_octave: int = POINTS_PER_OCTAVE) -> np.ndarray:
    """``ceil(n·log2(fmax/fmin)) + 1`` log-spaced frequencies from ``fmin`` to ``fmax`` (Hz), both included."""
    import numpy as np

    if not (0 < fmin <= fmax and math.isfinite(fmax)):
        raise InputError(f"frequency range {fmin:g}:{fmax:g} Hz is not 0 < FMIN <= FMAX")
    if fmax == fmin:
        return np.array([fmin])
    n = max(int(np.ceil(points_per_octave * np.log2(fmax / fmin))) + 1, 2)
    return np.geomspace(fmin, fmax, n)


def band_curve(conn: Conn) -> Curve:
    """The connection's band values at the bands' exact centres (every band listed; unusable ones excluded)."""
    import numpy as np

    pts = conn.bands or ()
    f = np.array([b.f_centre for b in pts])
    nan = np.full(f.size, np.nan)
    k, kl, kh, q, ql, qh = (nan.copy() for _ in range(6))
    status = []
    for i, b in enumerate(pts):
        s, im = b.values.get("stiffness"), b.values.get("imag")
        if b.status in EXCLUDED_BAND or s is None or im is None:
            status.append(f"excluded: {b.status}" + (f": {b.reason}" if b.reason else ""))
            continue
        k[i], (kl[i], kh[i]) = s
        q[i], (ql[i], qh[i]) = im
        status.append(b.status)
    return Curve(conn, "bands", f, k, q, (kl, kh), (ql, qh), tuple(status))


def fractional_curve(rep: ReportInput, conn: Conn, grid: np.ndarray) -> Curve:
    """The fractional Zener law of a connection on ``grid`` (Hz), with first-order intervals of ``k'`` and
    ``k''`` from the report's covariance of ``(k0, k∞, log τ, α)`` (Student t on the fit's dof)."""
    import numpy as np

    from frfid.engine.fractional import _jacobian, zener
    from frfid.engine.quantiles import t_ppf

    p = conn.params
    vals = [p["k0"].value, p["k_inf"].value, p["tau"].value, p["alpha"].value]
    w = 2.0 * np.pi * grid
    k = zener(w, *vals)
    fd = rep.fractional or {}
    cov = np.array(fd.get("covariance", {}).get(conn.name, np.full((4, 4), np.nan)), dtype=float)
    ci = None
    if cov.shape == (4, 4) and np.isfinite(cov).all():
        tq = float(t_ppf(0.5 + rep.confidence / 2.0, float(fd.get("dof", 1e6))))
        J = _jacobian(w, np.array([vals[0], vals[1], math.log(vals[2]), vals[3]]), 1)[:, 0, :]
        se_r = np.sqrt(np.clip(np.einsum("np,pq,nq->n", J.real, cov, J.real), 0, None))
        se_i = np.sqrt(np.clip(np.einsum("np,pq,nq->n", J.imag, cov, J.imag), 0, None))
        ci = ((k.real - tq * se_r, k.real + tq * se_r), (k.imag - tq * se_i, k.imag + tq * se_i))
    st = model_status(conn, ("k0", "k_inf", "tau", "alpha"))
    return Curve(conn, "fractional", grid, k.real, k.imag, ci[0] if ci else None, ci[1] if ci else None,
                 (st,) * grid.size)


def constant_curve(conn: Conn, grid: np.ndarray) -> Curve:
    """The whole-band (constant) model of a connection on ``grid`` (Hz); intervals of ``k'`` (kd, hysteretic)
    and ``k''`` (hysteretic: ``η`` and ``k`` combined to first order without their covariance — not given)."""
    import numpy as np

    p = conn.params
    w = 2.0 * np.pi * grid
    k0 = p["stiffness"].value
    storage = k0 - w**2 * p["mass"].value if "mass" in p else np.full(grid.size, k0)
    if "loss_factor" in p:
        loss = np.full(grid.size, p["loss_factor"].value * k0)
        loss_ci = None
    else:
        d = p["damping"]
        loss = w * d.value
        loss_ci = (w * d.ci[0], w * d.ci[1]) if d.ci else None
    s_ci = None
    if "mass" not in p and p["stiffness"].ci:
        s_ci = (np.full(grid.size, p["stiffness"].ci[0]), np.full(grid.size, p["stiffness"].ci[1]))
    keys = [k for k in ("stiffness", "damping", "loss_factor", "mass") if k in p]
    return Curve(conn, "constant", grid, storage, loss, s_ci, loss_ci, (model_status(conn, keys),) * grid.size)


def model_status(conn: Conn, keys: list[str] | tuple[str, ...]) -> str:
    """A model curve's status from its parameters': ``excluded: …`` when one is not determined (or not
    positive), ``unreliable`` when an interval is unreliable, ``weakly_determined`` when one is weak or
    consistent with 0, else ``ok``."""
    ps = [conn.params[k] for k in keys if k in conn.params]
    bad = [p.key for p in ps if p.status in ("undetermined", "negative")]
    if bad:
        return f"excluded: {', '.join(bad)} not determined or not positive"
    if any(not p.reliable for p in ps) or not conn.reliable:
        return "unreliable"
    if any(p.status in ("weak", "zero") for p in ps):
        return "weakly_determined"
    return "ok"


def curves(rep: ReportInput, source: str, frequencies: tuple[float, float] | None = None,
           points_per_octave: int = POINTS_PER_OCTAVE) -> list[Curve]:
    """Every connection's curve from ``source`` (see :func:`choose_source`).

    Parameters
    ----------
    frequencies
        ``(fmin, fmax)`` Hz of a model curve's grid; default for the fractional model the range its fit used;
        needed for a constant model.
    """
    src = choose_source(rep, source)
    if src == "bands":
        return [band_curve(c) for c in rep.conns if c.bands is not None]
    if frequencies is None:
        if src == "constant":
            raise InputError("a constant-model report holds no frequency axis: give --frequencies FMIN:FMAX (Hz) "
                             "for the table's rows", None if rep.source == "<report>" else rep.source)
        lo, hi = (rep.fractional or {})["frequency_range_hz"]
        frequencies = (float(lo), float(hi))
    grid = log_grid(*frequencies, points_per_octave)
    if src == "fractional":
        return [fractional_curve(rep, c, grid) for c in rep.conns]
    return [constant_curve(c, grid) for c in rep.conns]
