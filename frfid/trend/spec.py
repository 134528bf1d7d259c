"""Specification limits of a trend's parameters: from ``--spec [CONN.]Q[@FHz]=LO:HI`` on the command line and
from a check file's expectations and master curves (``--limits CHECKFILE``), as ``frfid check`` reads them.

A limit names a quantity (``k``, ``d``, ``m``, ``eta``, … as ``--expect`` does), optionally a connection (default
every connection) and a band (``k@100Hz``: the band of nominal centre 100 Hz). Bounds are in the parameter's
unit unless they name theirs (``k=190kN/m:210kN/m``); either side may be open (``d=:100``). When several limits
match a parameter, one from ``--spec`` wins over a check file's, then the most specific: connection and band
named, then connection, then none; among equally specific ones the last given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from frfid.errors import InputError
from frfid.trend.series import BAND_SHORT, SHORT, Series

ALIASES = {**{k: v for k, v in SHORT.items()}, **{v: v for v in SHORT.values()}, "c": "d",
           **{v: v for v in BAND_SHORT.values()}}
"""Quantity names a limit may use -> the short name of parameter names."""


@dataclass(frozen=True)
class Limit:
    """A specification range ``[low, high]`` (None: open side) in ``unit`` (None: the parameter's own)."""

    quantity: str
    low: float | None
    high: float | None
    connection: str | None = None
    band_hz: float | None = None
    unit: str | None = None
    source: str = "--spec"

    def matches(self, s: Series) -> bool:
        if self.quantity != s.quantity or (self.connection is not None and self.connection != s.connection):
            return False
        if (self.band_hz is None) != (s.band_hz is None):
            return False
        return self.band_hz is None or math.isclose(self.band_hz, s.band_hz or 0.0, rel_tol=1e-6)

    @property
    def rank(self) -> int:
        return (self.connection is not None) * 2 + (self.band_hz is not None)


def _bound(x: float) -> float | None:
    return x if math.isfinite(x) else None


def parse_spec(text: str) -> Limit:
    """``[CONN.]Q[@FHz]=LO:HI`` (e.g. ``3Z+.k=1.9e5:2.1e5``, ``k@100Hz=2.8e5:3.2e5``, ``k=190kN/m:210kN/m``);
    ValueError when malformed."""
    from frfid.checks import parse_range_with_unit

    key, sep, rng = text.partition("=")
    if not sep or not key.strip():
        raise ValueError(f"--spec {text!r} is not [CONN.]PARAM=LO:HI (e.g. 3Z+.k=1.9e5:2.1e5)")
    name, at, band_text = key.strip().partition("@")
    conn, _, q = name.rpartition(".")
    quantity = ALIASES.get(q.strip().lower())
    if quantity is None:
        raise ValueError(f"--spec {text!r}: unknown parameter {q!r} (use k, d, m, eta, k0, k_inf, tau, alpha; per "
                         "band also imag, magnitude, level)")
    band = None
    if at:
        t = band_text.strip()
        t = t[:-2].strip() if t.lower().endswith("hz") else t
        try:
            band = float(t)
        except ValueError:
            raise ValueError(f"--spec {text!r}: band {band_text!r} is not a frequency in Hz (e.g. @100Hz)") from None
    lo, hi, unit = parse_range_with_unit(rng)
    return Limit(quantity, _bound(lo), _bound(hi), conn.strip() or None, band, unit)


def checkfile_limits(path: str, dataset: str | None, first_report: dict[str, Any] | None) -> list[Limit]:
    """The ranges of a check file's expectations (``[dataset.expect]``) and master curves, as limits.

    Master curves are evaluated at the band centres of ``first_report`` (the first run with bands), as
    ``frfid check`` evaluates them (:func:`frfid.master.evaluate_curve`).

    Raises
    ------
    InputError
        The check file is invalid, names no dataset ``dataset``, or its datasets give one parameter different
        ranges (choose one with ``dataset``).
    """
    from frfid.checkfile import load

    datasets = load(path)
    if dataset is not None:
        datasets = [d for d in datasets if d.name == dataset]
        if not datasets:
            raise InputError(f"--limits-dataset {dataset!r}: no dataset of that name", path)
    found: dict[tuple[Any, ...], tuple[Limit, str]] = {}
    for d in datasets:
        for e in d.options.expect:
            lim = Limit(SHORT[e.parameter], _bound(e.low), _bound(e.high), e.connection, None, e.unit, path)
            _add(found, lim, d.name, path)
        if first_report is not None:
            from frfid.master import evaluate_curve

            for curve in d.options.master_curves:
                for item in evaluate_curve(first_report, curve):
                    key = str(item.get("parameter", "")).split(" @ ")[0]
                    if item.get("check") != "master_curve" or "band" not in item or key not in BAND_SHORT:
                        continue
                    lo, hi = item["expected"][:2]
                    lim = Limit(BAND_SHORT[key], lo, hi, item["connection"] or None, float(item["band"]), None, path)
                    _add(found, lim, d.name, path)
    if not found:
        raise InputError("the check file states no range (no [dataset.expect] and no master_curve"
                         + (" for bands in the reports" if first_report is not None else "") + ")", path)
    return [lim for lim, _ in found.values()]


def _add(found: dict[tuple[Any, ...], tuple[Limit, str]], lim: Limit, name: str, path: str) -> None:
    key = (lim.quantity, lim.connection, lim.band_hz)
    if key in found and found[key][0] != lim:
        label = f"{lim.connection + '.' if lim.connection else ''}{lim.quantity}" + (
            f"@{lim.band_hz:g}Hz" if lim.band_hz is not None else "")
        raise InputError(f"datasets {found[key][1]!r} and {name!r} give {label} different ranges: choose one with "
                         "--limits-dataset NAME", path)
    found[key] = (lim, name)


def resolve(limits: list[Limit], s: Series) -> tuple[float | None, float | None, str] | None:
    """The limits of series ``s`` in its unit, and where they came from; None when no limit matches.

    Raises
    ------
    InputError
        A limit's unit is not of the parameter's kind.
    """
    matching = [lim for lim in limits if lim.matches(s)]
    if not matching:
        return None
    # --spec before a check file, then the most specific; max keeps the first of equals: the last given
    best = max(reversed(matching), key=lambda lim: (lim.source == "--spec", lim.rank))
    lo, hi = best.low, best.high
    if best.unit is not None:
        from frfid.checks import Expectation, to_report_units

        long = next((k for k, v in SHORT.items() if v == s.quantity), s.quantity)
        a, b = to_report_units(Expectation(long, -math.inf if lo is None else lo, math.inf if hi is None else hi,
                                           s.connection, best.unit), s.unit)
        lo, hi = _bound(a), _bound(b)
    return lo, hi, best.source
