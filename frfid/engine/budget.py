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
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from frfid.engine.fit import FitResult, LineStats, Model, fit_part
from frfid.engine.options import TERMS, declared_terms
from frfid.engine.quantiles import t_ppf
from frfid.engine.result import ConnectionResult
from frfid.engine.wholeband import Fitted

__all__ = ["TERMS", "apply_budget", "check_terms", "combine", "needs_states", "state_sensitivities"]

PER_STATE_TERMS = ("calibration_connected", "calibration_free")
"""The terms that need each state's own dynamic stiffness (:func:`state_sensitivities`)."""


check_terms = declared_terms
"""The declared terms, validated (:func:`frfid.engine.options.declared_terms`)."""


def needs_states(terms: Mapping[str, float]) -> bool:
    """True when a declared term concerns one state only (the scan then keeps the connected state's inverse)."""
    return bool(set(PER_STATE_TERMS) & set(terms))


def apply_budget(f: Fitted, results: list[ConnectionResult], diag: dict) -> None:
    """The declared type-B terms combined with each parameter's statistical term (``ConnectionResult.budget``),
    and the terms into ``diag["uncertainty_budget"]``; nothing when none is declared."""
    terms = f.options.uncertainty
    if not terms:
        return
    sens = (state_sensitivities(f.stats, f.problem.patterns.B, f.model, f.fit, f.scan.zc[f.ok])
            if needs_states(terms) else None)
    combine(results, terms, f.dof_t, f.options.confidence, sens)
    diag["uncertainty_budget"] = dict(terms)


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
    phi, psi = mdl.re_basis(ls.omega), mdl.im_basis(ls.omega)

    def theta(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        wz = ls.w * z
        y = wz.real @ B + 1j * (wz.imag @ B)
        alt = replace(ls, z=z, y=y)
        return fit_part(alt, fit.h, phi, "re").theta, fit_part(alt, fit.h, psi, "im").theta

    out = []
    for dz in (-z_conn, z_conn - ls.z):  # H_c → (1+a) H_c: δZc = −a H_c⁻¹;  H_f → (1+b) H_f: δZc = +b H_f⁻¹
        tr, ti = theta(dz)
        s = {name: tr[a] for a, name in enumerate(mdl.re_names)}
        if mdl.name == "hysteretic":
            k, h = fit.theta_re[0], fit.theta_im[0]
            with np.errstate(divide="ignore", invalid="ignore"):
                s["loss_factor"] = np.where(k != 0, (ti[0] - (h / k) * tr[0]) / k, 0.0)
        else:
            s["damping"] = ti[0]
        out.append(s)
    return out[0], out[1]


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
            comp: dict[str, float] = {"statistical": u_a}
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
            cr.budget[name] = {"kind": "total: statistical (type A) and declared type-B terms combined (GUM)",
                               "std_uncertainty": u_c, "coverage_factor": k,
                               "effective_dof": nu if math.isfinite(nu) else None,
                               "ci": [theta - k * u_c, theta + k * u_c], "components": comp}
