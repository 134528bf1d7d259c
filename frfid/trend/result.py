"""The outcome of a trend (:class:`TrendResult`): the runs, each parameter's chart, the violations, the verdict,
and its JSON form (schema ``frfid.trend/1``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from frfid.trend.chart import Chart, Violation
from frfid.trend.load import TrendRun

SCHEMA = "frfid.trend/1"
EXIT_OK, EXIT_FAIL = 0, 1


def _f(x: float | None) -> float | None:
    return x if x is not None and math.isfinite(x) else None


@dataclass
class TrendResult:
    """A production trend over many runs.

    Attributes
    ----------
    runs
        The runs in the trend's order (``runs[i].index == i + 1``).
    charts
        One per parameter, in the order the parameters first appear.
    settings
        What the trend used: order, baseline, rules, fail_on, min_cpk.
    notices
        What the reader should know (gaps, unit conversions, how the runs were ordered).
    capability_failures
        ``(parameter, message)`` for each parameter below ``min_cpk`` (or without a Cpk).
    """

    runs: list[TrendRun]
    charts: list[Chart]
    settings: dict[str, Any]
    notices: list[str] = field(default_factory=list)
    capability_failures: list[tuple[str, str]] = field(default_factory=list)

    @property
    def violations(self) -> list[Violation]:
        """Every rule that fired and every finding, by parameter then run."""
        return [v for c in self.charts for v in c.violations]

    @property
    def failing(self) -> list[Violation]:
        """The violations whose rule is one of ``settings["fail_on"]``."""
        fail_on = set(self.settings["fail_on"])
        return [v for v in self.violations if v.rule in fail_on]

    @property
    def passed(self) -> bool:
        """No failing violation and no capability failure (exit 0)."""
        return not self.failing and not self.capability_failures

    @property
    def exit_status(self) -> int:
        """0 passed, 1 a rule in ``fail_on`` fired or capability below ``min_cpk`` (as a failed expectation of
        ``frfid check``)."""
        return EXIT_OK if self.passed else EXIT_FAIL

    def chart(self, name: str) -> Chart:
        """The chart of parameter ``name`` (KeyError if there is none)."""
        for c in self.charts:
            if c.name == name:
                return c
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``--json``): schema, settings, runs, parameters with their points and statistics,
        violations and the verdict; values in each parameter's unit, null where not defined."""
        runs = [{"index": r.index, "name": r.name, "source": r.source, "error": r.error,
                 "meta": r.meta} for r in self.runs]
        params = [_chart_dict(c, set(self.settings["fail_on"])) for c in self.charts]
        return {"schema": SCHEMA, "settings": self.settings, "runs": runs, "parameters": params,
                "violations": [v.to_dict() for v in self.violations],
                "failing": [v.to_dict() for v in self.failing],
                "capability_failures": [{"parameter": p, "message": m} for p, m in self.capability_failures],
                "passed": self.passed, "exit_status": self.exit_status, "notices": list(self.notices)}


def first_failing(c: Chart, fail_on: set[str]) -> int | None:
    """The first run at which a rule or finding of ``fail_on`` fired on chart ``c`` (None: none did)."""
    return min((v.run for v in c.violations if v.rule in fail_on), default=None)


def _chart_dict(c: Chart, fail_on: set[str]) -> dict[str, Any]:
    s = c.series
    points = []
    for i, p in enumerate(s.points, start=1):
        points.append(None if p is None else {
            "run": i, "value": p.value, "ci": list(p.ci) if p.ci else None, "std_error": _f(p.std_error),
            "interval_reliable": p.reliable, "findings": c.findings.get(i, [])})
    cap = {k: _f(v) for k, v in c.capability.items()}
    return {"name": s.name, "connection": s.connection, "quantity": s.quantity, "band_hz": s.band_hz,
            "unit": s.unit, "runs_available": len(c.available()), "baseline_runs": c.baseline_runs,
            "centre": _f(c.centre), "sigma_within": _f(c.sigma_within), "sigma_overall": _f(c.sigma_overall),
            "lcl": _f(c.lcl), "ucl": _f(c.ucl),
            "spec": None if not c.has_spec else {"low": c.spec_low, "high": c.spec_high, "source": c.spec_source},
            "capability": cap or None, "u_over_sigma": _f(c.u_ratio), "note": c.note,
            "step": None if c.step is None else {k: (_f(v) if isinstance(v, float) else v) for k, v in c.step.items()},
            "first_failing_run": first_failing(c, fail_on), "points": points}
