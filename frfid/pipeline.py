"""From files to a report: read the states, identify, build the report, evaluate the checks.

The CLI commands ``identify``, ``batch`` and ``check`` are thin layers over :func:`identify_files`; a notebook
can call it the same way::

    from frfid.pipeline import IdentifyOptions, identify_files
    run = identify_files("conn.uff", ["free.uff"], IdentifyOptions(units="file"))
    run.report["connections"][0]["stiffness"]
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from frfid.checks import Expectation, evaluate
from frfid.errors import InputError

if TYPE_CHECKING:
    from frfid.engine import Result
    from frfid.frf import FRFData
    from frfid.report import ReportUnits

MODELS = ("kd", "kdm", "hysteretic")


@dataclass(frozen=True)
class IdentifyOptions:
    """Options of one identification run (the CLI's identify options).

    Attributes
    ----------
    ground, pair
        Connection specs: DOF names (``11Z+``) and ``A:B`` pairs; both empty means a grounded connection at
        every DOF common to both states.
    band
        ``(fmin, fmax)`` Hz, or None for all lines.
    exclude
        Bands ``(fmin, fmax)`` Hz to leave out.
    model
        ``"kd"``, ``"kdm"`` or ``"hysteretic"``.
    confidence
        Interval level, e.g. 0.95.
    averages
        Number of averages behind the FRFs (coherence noise model), overriding the files.
    quantity
        Quantity of the input files when they do not say (or to override).
    units
        ``"si"`` or ``"file"`` (the connected file's units).
    h5_frf, h5_freq, h5_dofs
        Dataset names in HDF5 / MATLAB files.
    common_lines
        Use only the lines both states share when their grids differ.
    robust, bootstrap, noise
        Engine options (robust outlier step, bootstrap replicates, noise model).
    expect, max_rel_ci
        CI gates (see :mod:`frfid.checks`).
    """

    ground: tuple[str, ...] = ()
    pair: tuple[str, ...] = ()
    band: tuple[float, float] | None = None
    exclude: tuple[tuple[float, float], ...] = ()
    model: str = "kd"
    confidence: float = 0.95
    averages: int | None = None
    quantity: str | None = None
    units: str = "si"
    h5_frf: str | None = None
    h5_freq: str | None = None
    h5_dofs: str | None = None
    common_lines: bool = False
    robust: bool = True
    bootstrap: int = 0
    noise: str = "auto"
    expect: tuple[Expectation, ...] = field(default_factory=tuple)
    max_rel_ci: tuple[Expectation, ...] = field(default_factory=tuple)

    def settings(self) -> dict[str, Any]:
        """The settings section of the report (what a re-run needs to give the same numbers)."""
        return {
            "connections_requested": [*self.ground, *self.pair] or "default (grounded at every common DOF)",
            "band_hz": list(self.band) if self.band else None,
            "exclude_hz": [list(b) for b in self.exclude],
            "averages": self.averages,
            "quantity_override": self.quantity,
            "units": self.units,
            "common_lines": self.common_lines,
            "robust": self.robust,
            "bootstrap": self.bootstrap,
            "noise_requested": self.noise,
        }


@dataclass
class Run:
    """The outcome of :func:`identify_files`: the report dictionary plus what CSV and plot writers need."""

    report: dict[str, Any]
    result: Result
    units: ReportUnits

    @property
    def passed(self) -> bool:
        return bool(self.report["checks"]["passed"])


def read_state(path: str | os.PathLike[str], options: IdentifyOptions) -> FRFData:
    """Read one state's file with the options' reader settings."""
    from frfid.io import read

    return read(path, quantity=options.quantity, h5_frf=options.h5_frf, h5_freq=options.h5_freq,
                h5_dofs=options.h5_dofs)


def connections_from(options: IdentifyOptions) -> list[Any] | None:
    """Engine connections from the options' ``ground`` / ``pair`` specs (None: the engine's default)."""
    from frfid.engine import Connection

    out = []
    for text in options.ground:
        try:
            out.append(Connection.ground(text))
        except ValueError as exc:
            raise InputError(f"--ground {text}: {exc}") from None
    for text in options.pair:
        if text.count(":") != 1:
            raise InputError(f"--pair {text}: expected two DOFs as A:B, e.g. 21Z+:101Z+")
        try:
            out.append(Connection.parse(text))
        except ValueError as exc:
            raise InputError(f"--pair {text}: {exc}") from None
    return out or None


def _describe_input(path: str | os.PathLike[str], data: FRFData) -> dict[str, Any]:
    from frfid.report import sha256

    return {"path": os.fspath(path), "sha256": sha256(path), "format": data.format, "quantity": data.quantity,
            "units": data.units.as_dict(), "lines": data.n_lines, "dofs": [d.name for d in data.dofs]}


def identify_files(connected: str | os.PathLike[str], free: Sequence[str | os.PathLike[str]],
                   options: IdentifyOptions | None = None,
                   progress: Callable[[int, int], None] | None = None) -> Run:
    """Identify connection parameters from a connected-state file and one or more free-state files.

    Parameters
    ----------
    connected
        File with the FRFs of the connected structure.
    free
        File(s) with the FRFs without the connections (one per separately measured substructure).
    options
        Run options.
    progress
        Called as ``progress(done, total)`` while the engine works.

    Returns
    -------
    Run with the report (values in the chosen units) and the engine result.

    Raises
    ------
    InputError
        Bad files, options or data.
    """
    from frfid.engine import identify
    from frfid.report import ReportUnits, build_report

    options = options or IdentifyOptions()
    if not free:
        raise InputError("no free-state file given")
    if options.model not in MODELS:
        raise InputError(f"unknown model {options.model!r} (use {', '.join(MODELS)})")
    conn_data = read_state(connected, options)
    free_data = [read_state(p, options) for p in free]
    conns = connections_from(options)
    result = identify(conn_data, free_data, conns, model=options.model, band=options.band,
                      exclude=list(options.exclude), confidence=options.confidence, averages=options.averages,
                      noise=options.noise, robust=options.robust, bootstrap=options.bootstrap,
                      common_lines=options.common_lines, progress=progress)
    units, unit_notice = ReportUnits.choose(options.units, conn_data.units)
    inputs = {"connected": _describe_input(connected, conn_data),
              "free": [_describe_input(p, d) for p, d in zip(free, free_data, strict=True)]}
    report = build_report(result, inputs, options.settings(), units, [unit_notice] if unit_notice else [])
    report["checks"] = evaluate(report, list(options.expect), list(options.max_rel_ci))
    return Run(report, result, units)
