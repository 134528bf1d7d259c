"""``frfid trend``: a thin layer over :func:`frfid.trend.api.trend`; the CLI registers it with
``main.add_command(trend_command)``. Only click is imported at module level."""

from __future__ import annotations

import sys
from typing import Any

import click

from frfid.errors import InputError

BAND_CHOICES = ("k", "imag", "eta", "magnitude", "level", "d")


def _rules(text: str | None, option: str, findings: bool) -> tuple[str, ...] | None:
    if text is None:
        return None
    from frfid.trend.chart import FINDINGS
    from frfid.trend.rules import RULES, parse_rules

    try:
        return parse_rules(text, tuple(FINDINGS if findings else RULES))
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint=option) from None


@click.command("trend")
@click.argument("inputs", nargs=-1, required=True, type=click.Path())
@click.option("--order-by", default="given", show_default=True, metavar="given|name|date|meta:KEY",
              help="Order of the runs: as given, by run name (part2 before part10), by the reports' meta.date "
                   "(else the files' modification times), or by report meta KEY.")
@click.option("--baseline", type=click.IntRange(2), metavar="N",
              help="Centre line and sigma from the first N runs (Phase II: later runs judged against them). "
                   "Default: every run (a retrospective study).")
@click.option("--spec", "specs", multiple=True, metavar="[CONN.]PARAM[@FHz]=LO:HI",
              help="Specification limits of a parameter (k, d, m, eta, …; per band k@100Hz), in its unit unless "
                   "the bounds name theirs (k=190kN/m:210kN/m); repeatable; overrides --limits.")
@click.option("--limits", metavar="CHECKFILE", type=click.Path(dir_okay=False),
              help="Take specification limits from a check file's expectations and master curves.")
@click.option("--limits-dataset", metavar="NAME", help="The check file's dataset whose ranges to take.")
@click.option("--param", "params", multiple=True, metavar="PATTERN",
              help="Only parameters matching this glob (3Z+.k, '*.k', '*@100Hz'); repeatable.")
@click.option("--band-quantity", "band_quantities", multiple=True, type=click.Choice(BAND_CHOICES),
              help="Per-band quantities to trend (default k and eta); repeatable.")
@click.option("--rules", "rules_text", metavar="RULES",
              help="Rules to apply, comma separated: we1,we2,we3,we4 (default), trend (Nelson: 6 rising or "
                   "falling), all.")
@click.option("--fail-on", "fail_text", metavar="RULES",
              help="Rules and findings that give exit 1: rule names, spec (a value outside the specification), "
                   "unmeasurable (an interval wider than it), all, none. Default: the rules applied and spec.")
@click.option("--min-cpk", type=click.FloatRange(0, min_open=True), metavar="X",
              help="Exit 1 when a parameter with specification limits has Cpk below X (e.g. 1.33).")
@click.option("--label", metavar="KEY", help="Name runs by their reports' meta KEY (e.g. serial).")
@click.option("--csv", "csv_path", metavar="PATH", help="One row per run and parameter (CSV; '-' for stdout).")
@click.option("--json", "json_path", metavar="PATH", help="The trend as JSON ('-' for stdout).")
@click.option("--png", "png_path", metavar="PATH", help="The run charts, one panel per parameter (PNG; needs "
                                                        "matplotlib).")
@click.option("--html", "html_path", metavar="PATH", help="A self-contained HTML page ('-' for stdout).")
@click.option("--format", "out_format", type=click.Choice(["auto", "table", "plain"]), default="auto",
              show_default=True, help="stdout: a table on a terminal, tab-separated lines otherwise.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on stdout (files and exit code only).")
@click.option("--force", is_flag=True, help="Replace an existing target even if it does not look like a "
                                            "previous frfid output.")
def trend_command(inputs: tuple[str, ...], order_by: str, baseline: int | None, specs: tuple[str, ...],
                  limits: str | None, limits_dataset: str | None, params: tuple[str, ...],
                  band_quantities: tuple[str, ...], rules_text: str | None, fail_text: str | None,
                  min_cpk: float | None, label: str | None, csv_path: str | None, json_path: str | None,
                  png_path: str | None, html_path: str | None, out_format: str, quiet: bool, force: bool) -> None:
    """Follow each identified parameter across many frfid reports of one design (a production batch).

    INPUTS: JSON reports (frfid identify -o), JSON Lines of frfid batch, frfid check --json files, text files
    listing report paths (one per line, relative to the list), or folders of reports. Per parameter (each
    connection's k, d, …; each band's k and eta): an individuals run chart with centre line and limits
    (±3σ, σ = MR̄/1.128), the Western Electric rules, and Cp/Cpk/Pp/Ppk against specification limits.

    Exit code: 0 no failing rule (and Cpk >= --min-cpk), 1 a rule in --fail-on fired or capability too low,
    2 bad input. See docs/trends.md.

    \b
    Examples:
      frfid trend reports/*.json --baseline 20 --spec 3Z+.k=1.9e5:2.1e5 --png trend.png
      frfid batch manifest.txt > batch.jsonl; frfid trend batch.jsonl --limits lab-checks.toml --min-cpk 1.33
    """
    from frfid.atomic import Target, check_targets
    from frfid.trend.api import trend

    if limits_dataset and not limits:
        raise click.BadParameter("needs --limits CHECKFILE", param_hint="--limits-dataset")
    rules = _rules(rules_text, "--rules", False)
    fail_on = _rules(fail_text, "--fail-on", True)
    targets = [Target(p, kind, opt) for opt, p, kind in (("--csv", csv_path, "csv"), ("--json", json_path, "json"),
                                                         ("--png", png_path, "plot"), ("--html", html_path, "html"))
               if p is not None]
    check_targets(targets, [*inputs, *([limits] if limits else [])], force=force)
    if png_path:
        from frfid.plot import require_matplotlib

        if png_path == "-":
            raise InputError("--png -: give a .png file (a PNG does not go to a terminal)")
        if not png_path.lower().endswith(".png"):
            raise InputError("--png writes a PNG image: give a file name ending in .png", png_path)
        require_matplotlib("--png")
    kw: dict[str, Any] = {}
    if rules is not None:
        kw["rules"] = rules
    if band_quantities:
        kw["band_quantities"] = band_quantities
    result = trend(list(inputs), order_by=order_by, baseline=baseline, specs=specs, limits=limits,
                   limits_dataset=limits_dataset, params=params, fail_on=fail_on, min_cpk=min_cpk, label=label, **kw)
    # the reports a list or folder named are inputs too: never written over (checked again, still before writing)
    check_targets(targets, [*inputs, *([limits] if limits else []), *{r.path for r in result.runs if r.path}],
                  force=force)
    _write(result, csv_path, json_path, png_path, html_path)
    to_stdout = "-" in (csv_path, json_path, html_path)
    if not quiet and not to_stdout:
        from frfid.trend.text import print_result

        print_result(result, out_format)
    elif result.notices:
        from frfid.display import printable

        for n in result.notices:
            click.echo(f"notice: {printable(n)}", err=True)
    sys.exit(result.exit_status)


def _write(result: Any, csv_path: str | None, json_path: str | None, png_path: str | None,
           html_path: str | None) -> None:
    """Every requested output rendered to temporary files, then moved into place together (frfid.atomic)."""
    from frfid import atomic

    writers: list[tuple[str, Any]] = []
    if csv_path:
        from frfid.trend.text import csv_text

        writers.append((csv_path, atomic.text_writer(csv_text(result))))
    if json_path:
        from frfid.trend.text import json_text

        writers.append((json_path, atomic.text_writer(json_text(result))))
    if png_path:
        from frfid.trend.figure import draw

        writers.append((png_path, lambda tmp: draw(result, tmp)))
    if html_path:
        from frfid.trend.figure import html_text

        writers.append((html_path, atomic.text_writer(html_text(result))))
    atomic.write_all(writers)
