"""Uncertainty budget: the statistical (type A) standard error combined with declared type-B terms (GUM).

The interval frfid computes from the scatter of the fit (type A) cannot see errors that are the same on every
line: a sensor calibration error scales the FRFs smoothly and fits perfectly. A test engineer declares such terms
as relative standard uncertainties (type B); this module propagates them to every parameter and combines them
with the statistical one:

- ``calibration``: the sensors' calibration (response over force sensitivity, the two combined in quadrature),
  **shared by both states** (the same sensors and calibration): ``H`` of both states scales by ``1 + a``, hence
  ``Zc`` by ``1/(1 + a)`` exactly and every stiffness, damping and mass by the same factor — fully correlated
  between the states, so the term is ``u · |θ|`` (and 0 for the loss factor, a ratio).
- ``calibration_connected``, ``calibration_free``: a further calibration error of one state only (sensors
  re-mounted, re-calibrated or exchanged between the measurements), independent of the other state. Then
  ``Zc`` is no longer simply scaled: ``δZc = −a_c H_c⁻¹ + a_f H_f⁻¹`` — each state's own dynamic stiffness,
  which can be far larger than ``Zc`` (a stiff structure: ``Zc`` is a small difference of large numbers). The
  term is propagated through the fit exactly (its linear estimator applied to ``−H_c⁻¹`` and ``H_f⁻¹``).
- ``type_b``: any other relative term of the rig or the installation, applied as ``u · |θ|`` to every parameter.

Combination (GUM): ``u_c² = u_A² + Σ u_B²``; the effective degrees of freedom by Welch–Satterthwaite with the
declared terms taken as exactly known (``ν_B = ∞``): ``ν_eff = ν_A (u_c / u_A)⁴``; the coverage factor is the
Student-t quantile ``t_{ν_eff}((1 + p)/2)`` at the result's confidence level ``p``, and the total interval is
``θ ± k u_c``. The statistical interval stays beside it, unchanged.

**Estimated terms.** frfid also estimates systematic errors of its own inputs (the H1 estimator's force-noise
bias, :mod:`frfid.engine.h1bias`; the window's smoothing, :mod:`frfid.engine.leakage`). Each such term is given
as a :class:`Systematic`: the change of the touched entries of ``Zc`` on every line per standard uncertainty of
the term (a profile over frequency, fully correlated along it), which the fit's linear estimator turns into a
standard uncertainty of every parameter. These terms are part of the *headline* interval (``Estimate`` of the
result, the report's ``ci``, the gates): ``u² = u_A² + Σ u_est²``, Welch–Satterthwaite as above; the statistical
interval alone is kept in ``ConnectionResult.statistical``, and each term's share of ``u²`` in
``ConnectionResult.systematic_terms``. Declared terms then add to the headline in the total interval.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from frfid.engine.fit import FitResult, LineStats, Model, fit_part
from frfid.engine.options import TERMS, declared_terms
from frfid.engine.quantiles import t_ppf
from frfid.engine.result import ConnectionResult, Estimate
from frfid.engine.systematic import Systematic, state_changes
from frfid.engine.wholeband import Fitted

__all__ = ["TERMS", "Systematic", "apply_budget", "check_terms", "combine", "needs_states", "parameter_shifts",
           "state_sensitivities"]

PER_STATE_TERMS = ("calibration_connected", "calibration_free")
"""The terms that need each state's own dynamic stiffness (:func:`state_sensitivities`)."""


check_terms = declared_terms
"""The declared terms, validated (:func:`frfid.engine.options.declared_terms`)."""


def needs_states(terms: Mapping[str, float]) -> bool:
    """True when a declared term concerns one state only (the scan then keeps the connected state's inverse)."""
    return bool(set(PER_STATE_TERMS) & set(terms))


def apply_budget(f: Fitted, results: list[ConnectionResult], diag: dict,
                 systematic: Sequence[Systematic] = ()) -> None:
    """The estimated terms into every parameter's headline interval (the statistical one kept beside it), then
    the declared type-B terms on top (``ConnectionResult.budget``), the declared terms into
    ``diag["uncertainty_budget"]``."""
    if systematic:
        add_estimated(f, results, systematic)
    terms = f.options.uncertainty
    if not terms:
        return
    sens = (state_sensitivities(f.stats, f.problem.patterns.B, f.model, f.fit, f.lines.rows("zc"))
            if needs_states(terms) else None)
    combine(results, terms, f.dof_t, f.options.confidence, sens)
    diag["uncertainty_budget"] = dict(terms)


def add_estimated(f: Fitted, results: list[ConnectionResult], systematic: Sequence[Systematic]) -> None:
    """Each parameter's headline ``Estimate`` widened by the estimated terms (GUM, Welch–Satterthwaite with the
    terms taken as known), the statistical one into ``ConnectionResult.statistical`` and the components and
    their shares of the variance into ``ConnectionResult.systematic_terms``."""
    shifts = [(t.name, parameter_shifts(f.stats, f.problem.patterns.B, f.model, f.fit, t.dz)) for t in systematic]
    p = 0.5 + f.options.confidence / 2.0
    for e, cr in enumerate(results):
        for name, est in list(cr.parameters.items()):
            u_a = est.std_error
            if not math.isfinite(u_a) or name not in shifts[0][1]:
                continue
            parts: dict[str, float] = {}
            for t, sh in shifts:
                parts[t] = parts.get(t, 0.0) + float(sh[name][e]) ** 2
            comp = {"statistical": u_a, **{t: math.sqrt(v) for t, v in parts.items()}}
            var = sum(v**2 for v in comp.values())
            if var <= u_a**2:
                continue
            nu_a = est.dof if est.dof is not None else f.dof_t
            nu = nu_a * var**2 / u_a**4 if u_a > 0 else math.inf
            cr.statistical[name] = est
            cr.parameters[name] = Estimate.of(est.value, var, float(t_ppf(p, nu)), nu if math.isfinite(nu) else None)
            cr.systematic_terms[name] = {"components": comp, "shares": {k: v**2 / var for k, v in comp.items()}}


def parameter_shifts(ls: LineStats, B: np.ndarray, mdl: Model, fit: FitResult,
                     dz: np.ndarray) -> dict[str, np.ndarray]:
    """The change of every parameter (``(E,)`` per name, SI) when the touched entries of ``Zc`` change by ``dz``
    (complex ``(n, T)`` over the fit's lines): the fit's linear estimator with its weights and line factors."""
    phi, psi = mdl.re_basis(ls.omega), mdl.im_basis(ls.omega)
    wz = ls.w * dz
    y = wz.real @ B + 1j * (wz.imag @ B)
    alt = replace(ls, z=dz, y=y)
    tr, ti = fit_part(alt, fit.h, phi, "re").theta, fit_part(alt, fit.h, psi, "im").theta
    s = {name: tr[a] for a, name in enumerate(mdl.re_names)}
    if mdl.name == "hysteretic":
        k, h = fit.theta_re[0], fit.theta_im[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            s["loss_factor"] = np.where(k != 0, (ti[0] - (h / k) * tr[0]) / k, 0.0)
    else:
        s["damping"] = ti[0]
    return s


def state_sensitivities(ls: LineStats, B: np.ndarray, mdl: Model, fit: FitResult, z_conn: np.ndarray,
                        ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Change of every parameter per unit relative calibration error of the connected and of the free state.

    Parameters
    ----------
    ls
        The final fit's line statistics (``ls.z`` the touched entries of ``Zc``).
    B
        Pattern matrix ``(T, E)``.
    mdl
        Parameter model.
    fit
        The final fit.
    z_conn
        Touched entries of the connected state's inverse ``H_c⁻¹`` on the same lines, complex ``(n, T)``.

    Returns
    -------
    conn, free
        Per parameter name, ``(E,)`` arrays in the parameter's SI unit per unit relative error.
    """
    conn, free = state_changes(ls.z, z_conn)
    return parameter_shifts(ls, B, mdl, fit, conn), parameter_shifts(ls, B, mdl, fit, free)


def combine(results: list[ConnectionResult], terms: Mapping[str, float], dof_a: float, confidence: float,
            sens: tuple[dict[str, np.ndarray], dict[str, np.ndarray]] | None) -> None:
    """Attach the budget to every determined parameter of ``results`` (``ConnectionResult.budget``).

    Parameters
    ----------
    results
        Connection results (their ``std_error`` is the type-A term).
    terms
        Declared relative standard uncertainties (:data:`TERMS`), already checked.
    dof_a
        Degrees of freedom of the statistical term.
    confidence
        Level of the total interval.
    sens
        From :func:`state_sensitivities` (needed for the per-state calibration terms).
    """
    if not terms:
        return
    for e, cr in enumerate(results):
        for name, est in cr.parameters.items():
            u_a = est.std_error
            if not math.isfinite(u_a):
                continue
            theta = est.value
            comp: dict[str, float] = dict(cr.systematic_terms[name]["components"]) if name in cr.systematic_terms else \
                {"statistical": u_a}
            if "calibration" in terms:
                shared = -theta if name != "loss_factor" else 0.0  # both states scaled alike: Zc/(1+a)
                comp["calibration"] = abs(shared) * terms["calibration"]
            if sens is not None:
                for key, s in (("calibration_connected", sens[0]), ("calibration_free", sens[1])):
                    if key in terms:
                        comp[key] = abs(float(s[name][e])) * terms[key]
            if "type_b" in terms:
                comp["type_b"] = abs(theta) * terms["type_b"]
            u_c = math.sqrt(sum(v**2 for v in comp.values()))
            nu_a = est.dof if est.dof is not None else dof_a  # the parameter's own, where the fit gives one
            nu = nu_a * (u_c / u_a) ** 4 if u_a > 0 else math.inf
            k = float(t_ppf(0.5 + confidence / 2.0, nu))
            kind = ("total: statistical (type A), estimated systematic and declared type-B terms combined (GUM)"
                    if name in cr.systematic_terms else
                    "total: statistical (type A) and declared type-B terms combined (GUM)")
            cr.budget[name] = {"kind": kind,
                               "std_uncertainty": u_c, "coverage_factor": k,
                               "effective_dof": nu if math.isfinite(nu) else None,
                               "ci": [theta - k * u_c, theta + k * u_c], "components": comp}
