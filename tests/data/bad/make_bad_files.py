"""Regenerate the malformed input files of this folder (``python tests/data/bad/make_bad_files.py``).

Every file is a small edit of ``good.uff``: the two-mount bar of ``tests/conftest.py`` (DOFs 3Z+ and 9Z+, SI
receptance, 6 lines from 5 to 800 Hz, no noise), written by frfid. ``tests/test_bad_input.py`` uses them; see
``README.md`` for what each one is.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))


def lines_of(text: str) -> list[str]:
    return text.splitlines(True)


def first_data_line(lines: list[str], dataset: int) -> int:
    """Index of the first data line of the ``dataset``-th dataset 58 (1-based)."""
    starts = [i for i, ln in enumerate(lines) if ln.startswith("    58")]
    return starts[dataset - 1] + 12


def main() -> None:
    from frfid.io import write
    from tests.conftest import two_mounts

    conn, free = two_mounts(noise=0.0, n_lines=6)
    good = HERE / "good.uff"
    write(conn, good)
    text = good.read_text()
    # frfid writes a date into each record's header; fix it so that regenerating gives the same bytes
    import re

    text = re.sub(r"\d\d-[A-Z][a-z]{2}-\d\d \d\d:\d\d:\d\d", "01-Jan-26 00:00:00", text)
    good.write_text(text)
    lines = lines_of(text)
    k = first_data_line(lines, 1)

    out: dict[str, bytes] = {}
    out["empty.uff"] = b""
    out["not_uff.txt"] = b"Frequency response of the bracket, measured 3 May\n1 2 3\n4 5 6\n"
    out["random_bytes.uff"] = bytes((i * 2654435761 >> 7) & 0xFF for i in range(600))
    out["unknown_format.zip"] = b"PK\x03\x04" + bytes(60)
    cut = first_data_line(lines, 2) + 1
    out["truncated.uff"] = "".join(lines[:cut]).encode()
    out["no_final_delimiter.uff"] = "".join(lines[:-1]).encode()
    bad = list(lines)
    bad[k] = bad[k].replace("5.03740741925e-06", "   5.0374O741925e-06"[-17:], 1)  # letter O for zero
    out["non_numeric.uff"] = "".join(bad).encode()
    bad = list(lines)
    bad[k] = bad[k].replace("5.03740741925e-06", "5.03740741925D-0X", 1)
    out["fortran_d_garbled.uff"] = "".join(bad).encode()
    out["fortran_d.uff"] = re.sub(r"(\d)e([+-]\d\d)", r"\1D\2", text).encode()
    opening = next(i for i, ln in enumerate(lines) if ln.startswith("    58")) - 1
    out["missing_delimiter.uff"] = "".join(lines[:opening] + lines[opening + 1:]).encode()
    out["fewer_values.uff"] = "".join(lines[:k] + lines[k + 1:]).encode()
    bad = list(lines)
    bad[k] = f"{'nan':>20s}" + bad[k][20:]
    out["nan.uff"] = "".join(bad).encode()
    bad = list(lines)
    bad[k] = f"{'-inf':>20s}" + bad[k][20:]
    out["inf.uff"] = "".join(bad).encode()
    bad = list(lines)
    bad[k] = bad[k].replace("5.03740741925e-06", "5.03740741925e+96", 1)
    out["absurd_magnitude.uff"] = "".join(bad).encode()
    for name, data in out.items():
        (HERE / name).write_bytes(data)
    write(free, HERE / "good_free.uff")
    free_text = re.sub(r"\d\d-[A-Z][a-z]{2}-\d\d \d\d:\d\d:\d\d", "01-Jan-26 00:00:00",
                       (HERE / "good_free.uff").read_text())
    (HERE / "good_free.uff").write_text(free_text)


if __name__ == "__main__":
    main()
