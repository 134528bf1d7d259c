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
