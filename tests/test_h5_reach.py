"""HDF5 that reaches outside its file (external links, external raw storage, virtual datasets) is refused by
every reader and by convert, naming the object and where it points; nothing outside the named file is read."""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from frfid.cli import main
from frfid.errors import InputError
from frfid.io import read
from tests.matfiles import write_mat73

F = np.arange(1, 61) * 5.0
H = (1 / (1e4 - (2 * np.pi * F) ** 2 * 1e-2 + 1j * 2 * np.pi * F))[:, None, None] * np.ones((1, 2, 2))


def base(f: h5py.File, frf: bool = True) -> None:
    f.attrs["quantity"] = "receptance"
    f["freq"] = F
    f["dofs"] = np.array([b"1Z+", b"2Z+"])
    if frf:
        f["frf"] = H


def make(path: Path, edit) -> Path:
    with h5py.File(path, "w") as f:
        base(f, frf=False)
        edit(f)
    return path


def good(path: Path) -> Path:
    with h5py.File(path, "w") as f:
        base(f)
    return path


def external_link(tmp: Path, target: str = "other.h5") -> Path:
    return make(tmp / "extlink.h5", lambda f: f.__setitem__("frf", h5py.ExternalLink(target, "/frf")))


def external_storage(tmp: Path, target: str = "secret.key") -> Path:
    return make(tmp / "extstore.h5", lambda f: f.create_dataset("frf", shape=(60, 2, 2), dtype="c16",
                                                                 external=[(target, 0, 60 * 4 * 16)]))


def virtual(tmp: Path, source: str = "src.h5") -> Path:
    with h5py.File(tmp / source, "w") as f:
        f["frf"] = H
    layout = h5py.VirtualLayout(shape=(60, 2, 2), dtype="c16")
    layout[...] = h5py.VirtualSource(source, "frf", shape=(60, 2, 2))
    return make(tmp / "vds.h5", lambda f: f.create_virtual_dataset("frf", layout))


@pytest.fixture
def tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)  # relative external names resolve here, as they would for a user
    good(tmp_path / "other.h5")
    (tmp_path / "secret.key").write_bytes(os.urandom(60 * 4 * 16))
    return tmp_path


@pytest.mark.parametrize(("build", "message"), [
    (external_link, r"'/frf' is an external link to '/frf' in the file 'other.h5'"),
    (external_storage, r"dataset '/frf' stores its values in the external file 'secret.key' \(byte 0, 3840 bytes\)"),
    (virtual, r"dataset '/frf' is a virtual dataset mapping 'frf' in 'src.h5'"),
])
def test_outside_reach_refused_even_when_the_target_is_valid(tmp, build, message):
    path = build(tmp)
    with pytest.raises(InputError, match=message):
        read(path)


def test_virtual_dataset_with_missing_source_is_not_read_as_zeros(tmp):
    path = virtual(tmp)
    (tmp / "src.h5").unlink()
    with pytest.raises(InputError, match="virtual dataset"):
        read(path)


def test_external_link_to_a_damaged_file_or_a_fifo_does_not_hang(tmp):
    (tmp / "damaged.h5").write_bytes((tmp / "other.h5").read_bytes()[:800])
    with pytest.raises(InputError, match=r"external link .* 'damaged.h5'"):
        read(external_link(tmp, "damaged.h5"))
    os.mkfifo(tmp / "fifo")
    with pytest.raises(InputError, match=r"external link .* 'fifo'"):
        read(external_link(tmp, "fifo"))
    with pytest.raises(InputError, match="external file 'fifo'"):
        read(external_storage(tmp, "fifo"))


def test_an_external_link_anywhere_is_refused(tmp):
    """Not only where the reader looks: a link in a subgroup is named with its path."""
    def edit(f: h5py.File) -> None:
        f["frf"] = H
        f.create_group("meta")["calib"] = h5py.ExternalLink("other.h5", "/freq")
    with pytest.raises(InputError, match="'/meta/calib' is an external link"):
        read(make(tmp / "x.h5", edit))


def test_soft_links_inside_the_file_are_fine(tmp):
    def edit(f: h5py.File) -> None:
        f["data/frf"] = H
        f["frf"] = h5py.SoftLink("/data/frf")
    np.testing.assert_array_equal(read(make(tmp / "x.h5", edit)).values, H)


def _links_ahead_of_external(f: h5py.File, n: int) -> None:
    for i in range(n):  # named ahead of 'frf' in the walk's (alphabetical) order
        f[f"a{i:05d}"] = h5py.SoftLink("/freq")
    f["frf"] = h5py.ExternalLink("other.h5", "/frf")


@pytest.mark.parametrize("cap", [10, 60, 1000])
def test_external_link_behind_more_links_than_the_walk_checks_is_refused(tmp, monkeypatch, cap):
    """Issue 23 case 0: the walk used to stop at its cap and pass the file, so an external link after 200,001
    soft links was followed. Whatever the cap, the file is refused (as unchecked or naming the link)."""
    from frfid.io import h5guard

    monkeypatch.setattr(h5guard, "MAX_WALK", cap)
    path = make(tmp / "many.h5", lambda f: _links_ahead_of_external(f, 100))
    with pytest.raises(InputError, match=r"more than [\d,]+ links|external link to '/frf'") as err:
        read(path)
    assert ("more than" in str(err.value)) == (cap < 103), str(err.value)
    result = CliRunner().invoke(main, ["info", str(path)])
    assert result.exit_code == 2, result.output


def test_many_soft_links_under_the_cap_read(tmp, monkeypatch):
    from frfid.io import h5guard

    monkeypatch.setattr(h5guard, "MAX_WALK", 1000)

    def edit(f: h5py.File) -> None:
        f["frf"] = H
        for i in range(100):
            f[f"a{i:05d}"] = h5py.SoftLink("/freq")
    np.testing.assert_array_equal(read(make(tmp / "x.h5", edit)).values, H)


def test_matlab_file_with_external_link_refused(tmp):
    p = tmp / "x.mat"
    write_mat73(p, {"H": H[:, :, 0], "f": F, "dofs": ["1Z+", "2Z+"], "quantity": "receptance"})
    with h5py.File(p, "r+") as f:
        del f["H"]
        f["H"] = h5py.ExternalLink("other.h5", "/frf")
    with pytest.raises(InputError, match="'/H' is an external link"):
        read(p)


@pytest.mark.parametrize("build", [external_link, external_storage, virtual])
def test_convert_writes_nothing(tmp, build):
    src = build(tmp)
    out = tmp / "out.uff"
    res = CliRunner().invoke(main, ["convert", str(src), str(out)], catch_exceptions=False)
    assert res.exit_code == 2 and res.stderr.startswith(f"error: {src}: ") and len(res.stderr.splitlines()) == 1
    assert not out.exists()


def test_chunks_never_written_are_valid(tmp):
    """Unwritten chunks read as the fill value: NaN marks the pairs never measured."""
    def edit(f: h5py.File) -> None:
        d = f.create_dataset("frf", shape=(60, 2, 2), dtype="c16", chunks=(60, 1, 1), fillvalue=np.nan + 0j)
        d[:, 0, 0] = H[:, 0, 0]
        d[:, 1, 1] = H[:, 1, 1]
    got = read(make(tmp / "x.h5", edit)).values
    np.testing.assert_array_equal(got[:, [0, 1], [0, 1]], H[:, [0, 1], [0, 1]])
    assert np.isnan(got[:, 0, 1]).all() and np.isnan(got[:, 1, 0]).all()


def test_missing_compression_filter_is_named(tmp):
    path = make(tmp / "x.h5", lambda f: f.create_dataset("frf", data=H, chunks=(60, 2, 2), compression="lzf"))
    raw = bytearray(path.read_bytes())
    at = raw.find((32000).to_bytes(2, "little") + b"\x08\x00")  # the lzf entry of the filter pipeline message
    assert at > 0
    raw[at:at + 2] = (32015).to_bytes(2, "little")  # zstd: not in this HDF5 installation
    path.write_bytes(bytes(raw))
    if h5py.h5z.filter_avail(32015):
        pytest.skip("zstd filter installed here")
    with pytest.raises(InputError, match=r"dataset '/frf' is compressed with HDF5 filter 32015 \(zstd\)"):
        read(path)


def test_a_matrix_measured_on_its_diagonal_only_is_not_damaged(tmp):
    """100 DOFs, only the 100 point FRFs written: the dataset claims 100× the bytes the file holds, all in
    unwritten (NaN fill) chunks — valid, not 'far more than the file could hold: damaged'."""
    n, m = 200, 100
    f_axis = np.arange(1, n + 1) * 0.5
    h = 1 / (1e4 - (2 * np.pi * f_axis) ** 2 * 1e-2 + 1j * 2 * np.pi * f_axis)
    path = tmp / "diag.h5"
    with h5py.File(path, "w") as f:
        f.attrs["quantity"] = "receptance"
        f["freq"] = f_axis
        f["dofs"] = np.array([f"{i}Z+".encode() for i in range(1, m + 1)])
        d = f.create_dataset("frf", shape=(n, m, m), dtype="c16", chunks=(n, 1, 1), fillvalue=np.nan + 0j)
        for i in range(m):
            d[:, i, i] = h
    assert path.stat().st_size * 64 + (1 << 20) < n * m * m * 16
    got = read(path).values
    np.testing.assert_array_equal(got[:, np.arange(m), np.arange(m)], np.repeat(h[:, None], m, axis=1))
    off = ~np.eye(m, dtype=bool)
    assert np.isnan(got[:, off]).all()


@pytest.mark.parametrize("compression", [None, "gzip"])
def test_a_huge_sparse_chunked_dataset_is_refused_from_its_size_not_called_damaged(tmp, monkeypatch, compression):
    """Issue 23 case 14: a valid chunked dataset declaring 51 GB (never written, or a gzip bomb of that size)
    was called 'damaged'; it is refused from its size against the memory frfid may use, saying so."""
    from frfid import resources

    monkeypatch.setattr(resources, "read_limit", lambda: 2_000_000_000)
    n, m = 200_000, 160  # 200,000 lines × 160 × 160 × 16 bytes = 81.9 GB declared
    path = tmp / "huge.h5"
    with h5py.File(path, "w") as f:
        f.attrs["quantity"] = "receptance"
        f["freq"] = np.arange(1, n + 1) * 0.01
        f["dofs"] = np.array([f"{i}Z+".encode() for i in range(1, m + 1)])
        f.create_dataset("frf", shape=(n, m, m), dtype="c16", chunks=(1000, 1, 1), compression=compression)
    with pytest.raises(InputError) as err:
        read(path)
    text = str(err.value)
    assert "damaged" not in text
    assert "reading it would need 81.9 GB, more than the 2.0 GB frfid may use for one read" in text
    assert "half the memory available" in text


def test_a_second_frf_candidate_at_the_root_is_named(tmp):
    """Issue 23 case 16: both 'frf' and 'H' at the root: 'frf' was read without a word about 'H'."""
    def edit(f: h5py.File) -> None:
        f["frf"] = H
        f["H"] = 2 * H
        f["h"] = h5py.SoftLink("/frf")  # the same dataset under another name: no other candidate
    data = read(make(tmp / "two.h5", edit))
    np.testing.assert_array_equal(data.values, H)
    said = [n for n in data.notices if "also has" in n]
    assert said == [f"{tmp / 'two.h5'}: read dataset '/frf' as the FRFs; the file also has dataset '/H' (name the "
                    "one to read with --h5-frf)"]
