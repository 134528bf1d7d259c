"""The file-kind question the readers and the output commit point share (``frfid.filekind``).

``frfid.io.sniff`` names an input's format from its first bytes; ``frfid.atomic`` asks whether an existing
``convert`` target is an FRF file before it replaces it. Both ask ``frfid.filekind``; these tests pin its answers
on hand-made heads whose kind is known by construction, and check that the two askers agree on every file the
tests have.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frfid.atomic import foreign
from frfid.errors import InputError
from frfid.filekind import HDF5_SIGNATURE, HEAD_BYTES, describe, frf_format
from frfid.io import sniff

ROOT = Path(__file__).resolve().parent.parent
USER_BLOCK = b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(512, b" ")

HEADS = {
    "hdf5": HDF5_SIGNATURE + b"\0" * 100,
    "matlab-header": USER_BLOCK[:200],
    "matlab-user-block": b"x" * 512 + HDF5_SIGNATURE,
    "matlab5-header": b"MATLAB 5.0 MAT-file, Platform: GLNXA64".ljust(128, b" "),
    "matlab5-endian": b"MATLAB 7.0 MAT-file".ljust(126, b" ") + b"IM",
    "matlab4": b"MATLAB 4.2 data".ljust(128, b" "),
    "uff": b"    -1\n    58\n",
    "uff-blank-lines": b"\n\n  \t\r\n    -1\n   164\n",
    "empty": b"",
    "blank": b" \n" * 600,
    "png": b"\x89PNG\r\n\x1a\n",
    "text": b"hello -1\n",
}
KINDS = {"hdf5": "hdf5", "matlab-header": "matlab", "matlab-user-block": "matlab", "matlab5-header": "matlab5",
         "matlab5-endian": "matlab5", "uff": "uff", "uff-blank-lines": "uff"}


@pytest.mark.parametrize("name", sorted(HEADS))
def test_frf_format_names_the_format_of_each_head(name):
    assert frf_format(HEADS[name]) == KINDS.get(name)


@pytest.mark.parametrize("name", sorted(HEADS))
def test_sniff_and_the_commit_point_agree_on_hand_made_files(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(HEADS[name])
    expected = KINDS.get(name)
    if expected is None:
        with pytest.raises(InputError):
            sniff(path)
    else:
        assert sniff(path) == expected
    # an empty file may always be replaced; otherwise only an FRF file is taken for a previous convert output
    replaceable = name == "empty" or expected is not None
    assert (foreign(path, "frf") is None) == replaceable


def _test_files() -> list[Path]:
    folders = [ROOT / "sample_data", ROOT / "tests" / "data" / "bad", ROOT / "tests" / "data" / "vendor-uff"]
    return sorted(p for d in folders for p in d.iterdir() if p.is_file() and p.suffix not in (".md", ".py", ""))


@pytest.mark.parametrize("path", _test_files(), ids=lambda p: p.name)
def test_sniff_and_the_commit_point_agree_on_every_test_file(path):
    try:
        kind = sniff(path)
    except InputError:
        kind = None
    assert (foreign(path, "frf") is None) == (kind is not None or path.stat().st_size == 0)
    assert frf_format(path.read_bytes()[:HEAD_BYTES]) == kind


def test_files_frfid_writes_are_recognised(tmp_path):
    """HDF5 from frfid's writer, MATLAB v7.3 with its user block, MATLAB v5 from scipy: each named rightly."""
    from scipy.io import savemat

    from frfid.io import read, write
    from tests.matfiles import write_mat73

    data = read(ROOT / "sample_data" / "paper_conn.uff")
    write(data, tmp_path / "x.h5")
    write_mat73(tmp_path / "x.mat", {"H": data.values, "f": data.frequency, "dofs": [d.name for d in data.dofs]})
    savemat(tmp_path / "v5.mat", {"H": np.ones(3), "f": np.arange(3.0)})
    for name, kind in (("x.h5", "hdf5"), ("x.mat", "matlab"), ("v5.mat", "matlab5")):
        assert sniff(tmp_path / name) == kind
        assert foreign(tmp_path / name, "frf") is None
        assert foreign(tmp_path / name, "json") is not None


def test_describe_names_what_a_refused_file_holds():
    assert describe(HDF5_SIGNATURE, 8) == "an HDF5 file (8 bytes)"
    assert describe(b"#!/bin/sh\n", 10) == "a script (10 bytes)"
    assert describe(b'{"a": 1}', 8) == "JSON that is not an frfid report (8 bytes)"
    assert describe(b"\xff\xfe\x00binary", 9) == "binary data (9 bytes)"
