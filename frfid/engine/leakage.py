"""Stage 1c: the analysis window's smoothing of the FRFs — undone where the window is known, carried where not.

An H1 estimate from windowed frames is, in expectation, the true FRF averaged over neighbouring lines with the
window's power kernel ``p_j`` (:mod:`frfid.windows`): to second order

    Ĝ_n = G_n + ½ σ² Δ²G_n,     Δ²G_n = G_{n+1} − 2 G_n + G_{n−1},   σ² = Σ j² p_j  (Hann 1/3, flat-top 1.55)

in the quantity the analyser estimated (the file's). The bias is smooth in frequency, the same in every average,
largest at lightly damped resonances, and invisible to any noise statistic; at a resonance with a half-power
bandwidth of ``b`` lines it is of relative order ``σ²/b²``.

- **Window known** (the file's dataset 1858 or HDF5 attribute, or ``window``): the smoothing is undone on
  loading, ``G ← Ĝ − ½ σ² Δ²Ĝ`` (:attr:`frfid.engine.inputs.State.smoothing`), so that weights, the fit, the
  intervals, the bands and the trend check all see corrected FRFs. What remains is of fourth order (``(σ²/2)²
  Δ⁴G``; exactly so for a periodic excitation, whose kernel is the line-domain one; to fourth order also for
  continuous random excitation, whose continuous Hann kernel has the same second and fourth moments). Lines where
  the correction exceeds :data:`TAYLOR_LIMIT` of the FRF matrix (a resonance narrower than about two lines: the
  expansion fails) are left out with reason ``"leakage"``.
- **Window not known**: nothing is corrected; the smoothing a Hann window (the usual one for random excitation)
  would have caused, ``(1/6) Δ²Ĝ``, is carried as an estimated type-B term ``leakage`` of the budget, through
  the fit's linear estimator (:mod:`frfid.engine.budget`), and into the trend check's band values.
- **Rectangular** (``rect``, ``none``): no smoothing — frfid takes the excitation to have been leakage-free
  (burst random, periodic chirp, an impact that dies out in the frame); a rectangular window on continuous random
  noise leaks without bound and no second-order correction exists for it.
- **Exponential** (impact tests, ``exponential:τ``): the window multiplies a transient by ``e^{−t/τ}``, so the
  measured FRFs are the transfer functions at ``s = iω + a``, ``a = 1/τ``, exactly — and so is the identity:
  ``Zc_meas(ω) = Zc(iω + a)``. For models analytic in ``s`` the fitted parameters map back exactly
  (``kd``: ``k = k' − a d'``; ``kdm``: ``m = m'``, ``d = d' − 2a m'``, ``k = k' − a d' + a² m'``), with their
  covariance; the hysteretic, per-band and fractional models are not analytic in ``s`` and are left as measured,
  with a warning.

This module plans the correction and works on the scan's chunks; what follows the fit (the carried term, the
lines it dominates, the exponential window's mapping) is :mod:`frfid.engine.leakfit`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from frfid.engine.options import Options, parse_window
from frfid.engine.prepare import Problem
from frfid.windows import COSINE_SUMS, correlation_lags, second_moment

TAYLOR_LIMIT = 0.1
"""Lines whose smoothing correction exceeds this fraction of the FRF matrix (Frobenius norms, either state) are
left out: there the second-order expansion's next term is no longer below ~1 % of the FRF."""
UNKNOWN_AS = "hann"
"""The window whose smoothing is carried when a file does not say (the usual one for random excitation)."""


@dataclass
class Leakage:
    """What the stage found and does, per state and dataset.

    Attributes
    ----------
    windows
        ``{"connected" | "free": [(window or None, τ or None) per dataset]}`` as used.
    modes
        Per state and dataset: ``"corrected"``, ``"none"`` (no smoothing), ``"unknown"`` (carried) or
        ``"exponential"``.
    """

    windows: dict[str, list[tuple[str | None, float | None]]]
    modes: dict[str, list[str]]
    notices: list[str] = field(default_factory=list)

    @property
    def carry(self) -> bool:
        """Some dataset's window is unknown: its would-be smoothing is carried as a type-B term."""
        return any(m == "unknown" for v in self.modes.values() for m in v)

    @property
    def corrected(self) -> bool:
        return any(m == "corrected" for v in self.modes.values() for m in v)

    def carried_coefficients(self, key: str) -> list[float]:
        """Per dataset of a state, the coefficient of ``Δ²Ĝ`` carried (``½ σ²`` of :data:`UNKNOWN_AS` for an
        unknown window, else 0)."""
        s = 0.5 * second_moment(UNKNOWN_AS)
        return [s if m == "unknown" else 0.0 for m in self.modes[key]]

    @property
    def correlation_lags(self) -> int:
        """The longest correlation length over lines any dataset's window gives its errors (an unknown window
        taken as Hann's; :func:`frfid.windows.correlation_lags`)."""
        return max((correlation_lags(w) if w != "exponential" else 0 for v in self.windows.values() for w, _ in v),
                   default=0)

    @property
    def exponential(self) -> float | None:
        """``a = 1/τ`` (1/s) when every dataset of both states has the same exponential window, else None."""
        taus = {tau for v in self.windows.values() for _, tau in v}
        kinds = {m for v in self.modes.values() for m in v}
        if kinds == {"exponential"} and len(taus) == 1:
            return 1.0 / float(next(iter(taus)))  # type: ignore[arg-type]
        return None

    def diagnostics(self) -> dict[str, Any]:
        """``diagnostics.leakage``."""
        return {"windows": {k: [{"window": w, "tau_s": t, "treatment": m}
                                for (w, t), m in zip(v, self.modes[k], strict=True)]
                            for k, v in self.windows.items()},
                "taylor_limit": TAYLOR_LIMIT}


def plan_leakage(problem: Problem, options: Options) -> tuple[Problem, Leakage]:
    """Each dataset's window (the file's; ``options.window`` where the file does not say), what is done about
    it, and the problem with the known windows' smoothing undone on loading (:attr:`State.smoothing`)."""
    given = parse_window(options.window) if options.window is not None else None
    windows: dict[str, list[tuple[str | None, float | None]]] = {}
    modes: dict[str, list[str]] = {}
    notices: list[str] = []
    states = {}
    for key, state in (("connected", problem.conn), ("free", problem.fr)):
        ws, ms, coefs = [], [], []
        for ds in state.datasets:
            w, tau = (ds.window, ds.window_tau) if ds.window is not None else (given or (None, None))
            if w is None:
                mode = "unknown"
            elif w == "exponential":
                mode = "exponential"
            elif w in COSINE_SUMS and second_moment(w) > 0:
                mode = "corrected"
            else:
                mode = "none"
            ws.append((w, tau))
            ms.append(mode)
            coefs.append(0.5 * second_moment(w) if mode == "corrected" else 0.0)
        windows[key], modes[key] = ws, ms
        states[key] = replace(state, smoothing=coefs) if any(coefs) else state
    out = Leakage(windows, modes, notices)
    if out.carry:
        notices.append("analysis window not stated in the files: the smoothing a Hann window would cause is carried "
                       "as an uncertainty (leakage), nothing corrected; give --window (hann, flattop, rect, "
                       "exponential:TAU) to correct it")
    mixed = {m for v in modes.values() for m in v}
    if "exponential" in mixed and out.exponential is None:
        notices.append("exponential windows differ between the files (or only some have one): the measured FRFs are "
                       "left as they are, the parameters not mapped back")
    if any(states[k] is not s for k, s in (("connected", problem.conn), ("free", problem.fr))):
        problem = replace(problem, conn=states["connected"], fr=states["free"])
    return problem, out


def chunk_bias(problem: Problem, leak: Leakage, sl: slice, Hc: np.ndarray, Hf: np.ndarray,
               est: np.ndarray) -> np.ndarray | None:
    """On lines ``sl`` of the scan, the carried smoothing's change of the touched entries of ``Zc``, complex
    ``(n, T)`` (None when no window is unknown); ``Hc``, ``Hf`` the chunk's symmetrised FRF matrices."""
    if not leak.carry:
        return None
    dofs = problem.check_dofs
    bc = problem.conn.smoothing_bias(sl, dofs, leak.carried_coefficients("connected"))
    bf = problem.fr.smoothing_bias(sl, dofs, leak.carried_coefficients("free"))
    return problem.identity.bias(Hc, Hf, _sym(bc), _sym(bf), problem.patterns, est)


def chunk_ratio(problem: Problem, sl: slice, Hc: np.ndarray, Hf: np.ndarray) -> np.ndarray | None:
    """On lines ``sl``, the larger of the two states' ``‖½σ²Δ²Ĝ‖ / ‖G‖`` (Frobenius, over the check DOFs, in
    receptance): how large the smoothing correction is against the FRFs (None when nothing is corrected)."""
    out = None
    dofs = problem.check_dofs
    for state, H in ((problem.conn, Hc), (problem.fr, Hf)):
        if state.smoothing is None or not any(state.smoothing):
            continue
        b = state.smoothing_bias(sl, dofs, state.smoothing)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.linalg.norm(b.reshape(b.shape[0], -1), axis=1) / np.linalg.norm(H.reshape(H.shape[0], -1), axis=1)
        r = np.nan_to_num(r, nan=0.0, posinf=np.inf)
        out = r if out is None else np.maximum(out, r)
    return out


def screen_leakage(reason: np.ndarray, ratio: np.ndarray | None) -> np.ndarray:
    """``reason`` with the candidate lines whose smoothing correction exceeds :data:`TAYLOR_LIMIT` marked
    ``"leakage"`` (never all of them)."""
    if ratio is None:
        return reason
    bad = (reason == "") & (ratio > TAYLOR_LIMIT)
    if not bad.any() or bad.sum() == (reason == "").sum():
        return reason
    out = reason.copy()
    out[bad] = "leakage"
    return out


def _sym(H: np.ndarray) -> np.ndarray:
    return 0.5 * (H + np.swapaxes(H, 1, 2))


__all__ = ["TAYLOR_LIMIT", "Leakage", "chunk_bias", "chunk_ratio", "plan_leakage", "screen_leakage"]
