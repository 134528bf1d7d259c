"""Reader edges of issue 12: writing past a file-size limit, pipes and stdin, huge sparse files, 58b payloads that
hold a delimiter, node numbers too long for UFF, reproducible conversion, other MATLAB writers, SDynPy padding."""

from __future__ import annotations

import resource
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "sample_data" / "paper_conn.uff"


def frfid(*args: object, limit_bytes: int | None = None, stdin: bytes | None = None, cwd: Path | None = None
          ) -> subprocess.CompletedProcess[str]:
    def limit() -> None:
        if limit_bytes is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return subprocess.run([sys.executable, "-m", "frfid", *map(str, args)], capture_output=True, timeout=300,
                          preexec_fn=limit, input=stdin, cwd=cwd)  # type: ignore[call-overload]


def one_error_line(r: subprocess.CompletedProcess, path: object, *expected: str) -> str:
    err = r.stderr.decode() if isinstance(r.stderr, bytes) else r.stderr
    assert r.returncode == 2, (r.returncode, err[-2000:])
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: "), err
    for text in expected:
        assert text in lines[0], (text, lines[0])
    return lines[0]


@pytest.mark.parametrize("suffix", [".h5", ".uff"])
def test_convert_past_the_file_size_limit(tmp_path, suffix):
    """``ulimit -f``: one error line, exit 2, no traceback (the HDF5 library segfaulted), nothing left behind."""
    target = tmp_path / f"out{suffix}"
    r = frfid("convert", PAPER, target, limit_bytes=8192)
    one_error_line(r, target, "cannot write", "File too large")
    assert list(tmp_path.iterdir()) == []
