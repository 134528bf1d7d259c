"""Summary CSV: the dataset column is filled, and each row carries only the warnings that concern it."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from click.testing import CliRunner

from frfid.cli import main
from frfid.report import summary_csv

ROOT = Path(__file__).resolve().parents[1]


def test_each_row_gets_the_warnings_that_concern_it(tmp_path: Path) -> None:
    # sample_data/README.md: only 3Z+ and 19Z+ carry springs; 9Z+ and 15Z+ are zeros (consistent with 0)
    out = tmp_path / "s.csv"
    r = CliRunner().invoke(main, ["identify", str(ROOT / "sample_data" / "mounts_conn.uff"),
                                  str(ROOT / "sample_data" / "mounts_free.uff"), "--summary-csv", str(out), "-q"])
    assert r.exit_code == 0, r.output
    rows = {(x["connection"], x["parameter"]): x for x in csv.DictReader(io.StringIO(out.read_text()))}
    assert {x["dataset"] for x in rows.values()} == {str(ROOT / "sample_data" / "mounts_conn.uff")}
    assert rows[("9Z+", "stiffness")]["warnings"].startswith("stiffness is consistent with 0")
    assert "damping" not in rows[("9Z+", "stiffness")]["warnings"]
    assert rows[("9Z+", "damping")]["warnings"].startswith("damping is consistent with 0")
    assert "stiffness" not in rows[("9Z+", "damping")]["warnings"]
    assert rows[("3Z+", "stiffness")]["warnings"] == "" and rows[("19Z+", "damping")]["warnings"] == ""


def test_connection_warnings_on_their_rows_and_run_warnings_once() -> None:
    est = {"value": 1.0, "ci": [0.5, 1.5], "std_error": 0.25}
    report = {"inputs": {"connected": {"path": "lab/conn.uff"}}, "units": {"stiffness": "N/m", "damping": "N s/m"},
              "lines": {"used": 9, "total": 10}, "warnings": ["the fit's residuals are 3× the noise"],
              "connections": [{"name": "1Z+", "type": "ground", "dofs": ["1Z+"], "stiffness": est, "damping": est,
                               "warnings": ["stiffness estimate is not positive", "near a rigid-body mode"]}]}
    rows = list(csv.DictReader(io.StringIO(summary_csv(report))))
    assert [r["dataset"] for r in rows] == ["lab/conn.uff"] * 2
    assert rows[0]["warnings"] == "stiffness estimate is not positive | near a rigid-body mode"
    assert rows[1]["warnings"] == "near a rigid-body mode"
    assert [r["run_warnings"] for r in rows] == ["the fit's residuals are 3× the noise", ""]  # once, not per row
    report["diagnosis"] = {"headline": "the states look swapped"}
    assert next(csv.DictReader(io.StringIO(summary_csv(report))))["run_warnings"].startswith(
        "DIAGNOSIS: the states look swapped | ")
    assert next(csv.DictReader(io.StringIO(summary_csv(report, "set 7"))))["dataset"] == "set 7"
