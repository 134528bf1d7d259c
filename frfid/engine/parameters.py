"""Stage 7: each connection's parameters with their intervals, from the whole-band fit."""

from __future__ import annotations

import numpy as np

from frfid.engine.connections import Connection
from frfid.engine.fit import FitResult, Model, robust_fit
from frfid.engine.inputs import names
from frfid.engine.quantiles import t_ppf
from frfid.engine.result import ConnectionResult, Estimate
from frfid.engine.screen import ENTRY_NONLINEARITY_MAX
from frfid.engine.wholeband import Fitted

WEAK_SHARE = 0.5
"""An interval half-width beyond this share of the estimate gets a 'weakly determined' warning."""


def estimate_parameters(f: Fitted) -> tuple[list[ConnectionResult], list[str]]:
    """Per connection its parameters and intervals (Student t on each parameter's own degrees of freedom when
    the covariance is residual-based, else on the fit's); connections the screening left without usable entries
    get a biased value from all their entries and no interval.

    Returns
    -------
    results, warnings
    """
    conns, mdl, fit = f.problem.connections, f.model, f.fit
    results = connection_results(conns, mdl, fit, f.tq, f.options.confidence)
    undetermined = f.screened.undetermined
    if undetermined.any():  # a value from all their entries on the lines used, marked as biased
        lines, ok = f.lines, f.ok
        ent = (np.abs(f.problem.patterns.B[:, undetermined]) > 0).any(axis=1)
        st_u = lines.stats(np.where(ent, lines.rows("w"), f.screened.w))
        raw = connection_results(conns, mdl, robust_fit(st_u, f.problem.patterns.B, mdl, fit.h > 0, ok,
                                                        robust=False), f.tq)
        for e in np.nonzero(undetermined)[0]:
            cr = results[e]
            cr.parameters = {k: Estimate(v.value, np.inf, (-np.inf, np.inf)) for k, v in raw[e].parameters.items()}
            cr.warnings = [f"not determined: on every line the FRFs at {names(cr.connection.dofs)} are too noisy "
                           f"for their inverse (relative error of the inverse > {ENTRY_NONLINEARITY_MAX:g}); the "
                           "value shown is biased and has no interval"]
    info = (fit.h[:, None] * f.stats.diag_F).sum(axis=0)  # (E,): what the used lines tell of each connection
    for e in np.nonzero((info <= 0) & ~undetermined)[0]:
        results[e].warnings = ["not determined: no line of the fit informs it (the lines that did were left out "
                               "as sensitive, as outliers or as too noisy for first-order propagation); no interval"]
    warnings = []
    if not fit.well_posed:
        warnings.append(f"the {mdl.name} model's parameters are not all determined by these lines (normal matrix "
                        "singular): widen the band or use a simpler model")
    return results, warnings


def connection_results(conns: list[Connection], mdl: Model, fit: FitResult, tq: float,
                       confidence: float | None = None) -> list[ConnectionResult]:
    """:class:`ConnectionResult` per connection from a fit: values, standard errors and intervals (SI).

    Parameters
    ----------
    conns
        The connections, in the fit's order.
    mdl
        The parameter model.
    fit
        The fit (its covariance and, when residual-based, per-parameter degrees of freedom).
    tq
        Student-t quantile on the fit's degrees of freedom (used where the fit has no per-parameter ones).
    confidence
        Interval level: with it and per-parameter degrees of freedom, each parameter gets its own quantile.
    """
    E = len(conns)
    n_re = len(mdl.re_names) * E
    tq_re, tq_im = np.full(n_re, tq), np.full(fit.cov_im.shape[0], tq)
    dof_re = dof_im = None
    if confidence is not None and fit.dof_re is not None and fit.dof_im is not None:
        p = 0.5 + confidence / 2.0
        dof_re, dof_im = np.maximum(fit.dof_re, 1.0), np.maximum(fit.dof_im, 1.0)
        tq_re = np.array([float(t_ppf(p, v)) for v in dof_re])
        tq_im = np.array([float(t_ppf(p, v)) for v in dof_im])
    out = []
    for e, c in enumerate(conns):
        und_re = fit.undetermined_re[:, e] if fit.undetermined_re is not None else np.zeros(len(mdl.re_names), bool)
        und_im = bool(fit.undetermined_im[0, e]) if fit.undetermined_im is not None else False
        params: dict[str, Estimate] = {}
        for a, name in enumerate(mdl.re_names):
            i = a * E + e
            params[name] = Estimate.of(fit.theta_re[a, e], np.inf if und_re[a] else fit.cov_re[i, i], tq_re[i],
                                       None if dof_re is None else dof_re[i])
        if mdl.name == "hysteretic":
            params["loss_factor"] = _loss_factor(fit, e, bool(und_im or und_re[0]), max(tq_re[e], tq_im[e]),
                                                 None if dof_im is None else min(dof_re[e], dof_im[e]))
        else:
            params["damping"] = Estimate.of(fit.theta_im[0, e], np.inf if und_im else fit.cov_im[e, e], tq_im[e],
                                            None if dof_im is None else dof_im[e])
        out.append(ConnectionResult(c, params, _warnings(params, mdl)))
    return out


def _loss_factor(fit: FitResult, e: int, undetermined: bool, tq: float, dof: float | None) -> Estimate:
    """η = h / k with its first-order variance from the (co)variances of k and h."""
    k, h = fit.theta_re[0, e], fit.theta_im[0, e]
    vk, vh, ckh = fit.cov_re[e, e], fit.cov_im[e, e], fit.cov_x[e, e]
    eta = h / k if k != 0 else 0.0
    var_eta = (vh - 2 * eta * ckh + eta**2 * vk) / k**2 if k != 0 else np.inf
    return Estimate.of(eta, np.inf if undetermined else var_eta, tq, dof)


def _warnings(params: dict[str, Estimate], mdl: Model) -> list[str]:
    """What a user should know about one connection's estimates."""
    warn = []
    lost = [n for n, v in params.items() if not np.isfinite(v.std_error)]
    if lost:
        warn.append(f"{', '.join(lost)} not determined by these lines (the {mdl.name} model's parameters "
                    "cannot be told apart here): no interval; widen the band or use a simpler model")
    if params["stiffness"].value <= 0:
        warn.append("stiffness estimate is not positive")
    for name, est in params.items():
        if est.value != 0 and np.isfinite(est.std_error) and est.ci[1] - est.value > WEAK_SHARE * abs(est.value):
            if est.ci[0] <= 0.0 <= est.ci[1]:
                warn.append(f"{name} is consistent with 0: its interval contains 0 (weakly determined)")
            else:
                warn.append(f"{name} is weakly determined: its interval is wider than ±50% of the estimate")
    return warn


def parameter_covariance(conns: list[Connection], mdl: Model, fit: FitResult) -> dict:
    """Covariance of every linear parameter (SI), for reports of multi-DOF joints.

    Parameters are named ``CONNECTION.PARAMETER`` in the order real parts (stiffness, mass) then imaginary
    parts (damping, or ``h = kη`` for the hysteretic model), connection by connection within each.
    """
    labels = [f"{c.name}.{p}" for p in mdl.re_names for c in conns]
    labels += [f"{c.name}.{'h' if mdl.name == 'hysteretic' else p}" for p in mdl.im_names for c in conns]
    top = np.hstack([fit.cov_re, fit.cov_x])
    bottom = np.hstack([fit.cov_x.T, fit.cov_im])
    return {"parameters": labels, "matrix": np.vstack([top, bottom])}
