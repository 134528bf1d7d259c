"""Readers under fuzzing: a mutated file gives a valid FRFData or an InputError, never anything else.

Property tests (hypothesis, derandomized: the same examples on every run) mutate valid UFF58 (ASCII and binary
58b), frfid HDF5, generic HDF5 and MATLAB v7.3 files. UFF mutations work on the bytes (truncation, byte
flips, deleted or repeated lines, numbers swapped for text, header fields changed). HDF5 mutations are
structural, made with h5py (missing datasets, wrong shapes and dtypes, bad attributes, truncation at block
boundaries, flips in the signature region): random byte flips can hang or crash the HDF5 C library, so they
run in subprocesses with a timeout in the fuzz harness (``fuzz/fuzz_readers.py``, ``make fuzz``) — and the
kinds of damage that harness found to hang, crash or exhaust it are checked here, in a subprocess too.
"""

from __future__ import annotations

import shutil
import struct
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from frfid.errors import InputError
from frfid.frf import FRFData
from frfid.io import read, write
from frfid.units import make_units
from tests.conftest import two_mounts
from tests.matfiles import write_mat73


def _load_every_frfid_module() -> None:
    """Hypothesis mixes the literal constants of the local modules loaded so far into its examples, so the
    examples would depend on which tests ran before in the same process; loading every frfid module first
    makes them depend on the code only (``derandomize`` does the rest)."""
    import importlib
    import pkgutil

    import frfid

    for module in pkgutil.walk_packages(frfid.__path__, "frfid."):
        if not module.name.endswith("__main__"):
            importlib.import_module(module.name)


_load_every_frfid_module()

FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def assert_valid(data: FRFData) -> None:
    """What every FRFData a reader returns must satisfy."""
    f, v = data.frequency, data.values
    assert isinstance(data, FRFData)
    assert f.ndim == 1 and f.size > 0 and f.dtype == np.float64
    assert np.all(np.isfinite(f)) and f[0] >= 0 and np.all(np.diff(f) > 0)
    assert v.dtype == np.complex128 and v.shape == (f.size, len(data.responses), len(data.references))
    nan = np.isnan(v)
    unmeasured = nan.all(axis=0)
    assert np.array_equal(nan.any(axis=0), unmeasured)  # NaN only for whole unmeasured pairs
    assert not unmeasured.all()
    assert np.all(np.isfinite(v[:, ~unmeasured]))
    assert len(set(data.responses)) == len(data.responses) and len(set(data.references)) == len(data.references)
    if data.coherence is not None:
        c = data.coherence
        assert c.shape == v.shape
        assert np.all(np.isnan(c) | ((c >= 0) & (c <= 1)))


def read_or_refuse(path: Path) -> None:
    """``read`` gives valid data or an InputError, and prints nothing (a warning fails the test)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            data = read(path)
    except InputError as exc:
        assert str(exc).startswith(f"{path}: ") and "\n" not in str(exc)
        return
    assert_valid(data)


# ---------------------------------------------------------------------- seeds
@pytest.fixture(scope="module")
def work() -> Path:
    d = Path(tempfile.mkdtemp(prefix="frfid-fuzz-"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


def _seed_data() -> FRFData:
    conn, _ = two_mounts(n_lines=8)
    coh = np.full(conn.values.shape, 0.9)
    return FRFData(conn.frequency, conn.values, conn.responses, conn.references,
                   units=make_units("in", "lbf", "receptance"), coherence=coh, averages=12)


@pytest.fixture(scope="module")
def seeds(work: Path) -> dict[str, bytes]:
    data = _seed_data()
    out = {}
    write(data, work / "seed.uff")
    write(data, work / "seed_b.uff", format="uff58b")
    write(data, work / "seed.h5")
    H = data.values / data.units.to_si
    with h5py.File(work / "generic.h5", "w") as f:
        ds = f.create_dataset("frf", data=H)
        ds.attrs["quantity"] = "receptance"
        ds.attrs["units"] = "in/lbf"
        f["freq"] = data.frequency
        f.create_dataset("dofs", data=["3Z+", "9Z+"], dtype=h5py.string_dtype())
    write_mat73(work / "seed.mat", {"H": H, "f": data.frequency, "dofs": ["3Z+", "9Z+"],
                                    "quantity": "receptance", "units": "in/lbf"})
    for name in ("seed.uff", "seed_b.uff", "seed.h5", "generic.h5", "seed.mat"):
        out[name] = (work / name).read_bytes()
        read_or_refuse(work / name)  # the seeds themselves are valid
        assert_valid(read(work / name))
    return out


# ---------------------------------------------------------------------- UFF: byte-level mutations
TOKENS = [b"abc", b"nan", b"inf", b"-inf", b"1e999", b"1D+03", b"-1", b"", b"0", b"1e-320", b"9999999999", b"--",
          b"1.2.3", b"1e+300", b"-0", b"b", b"58", b"    -1", b"\xff\xfe", b"\x00"]


@st.composite
def uff_mutation(draw: st.DrawFn, raw: bytes) -> bytes:
    kind = draw(st.sampled_from(["truncate", "flip", "delete_line", "repeat_line", "token", "header_field",
                                 "cut_line", "insert_bytes"]))
    lines = raw.split(b"\n")
    if kind == "truncate":
        return raw[:draw(st.integers(0, len(raw) - 1))]
    if kind == "flip":
        b = bytearray(raw)
        for _ in range(draw(st.integers(1, 4))):
            i = draw(st.integers(0, len(b) - 1))
            b[i] ^= 1 << draw(st.integers(0, 7))
        return bytes(b)
    if kind == "insert_bytes":
        i = draw(st.integers(0, len(raw)))
        return raw[:i] + draw(st.binary(min_size=1, max_size=12)) + raw[i:]
    i = draw(st.integers(0, len(lines) - 1))
    if kind == "delete_line":
        del lines[i]
    elif kind == "repeat_line":
        lines.insert(i, lines[draw(st.integers(0, len(lines) - 1))])
    elif kind == "cut_line":
        lines[i] = lines[i][:draw(st.integers(0, len(lines[i])))]
    elif kind == "token":
        tokens = lines[i].split()
        if tokens:
            old = draw(st.sampled_from(tokens))
            lines[i] = lines[i].replace(old, draw(st.sampled_from(TOKENS)), 1)
    else:  # a fixed-width field in the 13 header lines of some dataset
        starts = [k for k, ln in enumerate(lines) if ln.strip()[:2] in (b"58", b"16")]
        k = draw(st.sampled_from(starts)) - 1 + draw(st.integers(0, 12))
        if k < len(lines):
            line = bytearray(lines[k].ljust(80))
            width = draw(st.sampled_from([1, 2, 4, 5, 6, 10, 12, 13]))
            at = draw(st.integers(0, 80 - width))
            line[at:at + width] = draw(st.sampled_from(TOKENS)).rjust(width)[:width]
            lines[k] = bytes(line)
    return b"\n".join(lines)


@pytest.mark.parametrize("seed", ["seed.uff", "seed_b.uff"])
def test_uff_mutations_read_or_refuse(seeds: dict[str, bytes], work: Path, seed: str) -> None:
    path = work / f"mutated-{seed}"

    @FUZZ
    @given(data=st.data())
    def prop(data: st.DataObject) -> None:
        path.write_bytes(data.draw(uff_mutation(seeds[seed])))
        read_or_refuse(path)

    prop()


# ---------------------------------------------------------------------- HDF5 / MATLAB: structural mutations
def _datasets(f: h5py.File) -> list[str]:
    names: list[str] = []
    f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    return sorted(names)


def _objects(f: h5py.File) -> list[str]:
    names = ["/"]
    f.visititems(lambda n, o: names.append(n))
    return names


VALUES = st.one_of(
    st.sampled_from(["receptance", "mobility", "accelerance", "strain", "in/lbf", "m/s^2/N", "furlong", "", "Hz",
                     "rad/s", "kHz", "frfid-frf", "double", "char", "cell", "string", "struct", "x" * 300]),
    st.integers(-3, 3), st.floats(allow_nan=True, allow_infinity=True),
    st.lists(st.integers(-2, 3), min_size=0, max_size=3).map(lambda v: np.array(v, dtype=np.int64)),
    st.binary(max_size=8).map(np.bytes_),
)
SHAPES = st.lists(st.integers(0, 9), min_size=0, max_size=3).map(tuple)
DTYPES = st.sampled_from(["f8", "f4", "i4", "u1", "c16", "c8", "b1", "str", "S4", "compound-ri", "compound-xy"])


def _array(rng: np.random.Generator, shape: tuple[int, ...], dtype: str, scale: float,
           poison: float | None) -> tuple[np.ndarray, object]:
    """An array (and the h5py dtype to store it with) of a shape and kind, optionally with NaN/inf/0 in it."""
    size = int(np.prod(shape)) if shape else 1
    base = rng.standard_normal(size).reshape(shape) * scale
    if poison is not None:
        base.reshape(-1)[: max(1, size // 3)] = poison
    if dtype == "str":
        return np.array([str(x) for x in base.reshape(-1)], dtype=object).reshape(shape), h5py.string_dtype()
    if dtype.startswith("compound"):
        names = ("r", "i") if dtype == "compound-ri" else ("x", "y")
        comp = np.zeros(shape, dtype=[(names[0], "f8"), (names[1], "f8")])
        comp[names[0]] = base
        return comp, None
    if dtype[0] == "c":
        with np.errstate(invalid="ignore"):
            return (base + 1j * np.flip(base)).astype(dtype), None
    with np.errstate(invalid="ignore", over="ignore"):
        return base.astype(dtype), None


@st.composite
def h5_mutation(draw: st.DrawFn) -> Callable[[Path], None]:
    """A function that damages the HDF5 file at a path (through h5py, or by truncating / signature flips)."""
    kind = draw(st.sampled_from(["delete", "reshape", "retype", "set_attr", "delete_attr", "values",
                                 "truncate", "signature", "rename", "group_for_dataset"]))
    seed = draw(st.integers(0, 2**16))
    if kind == "truncate":
        blocks = draw(st.integers(0, 40))

        def damage(path: Path) -> None:
            raw = path.read_bytes()
            path.write_bytes(raw[:min(len(raw) - 1, blocks * 512)])
        return damage
    if kind == "signature":
        region = draw(st.sampled_from(["hdf5", "matlab"]))
        at = draw(st.integers(0, 7)) + (512 if region == "matlab" else 0)
        bit = draw(st.integers(0, 7))

        def damage(path: Path) -> None:
            raw = bytearray(path.read_bytes())
            at_ = at if raw[:8] == b"\x89HDF\r\n\x1a\n" or region == "matlab" else at + 512
            raw[at_] ^= 1 << bit
            path.write_bytes(bytes(raw))
        return damage
    shape, dtype = draw(SHAPES), draw(DTYPES)
    scale = draw(st.sampled_from([1.0, 1e-6, 1e30, -1.0]))
    poison = draw(st.sampled_from([None, np.nan, np.inf, 0.0]))
    value = draw(VALUES)
    attr_name = draw(st.sampled_from(["quantity", "units", "response_unit", "force_unit", "format",
                                      "format_version", "averages", "MATLAB_class", "MATLAB_empty", "unit"]))
    pick = draw(st.integers(0, 1000))

    def damage(path: Path) -> None:
        with h5py.File(path, "r+") as f:
            names = _datasets(f)
            name = names[pick % len(names)]
            if kind == "delete":
                del f[name]
            elif kind in ("reshape", "retype"):
                old = f[name]
                new_shape = shape if kind == "reshape" or old.shape is None else old.shape
                data, dt = _array(np.random.default_rng(seed), new_shape, dtype, scale, poison)
                attrs = dict(old.attrs)
                del f[name]
                new = f.create_dataset(name, data=data, dtype=dt)
                for k, v in attrs.items():
                    new.attrs[k] = v
            elif kind == "values":
                ds = f[name]
                if ds.dtype.kind in "fc" and ds.shape and ds.size:
                    a = ds[()]
                    a.reshape(-1)[seed % a.size] = [np.nan, np.inf, -np.inf, 0.0, 1e300, -1.0][seed % 6]
                    ds[...] = a
            elif kind == "set_attr":
                objs = _objects(f)
                f[objs[pick % len(objs)]].attrs[attr_name] = value
            elif kind == "delete_attr":
                objs = _objects(f)
                attrs = f[objs[pick % len(objs)]].attrs
                if attrs:
                    del attrs[sorted(attrs)[seed % len(attrs)]]
            elif kind == "rename":
                f.move(name, name + "_renamed")
            else:
                attrs = dict(f[name].attrs)
                del f[name]
                g = f.create_group(name)
                for k, v in attrs.items():
                    g.attrs[k] = v
    return damage


@pytest.mark.parametrize("seed", ["seed.h5", "generic.h5", "seed.mat"])
def test_hdf5_and_mat_structural_mutations_read_or_refuse(seeds: dict[str, bytes], work: Path, seed: str) -> None:
    path = work / f"mutated-{seed}"

    @FUZZ
    @given(damages=st.lists(h5_mutation(), min_size=1, max_size=3))
    def prop(damages: list[Callable[[Path], None]]) -> None:
        path.write_bytes(seeds[seed])
        for damage in damages:
            try:
                damage(path)
            except (OSError, KeyError, ValueError, TypeError):
                break  # the file is already too damaged for h5py to edit: read what there is
        read_or_refuse(path)

    prop()


# ---------------------------------------------------------------------- what made the HDF5 library hang or crash
def _damaged(raw: bytes, kind: str, vlen_at: int) -> bytes:
    """The kinds of damage byte-flip fuzzing found to hang, crash or exhaust the HDF5 library, made on purpose."""
    b = bytearray(raw)
    if kind == "global-heap-free-space-0":  # the library's heap parser loops for ever
        p = b.find(b"GCOL") + 16
        while struct.unpack_from("<H", b, p)[0] != 0:
            p += 16 + (struct.unpack_from("<Q", b, p + 8)[0] + 7) // 8 * 8
        struct.pack_into("<Q", b, p + 8, 0)
    elif kind == "float-not-ieee":  # exponent bias 3071: converting the values corrupts the heap (abort)
        ieee = bytes.fromhex("11203f00080000000000400034" "0b0034ff030000")
        hits = [k for k in range(len(b)) if b[k:k + len(ieee)] == ieee]
        assert len(hits) >= 2, "IEEE double datatype message not found: the HDF5 file layout changed"
        k = hits[1]  # the first is /frequency, then the real part of /frf
        b[k + 16:k + 18] = (3071).to_bytes(2, "little")
    elif kind == "vlen-length-huge":  # the library allocates and touches 3.7 GB before it fails
        b[vlen_at:vlen_at + 4] = (0xDCEE32B8).to_bytes(4, "little")
    else:  # "vlen-string-as-sequence": reading the attribute segfaults
        vlen = bytes.fromhex("1901010010000000")
        k = b.find(vlen)
        assert k >= 0, "variable-length string datatype message not found: the HDF5 file layout changed"
        b[k + 1] = 0x03
    return bytes(b)


@pytest.mark.parametrize(("kind", "message"), [
    ("global-heap-free-space-0", "global heap collection at byte"),
    ("float-not-ieee", "exponent bias 3071, not IEEE 754"),
    ("vlen-string-as-sequence", "variable-length sequence"),
    ("vlen-length-huge", "dataset '/responses': string 1 claims 3706598072 bytes"),
])
def test_damage_that_hangs_or_crashes_the_hdf5_library_is_refused(tmp_path: Path, kind: str, message: str) -> None:
    conn, _ = two_mounts(n_lines=60)
    good = tmp_path / "good.h5"
    write(conn, good)
    bad = tmp_path / f"{kind}.h5"
    with h5py.File(good, "r") as f:
        vlen_at = f["responses"].id.get_offset()  # the first (length, heap ID) of the DOF names
    bad.write_bytes(_damaged(good.read_bytes(), kind, vlen_at))
    # in a real process: if the guard regressed, this would hang or crash, not pass
    r = subprocess.run([sys.executable, "-m", "frfid", "info", str(bad)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stdout == "", (r.returncode, r.stderr[-500:])
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {bad}: ") and message in lines[0], r.stderr


def test_gcol_letters_in_data_are_not_taken_for_a_heap(tmp_path: Path) -> None:
    """The heap check looks for the 'GCOL' signature: the same letters inside data must not trip it."""
    conn, _ = two_mounts(n_lines=60)
    path = tmp_path / "with-letters.h5"
    write(conn, path)
    with h5py.File(path, "r+") as f:
        f.create_dataset("notes", data=np.frombuffer(b"GCOL\x02 not a heap GCOL" + bytes(64), dtype=np.uint8))
    assert_valid(read(path))


def test_fuzz_harness_outside_references_are_all_refused(tmp_path: Path) -> None:
    """The harness's third campaign (``make fuzz``): external links, external storage and virtual datasets put
    anywhere in the seeds, pointing at valid, damaged, FIFO, key or missing files — every case refused, none
    read, hung or crashed (without frfid's guard: data read from unnamed files, and hangs on the FIFO)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fuzz"))
    try:
        import fuzz_readers
    finally:
        sys.path.pop(0)
    seeds = fuzz_readers.make_seeds(tmp_path / "seeds")
    summary = fuzz_readers.hdf5_reach([seeds["frfid-h5"], seeds["generic-h5"], seeds["mat"]], 120.0, tmp_path,
                                      seed=3, max_cases=40)
    assert summary["cases"] == 40
    assert summary["failures"] == [] and summary["outcomes"] == {"input-error": 40}
