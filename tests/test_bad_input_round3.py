"""Issue 23 ("Bad input, round three"): crashes, dead workers, production-size manifests and check files, and
messages a user can act on. Each test failed before its fix; the output-path cases are in test_outputs.py and
the HDF5 walk in test_h5_reach.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frfid.io import read, write
from tests.test_bad_input import assert_one_error_line, run_cli

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"


def _few_lines(tmp: Path, n: int) -> list[Path]:
    out = []
    for name in ("paper_conn", "paper_free"):
        p = tmp / f"{name}_{n}.uff"
        write(read(SAMPLE / f"{name}.uff").select_lines(np.arange(n) + 40), p)
        out.append(p)
    return out


def test_two_line_files_are_bad_input_not_a_crash(tmp_path: Path) -> None:
    """Case 3b: the noise-floor estimate's early return (no line triple) gave three values for four: an
    IndexError traceback and exit 1. Two lines are now too few for an estimate, said in one line."""
    conn, free = _few_lines(tmp_path, 2)
    assert_one_error_line(run_cli("identify", conn, free, "-q"), conn, "only 2 usable line(s)", "too few")


def test_three_line_files_give_the_known_stiffness(tmp_path: Path) -> None:
    """Three exact lines of the paper's tube on a 1000 lbf/in spring: the early return's result is used."""
    import json

    conn, free = _few_lines(tmp_path, 3)
    out = run_cli("identify", conn, free, "--units", "file", "--format", "json")
    assert out.code == 0, out.stderr
    k = json.loads(out.stdout)["connections"][0]["stiffness"]["value"]
    assert k == pytest.approx(1000.0, rel=1e-6)


# ------------------------------------------------------------------------------- case 4: a worker killed
def _square_or_die(item):
    """A stand-in for one dataset's work: dies by SIGKILL (as the OOM killer kills) on a 'kill' entry, every
    time, or on a 'once' entry the first time only (a marker file records it)."""
    import os
    import signal

    entry, marker = item
    if entry.connected == "kill" or (entry.connected == "once" and not os.path.exists(marker)):
        Path(marker).touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return {"value": entry.line ** 2}, 0


@pytest.mark.parametrize("jobs", [2, 3])
def test_a_killed_worker_loses_only_its_dataset(tmp_path: Path, jobs: int, capfd) -> None:
    from frfid.batch import Entry, lost_record, run_entries

    marker = str(tmp_path / "died")
    names = ["ok"] * 30
    names[7], names[19] = "kill", "once"
    work = [(Entry(n, name, ()), marker) for n, name in enumerate(names)]
    out = list(run_entries(work, jobs, _square_or_die, lost_record))
    assert len(out) == 30
    for n, (record, status) in enumerate(out):
        if n == 7:  # dies alone too: an error record with the cause
            assert status == 2 and "killed by SIGKILL" in record["error"], record
            assert record["inputs"]["line"] == 7
        else:  # every other dataset finished, in order, with its own result (also the one killed once)
            assert (record, status) == ({"value": n * n}, 0)
    assert "notice: a worker process died (killed by SIGKILL" in capfd.readouterr().err


def test_batch_with_a_killed_worker_reports_it_and_finishes(monkeypatch) -> None:
    """Case 4 at the batch level: the killed dataset is an error record naming SIGKILL, the others are their
    reports, exit 2 (it used to end with a BrokenProcessPool traceback, exit 1). Fork inherits the patch."""
    import json
    import os
    import signal

    import frfid.pipeline
    from frfid.batch import Entry, run_batch
    from frfid.pipeline import IdentifyOptions

    real = frfid.pipeline.identify_files

    def identify_or_die(connected, free, options, **kw):
        if "mounts" in str(connected):
            os.kill(os.getpid(), signal.SIGKILL)
        return real(connected, free, options, **kw)

    monkeypatch.setattr(frfid.pipeline, "identify_files", identify_or_die)
    paper = (str(SAMPLE / "paper_conn.uff"), (str(SAMPLE / "paper_free.uff"),))
    mounts = (str(SAMPLE / "mounts_conn.uff"), (str(SAMPLE / "mounts_free.uff"),))
    entries = [Entry(n + 1, *(mounts if n == 2 else paper)) for n in range(5)]
    lines: list[str] = []
    status = run_batch(entries, IdentifyOptions(), jobs=2, emit=lines.append)
    assert status == 2 and len(lines) == 5
    records = [json.loads(ln) for ln in lines]
    assert "killed by SIGKILL" in records[2]["error"] and records[2]["inputs"]["line"] == 3
    for r in records[:2] + records[3:]:
        assert r["connections"][0]["stiffness"]["value"] == pytest.approx(1000 * 4.4482216152605 / 0.0254,
                                                                            rel=1e-6)


# ------------------------------------------------------------------------------- manifests (cases 5, 8, 9, 10)
def test_a_shard_parses_only_its_own_lines() -> None:
    """Case 5: every line went through click's option parser before any work, also the lines other shards
    take (0.7 ms a line). The parser is now called only for the shard's lines that carry options."""
    from frfid.batch import manifest_shard

    calls: list[list[str]] = []

    def parser(fields: list[str]) -> tuple[list[str], object]:
        calls.append(fields)
        return [f for f in fields if not f.startswith("-")], "opts"

    lines = ["# header", ""] + [f"c{i}.uff f{i}.uff" + (" --band 5:100" if i % 3 == 0 else "") for i in range(1000)]
    entries, total = manifest_shard("\n".join(lines) + "\n", parser, shard=(2, 10))
    assert total == 1000 and len(entries) == 100 and calls == []  # nothing parsed before it is asked for
    assert entries[2].connected == "c21.uff" and len(calls) == 1  # the first dataset: one line parsed
    assert [e.connected for e in entries] == [f"c{i}.uff" for i in range(1, 1000, 10)]
    assert [e.line for e in entries] == [i + 3 for i in range(1, 1000, 10)]
    assert len(calls) == len([i for i in range(1, 1000, 10) if i % 3 == 0])  # 34 of 1000, each once
    assert all(e.options == "opts" for e in entries if int(e.connected[1:-4]) % 3 == 0)
    assert all(e.options is None for e in entries if int(e.connected[1:-4]) % 3)


def test_shards_cover_the_manifest_once_with_bad_lines_in_place() -> None:
    from frfid.batch import manifest_shard, parse_manifest

    text = "a b\n  # c\n'unclosed x\n\nc d --q\n\t\ne f\ng\n"
    whole = parse_manifest(text)
    assert [e.line for e in whole] == [1, 3, 5, 7, 8] and whole[1].problem and whole[4].problem
    for n in (1, 2, 3, 7):
        got = sorted((e for i in range(1, n + 1) for e in manifest_shard(text, None, shard=(i, n))[0]),
                     key=lambda e: e.line)
        assert got == whole


def _in_situ_file(tmp: Path) -> Path:
    from frfid.simulate_joint import two_beam_joint
    from tests.test_joints import states

    path = tmp / "assembled.uff"
    write(states(two_beam_joint())[0], path)
    return path


def test_in_situ_on_a_manifest_line(tmp_path: Path) -> None:
    """Case 8: ``--in-situ`` given on a manifest line was refused as 'expected CONN FREE …, got 1 file(s)'."""
    import json

    from frfid.simulate_joint import two_beam_joint

    assembled = _in_situ_file(tmp_path)
    manifest = tmp_path / "m.txt"
    manifest.write_text(f"{assembled} --in-situ --joint 21:101 --joint-matrix full --side-a 1,11\n"
                        f"{assembled} {assembled} --pair 21Z+:101Z+ --in-situ\n")
    out = run_cli("batch", manifest)
    assert out.code == 2, out.stderr
    first, second = (json.loads(ln) for ln in out.stdout.splitlines())
    assert np.allclose(first["joints"][0]["matrices"]["stiffness"]["value"], two_beam_joint().K, rtol=1e-6)
    assert "--in-situ expects one file" in second["error"] and "got 2" in second["error"]


def test_nul_byte_in_a_manifest_path_is_bad_input(tmp_path: Path) -> None:
    """Case 9: a NUL byte in a path was an 'internal error … please report it'."""
    import json

    manifest = tmp_path / "m.txt"
    manifest.write_bytes(f"{SAMPLE}/paper_conn.uff {SAMPLE}/paper\0free.uff\n".encode()
                         + f"{SAMPLE}/paper_conn.uff {SAMPLE}/paper_free.uff\n".encode())
    out = run_cli("batch", manifest)
    assert out.code == 2
    bad, good = (json.loads(ln) for ln in out.stdout.splitlines())
    assert bad["error"] == "manifest line 1: field 2 holds a NUL byte (\\0), which no file name or option can hold"
    assert "internal" not in out.stdout and good["connections"][0]["name"] == "1Z+"


def test_a_line_break_in_a_manifest_path_stays_inside_its_stderr_line(tmp_path: Path) -> None:
    """A file name holding a character ``str.splitlines`` breaks at (U+2028, a form feed): the batch's reason on
    stderr stays one ``error:`` line, the break escaped (found by fuzz/fuzz_texts.py)."""
    manifest = tmp_path / "m.txt"
    manifest.write_text(f"{SAMPLE}/paper_conn.uff {SAMPLE}/pa\u2028per\x0cfree.uff\n", encoding="utf-8")
    out = run_cli("batch", manifest)
    assert out.code == 2
    lines = out.stderr.splitlines()
    assert lines and all(ln.startswith(("error: ", "notice: ", "warning: ")) for ln in lines), lines
    assert any("pa\\u2028per\\x0cfree.uff" in ln for ln in lines)


def test_byte_order_mark_in_a_manifest(tmp_path: Path) -> None:
    """Case 10 (manifests): a UTF-8 byte-order mark became part of the first path (line 1: file not found)."""
    import json

    manifest = tmp_path / "m.txt"
    manifest.write_bytes(b"\xef\xbb\xbf" + f"{SAMPLE}/paper_conn.uff {SAMPLE}/paper_free.uff\n".encode())
    out = run_cli("batch", manifest)
    assert out.code == 0, out.stdout
    assert json.loads(out.stdout)["inputs"]["connected"]["path"] == f"{SAMPLE}/paper_conn.uff"


def test_in_situ_side_nodes_must_be_measured(tmp_path: Path) -> None:
    """Case 13: ``--side-b 999`` (a node the file does not hold) was ignored, exit 0."""
    assembled = _in_situ_file(tmp_path)
    args = ["identify", assembled, "--in-situ", "--joint", "21:101", "-q"]
    assert run_cli(*args, "--side-b", "111").code == 0
    assert_one_error_line(run_cli(*args, "--side-b", "111,999"), assembled, "--side-b: node(s) 999 not measured")
    assert_one_error_line(run_cli(*args, "--side-a", "7"), assembled, "--side-a: node(s) 7 not measured")


# ------------------------------------------------------------------------ text inputs with a BOM (case 10)
def test_byte_order_mark_in_a_master_curve_and_a_band_edge_file(tmp_path: Path) -> None:
    """Case 10: a BOM made the master curve's first column 'f' unrecognised and the first band edge not a
    number; with it the run gives exactly the run without it."""
    import json

    bom = b"\xef\xbb\xbf"
    master = (ROOT / "examples" / "mount-master.csv").read_bytes()
    toml = (ROOT / "examples" / "mount-checks.toml").read_text().replace("../sample_data", str(SAMPLE))
    results = []
    for tag, prefix in (("plain", b""), ("bom", bom)):
        (tmp_path / f"{tag}.csv").write_bytes(prefix + master)
        (tmp_path / f"{tag}.toml").write_text(toml.replace("mount-master.csv", f"{tag}.csv"))
        (tmp_path / f"{tag}.txt").write_bytes(prefix + b"20\n50\n200\n")
        out = run_cli("check", tmp_path / f"{tag}.toml", "--json", "-")
        assert out.code == 0, out.stderr
        checks = json.loads(out.stdout)["datasets"][0]["report"]["checks"]
        edges = run_cli("identify", SAMPLE / "mounts_conn.uff", SAMPLE / "mounts_free.uff", "--bands",
                        tmp_path / f"{tag}.txt", "--format", "json")
        assert edges.code == 0, edges.stderr
        results.append((checks, [(b["f_lo"], b["f_hi"]) for b in json.loads(edges.stdout)["connections"][0]["bands"]]))
    assert results[0] == results[1]
    assert results[1][1] == [(20.0, 50.0), (50.0, 200.0)]
    assert sum(c["check"] == "master_curve" for c in results[1][0]["items"]) > 10


def test_an_explicit_band_without_lines_is_said(tmp_path: Path) -> None:
    """Case 12: ``--bands 10,20,900,1000`` on the mounts (lines to 800 Hz) dropped 900–1000 Hz without a word."""
    import json

    out = run_cli("identify", SAMPLE / "mounts_conn.uff", SAMPLE / "mounts_free.uff", "--bands", "10,20,900,1000",
                  "--format", "json")
    assert out.code == 0, out.stderr
    report = json.loads(out.stdout)
    freq = read(SAMPLE / "mounts_conn.uff").frequency
    assert freq.max() < 900  # the truth the warning states
    assert [(b["f_lo"], b["f_hi"]) for b in report["connections"][0]["bands"]] == [(10.0, 20.0), (20.0, 900.0)]
    said = [w for w in report["warnings"] if "hold no frequency line" in w]
    assert said == ["bands: 1 band(s) of --bands hold no frequency line of the data used, so have no estimate: "
                    "900–1000 Hz"]
    assert "900–1000 Hz" in out.stderr


# ------------------------------------------------------------------------------ check files (cases 6, 11)
def _check_file(tmp: Path, n: int, defaults: str = "", extra: str = "") -> Path:
    parts = [f"[defaults]\n{defaults}\n"] if defaults else []
    for i in range(n):
        parts.append(f'[[dataset]]\nname = "d{i}"\nconnected = "{SAMPLE}/paper_conn.uff"\n'
                     f'free = "{SAMPLE}/paper_free.uff"\n{extra if i == 0 else ""}\n[dataset.expect]\nk = [1, 2]\n')
    p = tmp / "c.toml"
    p.write_text("".join(parts))
    return p


def test_check_file_is_split_into_lines_once(tmp_path: Path) -> None:
    """Case 6: every key's line lookup split the whole file again (quadratic: 2,000 datasets 15 s). The file
    is split once per load, however many datasets and keys; the lines found are still each key's own."""
    from frfid.checkfile import _lines, load

    p = _check_file(tmp_path, 300)
    _lines.cache_clear()
    datasets = load(p)
    assert _lines.cache_info().misses == 1 and _lines.cache_info().hits >= 300
    assert [d.line for d in datasets] == [1 + 7 * i for i in range(300)]


def test_check_runs_load_the_check_file_once(tmp_path: Path, monkeypatch) -> None:
    """Case 6: ``frfid check`` loaded (and validated) the check file twice."""
    import frfid.checkfile

    calls = []
    real = frfid.checkfile.load
    monkeypatch.setattr(frfid.checkfile, "load", lambda p: calls.append(p) or real(p))
    out = run_cli("check", _check_file(tmp_path, 2))
    assert out.code == 1 and len(calls) == 1  # k = [1, 2] N/m fails: the 175 kN/m spring is far from it


def test_an_empty_exclude_switches_off_the_defaults(tmp_path: Path) -> None:
    """Case 11: ``exclude = []`` in a dataset could not switch off a ``[defaults]`` exclude."""
    from frfid.checkfile import load

    first, second = load(_check_file(tmp_path, 2, "exclude = [[100.0, 200.0]]", "exclude = []"))
    assert first.options.exclude == () and second.options.exclude == ((100.0, 200.0),)


# ------------------------------------------------------------------------- HTML reports stay small (case 7)
def _bar_files(tmp: Path, n_dofs: int, n_lines: int) -> list[Path]:
    """A steel bar on grounded springs measured at ``n_dofs`` Z DOFs, 1 % noise (as bench/run.py's)."""
    from frfid.simulate import Structure, add_noise, steel_bar, to_frfdata

    beam = steel_bar(n_elements=12)
    dofs = [f"{n}Z+" for n in np.linspace(1, 13, n_dofs).round().astype(int)]
    s = Structure([beam])
    for i, d in enumerate(dofs):
        s.ground(d, 2e5 * (1 + i % 3), 40.0)
    f = np.linspace(5.0, 1000.0, n_lines)
    rng = np.random.default_rng(1)
    out = []
    for name, st in (("conn", s), ("free", s.without_connections())):
        p = tmp / f"{name}_{n_dofs}_{n_lines}.h5"
        write(to_frfdata(f, add_noise(st.receptance(f, dofs), 0.01, rng), dofs, source=name), p)
        out.append(p)
    return out


def _svg_elements(page: str) -> int:
    return page.count("<path") + page.count("<use")


def test_an_html_report_does_not_grow_with_the_lines(tmp_path: Path) -> None:
    """Case 7: every per-line marker was an SVG element (8 DOFs × 4,096 lines: 31 MB, 18 s). The markers are
    now one image per panel: 20 times the lines give about the same page."""
    pytest.importorskip("matplotlib")
    pages = {}
    for n in (300, 6000):
        conn, free = _bar_files(tmp_path, 2, n)
        out = tmp_path / f"r{n}.html"
        assert run_cli("identify", conn, free, "-q", "--html", out).code == 0
        pages[n] = out.read_text()
    assert "<image" in pages[6000]
    assert _svg_elements(pages[6000]) < 1.2 * _svg_elements(pages[300])  # not ~6,000 more markers
    assert len(pages[6000].encode()) < 2_000_000


def test_an_html_plot_draws_a_bounded_number_of_connections(tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("matplotlib")
    import frfid.plot

    monkeypatch.setattr(frfid.plot, "HTML_CONNECTIONS", 1)
    conn, free = _bar_files(tmp_path, 3, 200)
    out = tmp_path / "r.html"
    assert run_cli("identify", conn, free, "-q", "--html", out).code == 0
    page = out.read_text()
    assert "The plot draws the first 1 of the 3 connections" in page
    few = tmp_path / "few.html"
    monkeypatch.setattr(frfid.plot, "HTML_CONNECTIONS", 3)
    assert run_cli("identify", conn, free, "-q", "--html", few).code == 0
    assert "The plot draws the first" not in few.read_text()
    assert page.count("<image") < few.read_text().count("<image")  # one panel pair drawn, not three


def test_convert_to_stdout_names_the_option_that_gives_the_format(tmp_path: Path) -> None:
    """Case 15: ``convert x.uff -`` asked for a file extension stdout cannot have and did not mention --to."""
    out = run_cli("convert", SAMPLE / "paper_conn.uff", "-")
    assert out.code == 2 and out.stdout == ""
    assert out.stderr == ("error: TARGET '-' is stdout, which has no extension to tell the format: give --to uff58, "
                          "--to uff58b or --to hdf5 (or a .uff, .unv, .h5 or .hdf5 name)\n")
    txt = tmp_path / "x.txt"
    assert_one_error_line(run_cli("convert", SAMPLE / "paper_conn.uff", txt), txt, "give --to uff58")
    assert not txt.exists()
    assert run_cli("convert", SAMPLE / "paper_conn.uff", "-", "--to", "uff58").stdout.lstrip().startswith("-1")


def test_a_joint_whose_interval_is_not_determined_gives_valid_json(tmp_path: Path) -> None:
    """Found by the manifest campaign (fuzz/fuzz_texts.py): a joint beside a ground at one of its nodes has no
    finite interval; the joints section held inf, so --format json and batch ended in a ValueError traceback.
    It is null there, as everywhere else in the report."""
    import json

    from frfid.simulate import Structure, steel_bar, to_frfdata

    s = Structure([steel_bar(n_elements=10)]).ground("3Z+", 2e5, 40.0).ground("9Z+", 5e5, 80.0)
    f = np.linspace(5.0, 800.0, 40)
    paths = []
    for name, st in (("conn", s), ("free", s.without_connections())):
        paths.append(tmp_path / f"{name}.uff")
        write(to_frfdata(f, st.receptance(f, ["3Z+", "9Z+"]), ["3Z+", "9Z+"], source=name), paths[-1])
    out = run_cli("identify", *paths, "--joint", "3:9", "--ground", "3Z+", "--format", "json")
    assert out.code in (0, 1) and "Traceback" not in out.stderr
    entry = json.loads(out.stdout)["joints"][0]["entries"][0]["stiffness"]
    assert entry["ci"] == [None, None] and entry["std_error"] is None
    manifest = tmp_path / "m.txt"
    manifest.write_text(f"{paths[0]} {paths[1]} --joint 3:9 --ground 3Z+\n")
    batch = run_cli("batch", manifest)
    assert batch.code in (0, 1) and json.loads(batch.stdout)["joints"][0]["entries"][0]["stiffness"]["ci"] == [None,
                                                                                                          None]


def test_batch_records_never_split_at_unicode_line_breaks(tmp_path: Path) -> None:
    """Found by the manifest campaign: U+2028 in a path went raw into the JSON line, and tools that split at it
    (str.splitlines) cut the record in two."""
    import json

    from frfid.batch import json_line

    line = json_line({"inputs": {"connected": {"path": "a\u2028b\x85c\u2029d"}}})
    assert line.splitlines() == [line]
    assert json.loads(line)["inputs"]["connected"]["path"] == "a\u2028b\x85c\u2029d"
