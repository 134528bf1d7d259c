"""What a test lab hands on: tidy tables for notebooks, the HTML page (size, joint matrices, master-curve
corridor, labelled settings), plots whose axes are in the unit their titles name, noise floors in each channel's
own units, and the README's notebook snippet."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

import frfid
from frfid.cli import main

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
MOUNT = [str(SAMPLE / "mount_conn.uff"), str(SAMPLE / "mount_free.uff")]
ROTJOINT = [str(SAMPLE / n) for n in ("rotjoint_conn.uff", "rotjoint_free_a.uff", "rotjoint_free_b.uff")]


@pytest.fixture(scope="module")
def mount_bands() -> frfid.pipeline.Run:
    return frfid.identify_files(MOUNT[0], MOUNT[1:], frfid.IdentifyOptions(bands="third-octave",
                                                                           meta=(("serial", "A1"),)))


# ---------------------------------------------------------------------- tidy tables
def test_parameter_records_are_the_reports_numbers(mount_bands: frfid.pipeline.Run) -> None:
    rows = mount_bands.to_records()
    report = mount_bands.to_dict()
    assert len(rows) == 2 * len(report["connections"])  # k and d per connection (model kd)
    for r in rows:
        c = next(c for c in report["connections"] if c["name"] == r["connection"])
        est = c[r["parameter"]]
        assert (r["value"], r["ci_low"], r["ci_high"]) == (est["value"], *est["ci"])
        assert r["unit"] == c["units"][r["parameter"]] and r["meta.serial"] == "A1"


def test_band_and_line_records(mount_bands: frfid.pipeline.Run) -> None:
    report = mount_bands.to_dict()
    rows = mount_bands.to_records("bands")
    k_rows = [r for r in rows if r["quantity"] == "stiffness" and r["connection"] == "3Z+"]
    bands = report["connections"][0]["bands"]
    assert len(k_rows) == len(bands)
    for r, b in zip(k_rows, bands, strict=True):
        assert r["f_centre"] == b["f_centre"] and r["status"] == b["status"]
        assert r["value"] == (b.get("stiffness") or {}).get("value")
    # sample_data/README.md: the 3Z+ mount's Re k rises from ~2e5 N/m towards ~6e5 N/m
    ok = [r["value"] for r in k_rows if r["status"] == "ok"]
    assert ok and 1.5e5 < min(ok) < max(ok) < 8e5
    lines = mount_bands.to_records("lines")
    n = mount_bands.result.per_line.frequency.size
    assert len(lines) == n * len(report["connections"])
    assert {r["stiffness_unit"] for r in lines} == {"N/m"}
    with pytest.raises(frfid.InputError, match="unknown table 'nope'"):
        mount_bands.to_records("nope")


def test_dataframe_when_pandas_is_installed(mount_bands: frfid.pipeline.Run) -> None:
    pd = pytest.importorskip("pandas")
    df = mount_bands.to_dataframe("parameters")
    assert isinstance(df, pd.DataFrame) and list(df["value"]) == [r["value"] for r in mount_bands.to_records()]


# ---------------------------------------------------------------------- HTML
def _html(tmp_path: Path, *args: str) -> str:
    out = tmp_path / "r.html"
    r = CliRunner().invoke(main, ["identify", *args, "--html", str(out), "-q"])
    assert r.exit_code in (0, 1), r.output
    return out.read_text(encoding="utf-8")


@pytest.mark.parametrize("extra", [[], ["--bands", "third-octave"]])
def test_two_connection_page_is_under_400_kB(tmp_path: Path, extra: list[str]) -> None:
    pytest.importorskip("matplotlib")
    page = _html(tmp_path, *MOUNT, *extra)
    assert "<svg" in page and len(page.encode("utf-8")) <= 400_000


def test_joint_matrices_with_units(tmp_path: Path) -> None:
    page = _html(tmp_path, *ROTJOINT, "--joint", "21:101", "--joint-matrix", "full")
    k = page[page.index("K (stiffness), full matrix"):]
    k = k[:k.index("</table>")]
    cells = re.findall(r'<td class="num">([^<]+)</td>', k)
    assert len(cells) == 4  # 2 directions × 2
    # the Makefile's demo truth: k_z = 1e5 N/m, k_θ = 2e3 N·m/rad, k_z,θ = 5e3 N/rad (the matrix symmetric)
    assert cells[0].endswith("kN/m") and cells[0].startswith("99.9")
    assert cells[1] == cells[2] and cells[1].endswith("kN/rad") and cells[1].startswith("4.98")
    assert cells[3].endswith("N·m/rad") and cells[3].startswith("1999")


def test_settings_are_labelled_once(tmp_path: Path) -> None:
    page = _html(tmp_path, *MOUNT)
    settings = page[page.index("<h2>Settings</h2>"):]
    settings = settings[:settings.index("</table>")]
    labels = re.findall(r"<tr><td>([^<]+)</td>", settings)
    assert "noise model used" in labels and "confidence level" in labels
    assert not [x for x in labels if "_" in x], labels  # no raw keys
    assert len(labels) == len(set(labels)) and "noise model" not in labels  # the model once


def test_check_page_draws_the_master_curve_corridor(tmp_path: Path) -> None:
    out = tmp_path / "c.html"
    r = CliRunner().invoke(main, ["check", str(ROOT / "examples" / "mount-checks.toml"), "--html", str(out)])
    assert r.exit_code == 0, r.output
    page = out.read_text(encoding="utf-8")
    charts = re.findall(r'<svg viewBox="[^"]+" [^>]*aria-label="([^"]+)"', page)
    assert charts == ["3Z+: stiffness", "3Z+: loss factor"]
    chart = page[page.index('aria-label="3Z+: stiffness"'):]
    chart = chart[:chart.index("</svg>")]
    assert chart.count("<circle") == 15 and 'fill="#116611"' in chart  # 15 bands, passing (green)
    assert "stiffness [kN/m]" in chart  # ticks in the unit the axis names


# ---------------------------------------------------------------------- plots
def _axes_of(run: frfid.pipeline.Run, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> list:
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    from matplotlib.figure import Figure

    seen: list = []
    original = Figure.savefig

    def record(self: Figure, *a: object, **k: object) -> None:
        self.canvas.draw()
        seen.extend(self.axes)
        original(self, *a, **k)

    monkeypatch.setattr(Figure, "savefig", record)
    frfid.plot.plot_run(run, tmp_path / "p.png")
    return seen


def test_plot_axes_are_in_the_titles_unit(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    run = frfid.identify_files(str(SAMPLE / "joined_conn.uff"), [str(SAMPLE / "joined_free_a.uff"),
                                                                 str(SAMPLE / "joined_free_b.uff")],
                               frfid.IdentifyOptions(pair=("11Z+:101Z+",)))
    ax = _axes_of(run, monkeypatch, tmp_path)[0]
    assert ax.get_ylabel() == "stiffness [kN/m]" and "kN/m" in ax.get_title()
    assert ax.yaxis.get_offset_text().get_text() == ""  # no ×10⁶ offset over the ticks
    lo, hi = ax.get_ylim()
    assert lo < 300 < hi and hi - lo < 100  # k = 3e5 N/m = 300 kN/m, ticks in kN/m
    assert ax.get_xscale() == "linear"


def test_band_plots_use_a_log_frequency_axis(mount_bands: frfid.pipeline.Run, monkeypatch: pytest.MonkeyPatch,
                                             tmp_path: Path) -> None:
    axes = _axes_of(mount_bands, monkeypatch, tmp_path)
    assert axes[0].get_xscale() == "log" and axes[0].get_ylabel() == "Re k [kN/m]"
    assert axes[0].yaxis.get_offset_text().get_text() == ""


# ---------------------------------------------------------------------- info
def test_noise_floor_in_each_channels_units() -> None:
    """rotjoint_conn.uff is in in/lbf with rotations in rad and moments in lbf·in: each floor is in its entry's
    unit, and floor × the unit's SI factor is the SI floor."""
    r = CliRunner().invoke(main, ["info", ROTJOINT[0], "--json", "--quality"])
    assert r.exit_code == 0, r.output
    floors = json.loads(r.stdout)["quality"]["noise_floor"]
    inch, lbf = 0.0254, 4.4482216152605
    factor = {"in/lbf": inch / lbf, "rad/lbf": 1 / lbf, "in/(lbf·in)": 1 / lbf, "rad/(lbf·in)": 1 / (lbf * inch)}
    seen = set()
    for n in floors:
        rotation = "RX" in n["channel"] or "RY" in n["channel"] or "RZ" in n["channel"]
        want = ("rad" if rotation else "in") + ("/(lbf·in)" if n["excitation"] == "moment" else "/lbf")
        assert n["unit"] == want, n
        assert n["floor"] * factor[want] == pytest.approx(n["floor_si"], rel=1e-6)
        seen.add(want)
    assert seen == set(factor)


# ---------------------------------------------------------------------- README
def test_readme_notebook_snippet_runs(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "README shows no Python snippet"
    monkeypatch.chdir(ROOT)
    ns: dict = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"README.md, Python example {i + 1}", "exec"), ns)
    report, rows = ns["report"], ns["rows"]
    assert report["meta"] == {"serial": "SN-0042"}
    # sample_data/README.md: the 3Z+ mount's stiffness rises with frequency; its whole-band k lies between
    assert 2e5 < report["connections"][0]["stiffness"]["value"] < 6.5e5
    assert rows and {"connection", "f_centre", "quantity", "value", "ci_low", "ci_high", "unit"} <= set(rows[0])
    printed = capsys.readouterr().out.split()
    assert float(printed[0]) == report["connections"][0]["stiffness"]["value"] and int(printed[1]) == len(rows)
