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
