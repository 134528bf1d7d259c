"""The rounding rule of frfid.numfmt against exact strings, and the terminal table that uses it."""

from __future__ import annotations

import pytest

from frfid.numfmt import choose_scale, format_column, format_estimate, value_and_half


@pytest.mark.parametrize(("value", "half", "expected"), [
    (199.8934, 0.37693, ("199.89", "0.38")),      # 2 significant digits in the half-width, value to that place
    (1.9989e5, 376.93, ("199890", "380")),
    (5.8363, 687.43, ("10", "690")),             # value rounded to the tens like its interval
    (9.96, 9.96, ("10", "10")),                  # 9.96 rounds up to two digits, not "10.0"
    (0.0996, 0.00996, ("0.100", "0.010")),
    (1000.0, 1.6121e-10, ("1000.00", "<0.01")),  # at most 6 significant digits; a vanishing interval says so
    (999.99999999, 1e-12, ("1000.00", "<0.01")),
    (-0.001, 5.0, ("0.0", "5.0")),               # never "-0.0"
    (-12.3456, 0.52, ("-12.35", "0.52")),
    (123.4, None, ("123.40", "∞")),              # no interval: not determined
    (123.4, float("inf"), ("123.40", "∞")),
])
def test_value_and_half(value: float, half: float | None, expected: tuple[str, str]) -> None:
    assert value_and_half(value, half) == expected


def test_si_prefixes_per_column() -> None:
    unit, cells = format_column("N/m", [(1.9989e5, 376.93), (840.88, 874.29), (4.9941e5, 700.24)])
    assert unit == "kN/m"
    assert cells == ["199.89 ± 0.38", "  0.84 ± 0.87", "499.41 ± 0.70"]
    # one scale per column: the small spring is in MN/m too, still to its own interval's precision
    assert format_column("N/m", [(5.0e7, 1.2e5), (2.0e5, 900.0)]) == ("MN/m", ["  50.00 ±    0.12",
                                                                               "0.20000 ± 0.00090"])
    assert format_column("N s/m", [(39.368, 0.60959), (-0.1608, 1.2154)]) == ("N s/m", ["39.37 ± 0.61",
                                                                                         " -0.2 ±  1.2"])
    assert format_column("kg", [(-0.019956, 0.0025095)]) == ("g", ["-20.0 ± 2.5"])
    assert format_column("kg", [(12.5, 0.31)]) == ("kg", ["12.50 ± 0.31"])
    assert format_column("N/m", [(1.0e5, 1.0e3), None]) == ("kN/m", ["100.0 ± 1.0", "—"])


def test_units_without_prefixes_keep_their_name() -> None:
    assert format_column("lbf/in", [(1000.0, 1.6121e-10)]) == ("lbf/in", ["1000.00 ± <0.01"])
    assert format_column("lbf s/in", [(-1.8534e-14, 2.9491e-14)]) == ("×10⁻¹⁵ lbf s/in", ["-19 ± 29"])
    assert format_column("1", [(0.02, 0.0013)]) == ("", ["0.0200 ± 0.0013"])  # dimensionless: no unit
    assert format_column("1", [(2e-7, 1e-8)]) == ("×10⁻⁹", ["200 ± 10"])
    assert format_estimate(0.50391, 0.00902, "1") == "0.5039 ± 0.0090"
    assert format_column("lbf/in", [(2.5e6, 1.2e4)]) == ("×10⁶ lbf/in", ["2.500 ± 0.012"])
    assert choose_scale("lbf/in", [None, float("nan")]).unit == "lbf/in"


def test_one_estimate_with_its_unit() -> None:
    assert format_estimate(1.9989e5, 376.93, "N/m") == "199.89 ± 0.38 kN/m"
    assert format_estimate(60.048, 0.21853, "N s/m") == "60.05 ± 0.22 N s/m"


# ---------------------------------------------------------------------- the terminal table
ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
MOUNTS = [str(ROOT / "sample_data" / n) for n in ("mounts_conn.uff", "mounts_free.uff")]
JOINED = [str(ROOT / "sample_data" / n) for n in ("joined_conn.uff", "joined_free_a.uff", "joined_free_b.uff")]


def _table(args: list[str], columns: str) -> str:
    from click.testing import CliRunner

    from frfid.cli import main

    r = CliRunner().invoke(main, ["identify", *args, "--format", "table"], env={"COLUMNS": columns})
    assert r.exit_code == 0, r.output
    return r.stdout


def _cells(args: list[str]) -> dict[str, str]:
    """Each estimate of the JSON report as the table must print it: kN/m and N s/m, two decimals.

    The report is read back, not hard-coded, so the test follows the estimates when the method
    moves them; the estimates themselves are checked against the simulator's truth here too.
    """
    import json

    from click.testing import CliRunner

    from frfid.cli import main

    r = CliRunner().invoke(main, ["identify", *args, "--format", "json"])
    assert r.exit_code == 0, r.output
    cells = {}
    # sample_data/README.md: 3Z+ k = 2e5 N/m, d = 40 N s/m; 19Z+ k = 5e5 N/m, d = 80 N s/m
    truth = {"3Z+": (2e5, 40.0), "19Z+": (5e5, 80.0)}
    for c in json.loads(r.stdout)["connections"]:
        if c["name"] not in truth:
            continue  # 9Z+, 15Z+: DOFs without a mount, their estimates straddle zero
        for name, scale, true in (("stiffness", 1e3, truth[c["name"]][0]), ("damping", 1.0, truth[c["name"]][1])):
            e = c[name]
            assert e["value"] == pytest.approx(true, rel=0.03)
            half = (e["ci"][1] - e["ci"][0]) / 2
            cells[f"{c['name']} {name}"] = f"{e['value'] / scale:.2f} ± {half / scale:.2f}"
    return cells


@pytest.mark.parametrize("columns", ["0", "20", "40", "80", "200"])
def test_numbers_are_never_cut(columns: str) -> None:
    out = _table(MOUNTS, columns)
    assert "…" not in out
    cells = _cells(MOUNTS)
    assert len(cells) == 4
    for cell in cells.values():
        assert cell in out
    assert ("kN/m" in out) and ("e+0" not in out)


@pytest.mark.parametrize("extra", [["--model", "kd"], ["--model", "kdm"]])
def test_table_rows_fit_80_columns_without_wrapping(extra: list[str]) -> None:
    out = _table([*JOINED, "--pair", "11Z+:101Z+", *extra], "80")
    rows = [ln for ln in out.splitlines() if ln.lstrip().startswith("11Z+:101Z+") and "±" in ln]
    assert len(rows) == 1, out  # one line per connection: no cell wrapped onto a second line
    assert len(rows[0]) <= 80
    assert rows[0].count("±") == (3 if "kdm" in extra else 2)
    d = float(rows[0].split("±")[1].split()[-1])  # the damping cell's value, N s/m
    assert d == pytest.approx(60.0, rel=0.01)  # sample_data/README.md: d = 60 N s/m
    assert rows[0].rstrip().endswith("/997")


def test_narrow_terminal_gets_one_value_per_line() -> None:
    out = _table(MOUNTS, "20")
    cells = _cells(MOUNTS)
    assert f"  stiffness   {cells['3Z+ stiffness']} kN/m" in out.splitlines()
    assert f"  damping     {cells['3Z+ damping']} N s/m" in out.splitlines()


def test_plot_titles_round_like_the_table(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("matplotlib")
    import io

    import matplotlib.pyplot as plt

    from frfid import plot
    from frfid.pipeline import IdentifyOptions, identify_files

    run = identify_files(MOUNTS[0], MOUNTS[1:], IdentifyOptions(ground=("3Z+", "19Z+")))
    titles: list[str] = []
    save = plt.Figure.savefig

    def grab(fig, *a, **k):  # the parameters' axes (the FRF check's overlay has its own titles)
        titles.extend(t for ax in fig.axes if (t := ax.get_title()) and not t.startswith("FRF check"))
        return save(fig, *a, **k)

    monkeypatch.setattr(plt.Figure, "savefig", grab)
    plot.plot_run(run, io.BytesIO(), fmt="png")
    cells = _cells([*MOUNTS, "--ground", "3Z+", "--ground", "19Z+"])
    assert titles == [f"{c}: {q} = {cells[f'{c} {q}']} {u}"
                      for c in ("3Z+", "19Z+") for q, u in (("stiffness", "kN/m"), ("damping", "N s/m"))]


def test_dimensionless_columns_show_no_unit() -> None:
    from frfid.terminal import result_columns

    report = {"units": {"stiffness": "N/m", "loss_factor": "1"},
              "connections": [{"name": "3Z+", "warnings": [], "stiffness": {"value": 2.0e5, "ci": [1.9e5, 2.1e5]},
                               "loss_factor": {"value": 0.5039, "ci": [0.4949, 0.5129]}}]}
    _, columns = result_columns(report)
    assert columns == [("stiffness", "kN/m", ["200 ± 10"]), ("loss_factor", "", ["0.5039 ± 0.0090"])]
