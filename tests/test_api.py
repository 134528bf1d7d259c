"""The notebook API: what ``dir(frfid)`` offers, the same report as the CLI, and the HTML page and plot of a run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

import frfid
from frfid.cli import main

ROOT = Path(__file__).resolve().parents[1]
MOUNTS = [str(ROOT / "sample_data" / n) for n in ("mounts_conn.uff", "mounts_free.uff")]


def test_dir_lists_the_public_api_and_nothing_else() -> None:
    names = dir(frfid)
    assert {"read", "identify", "identify_files", "IdentifyOptions", "report_html", "plot", "Connection"} <= set(names)
    assert "Any" not in names and "annotations" not in names
    assert set(names) == set(frfid.__all__)


def test_identify_files_gives_the_cli_report() -> None:
    """``identify_files(...).to_dict()`` is the report ``frfid identify -o -`` writes (sample_data/README.md:
    3Z+ k = 2e5 N/m, 19Z+ 5e5 N/m)."""
    run = frfid.identify_files(MOUNTS[0], MOUNTS[1:], frfid.IdentifyOptions(ground=("3Z+", "19Z+")))
    r = CliRunner().invoke(main, ["identify", *MOUNTS, "--ground", "3Z+", "--ground", "19Z+", "-o", "-"])
    assert r.exit_code == 0, r.output
    cli = json.loads(r.stdout)
    mine = json.loads(json.dumps(run.to_dict()))
    assert [c["stiffness"]["value"] for c in mine["connections"]] == [c["stiffness"]["value"]
                                                                       for c in cli["connections"]]
    k = {c["name"]: c["stiffness"]["value"] for c in mine["connections"]}
    assert k["3Z+"] == pytest.approx(2e5, rel=0.01) and k["19Z+"] == pytest.approx(5e5, rel=0.01)


def test_report_html_and_plot_of_a_run(tmp_path: Path) -> None:
    run = frfid.identify_files(MOUNTS[0], MOUNTS[1:], frfid.IdentifyOptions(ground=("3Z+", "19Z+")))
    page = frfid.report_html(run)
    assert page.startswith("<!DOCTYPE html>") and "3Z+" in page and "199.8" in page
    if frfid.plot.has_matplotlib():
        frfid.plot.plot_run(run, tmp_path / "run.png")
        assert (tmp_path / "run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
