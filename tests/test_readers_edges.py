"""Reader edges of issue 12: writing past a file-size limit, pipes and stdin, huge sparse files, 58b payloads that
hold a delimiter, node numbers too long for UFF, reproducible conversion, other MATLAB writers, SDynPy padding."""

from __future__ import annotations

import resource
import subprocess
import sys
from pathlib import Path

import pytest

from frfid.errors import InputError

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


# ---------------------------------------------------------------------- pipes, stdin, huge files
def _json(r: subprocess.CompletedProcess) -> dict:
    import json

    assert r.returncode == 0, r.stderr.decode()[-2000:]
    return json.loads(r.stdout)


def test_dash_and_dev_stdin_read_standard_input(tmp_path):
    """``-`` (and /dev/stdin, a pipe) is read once into memory: format detection no longer eats the first bytes."""
    free = ROOT / "sample_data" / "paper_free.uff"
    direct = _json(frfid("identify", PAPER, free, "--format", "json"))
    for name in ("-", "/dev/stdin"):
        piped = _json(frfid("identify", PAPER, name, "--format", "json", stdin=free.read_bytes()))
        assert piped["connections"] == direct["connections"]
        assert piped["inputs"]["free"][0]["sha256"] == direct["inputs"]["free"][0]["sha256"]
        assert piped["inputs"]["free"][0]["path"] == name
    info = frfid("info", "-", stdin=PAPER.read_bytes())
    assert info.returncode == 0 and b"format: uff58" in info.stdout


def test_hdf5_from_a_pipe_is_refused_clearly(tmp_path):
    h5 = tmp_path / "x.h5"
    assert frfid("convert", PAPER, h5).returncode == 0
    one_error_line(frfid("info", "-", stdin=h5.read_bytes()), "-", "HDF5 input from a pipe or stdin",
                   "save it to a file first")


def test_a_file_larger_than_memory_allows_is_scanned_not_read_whole(tmp_path, monkeypatch):
    """A sparse file beginning with '    -1' twice the size the memory allows (it gave a MemoryError traceback when
    files were read whole, then was refused from its size): scanned piece by piece, it is refused for what it is,
    a dataset without its closing delimiter."""
    from click.testing import CliRunner

    import frfid.resources
    from frfid.cli import main

    big = tmp_path / "big.uff"
    with big.open("wb") as fh:
        fh.write(b"    -1\n    58\n")
        fh.truncate(12 * 10**8)
    monkeypatch.setattr(frfid.resources, "available_memory", lambda: 12 * 10**8)
    res = CliRunner().invoke(main, ["info", str(big)], catch_exceptions=False)
    assert res.exit_code == 2
    assert res.stderr.strip() == (f"error: {big}: the file ends inside dataset 1 (type 58): its closing '-1' line "
                                  "is missing — the file is truncated")


def test_frf_arrays_larger_than_memory_allows_are_refused_before_parsing(monkeypatch):
    """The arrays a file's headers announce (here 1280 lines x 1 x 1 complex: 20,480 bytes) are compared with the
    memory available before any value is parsed."""
    import frfid.resources
    from frfid.io.uff import read_uff

    monkeypatch.setattr(frfid.resources, "available_memory", lambda: 30_000)  # read share: 15,000 bytes
    with pytest.raises(InputError) as info:
        read_uff(PAPER)
    assert "(1280 lines x 1 x 1 pairs) need 0.0 GB, more than the 0.0 GB of memory available" in str(info.value)
    monkeypatch.setattr(frfid.resources, "available_memory", lambda: 50_000)
    assert read_uff(PAPER).values.shape == (1280, 1, 1)


# ---------------------------------------------------------------------- 58b payloads holding a delimiter
def test_58b_payload_holding_a_delimiter_is_read_by_its_byte_count(tmp_path):
    """The double 3.2740118512920304 is stored as the bytes '    -1\\n@': pyuff's delimiter rule splits the
    dataset there; record 1's byte count says where the payload really ends."""
    import struct

    import numpy as np

    from frfid.io import read, write
    from frfid.simulate import paper_beam, to_frfdata

    trick = struct.unpack("<d", b"    -1\n@")[0]
    f = np.linspace(5.0, 400.0, 80)
    H = paper_beam().receptance(f, ["1Z+", "9Z+"])
    H[7, 0, 1] = trick + 1j * H[7, 0, 1].imag
    H[70, 1, 1] = H[70, 1, 1].real + 1j * trick
    H[79, 1, 0] = trick + 1j * H[79, 1, 0].imag
    data = to_frfdata(f, H, ["1Z+", "9Z+"], quantity="receptance")
    path = tmp_path / "trick.uff"
    write(data, path, format="uff58b")
    assert path.read_bytes().count(b"    -1\n@") == 3
    back = read(path)
    np.testing.assert_array_equal(back.values, data.values)  # 58b stores doubles: exact
    assert back.format == "uff58b" and not any("normalis" in n for n in back.notices)


# ---------------------------------------------------------------------- convert: node fields, reproducible
def _h5_with_nodes(path: Path, nodes: list[int]) -> Path:
    import numpy as np

    from frfid.io import write
    from frfid.simulate import paper_beam, to_frfdata

    f = np.linspace(5.0, 400.0, 40)
    H = paper_beam().receptance(f, ["1Z+", "9Z+"])
    write(to_frfdata(f, H, [f"{n}Z+" for n in nodes], quantity="receptance"), path)
    return path


def test_convert_refuses_a_node_too_long_for_i10(tmp_path):
    src = _h5_with_nodes(tmp_path / "x.h5", [1, 12345678901])
    out = tmp_path / "x.uff"
    one_error_line(frfid("convert", src, out), out, "node 12345678901 of 12345678901Z+ does not fit",
                   "at most 9999999999")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.h5"]


def test_ten_digit_nodes_round_trip(tmp_path):
    import numpy as np

    from frfid.io import read

    src = _h5_with_nodes(tmp_path / "x.h5", [1, 9999999999])
    out = tmp_path / "x.uff"
    assert frfid("convert", src, out).returncode == 0
    back, orig = read(out), read(src)
    assert [d.name for d in back.responses] == ["1Z+", "9999999999Z+"]
    np.testing.assert_allclose(back.values, orig.values, rtol=1e-11)


def test_convert_is_reproducible(tmp_path, monkeypatch):
    from frfid.io import read, write

    data = read(PAPER)
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    write(data, tmp_path / "a.uff")
    lines = (tmp_path / "a.uff").read_text().splitlines()
    first58 = lines.index("    58" + " " * 74)
    assert lines[first58 + 3].strip() == "NONE"  # ID line 3 of the first dataset 58: no current time
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    write(data, tmp_path / "b.uff")
    write(data, tmp_path / "c.uff")
    assert (tmp_path / "b.uff").read_bytes() == (tmp_path / "c.uff").read_bytes()
    assert "14-Nov-23 22:13:20" in (tmp_path / "b.uff").read_text()


def test_memory_running_out_while_parsing_is_one_error_line(tmp_path, monkeypatch):
    """A MemoryError anywhere in a reader (not only in the first read) becomes the file's error, no traceback."""
    from click.testing import CliRunner

    import frfid.io.uff.headers as headers
    from frfid.cli import main

    def exhausted(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(headers, "_scan", exhausted)
    res = CliRunner().invoke(main, ["info", str(PAPER)], catch_exceptions=False)
    assert res.exit_code == 2 and res.stderr.strip() == f"error: {PAPER}: not enough memory to read the file"


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_endless_devices_are_refused_from_their_first_bytes(device):
    if not Path(device).exists():
        pytest.skip(f"no {device}")
    one_error_line(frfid("info", device), device, "not a UFF58, HDF5 or MATLAB v7.3 file")
