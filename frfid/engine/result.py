"""Result dataclasses of an identification, all in SI units, with a deterministic JSON-ready ``to_dict()``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from frfid.dof import DOF
from frfid.dofunits import SI_PARAMETER_UNITS
from frfid.engine.connections import Connection

PARAMETER_UNITS: dict[str, str] = {"stiffness": "N/m", "damping": "N s/m", "mass": "kg", "loss_factor": "1",
                                   "k0": "N/m", "k_inf": "N/m", "tau": "s", "alpha": "1"}
"""SI unit of each parameter name."""

REASONS: tuple[str, ...] = ("band", "exclude", "singular", "leakage", "sensitive", "outlier")
"""Codes for lines left out of the fit (``""`` means used)."""


def _num(x: Any) -> Any:
    """A plain JSON value: Python float/int/bool/str, nested lists and dicts; non-finite floats become None."""
    if isinstance(x, dict):
        return {str(k): _num(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_num(v) for v in x]
    if isinstance(x, np.ndarray):
        return _num(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, DOF):
        return x.name
    return x


@dataclass(frozen=True)
class Estimate:
    """One identified parameter.

    Attributes
    ----------
    value
        Estimate, SI (N/m, N s/m, kg, or dimensionless loss factor).
    std_error
        Standard error, same unit.
    ci
        Confidence interval ``(lo, hi)`` at the result's confidence level.
    dof
        Degrees of freedom of the standard error (its Student-t quantile), when it is the parameter's own;
        ``None``: the fit's ``n_eff`` less the number of parameters.
    """

    value: float
    std_error: float
    ci: tuple[float, float]
    dof: float | None = field(default=None, compare=False)

    @classmethod
    def of(cls, value: float, variance: float, tq: float, dof: float | None = None) -> Estimate:
        """An estimate with its symmetric interval ``value ± tq·√variance``.

        A variance that is not a finite non-negative number, or a value that is not finite, gives no interval:
        infinite standard error, interval ``(−∞, ∞)`` (the parameter is not determined).
        """
        v, var = float(value), float(variance)
        if not (math.isfinite(v) and math.isfinite(var) and var >= 0.0):
            return cls(v, math.inf, (-math.inf, math.inf), None if dof is None else float(dof))
        se = math.sqrt(var)
        half = float(tq) * se
        return cls(v, se, (v - half, v + half), None if dof is None else float(dof))

    def contains(self, x: float) -> bool:
        """True when ``x`` lies in the confidence interval."""
        return bool(self.ci[0] <= x <= self.ci[1])

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"value": self.value, "std_error": self.std_error, "ci": list(self.ci)}
        if self.dof is not None and math.isfinite(self.std_error):
            d["dof"] = self.dof
        return _num(d)


@dataclass
class ConnectionResult:
    """Identified parameters of one connection.

    Attributes
    ----------
    connection
        The connection.
    parameters
        ``"stiffness"`` (N/m) and ``"damping"`` (N s/m) for model ``kd``; plus ``"mass"`` (kg) for ``kdm``;
        ``"stiffness"`` and ``"loss_factor"`` for ``hysteretic``.
    warnings
        Things about this connection's estimate a user should know.
    """

    connection: Connection
    parameters: dict[str, Estimate]
    warnings: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    """Why this connection's interval cannot be trusted (systematic misfit, a missing connection beside it,
    states swapped, …); empty when it can. Gates fail on a connection with reasons."""
    unreliable: list[str] = field(default_factory=list)
    """The parameters whose interval the ``reasons`` concern (every parameter for a connection-wide reason)."""
    budget: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Per parameter, the uncertainty budget (statistical and declared type-B terms combined) when terms were
    declared; see :func:`frfid.engine.budget.combine`."""
    parameter_reasons: dict[str, list[str]] = field(default_factory=dict)
    """Per parameter, the ``reasons`` that concern it."""
    bounded: dict[str, str] = field(default_factory=dict)
    """Reasons a systematic bound can stand for, and the bound's kind (``"spread"``: the spread of estimates from
    parts of the band; ``"bias"``: a bias bound); :func:`frfid.engine.judge.systematic_bounds`."""
    systematic: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Per parameter, the bound on the systematic error behind its reasons (SI): ``bound``, ``components`` and the
    reasons it ``covers``; a decision widens the interval by it (:func:`frfid.checks.decision_interval`)."""
    statistical: dict[str, Estimate] = field(default_factory=dict)
    """Per parameter whose headline interval holds estimated systematic terms (:mod:`frfid.engine.budget`), the
    statistical (type A) estimate alone; a parameter not listed has a purely statistical headline."""
    systematic_terms: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Per such parameter, the estimated systematic terms in its headline interval: ``{"components": {term:
    standard uncertainty}, "shares": {term: share of u²}}``."""

    @property
    def name(self) -> str:
        return self.connection.name

    @property
    def interval_reliable(self) -> bool:
        """False when a check found a reason the interval understates the error (see ``reasons``)."""
        return not self.reasons

    def add_reason(self, reason: str, parameters: list[str] | None = None, bound: str | None = None) -> None:
        """Mark the intervals of ``parameters`` (default: every parameter) unreliable, saying why; ``bound`` names
        the kind of systematic bound that can stand for this reason (None: none can)."""
        if reason not in self.reasons:
            self.reasons.append(reason)
        if bound is not None:
            self.bounded.setdefault(reason, bound)
        for p in parameters if parameters is not None else list(self.parameters):
            if p not in self.unreliable:
                self.unreliable.append(p)
            mine = self.parameter_reasons.setdefault(p, [])
            if reason not in mine:
                mine.append(reason)

    def __getitem__(self, key: str) -> Estimate:
        return self.parameters[key]

    def to_dict(self) -> dict[str, Any]:
        return _num({"name": self.connection.name, "kind": self.connection.kind,
                     "dofs": [d.name for d in self.connection.dofs],
                     "parameters": {k: {**v.to_dict(), "unit": units_of(self.connection)[k],
                                        "interval_reliable": k not in self.unreliable,
                                        "reasons": list(self.parameter_reasons.get(k, [])),
                                        "statistical": self.statistical.get(k, v).to_dict(),
                                        **({"systematic_terms": self.systematic_terms[k]}
                                           if k in self.systematic_terms else {}),
                                        **({"total": self.budget[k]} if k in self.budget else {}),
                                        **({"systematic": self.systematic[k]} if k in self.systematic else {})}
                                    for k, v in self.parameters.items()},
                     "interval_reliable": self.interval_reliable, "reasons": list(self.reasons),
                     "warnings": list(self.warnings)})


def units_of(connection: Connection) -> dict[str, str]:
    """SI unit of each parameter of a connection: N/m, N·m/rad or N/rad (and the damping, mass analogues)."""
    return {**PARAMETER_UNITS, **SI_PARAMETER_UNITS[connection.entry_kind]}  # fractional model: k0, k_inf, tau, alpha


@dataclass
class Diagnosis:
    """One cause that explains what the set-up checks found, said first (:func:`frfid.engine.judge.diagnose`).

    Attributes
    ----------
    cause
        ``"states_swapped"``, ``"scale_factor"``, ``"coupling_missing"`` or ``"rotations_unmeasured"``.
    headline
        The cause in one sentence, with its numbers.
    action
        What to do about it.
    evidence
        The statistics behind it.
    blocking
        The result cannot be used as it is: a run fails unless forced (swapped states).
    folds
        Markers of the messages it explains (each message containing one is folded under it).
    explains
        The run-wide warnings it explains, moved here from ``Result.warnings``.
    """

    cause: str
    headline: str
    action: str
    evidence: dict[str, Any] = field(default_factory=dict)
    blocking: bool = False
    folds: tuple[str, ...] = ()
    explains: list[str] = field(default_factory=list)

    def explained(self, text: str) -> bool:
        """True when ``text`` is a symptom of this cause."""
        return any(m in text for m in self.folds)

    def to_dict(self) -> dict[str, Any]:
        return _num({"cause": self.cause, "headline": self.headline, "action": self.action,
                     "evidence": self.evidence, "blocking": self.blocking, "folds": list(self.folds),
                     "explains": list(self.explains)})


@dataclass
class PerLine:
    """Per-line estimates (``n`` lines of the common grid, ``E`` connections), SI.

    Attributes
    ----------
    frequency
        Hz, ``(n,)``.
    stiffness, damping
        Per-line ``k(ω) = Re c(ω)`` (N/m) and equivalent viscous ``d(ω) = Im c(ω) / ω`` (N s/m), ``(n, E)``,
        with ``c`` the per-line least-squares connection dynamic stiffness; 0 on singular lines.
    stiffness_std, damping_std
        Their predicted (first-order) standard errors, ``(n, E)``; 0 on singular lines.
    weight
        Each line's share of the fit's information on each connection's stiffness, ``(n, E)``; sums to 1 over
        the lines, 0 for unused lines.
    used
        ``(n,)`` bool.
    reason
        ``(n,)`` str: ``""`` used, else one of ``"band"``, ``"exclude"``, ``"singular"``, ``"leakage"`` (a
        resonance narrower than the window's smoothing can be undone for), ``"sensitive"``, ``"outlier"``.
    """

    frequency: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    stiffness_std: np.ndarray
    damping_std: np.ndarray
    weight: np.ndarray
    used: np.ndarray
    reason: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        return _num({"frequency": self.frequency, "stiffness": self.stiffness, "damping": self.damping,
                     "stiffness_std": self.stiffness_std, "damping_std": self.damping_std, "weight": self.weight,
                     "used": self.used, "reason": [str(r) for r in self.reason]})


@dataclass
class Result:
    """The outcome of :func:`frfid.engine.identify`; every value in SI units.

    Attributes
    ----------
    connections
        One :class:`ConnectionResult` per connection, in the order given.
    per_line
        Per-line estimates and which lines were used.
    lines
        ``{"total": int, "used": int, "excluded": {reason: count}}``.
    model
        ``"kd"``, ``"kdm"`` or ``"hysteretic"``.
    confidence
        Confidence level of the intervals.
    noise_model
        ``"coherence"``, ``"floor"`` or ``"relative"``.
    noise_scale
        Relative model: the estimated relative FRF noise ε (std of ``|δH|/|H|``). Floor model: the same for the
        typical entry's relative part (its additive floor scales with it). Coherence model: the square
        root of the reduced χ² (1 when the coherence-predicted noise is right).
    n_eff
        Effective number of independent lines behind the intervals.
    dofs
        The DOF set the FRF matrices were formed over.
    diagnostics
        Consistency of untouched entries, condition numbers, residual autocorrelation, reduced χ², the
        interval's degrees of freedom, bootstrap results (if run), ….
    warnings, notices
        Warnings about the result; notices from the readers and the engine.
    bands
        Per-band estimates (:class:`frfid.engine.bands.BandSet`) when they were asked for, else None.
    """

    connections: list[ConnectionResult]
    per_line: PerLine
    lines: dict[str, Any]
    model: str
    confidence: float
    noise_model: str
    noise_scale: float
    n_eff: float
    dofs: tuple[DOF, ...]
    diagnostics: dict[str, Any]
    warnings: list[str] = field(default_factory=list)
    notices: list[str] = field(default_factory=list)
    bands: Any = None
    covariance: dict[str, Any] | None = None
    """Covariance of the linear parameters, SI: ``{"parameters": ["CONN.stiffness", …], "matrix": (P, P)}``."""
    ignored_dofs: dict[str, str] = field(default_factory=dict)
    """Every DOF of the files the run does not use, and why (``{dof name: reason}``)."""
    diagnosis: Diagnosis | None = None
    """The one cause the set-up checks found that explains their findings (None: none)."""

    def fold(self) -> None:
        """Move the run-wide warnings the diagnosis explains into it (they stay in the report, under it)."""
        d = self.diagnosis
        if d is None:
            return
        keep = []
        for w in self.warnings:
            (d.explains if d.explained(w) else keep).append(w)
        self.warnings = keep
    frf_check: Any = None
    """The FRF-level check (:class:`frfid.engine.frfcheck.FRFCheck`, with the driving points' FRFs for the overlay
    plot); its numbers are in ``diagnostics["frf_check"]``."""
    law: Any = None
    """The connections' law when it is not the whole-band fit's (:class:`frfid.engine.law.Law`: the fractional
    model's), the one the FRF-level check couples."""

    def __getitem__(self, name: str) -> ConnectionResult:
        """The result of the connection named ``name`` (e.g. ``"11Z+"`` or ``"21Z+:101Z+"``)."""
        for c in self.connections:
            if c.connection.name == name:
                return c
        wanted = Connection.parse(name).name
        for c in self.connections:
            if c.connection.name == wanted:
                return c
        raise KeyError(name)

    def to_dict(self, per_line: bool = True) -> dict[str, Any]:
        """JSON-ready nested dict (floats, ints, strings, lists; non-finite values as None), deterministic.

        Parameters
        ----------
        per_line
            Include the per-line arrays (large for long spectra).
        """
        out: dict[str, Any] = {
            "model": self.model,
            "confidence": self.confidence,
            "noise_model": self.noise_model,
            "noise_scale": self.noise_scale,
            "n_eff": self.n_eff,
            "dofs": [d.name for d in self.dofs],
            "units": dict(PARAMETER_UNITS),
            "connections": [c.to_dict() for c in self.connections],
            "lines": self.lines,
            "diagnostics": self.diagnostics,
            "warnings": list(self.warnings),
            "notices": list(self.notices),
            "dofs_ignored": dict(self.ignored_dofs),
            "diagnosis": self.diagnosis.to_dict() if self.diagnosis else None,
        }
        if per_line:
            out["per_line"] = self.per_line.to_dict()
        if self.bands is not None:
            out["bands"] = self.bands.to_dict()
        return _num(out)
