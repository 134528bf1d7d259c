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
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from frfid.checks import Expectation, check_rule, evaluate
from frfid.digests import Digests
from frfid.engine.options import MODEL_NAMES, Options
from frfid.errors import InputError
from frfid.report import ReportUnits

if TYPE_CHECKING:
    from frfid.engine import Result
    from frfid.frf import FRFData

MODELS = MODEL_NAMES
SAME_STATE_RTOL = 1e-9
"""Connected and free FRFs equal to this relative tolerance are taken to be the same measurement."""
MIN_SHARED_LINES = 3
"""Fewest frequency lines the states must share (with ``common_lines``) for an estimate."""


@dataclass(frozen=True)
class IdentifyOptions(Options):
    """Options of one identification run from files (the CLI's identify options): the engine's
    (:class:`frfid.engine.options.Options`: model, band, exclude, confidence, averages, noise, robust, bootstrap,
    common_lines, covariance, the declared type-B terms, bands, …) and these file-level ones.

    Attributes
    ----------
    ground, pair
        Connection specs: DOF names (``11Z+``) and ``A:B`` pairs; both empty means a grounded connection at
        every DOF common to both states.
    quantity
        Quantity of the input files when they do not say (or to override).
    units
        ``"si"`` or ``"file"`` (the connected file's units).
    h5_frf, h5_freq, h5_dofs
        Dataset names in HDF5 / MATLAB files.
    expect, max_rel_ci
        Checks (see :mod:`frfid.checks`).
    master_curves
        Master-curve checks of the band estimates (:mod:`frfid.master`; they need ``bands``).
    joint
        Multi-DOF joints ``NODE:NODE`` (every direction measured at both nodes) or ``NODE:NODE:Z,RY``; a
        ``ground`` entry ``NODE:Z,RY`` is a multi-DOF joint to ground (:mod:`frfid.engine.joints`).
    joint_matrix
        ``"diagonal"`` (one k, d per direction) or ``"full"`` (symmetric K and C, coupling terms included).
    in_situ
        Identify the joints from the assembled (connected) state alone (:mod:`frfid.engine.insitu`): no free
        state; joints from ``pair`` and ``joint``.
    side_a, side_b
        In-situ: node numbers on each side of the joints (beyond the joint nodes themselves, which the joint
        assigns); their DOFs check the in-situ condition.
    geometry, vp, length_unit
        Virtual points (:mod:`frfid.vpt`): geometry files (UFF 2411/2420/15, HDF5, CSV or TOML channel tables)
        and ``NODE:X,Y,Z[:r=R][:nodes=LIST]`` points; with either, every state's measured channels are turned
        into virtual-point FRFs first (the geometry defaults to the measured files themselves), their noise
        (``noise``: of the channels) propagated. ``length_unit``: of coordinates a file does not state and of
        ``vp`` positions (default m).
    decision_rule
        How checks decide (:data:`frfid.checks.DECISION_RULES`): ``"guarded"`` (default: pass when the decision
        interval lies inside the range, fail when outside, else inconclusive) or ``"simple"`` (the value alone).
    force
        Go on where frfid would refuse: states whose every significant stiffness and damping is negative (swapped
        files) are identified and the run exits 0; the CLI also replaces outputs that do not look like frfid's.
    meta
        Test metadata (part, serial number, rig, operator, preload, temperature, …) as ``(key, value)`` text
        pairs, in the order given (:func:`frfid.meta.parse_meta`): the report's ``meta`` section, every output's
        header. Nothing is computed from it.
    repeat, repeat_free
        Files of further runs of the connected state's measurement and of the free state's (each matched to the
        free file with its DOFs): the runs' mean is identified, their scatter is the noise
        (:func:`frfid.frf.with_repeats`).
    only_dofs
        Use only these DOFs of every file (names, ``11Z+``): the run is the one on files holding only them, and a
        universal file's other datasets are not parsed, only checked (:func:`frfid.io.read`'s ``dofs``); empty:
        every DOF.
    """

    ground: tuple[str, ...] = ()
    pair: tuple[str, ...] = ()
    quantity: str | None = None
    units: str = "si"
    h5_frf: str | None = None
    h5_freq: str | None = None
    h5_dofs: str | None = None
    expect: tuple[Expectation, ...] = field(default_factory=tuple)
    max_rel_ci: tuple[Expectation, ...] = field(default_factory=tuple)
    master_curves: tuple[Any, ...] = ()
    joint: tuple[str, ...] = ()
    joint_matrix: str = "diagonal"
    in_situ: bool = False
    side_a: tuple[int, ...] = ()
    side_b: tuple[int, ...] = ()
    geometry: tuple[str, ...] = ()
    vp: tuple[str, ...] = ()
    length_unit: str | None = None
    decision_rule: str = "guarded"
    force: bool = False
    repeat: tuple[str, ...] = ()
    repeat_free: tuple[str, ...] = ()
    meta: tuple[tuple[str, str], ...] = ()
    only_dofs: tuple[str, ...] = ()

    def read_files(self) -> tuple[str, ...]:
        """Every file these options make a run read besides its FRF files: a ``bands`` file of edges, geometry
        files, master-curve CSVs. They are inputs of the run like the FRF files, so never an output target
        (:func:`frfid.atomic.check_targets`), not even with ``--force``."""
        files = [*self.geometry, *(str(c.source) for c in self.master_curves)]
        if isinstance(self.bands, str) and os.path.isfile(self.bands.strip()):
            files.append(self.bands.strip())
        return tuple(files)

    def settings(self) -> dict[str, Any]:
        """The settings section of the report (what a re-run needs to give the same numbers)."""
        return {
            "connections_requested": [*self.ground, *self.pair] or ("default (grounded at every common DOF; with "
                                                                    "several free files, the connections found "
                                                                    "from the data)"),
            **({"only_dofs": list(self.only_dofs)} if self.only_dofs else {}),
            "band_hz": list(self.band) if self.band else None,
            "exclude_hz": [list(b) for b in self.exclude],
            "averages": self.averages,
            "quantity_override": self.quantity,
            "units": self.units,
            "common_lines": self.common_lines,
            "robust": self.robust,
            "bootstrap": self.bootstrap,
            "noise_requested": self.noise,
            "covariance": self.covariance,
            "uncertainty_budget": self.uncertainty or None,
            "force_noise": self.force_noise,
            "window": self.window,
            "bands": self.bands,
            "joints_requested": list(self.joint),
            "joint_matrix": self.joint_matrix,
            "in_situ": self.in_situ,
            "decision_rule": self.decision_rule,
            **({"repeat": list(self.repeat), "repeat_free": list(self.repeat_free)}
               if self.repeat or self.repeat_free else {}),
            **({"side_a": list(self.side_a), "side_b": list(self.side_b)} if self.in_situ else {}),
            **({"geometry": list(self.geometry), "virtual_points": list(self.vp), "length_unit": self.length_unit}
               if self.geometry or self.vp else {}),
        }


UNRECOGNISED_UNITS = ReportUnits("unrecognised file force/length", "unrecognised file force s/length",
                                 "unrecognised file force s^2/length", 1.0)
"""Report units when the input files' units are not recognised (results are in the files' own units)."""


@dataclass
class Run:
    """The outcome of :func:`identify_files`: the report dictionary plus what CSV and plot writers need."""

    report: dict[str, Any]
    result: Result
    units: ReportUnits

    @property
    def passed(self) -> bool:
        """Every expectation of the run met (its exit code would be 0)."""
        return bool(self.report["checks"]["passed"])

    def to_dict(self) -> dict[str, Any]:
        """The JSON report, as ``frfid identify -o`` writes it (a nested dict of JSON types)."""
        return self.report

    def to_records(self, table: str = "parameters") -> list[dict[str, Any]]:
        """A tidy table as a list of flat dicts (:mod:`frfid.records`): ``"parameters"`` (one row per
        connection and parameter), ``"bands"`` (per connection, band and quantity) or ``"lines"`` (per line and
        connection); values in the report's units, each row with its ``unit`` and the run's ``meta.*``."""
        from frfid.records import records

        return records(self, table)

    def to_dataframe(self, table: str = "parameters") -> Any:
        """:meth:`to_records` as a pandas DataFrame (needs pandas, which frfid does not require)."""
        from frfid.records import dataframe

        return dataframe(self, table)


def read_state(path: str | os.PathLike[str], options: IdentifyOptions) -> FRFData:
    """Read one state's file with the options' reader settings."""
    from frfid.io import read

    return read(path, quantity=options.quantity, h5_frf=options.h5_frf, h5_freq=options.h5_freq,
                h5_dofs=options.h5_dofs, dofs=options.only_dofs or None)


def _unit_text(data: FRFData) -> str:
    return f"{data.units.response} over {data.units.force}"


def _unit_system(data: FRFData) -> tuple[str, str]:
    """What a file's numbers are scaled in: its length (or response) unit and force unit, case-folded."""
    u = data.units
    return ((u.length or u.response).strip(), u.force.strip())


def _same_measurement(a: FRFData, b: FRFData) -> bool:
    """True when two files hold the same FRFs on the same grid over the same DOFs, in whatever order the DOFs
    (and so the datasets) are stored: content is compared, not order."""
    from frfid.frf import same_grid

    if set(a.responses) != set(b.responses) or set(a.references) != set(b.references) or not same_grid(a, b):
        return False
    rows = [b.responses.index(d) for d in a.responses]
    cols = [b.references.index(d) for d in a.references]
    reordered = b.values[:, rows][:, :, cols]
    return bool(np.allclose(a.values, reordered, rtol=SAME_STATE_RTOL, atol=0.0, equal_nan=True))


def check_inputs(connected: FRFData, free: Sequence[FRFData], options: IdentifyOptions) -> list[str]:
    """Check that the states can be combined; returns notices for the report.

    Rules (each violation is an :class:`InputError` naming the offending file):

    - units: files in recognised units are all in SI already and combine freely (a notice says when they
      differ); a file whose units are not recognised holds numbers of unknown scale, so it combines only with
      files carrying the very same unrecognised units (results are then in those units, labelled so), never
      with a file in recognised units;
    - the connected and free states are not the same measurement (same FRFs on the same grid: there would be
      nothing to identify);
    - with ``common_lines``, the grids share enough lines for an estimate.
    """
    from frfid.frf import common_lines

    notices: list[str] = []
    states = [connected, *free]
    known = [d for d in states if d.units.known]
    unknown = [d for d in states if not d.units.known]
    if unknown and known:
        bad, good = unknown[0], known[0]
        raise InputError(f"units {_unit_text(bad)} are not recognised, so the scale of its FRFs is unknown and "
                         f"they cannot be combined with {good.source} (in {_unit_text(good)}); label the file's "
                         "units (e.g. m/N, in/lbf, m/s^2/N) or convert it", bad.source)
    if unknown:
        first = unknown[0]
        for d in unknown[1:]:
            if (d.units.response, d.units.force) != (first.units.response, first.units.force):
                raise InputError(f"units {_unit_text(d)} are not recognised and differ from those of "
                                 f"{first.source} ({_unit_text(first)}, also not recognised): their scales "
                                 "cannot be related", d.source)
        notices.append(f"units not recognised ({_unit_text(first)}) in every file: FRFs used as in the files, "
                       "so stiffness, damping and mass are in the files' own force and length units, not SI")
    elif len({_unit_system(d) for d in states}) > 1:
        described = "; ".join(f"{d.source}: {_unit_text(d)}" for d in states)
        notices.append(f"the files use different units ({described}): each was converted to SI on reading")
    if len(free) == 1 and _same_measurement(connected, free[0]):
        raise InputError(f"holds the same FRFs as the connected file {connected.source} (to {SAME_STATE_RTOL:g}): "
                         "the free state must be measured without the connections", free[0].source)
    if options.common_lines:
        for d in free:
            shared = common_lines(connected, d)[0].size
            if shared < MIN_SHARED_LINES:
                raise InputError(f"--common-lines: only {shared} frequency line(s) are shared with {d.source} "
                                 f"({connected.describe_grid()} here, {d.describe_grid()} there): too few for an "
                                 "estimate", connected.source)
    return notices


def averages_notices(averages: int | None, states: Sequence[FRFData], noise_model: str) -> list[str]:
    """What ``--averages`` did: it overrides the number a file states, and it matters only to the coherence
    noise model (with the relative model it changes nothing, and the notice says so)."""
    if averages is None:
        return []
    if noise_model != "coherence":
        return [f"--averages {averages} has no effect: the noise model is {noise_model} (the number of averages "
                "is used only by the coherence noise model)"]
    return [f"--averages {averages} overrides the {d.averages} averages stated in {d.source}"
            for d in states if d.averages and d.averages != averages]


def connections_from(options: IdentifyOptions) -> list[Any] | None:
    """Engine connections from the options' ``ground`` / ``pair`` specs (None: the engine's default)."""
    from frfid.engine import Connection

    out = []
    for text in options.ground:
        if "," in text:  # a multi-DOF ground (NODE:Z,RY): a joint, resolved against the files' DOFs
            continue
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


def _describe_input(path: str | os.PathLike[str], data: FRFData, digests: Digests) -> dict[str, Any]:
    from frfid.display import path_text

    return {"path": path_text(path), "sha256": digests.get(path), "format": data.format, "quantity": data.quantity,
            "units": data.units.as_dict(), "lines": data.n_lines, "dofs": [d.name for d in data.dofs],
            "meta": dict(data.metadata)}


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
    options = options or IdentifyOptions()
    if options.in_situ and free:
        raise InputError("--in-situ identifies joints from the assembled structure alone: give no free-state file")
    if not free and not options.in_situ:
        raise InputError("no free-state file given")
    if options.model not in MODELS:
        raise InputError(f"unknown model {options.model!r} (use {', '.join(MODELS)})")
    check_rule(options.decision_rule)
    with Digests([connected, *free]) as digests:  # hashed while the files are read and the engine runs
        return _identify_files(connected, free, options, progress, digests)


def _identify_files(connected: str | os.PathLike[str], free: Sequence[str | os.PathLike[str]],
                    options: IdentifyOptions, progress: Callable[[int, int], None] | None, digests: Digests) -> Run:
    """:func:`identify_files` after its options' checks (the input digests being computed)."""
    from frfid.report import build_report

    conn_data = read_state(connected, options)
    free_data = [read_state(p, options) for p in free]
    _check_selected(options, [conn_data, *free_data])
    conn_data, free_data = _with_repeats(conn_data, free_data, options)
    input_notices = check_inputs(conn_data, free_data, options) if free_data else []
    vp = None
    engine = options.engine()
    if options.geometry or options.vp:  # measured around the interface: to the virtual points first
        from frfid.vpt.stage import to_virtual_points

        states, vp = to_virtual_points([conn_data, *free_data], [connected, *free], options.geometry, options.vp,
                                       length_unit=options.length_unit, noise=options.noise,
                                       averages=options.averages)
        conn_data, free_data = states[0], states[1:]
        engine = replace(engine, noise="variance")  # the channels' noise, propagated
        input_notices += vp.notices
    if options.in_situ:
        _check_sides(options, conn_data, connected)
    conns, joints = _connections(options, conn_data, free_data)
    result = _run_engine(conn_data, free_data, conns, joints, engine, options, progress)
    if engine.inverse != "exact":  # a regularised inverse: what it costs, against the exact one
        from frfid.engine.regularised import compare

        exact = _run_engine(conn_data, free_data, conns, joints, replace(engine, inverse="exact"), options, None)
        result.warnings += compare(result, exact, engine.inverse)
    if vp is not None:
        result.warnings += vp.judge(result)
    input_notices += averages_notices(options.averages, [conn_data, *free_data], result.noise_model)
    units, unit_notice = ReportUnits.choose(options.units, conn_data.units)
    if not conn_data.units.known:  # check_inputs made sure every file has the same unrecognised units
        units, unit_notice = UNRECOGNISED_UNITS, None
    inputs = {"connected": _describe_input(connected, conn_data, digests),
              "free": [_describe_input(p, d, digests) for p, d in zip(free, free_data, strict=True)]}
    notices = [*input_notices, *([unit_notice] if unit_notice else [])]
    report = build_report(result, inputs, options.settings(), units, notices, meta=dict(options.meta))
    from frfid.quality import assess
    from frfid.report import _clean

    report["quality"] = {"connected": assess(conn_data), "free": [assess(d) for d in free_data]}
    if vp is not None:
        report["virtual_points"] = _clean(vp.report())
    if joints:  # JSON-safe like the rest of the report: an interval not determined (inf) is null
        from frfid.engine.joints import joint_reports

        report["joints"] = _clean(joint_reports(joints, result, units))
    report["checks"] = _clean(evaluate(report, list(options.expect), list(options.max_rel_ci),
                                       options.decision_rule))
    if options.master_curves:
        from frfid.master import evaluate_curve

        for curve in options.master_curves:
            report["checks"]["items"] += _clean(evaluate_curve(report, curve, options.decision_rule))
    diagnosis = report.get("diagnosis")
    if diagnosis and diagnosis["blocking"] and not options.force:  # the result cannot be used as it is
        report["checks"]["items"].insert(0, {
            "check": "setup", "connection": "", "parameter": diagnosis["cause"], "expected": [None, None],
            "value": None, "passed": False, "verdict": "fail",
            "message": f"{diagnosis['headline']}: {diagnosis['action']}"})
    report["checks"]["passed"] = all(i["passed"] for i in report["checks"]["items"])
    return Run(report, result, units)


def _check_selected(options: IdentifyOptions, states: Sequence[FRFData]) -> None:
    """Every DOF of ``--only-dofs`` must be measured in some file (a misspelt one would silently select
    nothing)."""
    from frfid.dof import parse_dof

    held = {d for s in states for d in s.dofs}
    missing = [t for t in options.only_dofs if parse_dof(t) not in held]
    if missing:
        raise InputError(f"--only-dofs: {', '.join(missing)} not measured in any file of the run")


def _check_sides(options: IdentifyOptions, assembled: FRFData, path: str | os.PathLike[str]) -> None:
    """Every node of ``--side-a``/``--side-b`` must be measured in the assembled state (a node it does not hold
    would be silently no side at all: the in-situ check would be weaker than asked)."""
    measured = {d.node for d in assembled.dofs}
    for option, nodes in (("--side-a", options.side_a), ("--side-b", options.side_b)):
        missing = [n for n in nodes if n not in measured]
        if missing:
            raise InputError(f"{option}: node(s) {', '.join(map(str, missing))} not measured in the assembled "
                             f"state (its nodes: {', '.join(map(str, sorted(measured)))})", path)


def _run_engine(conn_data: FRFData, free_data: Sequence[FRFData], conns: list[Any] | None, joints: list[Any],
                engine: Options, options: IdentifyOptions, progress: Callable[[int, int], None] | None) -> Result:
    """The engine on the states: in situ, or the standard identity with the joints' coupling check."""
    from frfid.engine import identify

    if options.in_situ:
        from frfid.engine.insitu import identify_in_situ

        return identify_in_situ(conn_data, conns or [], engine, side_a=options.side_a, side_b=options.side_b,
                                progress=progress)
    from frfid.engine.joints import coupling_check

    checker = coupling_check(joints)
    result = identify(conn_data, free_data, conns, engine, progress=progress, identity=checker)
    if checker is not None:
        checker.warn(result)
        result.fold()
    return result
def _with_repeats(conn: FRFData, frees: list[FRFData], options: IdentifyOptions) -> tuple[FRFData, list[FRFData]]:
    """The states with the ``repeat`` / ``repeat_free`` files' runs joined to them (each free repeat to the free
    file whose DOFs it holds)."""
    from frfid.frf import with_repeats

    if options.repeat:
        conn = with_repeats(conn, [read_state(p, options) for p in options.repeat])
    if options.repeat_free:
        runs: list[list[FRFData]] = [[] for _ in frees]
        for p in options.repeat_free:
            rep = read_state(p, options)
            match = [i for i, d in enumerate(frees) if set(d.dofs) == set(rep.dofs)]
            if len(match) != 1:
                raise InputError("--repeat-free: the file's DOFs match " + ("none" if not match else "several") +
                                 " of the free files", rep.source)
            runs[match[0]].append(rep)
        frees = [with_repeats(d, r) if r else d for d, r in zip(frees, runs, strict=True)]
    return conn, frees


def _connections(options: IdentifyOptions, conn_data: FRFData, free_data: Sequence[FRFData]
                 ) -> tuple[list[Any] | None, list[Any]]:
    """Connections from ``ground`` / ``pair`` and the multi-DOF joints (``joint``, ``ground`` as NODE:Z,RY),
    the joints' directions resolved against the DOFs every state measures."""
    from frfid.engine.joints import MATRICES, JointSpec, resolve_joints

    if options.joint_matrix not in MATRICES:
        raise InputError(f"unknown joint matrix {options.joint_matrix!r} (use {' or '.join(MATRICES)})")
    conns = connections_from(options) or []
    specs = [JointSpec.parse_ground(t) for t in options.ground if "," in t]
    specs += [JointSpec.parse_joint(t) for t in options.joint]
    available = [set(conn_data.dofs)]  # the free state: every free file together (substructures side by side)
    if free_data:
        available.append({d for ds in free_data for d in ds.dofs})
    joints = resolve_joints(specs, available, options.joint_matrix)
    conns += [c for j in joints for c in j.connections]
    return (conns or None), joints
