"""Stage after the whole-band fit: the analysis window's smoothing in the result — the carried smoothing as a
type-B term, the lines it dominates, and an exponential window's parameters mapped back (:mod:`frfid.engine.leakage`
is the stage before the fit)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from frfid.engine.leakage import Leakage
from frfid.engine.systematic import Systematic
from frfid.engine.wholeband import Fitted


def leakage_terms(f: Fitted) -> list[Systematic]:
    """The carried smoothing as an estimated type-B term of the budget (none when nothing is carried)."""
    if f.scan.zbias is None:
        return []
    zb = f.lines.rows("zbias")
    return [Systematic("leakage", zb)] if np.any(zb) else []


def bias_dominated(f: Fitted) -> int:
    """Used lines on which the carried smoothing's change of ``Zc`` exceeds the line's noise (weighted over its
    entries, the noise at the fit's scale): flagged, like sensitive lines, in ``diagnostics.leakage``."""
    if f.scan.zbias is None:
        return 0
    st, used = f.stats, f.fit.h > 0
    bias = np.sum(st.w * np.abs(f.lines.rows("zbias")) ** 2, axis=1)
    noise = f.s_bar**2 * np.sum(st.w * st.var, axis=1)
    return int(np.sum(used & (bias > noise)))


def exponential_map(f: Fitted, leak: Leakage) -> tuple[Fitted, list[str]]:
    """The fit's parameters mapped back from ``s = iω + a`` to ``s = iω`` for an exponential window (``kd``,
    ``kdm``), with their covariance; other models are left as measured, with a warning."""
    a = leak.exponential
    if a is None:
        return f, []
    mdl, fit = f.model, f.fit
    if mdl.name not in ("kd", "kdm"):
        return f, [f"exponential window (τ = {1 / a:.4g} s): the {mdl.name} model is not analytic in s, its "
                   "parameters are those of the windowed FRFs (damping raised by the window), not mapped back"]
    E = len(f.problem.connections)
    nre = len(mdl.re_names) * E
    n = nre + E
    T = np.eye(n)
    for e in range(E):
        k, d = e, nre + e
        if mdl.name == "kd":
            T[k, d] = -a
        else:
            m = E + e
            T[k, d], T[k, m] = -a, a * a
            T[d, m] = -2.0 * a
    theta = T @ np.concatenate([fit.theta_re.reshape(-1), fit.theta_im.reshape(-1)])
    C = np.block([[fit.cov_re, fit.cov_x], [fit.cov_x.T, fit.cov_im]])
    C = T @ C @ T.T
    new = replace(fit, theta_re=theta[:nre].reshape(fit.theta_re.shape),
                  theta_im=theta[nre:].reshape(fit.theta_im.shape), cov_re=C[:nre, :nre], cov_im=C[nre:, nre:],
                  cov_x=C[:nre, nre:])
    return replace(f, fit=new), [f"exponential window (τ = {1 / a:.4g} s): parameters mapped back from s = iω + "
                                 f"{a:.4g}/s (the window's added damping removed)"]


__all__ = ["bias_dominated", "exponential_map", "leakage_terms"]
