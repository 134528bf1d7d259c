"""The HTML test report: its content against the report's numbers, self-containment, and a real browser.

The browser test renders the page with headless Chromium (Debian package ``chromium``; CI: ``apt-get install -y
chromium``) to a screenshot and a dumped DOM; it is skipped, saying why, when no Chromium is installed.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest
from click.testing import CliRunner

from frfid.cli import main
from frfid.htmlreport import dict_table, render_report

ROOT = Path(__file__).resolve().parents[1]
MOUNTS = [str(ROOT / "sample_data" / n) for n in ("mounts_conn.uff", "mounts_free.uff")]
ARGS = ["--ground", "3Z+", "--ground", "19Z+", "--expect", "3Z+.k=1.9e5:2.1e5"]
TRUTH = {"3Z+": (2.0e5, 40.0), "19Z+": (5.0e5, 80.0)}  # sample_data/README.md


class _Cells(HTMLParser):
    """Text of every table row, and every resource-loading attribute."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[list[str]] = []
        self.refs: list[str] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self._cell = []
        for k, v in attrs:
            if k in ("src", "href", "xlink:href", "srcset", "data") and v:
                self.refs.append(v)

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


@pytest.fixture(scope="module")
def page(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    d = tmp_path_factory.mktemp("html")
    out, rep = d / "report.html", d / "report.json"
    r = CliRunner().invoke(main, ["identify", *MOUNTS, *ARGS, "--html", str(out), "-o", str(rep), "-q"])
    assert r.exit_code == 0, r.output
    return out, json.loads(rep.read_text())


def _parse(text: str) -> _Cells:
    p = _Cells()
    p.feed(text)
    return p


def test_page_shows_the_results_inputs_and_quality(page: tuple[Path, dict]) -> None:
    path, report = page
    text = path.read_text(encoding="utf-8")
    rows = _parse(text).rows
    results = {r[0]: r for r in rows if r and r[0] in TRUTH and len(r) == 5}
    assert set(results) == set(TRUTH)
    header = next(r for r in rows if r and r[0] == "connection" and "lines used" in r)
    assert header[2] == "stiffness [kN/m]" and header[3] == "damping [N s/m]"
    for name, (k, d) in TRUTH.items():
        kv, kh = (float(x) for x in results[name][2].split("±"))
        dv = float(results[name][3].split("±")[0])
        assert kv * 1e3 == pytest.approx(k, rel=0.01) and abs(kv * 1e3 - k) < 3 * kh * 1e3
        assert dv == pytest.approx(d, rel=0.05)
        est = next(c for c in report["connections"] if c["name"] == name)["stiffness"]
        assert kh * 1e3 == pytest.approx((est["ci"][1] - est["ci"][0]) / 2, rel=0.05)  # 2 significant digits
    for f in [report["inputs"]["connected"], *report["inputs"]["free"]]:
        assert f["sha256"] in text and len(f["sha256"]) == 64
    assert any(r[:1] == ["3Z+/9Z+"] for r in rows)  # the reciprocity table
    assert "PASS" in text and "every expectation met" in text
    assert text.count("<svg") == 1  # the plot, inline


def test_no_external_resources(page: tuple[Path, dict]) -> None:
    text = page[0].read_text(encoding="utf-8")
    assert not re.search(r"https?://", text), re.findall(r".{40}https?://.{40}", text)[:3]
    refs = _parse(text).refs
    assert all(r.startswith(("#", "data:")) for r in refs), refs  # links inside the SVG, inline images
    assert "<script" not in text and "@import" not in text
    assert set(re.findall(r"url\((.)", text)) <= {"#"}  # SVG clip paths by id only


def test_same_inputs_same_bytes(page: tuple[Path, dict], tmp_path: Path) -> None:
    again = tmp_path / "again.html"
    assert CliRunner().invoke(main, ["identify", *MOUNTS, *ARGS, "--html", str(again), "-q"]).exit_code == 0
    assert again.read_bytes() == page[0].read_bytes()


def test_without_matplotlib_the_page_says_so(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import frfid.plot

    monkeypatch.setattr(frfid.plot, "has_matplotlib", lambda: False)
    out = tmp_path / "r.html"
    assert CliRunner().invoke(main, ["identify", *MOUNTS, *ARGS, "--html", str(out), "-q"]).exit_code == 0
    text = out.read_text(encoding="utf-8")
    assert "<svg" not in text and "No plot: matplotlib is not installed" in text and "199." in text


def test_a_failing_run_leaves_an_existing_page_alone(tmp_path: Path) -> None:
    out = tmp_path / "r.html"
    out.write_text("keep")
    r = CliRunner().invoke(main, ["identify", MOUNTS[0], str(tmp_path / "missing.uff"), "--html", str(out)])
    assert r.exit_code == 2 and out.read_text() == "keep"


def test_band_tables_from_any_list_of_dicts() -> None:
    bands = [{"fmin_hz": 5.0, "fmax_hz": 100.0, "stiffness": 1.25e5}, {"fmin_hz": 100.0, "fmax_hz": 400.0,
                                                                       "stiffness": 1.5e5, "note": "stiffer"}]
    rows = _parse(dict_table(bands)).rows
    assert rows == [["fmin_hz", "fmax_hz", "stiffness", "note"], ["5", "100", "125000", "—"],
                    ["100", "400", "150000", "stiffer"]]
    est = {"value": 1.0e5, "ci": [0.9e5, 1.1e5], "std_error": 5e3}
    report = {"schema": "frfid.report/2", "frfid_version": "x", "settings": {"model": "kd", "confidence": 0.95},
              "inputs": {"connected": {"path": "c.uff"}, "free": []}, "units": {"stiffness": "N/m",
              "damping": "N s/m"}, "lines": {"used": 1, "total": 1}, "warnings": [], "notices": [],
              "checks": {"passed": True, "items": []},
              "connections": [{"name": "1Z+", "type": "ground", "dofs": ["1Z+"], "stiffness": est, "damping": est,
                               "warnings": [], "bands": bands}]}
    text = render_report(report)
    assert "<h2>Bands</h2>" in text and "<td>stiffer</td>" in text and "100 ± 10" in text
    report["connections"][0].pop("bands")
    assert "<h2>Bands</h2>" not in render_report(report)


def test_check_html_has_every_dataset_and_verdict(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    out = tmp_path / "check.html"
    r = CliRunner().invoke(main, ["check", "examples/lab-checks.toml", "--html", str(out)])
    assert r.exit_code == 0, r.output
    text = out.read_text(encoding="utf-8")
    rows = _parse(text).rows
    verdicts = [r for r in rows if len(r) == 6 and r[-1] in ("PASS", "FAIL")]
    assert len(verdicts) == 9 and {r[-1] for r in verdicts} == {"PASS"}
    for name in ("paper-spring", "mounts", "joint"):
        assert f"Dataset: {name}" in text
    assert not re.search(r"https?://", text)


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


@pytest.mark.skipif(_chromium() is None, reason="headless Chromium not installed (Debian: apt-get install chromium)")
def test_a_real_browser_renders_the_page(page: tuple[Path, dict], tmp_path: Path) -> None:
    exe = _chromium()
    path = page[0]
    base = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
            f"--user-data-dir={tmp_path / 'profile'}"]
    dom = subprocess.run([*base, "--enable-logging=stderr", "--v=0", "--dump-dom", path.as_uri()],
                         capture_output=True, text=True, timeout=180)
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert ":CONSOLE" not in dom.stderr, dom.stderr  # the page logged no error or message while loading
    rows = _parse(dom.stdout).rows
    shown = {r[0]: r for r in rows if r and r[0] in TRUTH and len(r) == 5}
    assert set(shown) == set(TRUTH)  # the browser built the results table
    for name, (k, _) in TRUTH.items():
        assert float(shown[name][2].split("±")[0]) * 1e3 == pytest.approx(k, rel=0.01)
    assert "<svg" in dom.stdout
    shot = tmp_path / "report.png"
    r = subprocess.run([*base, f"--screenshot={shot}", "--window-size=1200,2400", path.as_uri()],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0 and shot.is_file(), r.stderr[-2000:]
    png = shot.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    assert (width, height) == (1200, 2400)
    assert len(png) > 50_000  # a page of tables and text, not a blank screen (blank: a few kB)


def test_without_matplotlib_plot_advice_names_an_install_that_works(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    from frfid.errors import InputError
    from frfid.plot import has_matplotlib, require_matplotlib

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib now raises ImportError
    assert not has_matplotlib()
    with pytest.raises(InputError) as exc:
        require_matplotlib()
    assert str(exc.value) == "--plot needs matplotlib: pip install '.[plot]' in the frfid folder, or pip install " \
                             "matplotlib"
    assert "frfid[plot]" not in str(exc.value)  # no index has a package named frfid


def test_frfid_bands_in_html_as_in_the_terminal() -> None:
    from tests.test_band_table import REPORT

    report = {**REPORT, "schema": "frfid.report/2", "frfid_version": "x",
              "settings": {"model": "kd", "confidence": 0.95}, "inputs": {"connected": {"path": "c.uff"}, "free": []},
              "units": {"loss_factor": "1"}, "lines": {"used": 1, "total": 1}, "warnings": [], "notices": [],
              "checks": {"passed": True, "items": []},
              "connections": [{**REPORT["connections"][0], "type": "ground", "dofs": ["3Z+"], "warnings": [],
                               "loss_factor": {"value": 0.5039, "ci": [0.4949, 0.5129], "std_error": 0.0046}}]}
    cells = _parse(render_report(report)).rows
    assert ["connection", "type", "loss factor", "lines used"] in cells  # dimensionless: no "[1]"
    assert ["3Z+", "ground", "0.5039 ± 0.0090", "1/1"] in cells
    assert ["centre [Hz]", "band [Hz]", "lines", "Re k [kN/m]", "η", "|k| [kN/m]", "L_k [dB re 1 N/m]",
            "status"] in cells
    assert ["100", "89.12–112.2", "46/46", "458.82 ± 0.99", "0.2656 ± 0.0019", "474.73 ± 0.98", "113.529 ± 0.018",
            "ok"] in cells
