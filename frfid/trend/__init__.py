"""Production trends: many frfid reports of one design, each identified parameter followed across the batch on
an individuals run chart, with control limits, the Western Electric rules, and Cp/Cpk against the specification.

Example
-------
>>> from frfid.trend import trend
>>> result = trend(["reports/part01.json", "reports/part02.json", ...], baseline=20, specs=["3Z+.k=1.9e5:2.1e5"])
>>> result.exit_status, [v.message for v in result.failing]

Modules, one job each: :mod:`~frfid.trend.load` (reading and ordering runs), :mod:`~frfid.trend.series`
(parameters across runs), :mod:`~frfid.trend.spec` (specification limits), :mod:`~frfid.trend.stats` and
:mod:`~frfid.trend.rules` (sigma, limits, capability, rules), :mod:`~frfid.trend.chart` (one parameter's chart),
:mod:`~frfid.trend.result` (the outcome, JSON), :mod:`~frfid.trend.text` (terminal table, CSV),
:mod:`~frfid.trend.figure` (PNG, HTML). The method is docs/trends.md;
:mod:`~frfid.trend.api` holds :func:`trend`, :mod:`~frfid.trend.command` the ``frfid trend`` command. Names
are loaded on first use, so that the CLI's import of the command imports click only.
"""

from __future__ import annotations

import importlib
from typing import Any

_NAMES = {"trend": "frfid.trend.api", "TrendResult": "frfid.trend.result", "TrendRun": "frfid.trend.load",
          "FINDINGS": "frfid.trend.chart", "RULES": "frfid.trend.rules"}
"""Public names and the module each lives in."""

__all__ = sorted(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        return getattr(importlib.import_module(_NAMES[name]), name)
    raise AttributeError(f"module 'frfid.trend' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
