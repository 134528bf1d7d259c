"""Outputs that never destroy, signals and pipes with the Unix conventions, text from files escaped.

The rules are in docs/bad-input.md ("Outputs, signals, pipes"). Signal tests run the CLI as a real process and
send real signals; every wait is bounded and nothing is timed.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from frfid.errors import InputError
from tests.test_bad_input import BAD, assert_one_error_line, run_cli

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
GOOD, GOOD_FREE = BAD / "good.uff", BAD / "good_free.uff"
WAIT = 120  # seconds: the bound of every wait below (never reached when things work)


def frfid_process(*args: object, cwd: Path | None = None, **kw: object) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "frfid", *map(os.fspath, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)  # type: ignore[call-overload]


def _not_messages(err: bytes) -> str:
    """stderr without the datasets' warning and notice lines (what is left must be exactly what a test expects)."""
    return "".join(ln for ln in err.decode().splitlines(keepends=True) if not ln.startswith(("warning: ", "notice: ")))


def wait_for_line(stream, limit: float = WAIT) -> bytes:
    """One line from a pipe, waiting at most ``limit`` seconds (fails the test otherwise)."""
    ready, _, _ = select.select([stream], [], [], limit)
    assert ready, "no output within the bound"
    return stream.readline()


@pytest.fixture
def work(tmp_path: Path) -> Path:
    for p in (GOOD, GOOD_FREE):
        shutil.copy(p, tmp_path / p.name)
    return tmp_path


# ---------------------------------------------------------------------------------------------- never destroy
def test_convert_never_writes_over_its_input(work: Path) -> None:
    src = work / "good.uff"
    before = src.read_bytes()
    assert_one_error_line(run_cli("convert", src, src), src, "is an input file", "refusing to overwrite it")
    link = work / "link.uff"
    os.link(src, link)  # the same file under another name
    assert_one_error_line(run_cli("convert", src, link, "--to", "uff58b"), link, "is an input file")
    sym = work / "sym.uff"
    sym.symlink_to(src)
    assert_one_error_line(run_cli("convert", sym, src, "--force"), src, "is an input file")  # --force: still no
    assert src.read_bytes() == before
    mat = work / "x.mat"
    shutil.copy(BAD / "time_datatype.mat", mat)
    mat_before = mat.read_bytes()
    assert_one_error_line(run_cli("convert", mat, mat, "--to", "hdf5"), mat, "is an input file")
    assert mat.read_bytes() == mat_before


def test_convert_asks_for_force_before_replacing_a_file_that_is_not_frf_data(work: Path) -> None:
    readme = work / "README.md"
    readme.write_text("# notes\nnot FRF data\n")
    out = run_cli("convert", work / "good.uff", readme, "--to", "uff58")
    assert_one_error_line(out, readme, "exists and holds text (21 bytes), not a previous frfid output",
                          "--force")
    assert readme.read_text() == "# notes\nnot FRF data\n"
    assert run_cli("convert", work / "good.uff", readme, "--to", "uff58", "--force").code == 0
    assert readme.read_text().lstrip().startswith("-1")
    # an existing FRF file (a previous conversion) is replaced without --force
    h5 = work / "good.h5"
    assert run_cli("convert", work / "good.uff", h5).code == 0
    assert run_cli("convert", work / "good_free.uff", h5).code == 0
    assert sorted(p.name for p in work.iterdir()) == ["README.md", "good.h5", "good.uff", "good_free.uff"]


def test_identify_outputs_replace_only_previous_outputs(work: Path) -> None:
    good = [work / "good.uff", work / "good_free.uff"]
    notes = work / "notes.txt"
    notes.write_text("lab notes, keep\n")
    key = work / "id_key"
    key.write_text("-----BEGIN OPENSSH PRIVATE KEY-----\n")
    for option, target in (("-o", notes), ("--csv", key), ("--summary-csv", notes)):
        assert_one_error_line(run_cli("identify", *good, option, target), target, "not a previous frfid output")
    assert notes.read_text() == "lab notes, keep\n" and key.read_text().startswith("-----BEGIN")
    assert "a key or certificate" in run_cli("identify", *good, "--csv", key).stderr
    # a previous run's outputs are replaced: the second run over the first's files works
    outs = ["-o", work / "r.json", "--csv", work / "l.csv", "--summary-csv", work / "s.csv"]
    assert run_cli("identify", *good, *outs, "-q").code == 0
    first = (work / "r.json").read_text()
    assert run_cli("identify", *good, *outs, "-q").code == 0
    assert (work / "r.json").read_text() == first
    assert run_cli("identify", *good, "-o", notes, "--force", "-q").code == 0
    assert json.loads(notes.read_text())["schema"] == "frfid.report/2"


def test_check_refuses_junit_onto_a_file_it_reads(work: Path) -> None:
    (work / "lab.toml").write_text('[[dataset]]\nname = "a"\nconnected = "good.uff"\nfree = "good_free.uff"\n')
    data = work / "good_free.uff"
    before = data.read_bytes()
    for option in ("--junit", "--json"):
        assert_one_error_line(run_cli("check", work / "lab.toml", option, data), data, "is an input file")
    assert_one_error_line(run_cli("check", work / "lab.toml", "--junit", work / "lab.toml"), work / "lab.toml",
                          "is an input file")
    assert data.read_bytes() == before


def test_empty_output_names_and_stdout_twice_are_refused(work: Path) -> None:
    good = [work / "good.uff", work / "good_free.uff"]
    for option in ("-o", "--csv", "--summary-csv", "--plot"):
        out = run_cli("identify", *good, option, "")
        assert out.code == 2 and out.stderr == f"error: {option} was given an empty file name (use {option} PATH, " \
                                               "or '-' for stdout)\n"
    (work / "lab.toml").write_text('[[dataset]]\nname = "a"\nconnected = "good.uff"\nfree = "good_free.uff"\n')
    out = run_cli("check", work / "lab.toml", "--junit", "")
    assert out.code == 2 and "--junit was given an empty file name" in out.stderr
    out = run_cli("identify", *good, "-o", "-", "--summary-csv", "-")
    assert out.code == 2 and "'-' (stdout) is given to both -o and --summary-csv" in out.stderr
    assert sorted(p.name for p in work.iterdir()) == ["good.uff", "good_free.uff", "lab.toml"]


def test_dash_is_stdout_for_every_output(work: Path) -> None:
    good = [work / "good.uff", work / "good_free.uff"]
    csv_out = run_cli("identify", *good, "--csv", "-")
    assert csv_out.code == 0 and csv_out.stdout.startswith("frequency [Hz],connection,")  # the CSV only, no table
    assert run_cli("identify", *good, "--csv", work / "l.csv", "-q").code == 0
    assert csv_out.stdout == (work / "l.csv").read_text()
    summary = run_cli("identify", *good, "--summary-csv", "-", "-o", work / "r.json")
    assert summary.stdout.startswith("dataset,connection,") and json.loads((work / "r.json").read_text())
    (work / "lab.toml").write_text(f'[[dataset]]\nname = "a"\nconnected = "{SAMPLE}/mounts_conn.uff"\n'
                                   f'free = "{SAMPLE}/mounts_free.uff"\nground = ["3Z+", "19Z+"]\n'
                                   '[dataset.expect]\nk = [1e5, 1e6]\n')
    junit = run_cli("check", work / "lab.toml", "--junit", "-")
    assert junit.code == 0 and ET.fromstring(junit.stdout).get("tests") == "2"
    checked = run_cli("check", work / "lab.toml", "--json", "-")
    assert json.loads(checked.stdout)["schema"] == "frfid.check/1"
    converted = run_cli("convert", work / "good.uff", "-", "--to", "uff58")
    assert converted.code == 0 and converted.stdout.lstrip().startswith("-1")
    assert "-" not in os.listdir(work)  # never a file named '-'


def test_special_files_are_written_into_never_replaced(work: Path) -> None:
    fifo = work / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    out = run_cli("identify", work / "good.uff", work / "good_free.uff", "-o", fifo, "-q")
    reader.join(WAIT)
    assert out.code == 0, out.stderr
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still the FIFO, not a regular file renamed over it
    assert json.loads(got[0])["schema"] == "frfid.report/2"
    assert sorted(os.listdir(work)) == ["good.uff", "good_free.uff", "pipe"]  # no temporary file beside it
    from frfid.atomic import Target, check_targets

    check_targets([Target(os.devnull, "json", "-o")])  # a device: accepted without probing /dev


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_device_fails_before_any_file_is_replaced(work: Path) -> None:
    out = run_cli("identify", work / "good.uff", work / "good_free.uff", "-o", work / "r.json", "--csv", "/dev/full")
    assert_one_error_line(out, "/dev/full", "cannot write: No space left on device")
    assert sorted(os.listdir(work)) == ["good.uff", "good_free.uff"]  # r.json not written, nothing left over


def test_sigterm_while_writing_leaves_no_temporary_file(work: Path) -> None:
    """SIGTERM arrives while the outputs are staged (hidden temporary files exist): all are removed, no target
    appears, exit 143."""
    script = textwrap.dedent(f"""
        import sys, time
        import frfid.atomic as atomic
        commit = atomic._commit
        def slow_commit(tmp, target):
            print("staged", flush=True)
            time.sleep({WAIT})
            commit(tmp, target)
        atomic._commit = slow_commit
        from frfid.cli import main
        main(["identify", "good.uff", "good_free.uff", "-o", "r.json", "--csv", "l.csv", "-q"])
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=work, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert wait_for_line(proc.stdout) == b"staged\n"
    assert sorted(p.name for p in work.iterdir() if p.name.endswith(".tmp")) != []  # mid-write indeed
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=WAIT)
    assert proc.returncode == 143
    assert err.decode() == "error: interrupted (SIGTERM)\n"
    assert sorted(os.listdir(work)) == ["good.uff", "good_free.uff"]


# ---------------------------------------------------------------------------------------------- pipes, signals
def _manifest(work: Path, n: int) -> Path:
    m = work / "manifest.txt"
    m.write_text(f"{work / 'good.uff'} {work / 'good_free.uff'}\n" * n)
    return m


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_batch_into_head_exits_141_quietly(work: Path, jobs: str) -> None:
    m = _manifest(work, 60)  # ~4 kB a line: far more than a pipe holds, so frfid writes after the reader left
    proc = frfid_process("batch", m, "--jobs", jobs, cwd=work)
    assert json.loads(wait_for_line(proc.stdout))["schema"] == "frfid.report/2"
    proc.stdout.close()  # what `| head -1` does
    _, err = proc.communicate(timeout=WAIT)
    assert proc.returncode == 141
    assert _not_messages(err) == ""  # quiet: only the datasets' own warnings and notices


def _default_sigint() -> None:
    """In the child, before it starts Python: SIGINT back to its default action. A shell without job control
    (``make test &`` from a script, ``nohup``) starts background jobs with SIGINT ignored, the child would inherit
    that, and frfid rightly leaves an ignored SIGINT ignored: the test would wait for an exit that never comes."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_exits_130(work: Path) -> None:
    proc = frfid_process("batch", _manifest(work, 4000), cwd=work, preexec_fn=_default_sigint)
    wait_for_line(proc.stdout)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=WAIT)
    assert proc.returncode == 130
    assert _not_messages(err) == "error: interrupted (SIGINT)\n"


def _children(pid: int) -> set[int]:
    out = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.add(int(entry))
    return out


def _gone(pids: set[int]) -> bool:
    deadline = time.monotonic() + WAIT
    while time.monotonic() < deadline:
        alive = {p for p in pids if os.path.exists(f"/proc/{p}")
                 and Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"}
        if not alive:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_workers_die_with_the_parent(work: Path, sig: signal.Signals) -> None:
    """SIGTERM (handled) or SIGKILL (not): the workers go too, so a reader of stdout (`| jq`) sees its end."""
    proc = frfid_process("batch", _manifest(work, 4000), "--jobs", "2", cwd=work)
    wait_for_line(proc.stdout)
    workers = _children(proc.pid)
    assert len(workers) >= 2
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=WAIT)  # returns only when every holder of stdout/stderr closed it
    assert proc.returncode == (143 if sig == signal.SIGTERM else -signal.SIGKILL)
    assert _not_messages(err) == ("error: interrupted (SIGTERM)\n" if sig == signal.SIGTERM else "")  # no traceback
    assert _gone(workers)


# ---------------------------------------------------------------------------------------------- names and labels
def test_non_utf8_file_name_with_outputs(work: Path) -> None:
    name = os.fsdecode(b"conn\xff.uff")
    shutil.copy(work / "good.uff", work / name)
    r = subprocess.run([sys.executable, "-m", "frfid", "identify", name, "good_free.uff", "-o", "r.json",
                        "--summary-csv", "s.csv", "-q"], cwd=work, capture_output=True, timeout=WAIT)
    assert r.returncode == 0, r.stderr
    rep = json.loads((work / "r.json").read_bytes().decode("utf-8"))
    assert rep["inputs"]["connected"]["path"] == "conn\\xff.uff"  # the byte, readable, in valid UTF-8
    r = subprocess.run([sys.executable, "-m", "frfid", "identify", name, name], cwd=work, capture_output=True,
                       timeout=WAIT)
    assert r.returncode == 2 and r.stderr.decode().startswith("error: conn\\xff.uff: holds the same FRFs")
    info = subprocess.run([sys.executable, "-m", "frfid", "info", "--json", name], cwd=work, capture_output=True,
                          timeout=WAIT)
    assert info.returncode == 0 and json.loads(info.stdout)["source"] == "conn\\xff.uff"


def test_control_characters_from_files_never_reach_the_terminal(work: Path) -> None:
    evil = work / "c\x1b]0;owned\x07\x1b[2J.uff"
    text = GOOD.read_text().replace("SI: Meter (newton)", "SI: Meter\x1b[31m\u202e", 1)
    evil.write_text(text)
    out = run_cli("info", evil)
    assert out.code == 0, out.stderr
    assert "\x1b" not in out.stdout and "\x07" not in out.stdout and "\u202e" not in out.stdout
    assert "c\\x1b]0;owned\\x07\\x1b[2J.uff" in out.stdout
    bad = work / "bad\x1b[2J\n.uff"
    bad.write_text("not uff\n")
    err = run_cli("identify", bad, work / "good_free.uff")
    assert err.code == 2 and err.stderr == (f"error: {work}/bad\\x1b[2J\\n.uff: not a UFF58, HDF5 or MATLAB v7.3 "
                                            "file (unrecognised content at the start)\n")


def test_junit_with_control_characters_in_names_is_valid_xml(work: Path) -> None:
    (work / "lab.toml").write_text('[[dataset]]\nname = "bolt\\u001b[31m\\u0007A"\nconnected = "good.uff"\n'
                                   'free = "good_free.uff"\n[dataset.expect]\nk = [1, 2]\n'
                                   '[[dataset]]\nname = "gone\\u0000"\nconnected = "nope.uff"\n'
                                   'free = "good_free.uff"\n')
    out = run_cli("check", work / "lab.toml", "--junit", work / "j.xml")
    assert out.code == 2  # one dataset fails its check, the other has a missing file
    root = ET.parse(work / "j.xml").getroot()  # parses: no raw control character in the XML
    assert {c.get("classname") for c in root.iter("testcase")} == {"frfid.bolt\\x1b[31m\\x07A", "frfid.gone\\x00"}
    assert "\x1b" not in out.stdout and "bolt\\x1b[31m\\x07A" in out.stdout


# ---------------------------------------------------------------------------------------------- crashes -> errors
def test_max_rel_ci_inf_is_no_limit(work: Path) -> None:
    good = [work / "good.uff", work / "good_free.uff"]
    rep = json.loads(run_cli("identify", *good, "--max-rel-ci", "inf", "--format", "json").stdout)
    assert rep["checks"] == {"passed": True, "decision_rule": "guarded", "items": []}
    out = run_cli("identify", *good, "--max-rel-ci", "nan")
    assert out.code == 2 and "must be > 0" in out.stderr
    # a check file switches a default limit off for one dataset; the other keeps it (and fails it)
    (work / "lab.toml").write_text('[defaults]\nmax_rel_ci = 1e-9\n'
                                   '[[dataset]]\nname = "off"\nconnected = "good.uff"\nfree = "good_free.uff"\n'
                                   'max_rel_ci = inf\n'
                                   '[[dataset]]\nname = "on"\nconnected = "good.uff"\nfree = "good_free.uff"\n')
    checked = run_cli("check", work / "lab.toml", "--json", work / "c.json")
    assert checked.code == 1
    by_name = {d["name"]: d for d in json.loads((work / "c.json").read_text())["datasets"]}
    assert by_name["off"]["report"]["checks"] == {"passed": True, "decision_rule": "guarded", "items": []}
    assert not by_name["on"]["report"]["checks"]["passed"]
    m = _manifest(work, 2)
    batch = run_cli("batch", m, "--max-rel-ci", "inf")
    assert batch.code == 0 and len(batch.stdout.splitlines()) == 2


def test_bootstrap_beyond_the_limit_is_refused_up_front(work: Path) -> None:
    good = [work / "good.uff", work / "good_free.uff"]
    for n in ("100000000", "100000000000"):
        out = run_cli("identify", *good, "--bootstrap", n, "-o", work / "r.json")
        assert out.code == 2 and out.stderr.startswith(f"error: bootstrap of {n} replicates: at most 100000")
    assert not (work / "r.json").exists()
    from frfid.engine.fit import MAX_BOOTSTRAP, bootstrap_limit

    assert bootstrap_limit(1000, 2, 1, memory=1 << 40)[0] == MAX_BOOTSTRAP
    limit, per = bootstrap_limit(1000, 2, 1, memory=100 << 20)  # 100 MB available: half of it, per replicate
    assert limit == (50 << 20) // per < MAX_BOOTSTRAP


def test_check_targets_rules(tmp_path: Path) -> None:
    from frfid.atomic import Target, check_targets

    with pytest.raises(InputError, match="given an empty file name"):
        check_targets([Target("", "csv", "--csv")])
    prev = tmp_path / "prev.json"
    prev.write_text('{\n  "schema": "frfid.check/1"\n}\n')
    check_targets([Target(str(prev), "json", "--json")])
    with pytest.raises(InputError, match="holds JSON that is not an frfid report"):
        prev.write_text('{"name": "package.json"}')
        check_targets([Target(str(prev), "json", "--json")])
    empty = tmp_path / "empty.xml"
    empty.write_text("")
    check_targets([Target(str(empty), "xml", "--junit")])  # an empty file holds nothing to lose


# ------------------------------------------------------------------- issue 23: paths that slip past the guard
OUTPUT_OPTIONS = {  # every output option of every command, with the kind of file it writes
    "identify": ["-o", "--csv", "--summary-csv", "--bands-csv", "--stiffness-table", "--plot", "--html"],
    "check": ["--junit", "--json", "--html"],
}


def _lab(work: Path) -> Path:
    toml = work / "lab.toml"
    toml.write_text('[[dataset]]\nname = "a"\nconnected = "good.uff"\nfree = "good_free.uff"\n')
    return toml


@pytest.mark.parametrize("suffix", ["/", "//", "/.", "/./"])
def test_a_trailing_slash_never_reaches_a_file(work: Path, suffix: str) -> None:
    """Case 1: ``x/`` used to skip the input and not-an-output checks and then be written as ``x``."""
    good = [work / "good.uff", work / "good_free.uff"]
    readme = work / "README.md"
    readme.write_text("# keep\n")
    before = {p.name: p.read_bytes() for p in work.iterdir()}
    for option in OUTPUT_OPTIONS["identify"]:
        for target in (good[1], readme):
            extra = ["--bands", "10,100,1000"] if option == "--bands-csv" else []
            name = f"{target}{suffix}"
            assert_one_error_line(run_cli("identify", *good, *extra, option, name, "-q"), name,
                                  "names a folder")
    toml = _lab(work)
    before[toml.name] = toml.read_bytes()
    for option in OUTPUT_OPTIONS["check"]:
        for target in (toml, good[0], readme):
            name = f"{target}{suffix}"
            assert_one_error_line(run_cli("check", toml, option, name), name, "names a folder")
    name = f"{good[0]}{suffix}"
    assert_one_error_line(run_cli("convert", good[0], name, "--force"), name, "names a folder")
    assert {p.name: p.read_bytes() for p in work.iterdir()} == before  # nothing written, nothing left over


@pytest.mark.skipif(not os.path.exists("/proc/self/fd/1"), reason="needs /proc/self/fd")
@pytest.mark.parametrize("how", ["symlink", "chain", "proc"])
def test_a_path_naming_stdout_is_written_into_the_redirect(work: Path, how: str) -> None:
    """Case 2: ``-o`` naming fd 1 (a symlink to /proc/self/fd/1, /dev/stdout) while stdout goes to a file: the
    output goes into that file, the link stays a link (it used to be renamed over, the file left empty).
    /dev/stdout itself is not a target here: a regression run as root would replace the machine's /dev/stdout;
    the chain (a symlink to a relative symlink to /dev/fd/1) goes the same way through /dev."""
    link = work / "link.uff"
    link.symlink_to("/proc/self/fd/1")
    (work / "sub").mkdir()
    (work / "sub" / "fd1").symlink_to("/dev/fd/1")
    (work / "chain.uff").symlink_to("sub/fd1")
    target = {"symlink": link, "chain": work / "chain.uff", "proc": Path("/proc/self/fd/1")}[how]
    plain = work / "plain.uff"
    assert run_cli("convert", work / "good.uff", plain, "--to", "uff58").code == 0
    redirect = work / "out.uff"
    with redirect.open("wb") as out:
        r = subprocess.run([sys.executable, "-m", "frfid", "convert", work / "good.uff", target, "--to",
                            "uff58"], stdout=out,
                           stderr=subprocess.PIPE, timeout=WAIT)
    assert r.returncode == 0, r.stderr
    assert redirect.read_bytes() == plain.read_bytes()
    assert os.readlink(link) == "/proc/self/fd/1" and os.path.islink("/dev/stdout")
    with redirect.open("wb") as out:
        r = subprocess.run([sys.executable, "-m", "frfid", "identify", work / "good.uff", work / "good_free.uff",
                            "-q", "-o", target], stdout=out, stderr=subprocess.PIPE, timeout=WAIT)
    assert r.returncode == 0, r.stderr
    assert json.loads(redirect.read_text())["schema"] == "frfid.report/2"
    assert sorted(p.name for p in work.iterdir()) == ["chain.uff", "good.uff", "good_free.uff", "link.uff",
                                                      "out.uff", "plain.uff", "sub"]
    assert os.readlink(work / "chain.uff") == "sub/fd1"
    out = run_cli("identify", work / "good.uff", work / "good_free.uff", "-o", target, "--csv", "-")
    assert out.code == 2 and "stdout" in out.stderr and out.stdout == ""


def test_descriptor_names() -> None:
    from frfid.atomic import descriptor

    me = os.getpid()
    assert descriptor("/proc/self/fd/1") == (me, 1)
    assert descriptor(f"/proc/{me}/fd/7") == (me, 7)  # not open: still names a descriptor
    assert descriptor("/dev/fd/2") == (me, 2)
    assert descriptor("/proc/1/fd/0") == (1, 0)
    assert descriptor("/tmp/fd/1") is None and descriptor("-") is None and descriptor("/proc/self/fdx/1") is None


def test_force_never_makes_a_master_curve_or_band_edge_file_a_target(work: Path) -> None:
    """Case 3: ``--force`` replaced the run's own master-curve CSV or band-edge file."""
    good = [work / "good.uff", work / "good_free.uff"]
    edges = work / "edges.txt"
    edges.write_text("10 100 1000\n")
    for option in ("--bands-csv", "--summary-csv", "-o", "--html"):
        assert_one_error_line(run_cli("identify", *good, "--bands", edges, option, edges, "--force", "-q"), edges,
                              "is an input file", "refusing to overwrite")
    assert edges.read_text() == "10 100 1000\n"
    shutil.copy(ROOT / "examples" / "mount-master.csv", work / "master.csv")
    master = work / "master.csv"
    before = master.read_bytes()
    toml = work / "lab.toml"
    toml.write_text(f'[[dataset]]\nname = "m"\nconnected = "{SAMPLE}/mount_conn.uff"\nfree = "{SAMPLE}/mount_free.uff"'
                    '\nground = ["3Z+", "19Z+"]\nbands = "edges.txt"\n[dataset.master_curve]\nfile = "master.csv"\n'
                    'connection = "3Z+"\ntolerance = 0.05\n')
    for target in (master, edges):
        for option in OUTPUT_OPTIONS["check"]:
            assert_one_error_line(run_cli("check", toml, option, target, "--force"), target, "is an input file")
    assert master.read_bytes() == before and edges.read_text() == "10 100 1000\n"
