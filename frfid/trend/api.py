"""The trend entry point, :func:`trend` (what ``frfid trend`` calls; see :mod:`frfid.trend`)."""

from __future__ import annotations

import fnmatch
import os
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from frfid.errors import InputError
from frfid.trend.chart import FINDINGS, analyse
from frfid.trend.load import TrendRun, order_runs, read_inputs
from frfid.trend.result import TrendResult
from frfid.trend.rules import WESTERN_ELECTRIC
from frfid.trend.series import BAND_QUANTITIES_DEFAULT, collect
from frfid.trend.spec import Limit, checkfile_limits, parse_spec, resolve


def _runs(reports: Sequence[Any]) -> list[TrendRun]:
    """Runs from paths (files, lists, folders), report dictionaries or :class:`frfid.pipeline.Run` objects."""
    out: list[TrendRun] = []
    for i, item in enumerate(reports, start=1):
        if isinstance(item, str | os.PathLike):
            out += read_inputs([item])
        elif isinstance(item, TrendRun):
            out.append(item)
        else:
            rep = item.to_dict() if hasattr(item, "to_dict") else item
            if not isinstance(rep, dict) or not isinstance(rep.get("connections"), list):
                raise InputError(f"reports[{i - 1}] is not an frfid report (a dict with 'connections')")
            meta = rep.get("meta") if isinstance(rep.get("meta"), dict) else {}
            out.append(TrendRun(f"run {i}", f"<reports[{i - 1}]>", rep, meta=dict(meta)))
    return [replace(r, position=i) for i, r in enumerate(out, start=1)]


def trend(reports: Sequence[Any], *, order_by: str = "given", baseline: int | None = None,
          specs: Sequence[str | Limit] = (), limits: str | None = None, limits_dataset: str | None = None,
          params: Sequence[str] = (), band_quantities: Sequence[str] = BAND_QUANTITIES_DEFAULT,
          rules: Sequence[str] = WESTERN_ELECTRIC, fail_on: Sequence[str] | None = None,
          min_cpk: float | None = None, label: str | None = None) -> TrendResult:
    """Follow every identified parameter across many runs of one design.

    Parameters
    ----------
    reports
        Report files, JSON Lines of ``frfid batch``, ``frfid check --json`` files, lists of report paths, folders;
        or report dictionaries / :class:`frfid.pipeline.Run` objects.
    order_by
        ``given`` (default), ``name``, ``date`` or ``meta:KEY`` (:func:`frfid.trend.load.order_runs`).
    baseline
        Centre line and sigma from the first ``baseline`` runs (at least 2); None: from every run.
    specs
        Specification limits ``[CONN.]Q[@FHz]=LO:HI`` (:func:`frfid.trend.spec.parse_spec`), in each parameter's
        unit unless the bounds name theirs; they override the check file's.
    limits, limits_dataset
        A check file whose expectations and master curves give limits (one dataset of it).
    params
        Glob patterns of parameter names to keep (``3Z+.k``, ``*.k``, ``*@100Hz``); default all.
    band_quantities
        Per-band quantities to trend (``k``, ``imag``, ``eta``, ``magnitude``, ``level``, ``d``).
    rules
        Rules to apply (:data:`frfid.trend.rules.RULES`; default Western Electric 1–4).
    fail_on
        Rules and findings that fail the trend (:data:`FINDINGS`); default the rules applied and ``spec``.
    min_cpk
        Fail a parameter with a specification whose Cpk is below this (or not defined).
    label
        A ``meta`` key naming the runs.

    Raises
    ------
    InputError
        Bad input: unreadable or foreign files, fewer than two runs, a baseline longer than the runs, no
        parameter, a ``params`` pattern matching none, units that cannot be converted, bad limits.
    """
    runs, notices = order_runs(_runs(reports), order_by, label)
    if len(runs) < 2:
        raise InputError(f"a trend needs at least two runs, got {len(runs)}")
    if baseline is not None and not 2 <= baseline <= len(runs):
        raise InputError(f"--baseline {baseline}: must be between 2 and the number of runs ({len(runs)})")
    bad_q = [q for q in band_quantities if q not in ("k", "imag", "eta", "magnitude", "level", "d")]
    if bad_q:
        raise InputError(f"unknown band quantity {bad_q[0]!r} (use k, imag, eta, magnitude, level, d)")
    from frfid.trend.rules import RULES

    for what, names, known in (("rule", rules, RULES), ("--fail-on name", fail_on or (), FINDINGS)):
        unknown = [r for r in names if r not in known]
        if unknown:
            raise InputError(f"unknown {what} {unknown[0]!r} (use {', '.join(known)})")
    series, more = collect(runs, tuple(band_quantities))
    notices += more
    for pat in params:
        if not any(fnmatch.fnmatchcase(s.name, pat) for s in series):
            raise InputError(f"--param {pat!r} matches no parameter (there are: "
                             f"{', '.join(s.name for s in series[:8])}{', …' if len(series) > 8 else ''})")
    if params:
        series = [s for s in series if any(fnmatch.fnmatchcase(s.name, p) for p in params)]
    if not series:
        raise InputError("the runs hold no parameter to trend (every run an error record?)")
    lims: list[Limit] = []
    if limits:
        first = next((r.report for r in runs if r.report and any(c.get("bands") for c in r.report["connections"])),
                     None)
        lims += checkfile_limits(limits, limits_dataset, first)
    try:
        lims += [parse_spec(s) if isinstance(s, str) else s for s in specs]
    except ValueError as exc:
        raise InputError(str(exc)) from None
    applied = tuple(dict.fromkeys([*rules, *(r for r in (fail_on or ()) if r in FINDINGS and r not in
                                              ("spec", "unmeasurable"))]))
    fail = tuple(fail_on) if fail_on is not None else (*applied, "spec")
    names = [r.name for r in runs]
    charts = [analyse(s, names, baseline, resolve(lims, s), applied) for s in series]
    if min_cpk is not None and not any(c.has_spec for c in charts):
        raise InputError("--min-cpk needs specification limits (--spec or --limits) for at least one parameter")
    unmatched = [lim for lim in lims if lim.source == "--spec" and not any(lim.matches(s) for s in series)]
    if unmatched:
        notices.append(f"{len(unmatched)} --spec limit(s) match no parameter (e.g. {unmatched[0].quantity})")
    failures = []
    for c in charts:
        cpk = c.capability.get("cpk") if c.has_spec else None
        if min_cpk is not None and c.has_spec and (cpk is None or cpk < min_cpk):
            failures.append((c.name, f"Cpk {cpk:.3g} < {min_cpk:g}" if cpk is not None else
                             f"Cpk not defined (σ_within {c.capability.get('sigma_within')}), --min-cpk {min_cpk:g}"))
    levels = {(r.report.get("settings") or {}).get("confidence") for r in runs if r.report}
    if len(levels) > 1:
        notices.append(f"the reports' intervals are at different confidence levels ({sorted(map(str, levels))})")
    settings = {"order_by": order_by, "baseline": baseline, "rules": list(applied), "fail_on": list(fail),
                "min_cpk": min_cpk, "band_quantities": list(band_quantities), "params": list(params),
                "sigma": "within: moving range MR̄/1.128 (control limits, Cp, Cpk); overall: sample standard "
                         "deviation (Pp, Ppk)", "limits": limits}
    return TrendResult(runs, charts, settings, notices, failures)
