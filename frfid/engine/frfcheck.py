"""Stage: the identified connections checked against the measured FRFs themselves (an FBS plausibility check).

Coupling the free state with the identified connections predicts the connected state,

    H_pred(ω) = (H_free(ω)⁻¹ + Zc_fit(ω))⁻¹

over every DOF both states measure completely (the check set: a connection missing at a DOF beside the
identified ones shows there). Per entry of the upper triangle, over the lines the fit used (at most
:data:`MAX_LINES`, evenly spread), frfid reports

- ``relative_error``: ``sqrt(Σ |H_conn − H_pred|² / Σ |H_conn|²)``;
- ``frac``: the frequency-response assurance criterion ``|Σ H_conn* H_pred|² / (Σ |H_conn|² Σ |H_pred|²)``;
- ``noise_ratio``: the median over lines of ``|H_conn − H_pred|² / E|…|²`` divided by ``ln 2`` — about 1 when
  the difference is the measurements' noise (``|r|²/E|r|²`` of circular Gaussian noise is a unit exponential,
  median ``ln 2``). ``E|r|²`` is the noise model's (scaled to the noise seen in the FRFs themselves,
  ``s_frf``, else the fit's noise scale: the fit's own scale grows with a misfit and would hide it) of the
  measured connected entry plus that of the free state propagated through the coupling, ``δH_pred = T δH_free Tᵀ`` with
  ``T = H_pred H_free⁻¹``, plus the fitted parameters' own scatter propagated the same way,
  ``δH_pred = −H_pred δZc H_pred`` with ``δZc`` from the fit's covariance (:func:`_parameter_power`). The median
  keeps the few lines near resonances where a smooth error leaves the noise (a window's residual smoothing) from
  deciding it.

  The parameters' share matters where many connections are each determined to a few per cent: on twelve grounded
  springs of a beam (1 % noise, the benchmark's pair) it is what separates the entries between DOFs far apart
  from their noise — left out, a correct set-up was reported as not reproducing 38 of 78 entries (up to 5×
  the noise). The covariance is taken at the FRFs' own noise too (:func:`_noise_share`): a viscous model
  fitted to a Zener mount (residuals 8× the noise) inflates its parameters' covariance ~100-fold, and allowed
  for in full it hid the 50 % misfit (worst entry 1.5× the noise; 20× at the FRFs' noise).

A warning says when an entry's difference exceeds what the noise explains (``noise_ratio`` above
:data:`NOISE_RATIO`) *and* matters (``relative_error`` above :data:`RELATIVE_ERROR`): a connection missing or at
the wrong DOF, a wrong parameter model (the connection's stiffness depends on frequency), states that do not
belong together. The arrays of the driving points are kept for the overlay plot (:mod:`frfid.plot`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from frfid.engine.fit import model_c
from frfid.engine.law import Law
from frfid.engine.noise import carried_variances, entry_variances, repeat_variances, symmetrisation_factor
from frfid.engine.noisefloor import entry_variances_floor, sensor_power
from frfid.engine.stiffness import invert
from frfid.engine.wholeband import Fitted

MAX_LINES = 1024
"""Most lines the check reads (evenly spread over the used ones)."""
MIN_LINES = 128
"""… and the fewest it reads where :data:`PARAMETER_WORK` would allow fewer."""
PARAMETER_WORK = 200_000_000
"""Connections × entries × touched entries, summed over the lines read, that the parameters' share may cost: with
many connections and check DOFs the check reads fewer lines, evenly spread. 24 grounded DOFs (1.7·10⁵ a line):
1,024 lines, the share 0.18 s of a 1.4 s run at 4,096 lines; a full joint matrix over 24 DOFs (~2·10⁶ a line):
:data:`MIN_LINES`."""
CHUNK = 128
"""Lines per block of the check's arrays (a dozen ``(CHUNK, m, m)`` complex arrays at a time)."""
NOISE_RATIO = 4.0
"""An entry's median normalised difference power above this is beyond noise (its rms twice the noise)."""
RELATIVE_ERROR = 0.01
"""… and its relative error above this matters (1 % of the entry's power)."""
PARAMETER_FACTOR = 2.0
"""Standard uncertainties of the fitted parameters allowed for in the expected difference power."""
IN_SITU = ("in-situ identification: no free state was measured, so there is none to couple the joints to; the "
           "check of the in-situ condition (the A–B entries no joint reaches) stands for it")
"""``diagnostics.frf_check.skipped`` of an in-situ run."""
PARAMETER_CHUNK = 32
"""Lines per block of the parameters' share (:func:`_parameter_power`)."""
PLOT_ENTRIES = 4
"""Driving points kept for the overlay plot."""


@dataclass
class FRFCheck:
    """The check's numbers per entry and, for the plot, the driving points' FRFs on the lines read."""

    dofs: list[str]
    entries: list[dict[str, Any]]
    frequency: np.ndarray = field(default_factory=lambda: np.zeros(0))
    measured: dict[str, np.ndarray] = field(default_factory=dict)
    predicted: dict[str, np.ndarray] = field(default_factory=dict)
    free: dict[str, np.ndarray] = field(default_factory=dict)
    model: str = ""
    """The parameter model whose connections were coupled."""
    skipped: str = ""
    """Why the check did not run (empty: it ran)."""

    @property
    def worst(self) -> dict[str, Any] | None:
        live = [e for e in self.entries if math.isfinite(e["noise_ratio"])]
        return max(live, key=lambda e: (e["noise_ratio"] > NOISE_RATIO, e["relative_error"]), default=None)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [e for e in self.entries if e["noise_ratio"] > NOISE_RATIO and e["relative_error"] > RELATIVE_ERROR]

    def diagnostics(self) -> dict[str, Any]:
        """``diagnostics.frf_check``."""
        return {"dofs": self.dofs, "model": self.model, "lines": int(self.frequency.size), "passed": not self.failed,
                "limits": {"noise_ratio": NOISE_RATIO, "relative_error": RELATIVE_ERROR},
                "worst": self.worst, "entries": self.entries, **({"skipped": self.skipped} if self.skipped else {})}


def whole_band_law(f: Fitted) -> Law:
    """The whole-band fit's law, linear in its parameters ``[θ_re, θ_im]`` (their covariance's order: part,
    basis function, connection)."""
    mdl, fit = f.model, f.fit
    E = fit.theta_re.shape[1]

    def jacobian(w: np.ndarray) -> np.ndarray:
        beta = np.concatenate([mdl.re_basis(w), 1j * mdl.im_basis(w)], axis=1)  # (n, A)
        J = np.zeros((w.size, E, beta.shape[1], E), complex)
        J[:, np.arange(E), :, np.arange(E)] = beta  # connection e's value depends on its own parameters only
        return J.reshape(w.size, E, -1)

    return Law(mdl.name, lambda w: model_c(mdl.re_basis(w), mdl.im_basis(w), fit.theta_re, fit.theta_im),
               jacobian, np.block([[fit.cov_re, fit.cov_x], [fit.cov_x.T, fit.cov_im]]), f.s_bar)


def frf_check(f: Fitted, law: Law | None = None,
              subject: str = "the identified connections") -> tuple[FRFCheck, list[str]]:
    """The check (see the module notes) and its warning, if any; ``law``: the connections coupled (the
    whole-band fit's when None), ``subject`` what the warning names."""
    law = law or whole_band_law(f)
    p = f.problem
    if not p.identity.two_states:  # in situ: the "free" state is the assembled one; there is nothing to couple
        return FRFCheck([d.name for d in p.check_dofs], [], model=law.name, skipped=IN_SITU), []
    dofs = p.check_dofs
    rows = np.nonzero(f.used[f.ok])[0]
    # the parameters' share costs (connections × entries × touched entries) a line: many connections, fewer lines
    work = max(1, p.check.B.shape[1] * (len(p.check_dofs) * (len(p.check_dofs) + 1) // 2) * len(p.check.touched))
    most = int(min(MAX_LINES, max(MIN_LINES, PARAMETER_WORK // work)))
    if rows.size > most:
        rows = rows[np.unique(np.linspace(0, rows.size - 1, most).round().astype(np.intp))]
    lines = f.ok[rows]  # aligned line positions
    names = [d.name for d in dofs]
    if lines.size == 0:
        return FRFCheck(names, []), []
    m = len(dofs)
    iu = np.triu_indices(m)
    sums = np.zeros((4, iu[0].size), complex)  # Σ|H_c|², Σ|H_p|², Σ|r|², Σ H_c* H_p per entry
    ratios, kept = [], []
    plot = {d.name: ([], [], []) for d in p.dofs[:PLOT_ENTRIES]}
    for start in range(0, lines.size, CHUNK):  # a few blocks of lines: the arrays stay small beside the states
        blk = lines[start:start + CHUNK]
        Hc, Hp, Hf, r, var, good = _block(f, blk, law)
        hc, hp, rr, v = Hc[good][:, iu[0], iu[1]], Hp[good][:, iu[0], iu[1]], r[good][:, iu[0], iu[1]], \
            var[good][:, iu[0], iu[1]] + _parameter_power(f, law, Hp[good], blk[good], iu)
        sums += [np.sum(np.abs(hc) ** 2, axis=0), np.sum(np.abs(hp) ** 2, axis=0), np.sum(np.abs(rr) ** 2, axis=0),
                 np.sum(hc.conj() * hp, axis=0)]
        ratios.append(np.abs(rr) ** 2 / np.maximum(v, (1e-9 * np.abs(hc)) ** 2))  # floor: round-off (exact data)
        kept.append(blk[good])
        for d, (meas, pred, free) in plot.items():
            a = names.index(d)
            meas.append(Hc[good, a, a]), pred.append(Hp[good, a, a]), free.append(Hf[good, a, a])
    ratio = np.concatenate(ratios)
    out = FRFCheck(names, [], p.frequency[np.concatenate(kept)], model=law.name)
    for e, (i, j) in enumerate(zip(*iu, strict=True)):
        pc, pp, r2, cross = float(sums[0, e].real), float(sums[1, e].real), float(sums[2, e].real), sums[3, e]
        if pc == 0 or pp == 0:  # an entry exactly 0 (between separately measured substructures)
            continue
        out.entries.append({"response": names[i], "reference": names[j], "relative_error": math.sqrt(r2 / pc),
                            "frac": float(abs(cross) ** 2 / (pc * pp)),
                            "noise_ratio": float(np.median(ratio[:, e]) / math.log(2.0))})
    for d, (meas, pred, free) in plot.items():
        out.measured[d], out.predicted[d], out.free[d] = (np.concatenate(x) for x in (meas, pred, free))
    warnings = []
    bad = out.failed
    if bad:
        worst = max(bad, key=lambda e: e["relative_error"])
        warnings.append(f"{subject} do not reproduce the measured connected FRFs: "
                        f"{worst['response']}/{worst['reference']} differs from the coupled prediction by "
                        f"{100 * worst['relative_error']:.3g} % (FRAC {worst['frac']:.4f}), "
                        f"{worst['noise_ratio']:.3g}× the noise"
                        + (f", {len(bad) - 1} more entr{'y' if len(bad) == 2 else 'ies'} likewise" if len(bad) > 1
                           else "") + ": a connection missing or misplaced, or a parameter model that does not "
                        "describe it? (diagnostics.frf_check)")
    return out, warnings


def _block(f: Fitted, lines: np.ndarray, law: Law) -> tuple[np.ndarray, ...]:
    """On some aligned lines: the measured connected, predicted and free matrices over the check DOFs, the
    difference, its expected power under the noise model and the lines where both inverses exist."""
    p = f.problem
    Hc, Uc = _state(f, p.conn, lines, "connected")
    Hf, Uf = _state(f, p.fr, lines, "free")
    c = law.c(p.omega[lines])  # (n, E)
    m = Hc.shape[1]
    Zt = c.real @ p.check.B.T + 1j * (c.imag @ p.check.B.T)  # (n, T')
    Z = np.zeros((lines.size, m, m), complex)
    tk, tl = p.check.touched[:, 0], p.check.touched[:, 1]
    Z[:, tk, tl] = Zt
    Z[:, tl, tk] = Zt
    Zf, bad_f, _ = invert(Hf)
    Hp, bad_p, _ = invert(Zf + Z)
    P = np.abs(np.matmul(Hp, Zf)) ** 2  # |T|², T = H_pred H_free⁻¹
    s = f.s_frf if f.s_frf > 0 else f.s_bar
    s2 = s**2 if s > 0 else 1.0
    var = s2 * (Uc + np.matmul(np.matmul(P, Uf), np.swapaxes(P, 1, 2)))
    return Hc, Hp, Hf, Hc - Hp, var, ~(bad_f | bad_p)


def _parameter_power(f: Fitted, law: Law, Hp: np.ndarray, lines: np.ndarray,
                     iu: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """``E|δH_pred|²`` per line and upper-triangle entry from the law's parameter covariance, ``(n, U)``.

    ``Zc = Σ_e c_e(ω) P_e`` (``P_e`` connection ``e``'s symmetric pattern over the check DOFs, ``c_e`` its
    dynamic stiffness), so to first order ``δH_pred = −Σ_e δc_e H_pred P_e H_pred`` with ``δc = J δx`` (the law's
    Jacobian) and ``E|δH|² = Σ_ef G_e S_ef conj(G_f)``, ``G_e = H_pred P_e H_pred``, ``S = J C Jᴴ``. A parameter
    the lines cannot determine (no finite variance) adds nothing here: its estimate is reported as undetermined
    anyway."""
    if Hp.shape[0] > PARAMETER_CHUNK:  # its (lines, connections, entries) arrays a few at a time
        return np.concatenate([_parameter_power(f, law, Hp[k:k + PARAMETER_CHUNK], lines[k:k + PARAMETER_CHUNK],
                                                iu) for k in range(0, Hp.shape[0], PARAMETER_CHUNK)])
    p = f.problem
    if Hp.shape[0] == 0:
        return np.zeros((0, iu[0].size))
    tk, tl = p.check.touched[:, 0], p.check.touched[:, 1]
    # H P_t H for each touched entry t (its pattern: 1 at (tk, tl) and (tl, tk)), upper triangle: (n, U, T')
    A = Hp[:, :, tk][:, iu[0], :] * np.swapaxes(Hp[:, tl, :][:, :, iu[1]], 1, 2)
    off = tk != tl
    if off.any():
        A[:, :, off] += Hp[:, :, tl[off]][:, iu[0], :] * np.swapaxes(Hp[:, tk[off], :][:, :, iu[1]], 1, 2)
    G = np.swapaxes(np.matmul(A, p.check.B.astype(complex)), 1, 2)  # (n, E, U): H P_e H
    del A
    J = law.jacobian(p.omega[lines])  # (n, E, K)
    C = np.where(np.isfinite(law.cov), law.cov, 0.0) * _noise_share(f, law)
    S = np.matmul(np.matmul(J, C), np.swapaxes(J.conj(), 1, 2))  # (n, E, E): covariance of δc(ω), complex
    return PARAMETER_FACTOR**2 * np.maximum(np.sum(G * np.matmul(S, G.conj()), axis=1).real, 0.0)


def _noise_share(f: Fitted, law: Law) -> float:
    """The share of the law's parameter covariance the FRFs' own noise explains: ``(s_frf / s)²`` when the fit's
    residual scale ``s`` exceeds the noise seen in the FRFs (a misfit's share is what the check looks for:
    allowed for, a wrong model would widen its own allowance), else 1."""
    if f.s_frf > 0 and law.scale > f.s_frf:
        return (f.s_frf / law.scale) ** 2
    return 1.0


def _state(f: Fitted, state, lines: np.ndarray, key: str) -> tuple[np.ndarray, np.ndarray]:
    """A state's symmetrised FRF matrices over the check DOFs on ``lines`` and their unit-scale variances under
    the run's noise model (the floor model without its leakage term, which needs neighbouring lines)."""
    dofs = f.problem.check_dofs
    noise = f.noise
    alpha = symmetrisation_factor(state.direct_mask(dofs))
    H, aux, _ = state.load(lines, dofs, noise.coherence, variance=noise.variance)
    coh = None if noise.variance else aux
    if noise.variance:
        U = carried_variances(aux, alpha)
    elif noise.repeats:
        U = repeat_variances(H, state.load_variance(lines, dofs), alpha)
    elif noise.floor_coefs is not None:
        a, b, _ = noise.floor_coefs[key]
        U = entry_variances_floor(H, alpha, a, b, sensor_power(state, lines))
    else:
        U = entry_variances(H, alpha, coh, noise.averages[key])
    return 0.5 * (H + np.swapaxes(H, 1, 2)), U
