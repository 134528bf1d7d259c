"""The ``frfid`` command line: a thin layer over :mod:`frfid.pipeline` and the readers.

Start-up is light: this module imports only click; numpy, h5py, pyuff, rich and matplotlib are imported inside
the commands that need them.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable
from typing import Any

import click

from frfid import __version__
from frfid.errors import InputError
from frfid.trend.command import trend_command
from frfid.vpt.command import vpt_command

EXIT_OK, EXIT_CHECKS, EXIT_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
FRF_EXTENSIONS = (".uff", ".unv", ".h5", ".hdf5")
"""The extensions that tell ``convert`` its output format (frfid.io.write's)."""
H5_DOFS_HELP = "DOF-name dataset(s) in HDF5/MATLAB files: one list, or RESP,REF."
BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Environment variables that set the BLAS thread count; when none is set, the CLI uses one thread."""


def single_threaded_blas() -> None:
    """Keep BLAS (numpy's linear algebra) to one thread unless the user chose a thread count.

    frfid's matrices are small (a few DOFs, or a few hundred band parameters): a BLAS thread pool costs more
    than it saves on them, and on a machine whose cores are busy its threads wait for each other — the engine
    of a 6-DOF, 6,400-line run took 3× longer with OpenBLAS's default threads than with one on a shared 2-core
    machine, with identical numbers to 1e-14 (docs/performance.md). ``batch --jobs`` is how frfid uses several
    cores. Must run before numpy is imported (OpenBLAS reads the variables when it loads); a thread count the
    user set in any of :data:`BLAS_THREAD_VARS` is left alone.
    """
    if not any(os.environ.get(v) for v in BLAS_THREAD_VARS):
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[var] = "1"


class FrfidGroup(click.Group):
    """Turns :class:`InputError` into ``error: FILE: message`` on stderr and exit code 2 (no traceback), any
    other exception (a fault in frfid) into one ``error: internal error: …`` line and exit code 3, and
    signals and a closed stdout into the Unix exit codes (130 Ctrl-C, 143 SIGTERM, 141 broken pipe; see
    :mod:`frfid.signals`). Text from files is escaped before it reaches the terminal."""

    def main(self, *args: Any, standalone_mode: bool = True, **kwargs: Any) -> Any:
        """click's main, with a usage error (a bad option value, an unknown option, a missing argument) as one
        ``error:`` line on stderr and exit code 2, like every other bad input."""
        single_threaded_blas()
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            rv = super().main(*args, standalone_mode=False, **kwargs)
        except click.UsageError as exc:
            from frfid.display import printable

            if type(exc).__name__ == "NoArgsIsHelpError":  # `frfid` alone: the help, as click shows it
                exc.show()
                sys.exit(exc.exit_code)

            where = f" (see '{exc.ctx.command_path} --help')" if exc.ctx is not None else ""
            click.echo(f"error: {printable(exc.format_message())}{where}", err=True)
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            exc.show()
            sys.exit(exc.exit_code)
        except click.Abort:
            click.echo("error: aborted", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)

    def invoke(self, ctx: click.Context) -> Any:
        from frfid import signals
        from frfid.display import printable

        signals.install()
        try:
            try:
                out = super().invoke(ctx)
            except SystemExit:
                if not signals.received:
                    raise
                out = None
            finally:
                sys.stdout.flush()  # a closed pipe shows here, inside the handlers below, not at exit
            if signals.received:  # a signal whose exception Python could not raise where it arrived
                sig = signal.Signals(signals.received[0])
                click.echo(f"error: interrupted ({sig.name})", err=True)
                ctx.exit(signals.exit_code(sig))
            return out
        except InputError as exc:
            if ctx.obj and ctx.obj.get("debug"):
                raise
            click.echo(f"error: {printable(exc)}", err=True)
            ctx.exit(EXIT_INPUT)
        except BrokenPipeError:
            signals.quiet_stdout()
            ctx.exit(signals.EXIT_SIGPIPE)
        except KeyboardInterrupt:
            click.echo("error: interrupted (SIGINT)", err=True)
            ctx.exit(130)
        except signals.Terminated as exc:
            click.echo(f"error: interrupted ({exc})", err=True)
            ctx.exit(exc.exit_code)
        except (click.exceptions.Exit, click.ClickException, click.Abort):
            raise
        except Exception as exc:  # a fault in frfid itself: not bad input, and never an expectation's verdict
            if ctx.obj and ctx.obj.get("debug"):
                raise
            text = f"{type(exc).__name__}: {exc}".rstrip(": ")
            click.echo(f"error: internal error: {printable(text)} — a fault in frfid, not in the input; please "
                       "report it (frfid --debug … shows the traceback)", err=True)
            ctx.exit(EXIT_INTERNAL)


def _band(text: str, what: str) -> tuple[float, float]:
    from frfid.checks import parse_range

    try:
        lo, hi = parse_range(text)
    except ValueError:
        raise click.BadParameter(f"{text!r} is not a frequency band FMIN:FMAX in Hz (e.g. 5:1500)",
                                 param_hint=what) from None
    if not (lo >= 0 and hi < float("inf")):
        raise click.BadParameter(f"{text!r}: give both FMIN and FMAX in Hz, FMIN >= 0", param_hint=what)
    return lo, hi


ONLY_DOFS = click.option("--only-dofs", multiple=True, metavar="LIST",
                         help="Use only these DOFs of the files (comma list, e.g. 11Z+,21Z+; repeatable): the run "
                              "is the one on files holding only them; a universal file's other datasets are "
                              "checked, not parsed.")
"""``--only-dofs`` (:attr:`frfid.pipeline.IdentifyOptions.only_dofs`), one of :func:`identify_options`."""


def identify_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The identify options, shared by ``identify`` and ``batch``."""
    opts = [
        click.option("--ground", "ground", multiple=True, metavar="DOF",
                     help="Grounded connection at DOF (e.g. 11Z+); repeatable. Default: one at every DOF common "
                          "to both states."),
        click.option("--pair", "pair", multiple=True, metavar="DOF:DOF",
                     help="Connection between two DOFs (e.g. 21Z+:101Z+); repeatable."),
        click.option("--joint", "joint", multiple=True, metavar="NODE:NODE[:DIRS]",
                     help="Multi-DOF joint between two nodes over every direction measured at both (21:101) or "
                          "some (21:101:Z,RY); repeatable. A multi-DOF ground: --ground 21:Z,RY."),
        click.option("--joint-matrix", type=click.Choice(["diagonal", "full"]), default="diagonal",
                     show_default=True, help="Joint parameterisation: one k, d per direction, or a symmetric K "
                                             "and C with the coupling terms."),
        click.option("--in-situ", is_flag=True, help="Identify --pair/--joint connections from the assembled "
                                                     "structure alone (no free state): off-diagonal block of "
                                                     "the FRF matrix's inverse. See docs/joints.md."),
        click.option("--side-a", metavar="NODES", help="In-situ: nodes on side A (e.g. 1,2,3,21), to check the "
                                                       "in-situ condition with their DOFs."),
        click.option("--side-b", metavar="NODES", help="In-situ: nodes on side B (e.g. 101,102)."),
        click.option("--geometry", "geometry", multiple=True, metavar="FILE",
                     help="Channels measured around the joints: geometry (UFF 2411/2420/15, HDF5, CSV or TOML "
                          "channel table; repeatable) to turn each state into virtual-point FRFs first. See "
                          "docs/virtual-points.md."),
        click.option("--vp", "vp", multiple=True, metavar="NODE:X,Y,Z[:r=R][:nodes=LIST]",
                     help="A virtual point (position in m, or --length-unit; its channels by radius or node list); "
                          "repeatable. Default: the geometry's (with neither --geometry: the files' own)."),
        click.option("--length-unit", metavar="UNIT", help="Unit of coordinates a geometry file does not state "
                                                           "and of --vp positions (default m)."),
        click.option("--band", metavar="FMIN:FMAX", help="Use only lines in this band (Hz)."),
        click.option("--exclude", multiple=True, metavar="FMIN:FMAX", help="Leave out this band (Hz); repeatable."),
        click.option("--model", type=click.Choice(["kd", "kdm", "hysteretic", "fractional"]), default="kd",
                     show_default=True, help="kd: k + jωd; kdm: k − ω²m + jωd; hysteretic: k(1 + jη); fractional: "
                                             "(k0 + k∞(jωτ)^α)/(1 + (jωτ)^α)."),
        click.option("--confidence", type=click.FloatRange(0.5, 0.9999), default=0.95, show_default=True,
                     help="Confidence level of the intervals."),
        click.option("--averages", type=click.IntRange(1), help="Number of averages behind the FRFs, for the "
                                                                "coherence noise model; overrides what the files "
                                                                "say (the report's notices say so)."),
        click.option("--noise", type=click.Choice(["auto", "variance", "repeats", "coherence", "floor", "relative"]),
                     default="auto", show_default=True,
                     help="Noise model: the variances the data carry (virtual points) when both states do, else "
                          "the scatter of repeated runs when both states have them, else from coherence when both "
                          "files carry it, else floor (relative + additive, estimated from the FRFs); relative: "
                          "∝ |H|."),
        click.option("--repeat", multiple=True, metavar="FILE",
                     help="Another run of the connected state's measurement (same DOFs and lines); repeatable. "
                          "The runs' mean is used, their scatter gives the noise."),
        click.option("--repeat-free", multiple=True, metavar="FILE",
                     help="Another run of a free-state measurement (matched to the free file with its DOFs); "
                          "repeatable."),
        click.option("--covariance", type=click.Choice(["empirical", "model"]), default="empirical",
                     show_default=True, help="Intervals from the fit's own residuals (correlated neighbouring "
                                             "lines and per-connection noise taken as found), or from the noise "
                                             "model alone (one noise scale, AR(1) inflation)."),
        click.option("--quantity", type=click.Choice(["receptance", "mobility", "accelerance"]),
                     help="Quantity of the input files, needed when a file does not say. A UFF file that says "
                          "otherwise is read as this quantity (a notice records it); an HDF5/MATLAB file that "
                          "states another quantity is refused."),
        click.option("--units", type=click.Choice(["si", "file"]), default="si", show_default=True,
                     help="Report in SI (N/m, N s/m) or in the connected file's units (e.g. lbf/in)."),
        click.option("--common-lines", is_flag=True, help="Use only the lines both states share when their "
                                                          "frequency grids differ."),
        click.option("--no-robust", is_flag=True, help="Skip the robust (Huber) step against outlier lines."),
        click.option("--inverse", default="exact", show_default=True, metavar="exact|tsvd:REL|tikhonov:REL",
                     help="Invert the states exactly, or regularised (singular values below REL × the largest "
                          "truncated or damped): a diagnostic for ill-conditioned matrices; the report says how far "
                          "the estimates moved from the exact inverse's."),
        click.option("--bootstrap", type=click.IntRange(0), default=0, metavar="N",
                     help="Also run a block bootstrap with N replicates as a check on the intervals."),
        click.option("--h5-frf", metavar="NAME", help="FRF dataset in HDF5/MATLAB files."),
        click.option("--h5-freq", metavar="NAME", help="Frequency dataset in HDF5/MATLAB files."),
        click.option("--h5-dofs", metavar="NAME", help=H5_DOFS_HELP),
        click.option("--calibration", type=click.FloatRange(0, 1, max_open=True), default=0.0, metavar="REL",
                     help="Sensor calibration relative standard uncertainty (e.g. 0.01), same sensors in both "
                          "states: k, d, m scale by it. Adds a total interval beside the statistical one."),
        click.option("--calibration-connected", type=click.FloatRange(0, 1, max_open=True), default=0.0,
                     metavar="REL", help="Further calibration uncertainty of the connected state alone "
                                         "(independent of the free state's)."),
        click.option("--calibration-free", type=click.FloatRange(0, 1, max_open=True), default=0.0, metavar="REL",
                     help="Further calibration uncertainty of the free state alone."),
        click.option("--type-b", type=click.FloatRange(0, 1, max_open=True), default=0.0, metavar="REL",
                     help="Other declared relative standard uncertainty (rig, installation), on every parameter."),
        click.option("--force-noise", metavar="RATIO|DB",
                     help="The force channel's noise-to-signal power ratio (0.001, or -30dB): every FRF is "
                          "corrected for the H1 bias it causes. Default: estimated from the coherence where the "
                          "files carry it; 0: no correction. See docs/noise.md."),
        click.option("--window", metavar="hann|flattop|rect|none|exponential:TAU",
                     help="Analysis window behind the FRFs where the files do not say (TAU in s): its smoothing "
                          "of the FRFs is undone. Default: as the files say; unknown: a Hann window's smoothing "
                          "is carried as an uncertainty."),
        click.option("--expect", multiple=True, metavar="[CONN.]PARAM=LO:HI",
                     help="Check: PARAM (k, d, m, eta) of CONN (default every connection) must lie in "
                          "[LO, HI], report units unless the bounds name theirs (k=200kN/m:300kN/m); repeatable. "
                          "Not shown inside, not determined or an unreliable interval: exit 1; naming no "
                          "connection of the run: exit 2."),
        click.option("--max-rel-ci", multiple=True, metavar="[[CONN.]PARAM=]FRAC",
                     help="Check: interval half-width / |value| at most FRAC (every parameter, or the one "
                          "named; the total interval when a budget is declared; 'inf': no limit); repeatable. "
                          "Unmet: exit 1."),
        click.option("--decision-rule", type=click.Choice(["guarded", "simple"]), default="guarded",
                     show_default=True, help="How --expect and --max-rel-ci decide: guarded = pass only when the "
                                             "interval (with any systematic bound) lies inside the range, fail "
                                             "when outside, else INCONCLUSIVE (exit 1); simple = the value "
                                             "alone."),
        click.option("--force", is_flag=True, help="Go on where frfid would refuse: identify states that look "
                                                   "swapped (exit 0), replace an existing target even if it does "
                                                   "not look like a previous frfid output."),
        click.option("--meta", "meta", multiple=True, metavar="KEY=VALUE",
                     help="Test metadata for every output (part, serial, rig, operator, preload, temperature…; "
                          "e.g. --meta serial=SN-0042); repeatable. The files' own (UFF header, HDF5 "
                          "attributes) is added."),
        click.option("--bands", metavar="third-octave|octave|EDGES",
                     help="Also estimate k, η, |k| and L_k per band: third-octave, octave, a comma list of band "
                          "edges in Hz, or a file of edges."),
    ]
    for opt in reversed([*opts, ONLY_DOFS]):
        fn = opt(fn)
    return fn


def options_from(kw: dict[str, Any]) -> Any:
    """Build :class:`frfid.pipeline.IdentifyOptions` from the click keyword arguments of
    :func:`identify_options`: each flag's value goes to the field of the same name (``--no-robust`` to
    ``robust``), parsed where the command line spells it as text (bands ``FMIN:FMAX``, node lists, checks)."""
    from frfid.checks import parse_expectation, parse_max_rel_ci
    from frfid.meta import parse_meta
    from frfid.pipeline import IdentifyOptions

    convert: dict[str, Callable[[Any], Any]] = {
        "band": lambda v: _band(v, "--band") if v else None,
        "exclude": lambda v: tuple(_band(t, "--exclude") for t in v),
        "side_a": lambda v: _nodes(v, "--side-a"),
        "side_b": lambda v: _nodes(v, "--side-b"),
        "expect": lambda v: tuple(parse_expectation(t) for t in v),
        "max_rel_ci": lambda v: tuple(parse_max_rel_ci(t) for t in v),
        "in_situ": bool,
        "ground": tuple, "pair": tuple, "joint": tuple, "geometry": tuple, "vp": tuple, "repeat": tuple,
        "repeat_free": tuple,
        "only_dofs": lambda v: tuple(t.strip() for text in v for t in text.split(",") if t.strip()),
        "force_noise": lambda v: None if v is None else _force_noise(v),
        "window": lambda v: None if v is None else _window(v),
        "meta": parse_meta,
    }
    values: dict[str, Any] = {}
    try:
        for key, value in kw.items():
            if key == "no_robust":
                values["robust"] = not value
            else:
                values[key] = convert[key](value) if key in convert else value
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None
    return IdentifyOptions(**values)


def _force_noise(text: str) -> float:
    from frfid.engine.options import parse_force_noise
    from frfid.errors import InputError

    try:
        return parse_force_noise(text)
    except InputError as exc:
        raise click.BadParameter(str(exc), param_hint="--force-noise") from None


def _window(text: str) -> str:
    from frfid.engine.options import parse_window
    from frfid.errors import InputError

    try:
        parse_window(text)
    except InputError as exc:
        raise click.BadParameter(str(exc), param_hint="--window") from None
    return text


def _nodes(text: str | None, what: str) -> tuple[int, ...]:
    """A comma-separated node list (``1,2,3,21``)."""
    if not text:
        return ()
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts or not all(p.isdigit() for p in parts):
        raise click.BadParameter(f"{text!r}: expected node numbers separated by commas, e.g. 1,2,3,21",
                                 param_hint=what)
    return tuple(int(p) for p in parts)


@click.group(cls=FrfidGroup, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, "-V", "--version", prog_name="frfid")
@click.option("--debug", is_flag=True, help="Show a traceback on errors.")
@click.pass_context
def main(ctx: click.Context, debug: bool) -> None:
    """Identify stiffness and damping of structural connections from FRFs measured with and without them.

    \b
    Example:
      frfid identify conn.uff free.uff --units file
      frfid info conn.uff

    Exit codes: 0 done (and every expectation met), 1 an expectation not met, 2 bad invocation or bad input;
    130 Ctrl-C, 143 SIGTERM, 141 stdout closed by the reader (e.g. `| head`).
    """
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug


def reader_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The reader options of ``info`` and ``convert``: quantity and HDF5/MATLAB dataset names."""
    for opt in reversed([
        click.option("--quantity", type=click.Choice(["receptance", "mobility", "accelerance"]),
                     help="Quantity of the file, needed when it does not say (UFF: read as this, with a "
                          "notice, when it says otherwise; HDF5/MATLAB: a different stated quantity is refused)."),
        click.option("--h5-frf", metavar="NAME", help="FRF dataset in HDF5/MATLAB files."),
        click.option("--h5-freq", metavar="NAME", help="Frequency dataset in HDF5/MATLAB files."),
        click.option("--h5-dofs", metavar="NAME", help=H5_DOFS_HELP),
    ]):
        fn = opt(fn)
    return fn


# ---------------------------------------------------------------------------------------------------- info
@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print a JSON description instead of a table.")
@reader_options
@click.option("--geometry", "geometry", multiple=True, metavar="FILE",
              help="Geometry of the file's channels (default: the geometry the file itself holds, if any): the "
                   "virtual points' consistency is reported.")
@click.option("--vp", "vp", multiple=True, metavar="NODE:X,Y,Z[:r=R][:nodes=LIST]", help="A virtual point.")
@click.option("--length-unit", metavar="UNIT", help="Unit of coordinates a geometry file does not state.")
@click.option("--quality", "quality", is_flag=True,
              help="Read every value and add the data-quality summary (coherence, reciprocity, noise floor, matrix). "
                   "Default: the description from the file's headers alone (a universal file's values are checked "
                   "for damage, not parsed).")
def info(file: str, as_json: bool, quantity: str | None, h5_frf: str | None, h5_freq: str | None,
         h5_dofs: str | None, geometry: tuple[str, ...] = (), vp: tuple[str, ...] = (),
         length_unit: str | None = None, quality: bool = False) -> None:
    """Describe an FRF file: format, DOFs, quantity, units, lines, frequency range, coherence; its geometry and
    virtual points' consistency when it has channel geometry.

    \b
    Example:
      frfid info sample_data/paper_conn.uff
      frfid info --quality sample_data/mounts_conn.uff
      frfid info --json measurement.h5 | jq .dofs
      frfid info sample_data/bushing_free_a.uff --geometry sample_data/bushing_channels.csv
    """
    from frfid.describe import describe, describe_geometry
    from frfid.io import read, read_header

    names = {"quantity": quantity, "h5_frf": h5_frf, "h5_freq": h5_freq, "h5_dofs": h5_dofs}
    data = read(file, **names) if quality else None
    desc = describe(data if data is not None else read_header(file, **names))
    geo = describe_geometry(data if data is not None else lambda: read(file, **names), file, list(geometry), list(vp),
                            length_unit)
    if geo["geometry"] is not None:
        desc.update(geo)
    if as_json:
        import json

        from frfid.display import utf8_safe

        click.echo(utf8_safe(json.dumps(desc, indent=2, ensure_ascii=False)))
        return
    from frfid.terminal import print_info

    print_info(desc)


# ---------------------------------------------------------------------------------------------------- convert
FORCE_HELP = "Replace an existing target even if it does not look like a previous frfid output."


@main.command()
@click.argument("source", type=click.Path(dir_okay=False))
@click.argument("target", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--to", "fmt", type=click.Choice(["uff58", "uff58b", "hdf5"]),
              help="Output format (default from TARGET's extension: .uff/.unv UFF58, .h5/.hdf5 HDF5; needed "
                   "for '-', stdout).")
@reader_options
@click.option("--force", is_flag=True, help=FORCE_HELP)
def convert(source: str, target: str, fmt: str | None, quantity: str | None, h5_frf: str | None,
            h5_freq: str | None, h5_dofs: str | None, force: bool) -> None:
    """Convert FRFs between UFF58 (ASCII or binary 58b) and frfid HDF5, in the file's own units.

    TARGET is never an input of the run (write to a new name, then rename); an existing TARGET that is not an
    FRF file (a README, a script) is replaced only with --force.

    \b
    Example:
      frfid convert conn.uff conn.h5
      frfid convert conn.h5 conn.uff --to uff58b
    """
    from frfid.io import read, write

    _check_outputs([("TARGET", target, "frf")], (source,), force=force)
    if fmt is None and os.path.splitext(target)[1].lower() not in FRF_EXTENSIONS:
        named = ("TARGET '-' is stdout, which has no extension to tell the format" if target == "-" else
                 "cannot tell the output format from the extension")
        raise InputError(f"{named}: give --to uff58, --to uff58b or --to hdf5 (or a .uff, .unv, .h5 or .hdf5 "
                         "name)", None if target == "-" else target)
    data = read(source, quantity=quantity, h5_frf=h5_frf, h5_freq=h5_freq, h5_dofs=h5_dofs)
    write(data, target, format=fmt)


def _check_outputs(targets: list[tuple[str, str | None, str]], inputs: tuple[str, ...] = (), *,
                   force: bool = False) -> None:
    """Refuse output targets that could not or must not be written, before any work is done (exit 2, nothing
    written): ``(option, path or None, kind)`` each; the rules are :func:`frfid.atomic.check_targets`'."""
    from frfid.atomic import Target, check_targets

    check_targets([Target(p, kind, opt) for opt, p, kind in targets if p is not None], inputs, force=force)


# ---------------------------------------------------------------------------------------------------- identify
@main.command()
@click.argument("connected", type=click.Path(dir_okay=False))
@click.argument("free", nargs=-1, type=click.Path(dir_okay=False))
@identify_options
@click.option("-o", "--output", metavar="PATH", help="Write the JSON report here ('-' for stdout).")
@click.option("--csv", "csv_path", metavar="PATH", help="Write the per-frequency table (CSV) here ('-' for stdout).")
@click.option("--summary-csv", metavar="PATH", help="Write one row per connection and parameter (CSV) here ('-' "
                                                    "for stdout).")
@click.option("--bands-csv", metavar="PATH", help="Write the per-band estimates (CSV) here (needs --bands; '-' for "
                                                  "stdout).")
@click.option("--stiffness-table", metavar="PATH", help="Write k(f), η(f) (CSV) for multibody/FE tools: the "
                                                        "fractional model's curve, else the band values, else "
                                                        "the constant model ('-' for stdout).")
@click.option("--plot", "plot_path", metavar="PATH", help="Plot k(ω), d(ω), weights and estimates: PNG, SVG or PDF "
                                                          "from the extension (needs the 'plot' extra: "
                                                          "matplotlib).")
@click.option("--plot-log", is_flag=True, help="Logarithmic frequency axis in the plot (band results are drawn "
                                                "on one by default).")
@click.option("--html", "html_path", metavar="PATH", help="Write a self-contained HTML test report here (inputs "
                                                        "with sha256, settings, results, warnings, data quality, "
                                                        "the plot when matplotlib is installed; '-' for stdout).")
@click.option("--format", "out_format", type=click.Choice(["auto", "table", "plain", "json"]), default="auto",
              show_default=True, help="What to print on stdout: auto = a table on a terminal, plain lines "
                                      "otherwise; json = the report.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on stdout (files and exit code only; warnings and "
                                                  "notices still go to stderr).")
def identify(connected: str, free: tuple[str, ...], output: str | None, csv_path: str | None,
             summary_csv: str | None, plot_path: str | None, html_path: str | None, out_format: str, quiet: bool,
             bands_csv: str | None = None, stiffness_table: str | None = None, plot_log: bool = False,
             **kw: Any) -> None:
    """Identify connection stiffness and damping from a CONNECTED and one or more FREE state files.

    Several FREE files are substructures measured separately (joined by --pair connections). With --in-situ,
    no FREE file: the joints are identified from the assembled CONNECTED state alone.

    \b
    Examples:
      frfid identify conn.uff free.uff
      frfid identify conn.uff free.uff --units file --band 5:1500 -o report.json --csv lines.csv
      frfid identify joined.uff beamA.uff beamB.uff --pair 21Z+:101Z+
      frfid identify joined.uff beamA.uff beamB.uff --joint 21:101:Z,RY --joint-matrix full
      frfid identify joined.uff --in-situ --joint 21:101 --side-a 1,11,21 --side-b 101,111,121
      frfid identify conn.h5 free.h5 --expect k=9.5e5:1.05e6 --max-rel-ci k=0.05 -q
    """
    from frfid.pipeline import identify_files

    options = options_from(kw)
    if bands_csv and options.bands is None:
        raise click.BadParameter("needs --bands (which bands to estimate)", param_hint="--bands-csv")
    _check_outputs([("-o", output, "json"), ("--csv", csv_path, "csv"), ("--summary-csv", summary_csv, "csv"),
                    ("--bands-csv", bands_csv, "csv"), ("--stiffness-table", stiffness_table, "csv"),
                    ("--plot", plot_path, "plot"), ("--html", html_path, "html")],
                   (connected, *free, *options.read_files()), force=options.force)
    if plot_path:
        from frfid.plot import require_matplotlib

        _plot_format(plot_path)
        require_matplotlib()
    from frfid.terminal import engine_progress

    with engine_progress() as progress:
        run = identify_files(connected, list(free), options, progress=progress)
    _write_outputs(run, output, csv_path, summary_csv, plot_path, html_path, bands_csv, stiffness_table, plot_log)
    from frfid.terminal import print_bands, print_messages, print_report

    to_stdout = "-" in (output, csv_path, summary_csv, plot_path, html_path, bands_csv, stiffness_table)
    if not quiet and not to_stdout:
        if run.result.bands is not None and out_format != "json":  # the band values lead: they answer the trend
            print_bands(run.report, out_format)
        print_report(run.report, out_format)
    print_messages(run.report, "json" if to_stdout else out_format, quiet or to_stdout)
    sys.exit(EXIT_OK if run.passed else EXIT_CHECKS)


def _write_outputs(run: Any, output: str | None, csv_path: str | None, summary_csv: str | None,
                   plot_path: str | None, html_path: str | None = None, bands_csv: str | None = None,
                   stiffness_table: str | None = None, plot_log: bool = False) -> None:
    """Render every requested output into temporary files first, then move them all into place.

    A failure while rendering or writing (disk full, a plot error) leaves every target as it was.
    """
    from frfid import atomic
    from frfid.atomic import text_writer
    from frfid.report import dumps, per_line_csv
    from frfid.report import summary_csv as summary_text

    writers: list[tuple[str, Callable[[Any], None]]] = []

    if output:
        writers.append((output, text_writer(dumps(run.report))))
    if csv_path:
        writers.append((csv_path, text_writer(per_line_csv(run.result, run.units))))
    if summary_csv:
        writers.append((summary_csv, text_writer(summary_text(run.report))))
    if bands_csv:
        from frfid.report import bands_csv as bands_text

        writers.append((bands_csv, text_writer(bands_text(run.report))))
    if stiffness_table:
        from frfid.report import stiffness_table as table_text

        writers.append((stiffness_table, text_writer(table_text(run.result, run.units))))
    if plot_path:
        from frfid.plot import plot_run

        extra = {"log_x": True} if plot_log else {}
        writers.append((plot_path, lambda tmp: plot_run(run, tmp, fmt=_plot_format(plot_path), **extra)))
    if html_path:
        writers.append((html_path, text_writer(_html_text(run))))
    atomic.write_all(writers)


def _html_text(run: Any) -> str:
    """The HTML test report of a run (:func:`frfid.htmlreport.report_html`)."""
    from frfid.htmlreport import report_html

    return report_html(run)


def _plot_format(path: str) -> str:
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext not in ("png", "svg", "pdf"):
        if path == "-":
            raise InputError("--plot -: a plot cannot go to stdout (its format comes from the extension: give a "
                             ".png, .svg or .pdf file)")
        raise InputError("plot format must be .png, .svg or .pdf", path)
    return ext


# ---------------------------------------------------------------------------------------------------- export
EXPORT_EXTENSIONS = {".bdf": "nastran", ".dat": "nastran", ".nas": "nastran", ".blk": "nastran", ".csv": "csv",
                     ".json": "json"}
"""The extensions that tell ``export`` its target when --to is not given."""


def _grid_map(items: tuple[str, ...]) -> dict[int, int]:
    out: dict[int, int] = {}
    for item in items:
        node, sep, grid = item.partition("=")
        if not sep or not node.strip().isdigit() or not grid.strip().isdigit():
            raise click.BadParameter(f"{item!r} is not NODE=GRID (e.g. 21=1021)", param_hint="--grid")
        out[int(node)] = int(grid)
    return out


@main.command("export")
@click.argument("report", type=click.Path(dir_okay=False))
@click.option("--to", "to", type=click.Choice(["nastran", "csv", "json"]),
              help="nastran: bulk data (CBUSH/PBUSH, PBUSHT/TABLED1, DMIG); csv/json: the joint table. Default "
                   "from the extension of -o (.bdf .dat .nas .blk, .csv, .json).")
@click.option("-o", "--output", required=True, metavar="PATH", help="Write the export here ('-' for stdout).")
@click.option("--units", type=click.Choice(["SI", "mm-t-s", "in-lbf-s"], case_sensitive=False), default="SI",
              show_default=True, help="Units system: N/m, N/mm or lbf/in (N·m/rad, N·mm/rad, lbf·in/rad; …).")
@click.option("--damping", type=click.Choice(["viscous", "structural"]),
              help="Nastran damping: B (viscous) or GE (loss factor). Default the report model's own.")
@click.option("--source", type=click.Choice(["auto", "constant", "bands", "fractional"]), default="auto",
              show_default=True, help="Values: the fractional model, else the bands, else the whole-band estimate.")
@click.option("--reference-frequency", type=click.FloatRange(min=0, min_open=True), metavar="HZ",
              help="Where a constant damping is converted (viscous <-> GE) and fractional nominal values taken.")
@click.option("--frequencies", metavar="FMIN:FMAX", help="Frequency range (Hz) of a model's grid (needed for a "
                                                         "constant-model table).")
@click.option("--points-per-octave", type=click.IntRange(1, 1000), default=12, show_default=True,
              help="Density of a model's logarithmic frequency grid.")
@click.option("--eid-start", type=click.IntRange(1, 99_999_999), help="First CBUSH element ID (default 10*node + "
                                                                      "component).")
@click.option("--pid-start", type=click.IntRange(1, 99_999_999), help="First PBUSH property ID (default = EID).")
@click.option("--tid-start", type=click.IntRange(1, 99_999_999), help="First TABLED1 ID (default 10*PID + 1, 2, 3).")
@click.option("--grid", "grids", multiple=True, metavar="NODE=GRID", help="FE grid ID of a test node (repeatable; "
                                                                          "default the node number).")
@click.option("--field", type=click.Choice(["auto", "small", "large"]), default="auto", show_default=True,
              help="Nastran field width: auto = large (16) when small (8) would not keep the values to 1e-9.")
@click.option("--force", is_flag=True, help=FORCE_HELP)
def export(report: str, to: str | None, output: str, units: str, damping: str | None, source: str,
           reference_frequency: float | None, frequencies: str | None, points_per_octave: int,
           eid_start: int | None, pid_start: int | None, tid_start: int | None, grids: tuple[str, ...],
           field: str, force: bool) -> None:
    """Export a JSON REPORT of identify for FE and multibody models: a Nastran deck or a joint table.

    \b
    Examples:
      frfid identify conn.uff free.uff --bands third-octave -o r.json
      frfid export r.json --to nastran --units mm-t-s -o mounts.bdf
      frfid export r.json --to csv -o mounts.csv
      frfid export joint.json --to nastran --source constant -o joint.bdf   # a full joint: DMIG
    """
    from frfid import atomic
    from frfid.export import export_text, load_report

    units = {u.casefold(): u for u in ("SI", "mm-t-s", "in-lbf-s")}[units.casefold()]
    if to is None:
        to = EXPORT_EXTENSIONS.get(os.path.splitext(output)[1].lower())
        if to is None:
            raise InputError("cannot tell the export target from the extension: give --to nastran, csv or json",
                             None if output == "-" else output)
    _check_outputs([("-o", output, "bdf" if to == "nastran" else to)], (report,), force=force)
    rep = load_report(report)
    opts: dict[str, Any] = {"units": units, "source": source, "points_per_octave": points_per_octave,
                            "frequencies": _band(frequencies, "--frequencies") if frequencies else None}
    if to == "nastran":
        opts.update(damping=damping, reference_frequency=reference_frequency, eid_start=eid_start,
                    pid_start=pid_start, tid_start=tid_start, grid_map=_grid_map(grids), field=field)
    atomic.write_all([(output, atomic.text_writer(export_text(rep, to, **opts)))])


# ---------------------------------------------------------------------------------------------------- batch
@main.command()
@click.argument("manifest", type=click.Path(allow_dash=True, dir_okay=False))
@identify_options
@click.option("-j", "--jobs", type=click.IntRange(1), default=1, show_default=True,
              help="Datasets identified in parallel processes.")
@click.option("--shard", metavar="I/N", help="Process only datasets I, I+N, I+2N, … (I from 1 to N), to split a "
                                            "manifest across machines.")
def batch(manifest: str, jobs: int, shard: str | None, **kw: Any) -> None:
    """Identify many datasets; one JSON report per dataset on stdout (JSON Lines), in manifest order.

    Each MANIFEST line is `CONN FREE [FREE ...] [OPTIONS]`: whitespace separated, quotes for paths with
    spaces, '#' starts a comment, blank lines are skipped, relative paths are relative to the current
    directory. OPTIONS are identify options for that line only (e.g. `--pair 11Z+:101Z+`), read by the same
    rules as on the command line; an option given on a line replaces the command line's value of it. '-'
    reads the manifest from stdin. A dataset that fails gives {"inputs": ..., "error": "..."} and the others
    go on; every record's inputs carry the manifest line.

    Exit code: 2 if any dataset had bad input (or the manifest lists none), else 1 if any expectation failed,
    else 0.

    \b
    Examples:
      frfid batch manifest.txt --units file > reports.jsonl
      find lab/ -name conn.uff | awk '{d=$0; sub(/conn.uff$/, "", d); print $0, d "free.uff"}' | frfid batch -
      frfid batch manifest.txt --shard $((SLURM_ARRAY_TASK_ID+1))/8 --jobs 2   # task ids 0..7
    """
    from frfid.batch import manifest_shard, parse_shard, run_batch

    options = options_from(kw)
    try:
        index, count = parse_shard(shard) if shard else (1, 1)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--shard") from None
    raw = sys.stdin.buffer.read() if manifest == "-" else _read_bytes(manifest)
    entries, total = manifest_shard(os.fsdecode(raw), _line_parser(kw), options.in_situ, (index, count))
    name = "stdin" if manifest == "-" else manifest
    if not total:
        raise InputError("the manifest lists no dataset (only blank or comment lines): expected lines "
                         "CONN FREE [FREE ...] [OPTIONS]", name)
    if not entries:
        click.echo(f"notice: shard {index}/{count} holds no dataset (the manifest lists fewer than {index})",
                   err=True)
    status = run_batch(entries, options, jobs=jobs, emit=lambda line: click.echo(line))
    sys.exit(status)


def _line_parser(base: dict[str, Any]) -> Callable[[list[str]], tuple[list[str], Any]]:
    """A manifest-line parser made of the identify options themselves (click's parser, the same definitions and
    checks as the command line): ``fields -> (files, IdentifyOptions or None)``."""
    from click.core import ParameterSource

    cmd = identify_options(click.Command("manifest-line", add_help_option=False,
                                         params=[click.Argument(["files"], nargs=-1)]))

    def parse(fields: list[str]) -> tuple[list[str], Any]:
        try:
            ctx = cmd.make_context("manifest line", list(fields))
            given = [k for k in ctx.params if k != "files"
                     and ctx.get_parameter_source(k) is ParameterSource.COMMANDLINE]
            files = list(ctx.params["files"])
            if not given:
                return files, None
            line = {k: ctx.params[k] for k in given}
            if "meta" in line:  # metadata adds to the command line's (a key on both: the line's value)
                line["meta"] = (*base.get("meta", ()), *line["meta"])
            return files, options_from({**base, **line})
        except click.UsageError as exc:
            raise ValueError(exc.format_message()) from None

    return parse


def _read_bytes(path: str) -> bytes:
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", path) from None


# ---------------------------------------------------------------------------------------------------- check
@main.command()
@click.argument("checkfile", type=click.Path(dir_okay=False))
@click.option("--junit", "junit_path", metavar="PATH", help="Write JUnit XML (one test case per expectation; '-' "
                                                            "for stdout).")
@click.option("--json", "json_path", metavar="PATH", help="Write the full reports plus verdicts as JSON ('-' for "
                                                          "stdout).")
@click.option("--html", "html_path", metavar="PATH", help="Write a self-contained HTML report of every dataset and "
                                                        "verdict here ('-' for stdout).")
@click.option("-j", "--jobs", type=click.IntRange(1), default=1, show_default=True,
              help="Datasets identified in parallel processes.")
@click.option("--force", is_flag=True, help=FORCE_HELP)
def check(checkfile: str, junit_path: str | None, json_path: str | None, html_path: str | None, jobs: int,
          force: bool) -> None:
    """Re-identify every dataset of a TOML CHECKFILE and check each expectation (lab CI).

    Paths in CHECKFILE are relative to it. Exit 0 when every expectation holds, 1 when any fails, 2 when the
    check file or any dataset is invalid (the other datasets still run and are reported).

    \b
    Example:
      frfid check lab-checks.toml --junit frfid-junit.xml --jobs 2
    """
    from frfid.checkfile import load
    from frfid.checkrun import run_checks

    datasets = load(checkfile)
    inputs = [checkfile, *(p for d in datasets for p in (d.connected, *d.free, *d.options.read_files()))]
    _check_outputs([("--junit", junit_path, "xml"), ("--json", json_path, "json"), ("--html", html_path, "html")],
                   tuple(inputs), force=force)
    status = run_checks(checkfile, jobs=jobs, junit_path=junit_path, json_path=json_path, html_path=html_path,
                        datasets=datasets)
    sys.exit(status)


# ---------------------------------------------------------------------------------------------------- vpt
main.add_command(vpt_command)  # frfid/vpt/command.py: measured channels + geometry -> virtual-point FRFs
main.add_command(trend_command)  # frfid/trend/command.py: many reports -> run charts, rules, capability
