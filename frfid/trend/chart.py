"""One parameter's run chart: centre line, sigma and limits from the baseline, capability against the
specification, the out-of-control rules and the per-run findings.

Notes
-----
Gaps (runs without the parameter) are left out: the moving ranges and the rules read the available runs in
order, as if the gaps were not there; the charts and tables show them as gaps.

The reports' own confidence intervals are not used in the limits (the run-to-run scatter, measurement included,
is what the chart controls); they are shown on the chart and used for two findings per run: ``unmeasurable``
when the interval is wider than a two-sided specification window (that run's estimate cannot show conformance
whatever its value), and the report's own ``interval_reliable`` flag (``unreliable``). ``u/σ`` (the median
standard uncertainty of the runs over σ_overall) says how much of the scatter the measurement itself explains:
near 1, the chart mostly shows measurement noise, not the parts.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field
from typing import Any

from frfid.trend import rules as rule_mod
from frfid.trend import stats
from frfid.trend.series import Point, Series

FINDINGS: dict[str, str] = {
    **rule_mod.RULES,
    "spec": "value outside the specification limits",
    "unmeasurable": "confidence interval wider than the specification window",
}
"""Everything ``--fail-on`` can name: the rules, and the per-run specification findings."""


@dataclass(frozen=True)
class Violation:
    """A rule that fired (or a finding) at one run of one parameter.

    Attributes
    ----------
    parameter, rule
        The parameter's name and the rule's (:data:`FINDINGS`).
    run, run_name
        The run's 1-based index in the trend's order and its name.
    value
        The run's estimate (parameter unit); ``z`` its distance from the centre line in σ_within.
    """

    parameter: str
    rule: str
    run: int
    run_name: str
    value: float
    z: float | None
    message: str

    def to_dict(self) -> dict[str, Any]:
        return {"parameter": self.parameter, "rule": self.rule, "run": self.run, "run_name": self.run_name,
                "value": self.value, "z": None if self.z is None or not math.isfinite(self.z) else self.z,
                "message": self.message}


@dataclass
class Chart:
    """A parameter's run chart and its statistics (values in :attr:`unit`; ``None`` where not defined)."""

    series: Series
    baseline_runs: int
    centre: float | None = None
    sigma_within: float | None = None
    sigma_overall: float | None = None
    lcl: float | None = None
    ucl: float | None = None
    spec_low: float | None = None
    spec_high: float | None = None
    spec_source: str | None = None
    capability: dict[str, float | None] = field(default_factory=dict)
    u_ratio: float | None = None
    violations: list[Violation] = field(default_factory=list)
    findings: dict[int, list[str]] = field(default_factory=dict)
    """Run index -> its rule names and findings (``unreliable``, band status notes too)."""
    note: str = ""
    step: dict[str, Any] | None = None
    """Where the level most likely moved (:func:`frfid.trend.stats.change_point`), for a chart a rule flagged:
    ``run`` (the first run after the step), ``before``, ``after`` (means, parameter unit), ``shift_sigma``."""

    @property
    def name(self) -> str:
        return self.series.name

    @property
    def has_spec(self) -> bool:
        return self.spec_low is not None or self.spec_high is not None

    def available(self) -> list[tuple[int, Point]]:
        """``(run index, point)`` of the runs that have the parameter."""
        return [(i, p) for i, p in enumerate(self.series.points, start=1) if p is not None]


def _message(rule: str, value: float, z: float, chart: Chart) -> str:
    where = "above" if z > 0 else "below"
    zt = f"{abs(z):.2f}σ" if math.isfinite(z) else "off the centre (σ = 0)"
    return f"{rule_mod.RULES[rule]}: {value:.6g} {chart.series.unit}, {zt} {where} the centre line".rstrip()


def analyse(series: Series, names: list[str], baseline: int | None, spec: tuple[float | None, float | None, str]
            | None, rules: tuple[str, ...]) -> Chart:
    """The run chart of ``series``.

    Parameters
    ----------
    series
        The parameter across the runs (``points[i]``: run ``i + 1``).
    names
        The runs' names, in order.
    baseline
        Centre line and σ from runs 1…``baseline`` (None: every run).
    spec
        ``(low, high, source)`` in the parameter's unit, or None.
    rules
        The rules to apply (:data:`frfid.trend.rules.RULES` names).
    """
    n_base = len(series.points) if baseline is None else min(baseline, len(series.points))
    chart = Chart(series, n_base)
    if spec is not None:
        chart.spec_low, chart.spec_high, chart.spec_source = spec
    avail = chart.available()
    values = [p.value for _, p in avail]
    base = [p.value for i, p in avail if i <= n_base]
    chart.centre = stats.mean(base)
    chart.sigma_within = stats.sigma_within(base)
    chart.sigma_overall = stats.sigma_overall(base)
    if chart.centre is not None and chart.sigma_within is not None:
        chart.lcl = chart.centre - 3 * chart.sigma_within
        chart.ucl = chart.centre + 3 * chart.sigma_within
    else:
        chart.note = f"too few runs in the baseline ({len(base)}) for limits: no rule applied"
    chart.capability = stats.capability(values, chart.spec_low, chart.spec_high) if chart.has_spec else {}
    se = [p.std_error for _, p in avail if p.std_error is not None]
    so = stats.sigma_overall(values)
    chart.u_ratio = statistics.median(se) / so if se and so else None
    if chart.sigma_within is not None and chart.centre is not None:
        if chart.sigma_within == 0:
            chart.note = "no scatter in the baseline (σ_within = 0): every value off the centre line is beyond"
        z = stats.standardised(values, chart.centre, chart.sigma_within)
        for rule in rules:
            for pos, _side in rule_mod.fire(rule, z):
                run, p = avail[pos]
                chart.violations.append(Violation(series.name, rule, run, names[run - 1], p.value, z[pos],
                                                  _message(rule, p.value, z[pos], chart)))
    if chart.violations:
        cp = stats.change_point(values)
        if cp is not None and chart.sigma_within:
            m, before, after = cp
            chart.step = {"run": avail[m][0], "run_name": names[avail[m][0] - 1], "before": before, "after": after,
                          "shift_sigma": (after - before) / chart.sigma_within}
    _findings(chart, names)
    chart.violations.sort(key=lambda v: (v.run, list(FINDINGS).index(v.rule)))
    for v in chart.violations:
        chart.findings.setdefault(v.run, []).append(v.rule)
    for i, p in avail:
        extra = ([] if p.reliable else ["unreliable"]) + ([p.note] if p.note else [])
        if extra:
            chart.findings.setdefault(i, []).extend(extra)
    return chart


def _findings(chart: Chart, names: list[str]) -> None:
    """The per-run specification findings: a value outside the limits, an interval wider than the window."""
    lo, hi = chart.spec_low, chart.spec_high
    if lo is None and hi is None:
        return
    unit = chart.series.unit
    for i, p in chart.available():
        if (lo is not None and p.value < lo) or (hi is not None and p.value > hi):
            side = f"below {lo:.6g}" if lo is not None and p.value < lo else f"above {hi:.6g}"
            chart.violations.append(Violation(chart.name, "spec", i, names[i - 1], p.value, None,
                                              f"{FINDINGS['spec']}: {p.value:.6g} {unit} {side}"))
        if lo is not None and hi is not None and p.ci is not None and p.ci[1] - p.ci[0] > hi - lo:
            chart.violations.append(Violation(
                chart.name, "unmeasurable", i, names[i - 1], p.value, None,
                f"{FINDINGS['unmeasurable']}: interval {p.ci[1] - p.ci[0]:.3g} {unit} wide, window {hi - lo:.3g}"))
