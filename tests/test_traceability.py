"""Test metadata from the files (UFF 151 header and ID lines, HDF5 root attributes) and from the user (``--meta``,
a check file's ``[dataset.meta]``) round-trips into every output: JSON report, summary CSV, JUnit properties,
HTML header, batch lines and the notebook's tidy rows."""

from __future__ import annotations

import csv
import io
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

import frfid
from frfid.cli import main
from frfid.meta import parse_meta, trace_items

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"

HEADER_151 = """    -1
   151
Bracket_Rig2.mdl
Engine mount bracket, serial SN-0042, preload 12 kN
LMS Test.Lab 17A
11-Oct-17 09:34:21         5         0         0
12-Oct-17 10:00:00
LMS Test.Lab 17A
17-Oct-17 13:50:13
    -1
"""


def _with_header(src: Path, dst: Path, id3: str | None = None) -> Path:
    """A copy of a sample UFF with a dataset 151 in front and, optionally, ID line 3 of every 58 set to ``id3``."""
    lines = src.read_text(encoding="latin-1").splitlines()
    out = []
    for i, line in enumerate(lines):
        # a 58 record: delimiter, type line "    58", then ID lines 1–5 (records 1–5): line 3 is i
        if id3 is not None and i >= 4 and lines[i - 3].strip() == "58" and lines[i - 4].strip() == "-1":
            line = id3.ljust(80)
        out.append(line)
    dst.write_text(HEADER_151 + "\n".join(out) + "\n", encoding="latin-1")
    return dst


def test_uff_header_and_shared_id_lines_are_read(tmp_path: Path) -> None:
    path = _with_header(SAMPLE / "paper_conn.uff", tmp_path / "conn.uff", id3="17-Oct-17 13:49:58")
    meta = frfid.read(path).metadata
    assert meta["uff.model"] == "Bracket_Rig2.mdl"
    assert meta["uff.description"] == "Engine mount bracket, serial SN-0042, preload 12 kN"
    assert meta["uff.db_program"] == "LMS Test.Lab 17A"
    assert meta["uff.db_created"] == "11-Oct-17 09:34:21"  # the version integers after column 20 left out
    assert meta["uff.written"] == "17-Oct-17 13:50:13"
    assert meta["uff.id3"] == "17-Oct-17 13:49:58"  # the same in every record: the test's date
    assert meta["uff.id2"] == "frfid 0.1.0 from paper_conn"
    assert "uff.id4" not in meta  # "NONE"


def test_id_lines_that_name_the_channel_are_left_out() -> None:
    """bushing_conn.uff: ID line 1 is each record's channel pair; line 3 ('NONE' there) would be kept as the
    first record's date."""
    meta = frfid.read(SAMPLE / "bushing_conn.uff").metadata
    assert not any(k.startswith("uff.id1") for k in meta)
    assert meta["uff.id5"] == "window: rect"


def test_vendor_file_id_lines() -> None:
    """A Test.Lab-style file whose single FRF record carries a date in ID line 3."""
    meta = frfid.read(ROOT / "tests" / "data" / "vendor-uff" / "non_ascii_header.uff").metadata
    assert meta["uff.id3"] == "23-Mar-17 19:02:23"


def _h5_with_attributes(tmp_path: Path, src: str = "paper_conn.uff") -> Path:
    path = tmp_path / Path(src).with_suffix(".h5").name
    frfid.write(frfid.read(SAMPLE / src), path)
    with h5py.File(path, "r+") as f:
        f.attrs["serial"] = "SN-0042"
        f.attrs["temperature_C"] = 23.5
        f.attrs["run"] = np.int64(7)
        f.attrs["operator"] = np.bytes_(b"A. Lab")
        f.attrs["calibration_matrix"] = np.eye(3)  # an array: not metadata text
        f.attrs["MATLAB_class"] = "double"  # MATLAB's bookkeeping
    return path


def test_hdf5_root_attributes_are_read(tmp_path: Path) -> None:
    meta = frfid.read(_h5_with_attributes(tmp_path)).metadata
    assert meta == {"h5.serial": "SN-0042", "h5.temperature_C": "23.5", "h5.run": "7", "h5.operator": "A. Lab"}


def test_parse_meta_rules() -> None:
    assert parse_meta(["serial=SN-1", "rig = R 2 ", "serial=SN-2"]) == (("serial", "SN-2"), ("rig", "R 2"))
    assert parse_meta(["note=a=b"]) == (("note", "a=b"),)
    for bad in ("novalue", "=x", "1st=x", "bad key=x", "k=" + "x" * 501):
        with pytest.raises(ValueError):
            parse_meta([bad])


def _identify(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, ["identify", *args], catch_exceptions=False)
    return r.exit_code, r.stdout, r.stderr


def test_meta_and_file_metadata_reach_every_identify_output(tmp_path: Path) -> None:
    conn = _with_header(SAMPLE / "paper_conn.uff", tmp_path / "conn.uff", id3="17-Oct-17 13:49:58")
    free = _h5_with_attributes(tmp_path, "paper_free.uff")  # the free state from HDF5, with its attributes
    out = {k: tmp_path / f"r.{k}" for k in ("json", "csv", "html")}
    code, _, err = _identify(str(conn), str(free), "--meta", "serial=SN-0042", "--meta", "rig=R2", "-q",
                             "-o", str(out["json"]), "--summary-csv", str(out["csv"]), "--html", str(out["html"]))
    assert code == 0, err
    report = json.loads(out["json"].read_text(encoding="utf-8"))
    assert report["meta"] == {"serial": "SN-0042", "rig": "R2"}
    assert report["inputs"]["connected"]["meta"]["uff.description"].startswith("Engine mount bracket")
    assert report["inputs"]["free"][0]["meta"]["h5.temperature_C"] == "23.5"
    rows = list(csv.DictReader(io.StringIO(out["csv"].read_text(encoding="utf-8"))))
    assert rows and all(r["meta.serial"] == "SN-0042" and r["meta.rig"] == "R2" for r in rows)
    assert all(r["file.connected.uff.id3"] == "17-Oct-17 13:49:58" for r in rows)
    assert all(r["file.free1.h5.serial"] == "SN-0042" for r in rows)
    assert all(r["input.connected.sha256"] == report["inputs"]["connected"]["sha256"] for r in rows)
    page = out["html"].read_text(encoding="utf-8")
    head = page[page.index("<h2>Test</h2>"):page.index("</table>", page.index("<h2>Test</h2>"))]
    for text in ("SN-0042", "R2", "Bracket_Rig2.mdl", "file.free1.h5.temperature_C", "23.5"):
        assert text in head, text


def test_bad_meta_is_refused_in_one_line(tmp_path: Path) -> None:
    json_target = tmp_path / "r.json"
    code, out, err = _identify(str(SAMPLE / "paper_conn.uff"), str(SAMPLE / "paper_free.uff"), "--meta",
                               "serial", "-o", str(json_target))
    assert code == 2 and out == "" and not json_target.exists()
    assert "--meta 'serial': expected KEY=VALUE" in err and len(err.strip().splitlines()) == 1


def _check_file(tmp_path: Path, meta_table: str) -> Path:
    p = tmp_path / "checks.toml"
    p.write_text(f"""
[defaults]
meta = {{ rig = "R2", operator = "AB" }}

[[dataset]]
name = "paper"
connected = "{SAMPLE / 'paper_conn.uff'}"
free = "{SAMPLE / 'paper_free.uff'}"
{meta_table}
[dataset.expect]
k = [1.70e5, 1.80e5]
""", encoding="utf-8")
    return p


def test_check_file_meta_reaches_json_and_junit(tmp_path: Path) -> None:
    p = _check_file(tmp_path, '[dataset.meta]\nserial = "SN-7"\npreload_kN = 12.5\noperator = "CD"\nok = true\n')
    junit, js = tmp_path / "j.xml", tmp_path / "c.json"
    r = CliRunner().invoke(main, ["check", str(p), "--junit", str(junit), "--json", str(js)])
    assert r.exit_code == 0, r.output
    report = json.loads(js.read_text(encoding="utf-8"))["datasets"][0]["report"]
    # the dataset's keys on top of the defaults' (operator: the dataset's), in order, as text
    assert report["meta"] == {"rig": "R2", "operator": "CD", "serial": "SN-7", "preload_kN": "12.5", "ok": "true"}
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite is not None and next(iter(suite)).tag == "properties"  # JUnit: properties before the cases
    props = {p.get("name"): p.get("value") for p in suite.iter("property")}
    assert props["meta.serial"] == "SN-7" and props["meta.preload_kN"] == "12.5"
    assert props["frfid.version"] == frfid.__version__
    assert props["input.connected.sha256"] == report["inputs"]["connected"]["sha256"]
    assert props["file.connected.uff.id2"] == "frfid 0.1.0 from paper_conn"


def test_check_file_meta_must_be_a_table_of_scalars(tmp_path: Path) -> None:
    p = _check_file(tmp_path, '[dataset.meta]\nserial = ["a", "b"]\n')
    r = CliRunner().invoke(main, ["check", str(p)])
    assert r.exit_code == 2 and "'meta' must be a table whose values are text, numbers or true/false" in r.stderr
    assert "line " in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_batch_line_meta_adds_to_the_command_lines(tmp_path: Path) -> None:
    conn, free = SAMPLE / "paper_conn.uff", SAMPLE / "paper_free.uff"
    manifest = tmp_path / "m.txt"
    manifest.write_text(f"{conn} {free} --meta serial=A1 --meta rig=R9\n{conn} {free}\n", encoding="utf-8")
    r = CliRunner().invoke(main, ["batch", str(manifest), "--meta", "rig=R2", "--meta", "operator=AB"])
    assert r.exit_code == 0, r.output
    first, second = (json.loads(line) for line in r.stdout.splitlines())
    assert first["meta"] == {"rig": "R9", "operator": "AB", "serial": "A1"}
    assert second["meta"] == {"rig": "R2", "operator": "AB"}


def test_trace_items_order() -> None:
    report = {"meta": {"b": "2", "a": "1"}, "frfid_version": "9",
              "inputs": {"connected": {"sha256": "c", "meta": {"uff.id2": "x"}},
                         "free": [{"sha256": "f", "meta": {}}]}}
    assert trace_items(report) == [("meta.b", "2"), ("meta.a", "1"), ("frfid.version", "9"),
                                   ("input.connected.sha256", "c"), ("input.free1.sha256", "f"),
                                   ("file.connected.uff.id2", "x")]


def test_info_shows_what_the_file_says(tmp_path: Path) -> None:
    path = _with_header(SAMPLE / "paper_conn.uff", tmp_path / "conn.uff", id3="17-Oct-17 13:49:58")
    r = CliRunner().invoke(main, ["info", str(path), "--json"])
    assert r.exit_code == 0, r.output
    meta = json.loads(r.stdout)["metadata"]
    assert meta["uff.model"] == "Bracket_Rig2.mdl" and meta["uff.id3"] == "17-Oct-17 13:49:58"
    r = CliRunner().invoke(main, ["info", str(path)])
    assert "test uff.description: Engine mount bracket, serial SN-0042, preload 12 kN" in r.stdout
