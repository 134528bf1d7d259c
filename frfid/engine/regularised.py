"""What a regularised inverse (``inverse="tsvd:REL"`` or ``"tikhonov:REL"``) costs: the same run with the exact
inverse beside it, and how far every estimate moved.

A truncated or damped inverse of an ill-conditioned FRF matrix lowers the scatter of ``H⁻¹`` where its smallest
singular values are noise, but it is biased wherever they are not: the estimate it gives is not the connection's.
The intervals frfid computes do not include that bias, so the comparison is the honest statement of it.
"""

from __future__ import annotations

import math

from frfid.engine.result import Result


def compare(result: Result, exact: Result, method: str) -> list[str]:
    """Record in ``result.diagnostics["inverse"]`` each parameter's shift from the exact inverse's estimate (in its
    unit and in the exact interval's standard errors) and the ratio of the standard errors; the warning to give.

    Parameters
    ----------
    result
        The run with the regularised inverse.
    exact
        The same run with the exact inverse.
    method
        The regularised inverse's name (``tsvd:1e-06``).
    """
    rows: dict[str, dict[str, dict[str, float | None]]] = {}
    worst = 0.0
    for cr, ce in zip(result.connections, exact.connections, strict=True):
        for p, est in cr.parameters.items():
            ex = ce.parameters[p]
            shift = est.value - ex.value
            ok = math.isfinite(ex.std_error) and ex.std_error > 0
            z = shift / ex.std_error if ok else None
            rows.setdefault(cr.name, {})[p] = {
                "value_exact": ex.value, "shift": shift, "shift_in_standard_errors": z,
                "std_error_ratio": est.std_error / ex.std_error if ok and math.isfinite(est.std_error) else None}
            if z is not None:
                worst = max(worst, abs(z))
    result.diagnostics["inverse"] = {"method": method, "versus_exact": rows,
                                     "largest_shift_in_standard_errors": worst}
    return [f"regularised inverse ({method}): the estimates moved by up to {worst:.2g} standard errors from those "
            "of the exact inverse (diagnostics.inverse); that shift is a bias the intervals do not include"]
