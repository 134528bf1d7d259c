"""Bad input never crashes frfid or makes it lie: exit 2, one line on stderr naming the file, nothing written.

Every case runs the CLI (click's CliRunner, fast; a representative subset also as a real process) with a JSON
target that does not exist yet and a CSV target that does, and checks: exit code 2; stderr is exactly one line
``error: <file>: <what is wrong>``; no traceback; stdout empty; the new target not created, the existing one
untouched, no temporary file left behind. Files are in ``tests/data/bad/`` (see its README) or made here.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from frfid.cli import main
from frfid.frf import FRFData
from frfid.io import read, write
from frfid.units import make_units
from tests.conftest import TRUTH, two_mounts

BAD = Path(__file__).resolve().parent / "data" / "bad"
VENDOR = Path(__file__).resolve().parent / "data" / "vendor-uff"
KEEP = "connection,parameter,value\nexisting,report,1\n"  # a previous frfid CSV: must survive a failed run


@dataclass
class Outcome:
    code: int
    stdout: str
    stderr: str


def run_cli(*args: object, real_process: bool = False) -> Outcome:
    argv = [str(a) for a in args]
    if real_process:
        r = subprocess.run([sys.executable, "-m", "frfid", *argv], capture_output=True, text=True, timeout=120)
        return Outcome(r.returncode, r.stdout, r.stderr)
    res = CliRunner().invoke(main, argv, catch_exceptions=False)
    return Outcome(res.exit_code, res.stdout, res.stderr)


def assert_one_error_line(out: Outcome, path: object, *expected: str) -> str:
    """Exit 2, nothing on stdout, exactly ``error: <path>: …`` on stderr containing every ``expected``."""
    assert out.code == 2, (out.code, out.stdout[-500:], out.stderr[-2000:])
    assert "Traceback" not in out.stderr
    assert out.stdout == ""
    lines = out.stderr.splitlines()
    assert len(lines) == 1, out.stderr
    line = lines[0]
    assert line.startswith(f"error: {path}: "), line
    for text in expected:
        assert text in line, (text, line)
    return line


@pytest.fixture
def targets(tmp_path: Path) -> tuple[Path, Path, Callable[[], None]]:
    """A JSON target that must not appear, a CSV target that must survive, and the check of both."""
    out = tmp_path / "out"
    out.mkdir()
    new, existing = out / "report.json", out / "lines.csv"
    existing.write_text(KEEP)

    def untouched() -> None:
        assert not new.exists()
        assert existing.read_text() == KEEP
        assert sorted(p.name for p in out.iterdir()) == ["lines.csv"]  # no temporary files left either

    return new, existing, untouched


# ---------------------------------------------------------------------- input files made here
@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Good connected/free files (two-mount bar, 60 lines) and files that are wrong in one way each."""
    d = tmp_path_factory.mktemp("bad-input")
    conn, free = two_mounts(n_lines=60)
    p: dict[str, Path] = {}

    def put(name: str, data: FRFData) -> None:
        p[name] = d / name
        write(data, p[name])

    def like(data: FRFData, **changes: object) -> FRFData:
        kw = {"frequency": data.frequency, "values": data.values, "responses": data.responses,
              "references": data.references, "units": data.units, "source": data.source}
        kw.update(changes)
        return FRFData(**kw)  # type: ignore[arg-type]

    put("conn.uff", conn)
    put("free.uff", free)
    put("conn.h5", conn)
    put("free.h5", free)
    p["conn_b.uff"] = d / "conn_b.uff"
    write(conn, p["conn_b.uff"], format="uff58b")
    # grids
    put("free_61_lines.uff", two_mounts(n_lines=61)[1])
    put("free_every_other_line.uff", free.select_lines(np.arange(0, 60, 2)))
    put("free_shifted.uff", like(free, frequency=free.frequency + 2000.0))
    # DOFs and units
    put("free_other_dofs.uff", like(free, responses=("4Z+", "5Z+"), references=("4Z+", "5Z+")))
    put("free_3_and_5.uff", like(free, responses=("3Z+", "5Z+"), references=("3Z+", "5Z+")))
    put("free_in_lbf.h5", like(free, units=make_units("in", "lbf", "receptance")))
    accel = FRFData(free.frequency, free.values * -(free.omega**2)[:, None, None], free.responses,
                    free.references, "accelerance", make_units("mm/s^2", "N", "accelerance"))
    put("free_mm_per_s2.h5", accel)
    furlong = make_units("furlong", "N", "receptance")
    put("conn_furlong.uff", like(conn, units=furlong))
    put("free_furlong.uff", like(free, units=furlong))
    put("free_cubit.uff", like(free, units=make_units("cubit", "N", "receptance")))
    shutil.copy(p["conn.uff"], d / "conn_copy.uff")
    p["conn_copy.uff"] = d / "conn_copy.uff"
    put("conn_reordered.uff", like(conn, values=conn.values[:, ::-1, ::-1], responses=conn.responses[::-1],
                                   references=conn.references[::-1]))

    # HDF5 files with one thing wrong (made with h5py: structural damage only)
    def h5(name: str, edit: Callable[[h5py.File], None]) -> None:
        p[name] = d / name
        shutil.copy(p["conn.h5"], p[name])
        with h5py.File(p[name], "r+") as f:
            edit(f)

    def replace(name: str, data: object, **kw: object) -> Callable[[h5py.File], None]:
        def edit(f: h5py.File) -> None:
            del f[name]
            f.create_dataset(name, data=data, **kw)
        return edit

    def set_frf(fn: Callable[[np.ndarray], None]) -> Callable[[h5py.File], None]:
        def edit(f: h5py.File) -> None:
            a = f["frf"][()]
            fn(a)
            f["frf"][...] = a
        return edit

    h5("no_frf.h5", lambda f: f.__delitem__("frf"))
    h5("no_quantity.h5", lambda f: f.attrs.__delitem__("quantity"))
    h5("frf_wrong_shape.h5", replace("frf", np.zeros((60, 3, 2), complex)))
    h5("frequency_2d.h5", replace("frequency", np.zeros((60, 2))))
    h5("frequency_text.h5", replace("frequency", np.array(["x"] * 60, dtype=object), dtype=h5py.string_dtype()))
    h5("frequency_decreasing.h5", replace("frequency", np.linspace(800, 5, 60)))
    h5("frequency_huge.h5", replace("frequency", None, shape=(2**31,), dtype="f8"))  # 16 GB claimed, none stored
    h5("frf_inf.h5", set_frf(lambda a: a.__setitem__((7, 1, 1), np.inf)))
    h5("frf_partly_nan.h5", set_frf(lambda a: a.__setitem__((7, 0, 1), np.nan)))
    h5("coherence_above_1.h5", lambda f: f.create_dataset("coherence", data=np.full((60, 2, 2), 1.5)))
    h5("dof_names_bad.h5", replace("responses", np.array(["3Z+", "up"], dtype=object), dtype=h5py.string_dtype()))
    raw = p["conn.h5"].read_bytes()
    p["truncated.h5"] = d / "truncated.h5"
    p["truncated.h5"].write_bytes(raw[:len(raw) // 2])
    good = (BAD / "good.uff").read_text()
    p["abscissa_inf.uff"] = d / "abscissa_inf.uff"  # pyuff computes nan/inf from it and numpy warns on stderr
    p["abscissa_inf.uff"].write_text(good.replace("  5.00000e+00  1.59000e+02", "  5.00000e+00          inf", 1))
    # binary 58b with a garbled byte-ordering field: pyuff would decode the payload big-endian, silently
    raw = p["conn_b.uff"].read_bytes()
    p["byte_order_garbled.uff"] = d / "byte_order_garbled.uff"
    p["byte_order_garbled.uff"].write_bytes(raw.replace(b"    58b     1     2", b"    58b     x     2", 1))
    return p


# ---------------------------------------------------------------------- the table of cases
Args = Callable[[dict[str, Path]], tuple[list[object], object]]
"""files -> (CLI arguments after 'identify', the path the error line must name)."""


def reading(name: str, partner: str = "free.uff") -> Args:
    """The connected file is broken: it is named."""
    def args(files: dict[str, Path]) -> tuple[list[object], object]:
        path = BAD / name if (BAD / name).exists() else files[name]
        return [path, files[partner]], path
    return args


def with_free(name: str, *extra: str, named: str = "free") -> Args:
    """A good connected file with a problem free file (or options); ``named`` says which file the error names."""
    def args(files: dict[str, Path]) -> tuple[list[object], object]:
        free = files[name]
        return [files["conn.uff"], free, *extra], free if named == "free" else files["conn.uff"]
    return args


CASES: list[tuple[str, Args, tuple[str, ...]]] = [
    # files that are not what they claim
    ("empty", reading("empty.uff"), ("file is empty",)),
    ("text-not-uff", reading("not_uff.txt"), ("not a UFF58, HDF5 or MATLAB v7.3 file",)),
    ("random-bytes", reading("random_bytes.uff"), ("not a UFF58, HDF5 or MATLAB v7.3 file",)),
    ("unknown-format", reading("unknown_format.zip"), ("not a UFF58, HDF5 or MATLAB v7.3 file",)),
    # UFF damage
    ("truncated-inside-dataset", reading("truncated.uff"), ("ends inside dataset 3", "truncated")),
    ("no-final-delimiter", reading("no_final_delimiter.uff"), ("ends inside dataset 5", "closing '-1' line")),
    ("missing-delimiter", reading("missing_delimiter.uff"), ("line 7: text outside any dataset",)),
    ("non-numeric", reading("non_numeric.uff"), ("dataset 2 (58)", "line 20", "'5.0374O741925e-06' is not a number")),
    ("fortran-d-garbled", reading("fortran_d_garbled.uff"), ("line 20", "'5.03740741925D-0X' is not a number")),
    ("fewer-values", reading("fewer_values.uff"), ("dataset 2", "says 6 points, the data hold 4")),
    ("nan", reading("nan.uff"), ("dataset 2", "non-finite value (NaN) at point 1 of 6")),
    ("inf", reading("inf.uff"), ("dataset 2", "non-finite value (infinite) at point 1 of 6")),
    ("absurd-magnitude", reading("absurd_magnitude.uff"), ("FRF magnitude 5.04e+96", "not a physical FRF")),
    ("abscissa-step-inf", reading("abscissa_inf.uff"), ("dataset 2: abscissa (frequency) values are not all finite",)),
    ("58b-byte-order", reading("byte_order_garbled.uff"), ("(58b), type line: byte ordering is 'x'",)),
    # HDF5 damage (structural)
    ("mat-time-datatype", reading("time_datatype.mat", "free.h5"),
     ("variable 'units' has a datatype frfid cannot read safely (type class time)",)),
    ("h5-truncated", reading("truncated.h5", "free.h5"), ("not a readable HDF5 file (truncated: the file has",
                                                         "its HDF5 superblock says")),
    ("h5-missing-dataset", reading("no_frf.h5", "free.h5"), ("without the 'frf' dataset", "the file has: frequency")),
    ("h5-missing-attribute", reading("no_quantity.h5", "free.h5"), ("without the root attribute 'quantity'",)),
    ("h5-wrong-shape", reading("frf_wrong_shape.h5", "free.h5"), ("has shape [60, 3, 2]", "call for [60, 2, 2]")),
    ("h5-frequency-2d", reading("frequency_2d.h5", "free.h5"), ("'/frequency' has shape [60, 2]",)),
    ("h5-frequency-text", reading("frequency_text.h5", "free.h5"), ("'/frequency' holds text",)),
    ("h5-frequency-decreasing", reading("frequency_decreasing.h5", "free.h5"), ("not strictly increasing",)),
    ("h5-huge-dataspace", reading("frequency_huge.h5", "free.h5"),
     ("'/frequency' claims (2147483648,) elements (17179869184 bytes), far more than the file could hold",)),
    ("h5-inf", reading("frf_inf.h5", "free.h5"), ("1 infinite value(s)", "[7, 1, 1]")),
    ("h5-partly-nan", reading("frf_partly_nan.h5", "free.h5"), ("3Z+/9Z+ is NaN on 1 of 60 lines only",)),
    ("h5-coherence-above-1", reading("coherence_above_1.h5", "free.h5"), ("coherence outside [0, 1]",)),
    ("h5-bad-dof-name", reading("dof_names_bad.h5", "free.h5"), ("entry 2, 'up', is not a DOF name",)),
    # the two states do not fit together
    ("grids-differ", with_free("free_61_lines.uff", named="conn"),
     ("frequency grid differs from", "61 lines", "they share only 2 line(s), too few")),
    ("grids-share-half", with_free("free_every_other_line.uff", named="conn"),
     ("frequency grid differs from", "use --common-lines to keep the 30 lines both share")),
    ("common-lines-none-shared", with_free("free_shifted.uff", "--common-lines", named="conn"),
     ("--common-lines: only 0 frequency line(s) are shared",)),
    ("no-common-dof", with_free("free_other_dofs.uff", named="conn"), ("no DOF is measured in both states",)),
    ("ground-not-measured", with_free("free.uff", "--ground", "77Z+", named="conn"),
     ("connection 77Z+: DOF 77Z+ is not measured in the connected state",)),
    ("pair-not-measured-free", with_free("free_3_and_5.uff", "--pair", "3Z+:9Z+"),
     ("connection 3Z+:9Z+: DOF 9Z+ is not measured in the free state",)),
    ("unrecognised-with-known-units", with_free("free_furlong.uff"),
     ("units furlong over N are not recognised", "cannot be combined with")),
    ("two-unrecognised-units", lambda f: ([f["conn_furlong.uff"], f["free_cubit.uff"]], f["free_cubit.uff"]),
     ("units cubit over N are not recognised and differ from those of",)),
    ("band-leaves-no-line", with_free("free.uff", "--band", "2000:3000", named="conn"),
     ("band 2000–3000 Hz leaves no frequency line", "the data cover 5–800")),
    ("free-same-as-connected", with_free("conn_copy.uff"), ("holds the same FRFs as the connected file",)),
    ("free-same-as-connected-reordered", with_free("conn_reordered.uff"),
     ("holds the same FRFs as the connected file",)),
]

SUBPROCESS = {"empty", "truncated-inside-dataset", "non-numeric", "nan", "h5-wrong-shape", "grids-differ",
              "unrecognised-with-known-units", "58b-byte-order", "abscissa-step-inf"}


@pytest.mark.parametrize(("build", "expected"), [pytest.param(b, e, id=i) for i, b, e in CASES])
def test_bad_input_cli(files: dict[str, Path], targets, build: Args, expected: tuple[str, ...]) -> None:
    new, existing, untouched = targets
    args, named = build(files)
    out = run_cli("identify", *args, "-o", new, "--csv", existing)
    assert_one_error_line(out, named, *expected)
    untouched()


@pytest.mark.parametrize(("build", "expected"), [pytest.param(b, e, id=i) for i, b, e in CASES if i in SUBPROCESS])
def test_bad_input_real_process(files: dict[str, Path], targets, build: Args, expected: tuple[str, ...]) -> None:
    new, existing, untouched = targets
    args, named = build(files)
    out = run_cli("identify", *args, "-o", new, "--csv", existing, real_process=True)
    assert_one_error_line(out, named, *expected)
    untouched()


def test_every_listed_subprocess_case_exists() -> None:
    assert SUBPROCESS <= {i for i, _, _ in CASES}


@pytest.mark.parametrize("name", ["truncated.uff", "nan.uff", "random_bytes.uff"])
def test_info_and_convert_refuse_too(tmp_path: Path, name: str) -> None:
    path = BAD / name
    assert_one_error_line(run_cli("info", path), path)
    assert_one_error_line(run_cli("info", "--json", path), path)
    target = tmp_path / "converted.h5"
    assert_one_error_line(run_cli("convert", path, target), path)
    assert not target.exists() and list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------- vendor files: real, but no FRF
VENDOR_NO_FRF = [
    ("Sample_UFF58_ascii.uff", "1 dataset 58 of function type 1 (time response)"),
    ("Sample_UFF58b_bin.uff", "1 dataset 58 of function type 1 (time response)"),
    ("binary8byte.uff", "1 dataset 58 of function type 1 (time response)"),
    ("dataset_milestone_in_header.uff", "function type 1 (time response)"),
    ("time-history-not-all-columns-filled.uff", "function type 1 (time response)"),
    ("sample_dataset58_psd.uff", "function type 9 (power spectral density)"),
    ("testlab_161_164_18_15_82.uff", "no dataset 58: the file holds datasets 151, 164, 18, 15, 82 ×3"),
]


@pytest.mark.parametrize(("name", "what"), VENDOR_NO_FRF)
def test_vendor_files_without_frf(files: dict[str, Path], targets, name: str, what: str) -> None:
    path = VENDOR / name
    new, existing, untouched = targets
    out = run_cli("identify", path, files["free.uff"], "-o", new, "--csv", existing)
    line = assert_one_error_line(out, path, what)
    if "no dataset 58" not in what:
        assert "no FRF (dataset 58, function type 4)" in line
    untouched()
    assert_one_error_line(run_cli("info", path), path, what)


def test_vendor_psd_in_a_real_process(files: dict[str, Path], targets) -> None:
    path = VENDOR / "sample_dataset58_psd.uff"
    new, existing, untouched = targets
    out = run_cli("identify", path, files["free.uff"], "-o", new, "--csv", existing, real_process=True)
    assert_one_error_line(out, path, "no FRF", "power spectral density")
    untouched()


# ---------------------------------------------------------------------- what is not an error, and says so
def report(*args: object) -> dict:
    out = run_cli("identify", *args, "--format", "json")
    assert out.code == 0, out.stderr
    return json.loads(out.stdout)


def stiffness(rep: dict) -> dict[str, float]:
    return {c["name"]: c["stiffness"]["value"] for c in rep["connections"]}


def test_fortran_d_exponents_are_numbers_not_errors() -> None:
    good, d = read(BAD / "good.uff"), read(BAD / "fortran_d.uff")
    np.testing.assert_array_equal(d.values, good.values)
    assert any("Fortran 'D' exponents" in n for n in d.notices)
    a = report(BAD / "good.uff", BAD / "good_free.uff")
    b = report(BAD / "fortran_d.uff", BAD / "good_free.uff")
    assert stiffness(a) == stiffness(b)
    assert any("Fortran 'D' exponents" in n for n in b["notices"])


def test_common_lines_on_request_with_a_notice(files: dict[str, Path]) -> None:
    rep = report(files["conn.uff"], files["free_every_other_line.uff"], "--common-lines")
    assert rep["lines"]["total"] == 30
    assert any("using the 30 frequency lines common to both states" in n for n in rep["notices"])
    for name, k in stiffness(rep).items():
        assert k == pytest.approx(TRUTH[name][0], rel=0.05)


def test_known_unit_systems_combine_to_the_same_numbers(files: dict[str, Path]) -> None:
    si = report(files["conn.h5"], files["free.h5"])
    for other in ("free_in_lbf.h5", "free_mm_per_s2.h5"):
        mixed = report(files["conn.h5"], files[other])
        assert mixed["units"]["stiffness"] == "N/m"
        for name, k in stiffness(si).items():
            assert stiffness(mixed)[name] == pytest.approx(k, rel=1e-9)
        notice = [n for n in mixed["notices"] if n.startswith("the files use different units")]
        assert len(notice) == 1 and other in notice[0] and "converted to SI" in notice[0]
    assert not any(n.startswith("the files use different units") for n in si["notices"])


def test_same_unrecognised_units_give_numbers_labelled_as_such(files: dict[str, Path]) -> None:
    si = report(files["conn.uff"], files["free.uff"])
    rep = report(files["conn_furlong.uff"], files["free_furlong.uff"])
    assert rep["units"]["stiffness"] == "unrecognised file force/length"  # never "N/m": that would be a lie
    assert rep["units"]["damping"] == "unrecognised file force s/length"
    assert stiffness(rep) == pytest.approx(stiffness(si), rel=1e-9)  # the same numbers: the files' own
    assert any("units not recognised (furlong over N) in every file" in n for n in rep["notices"])
    assert report(files["conn_furlong.uff"], files["free_furlong.uff"], "--units", "file")["units"] == rep["units"]


# ---------------------------------------------------------------------- output targets refused up front
def test_output_targets_that_cannot_be_written(files: dict[str, Path], tmp_path: Path) -> None:
    good = [files["conn.uff"], files["free.uff"]]
    missing = tmp_path / "no-such-folder" / "r.json"
    assert_one_error_line(run_cli("identify", *good, "-o", missing), missing, "output folder does not exist")
    assert_one_error_line(run_cli("identify", *good, "--csv", tmp_path), tmp_path, "is a folder")
    conn_copy = tmp_path / "conn.uff"
    shutil.copy(files["conn.uff"], conn_copy)
    before = conn_copy.read_bytes()
    out = run_cli("identify", conn_copy, files["free.uff"], "-o", conn_copy)
    assert_one_error_line(out, conn_copy, "is an input file")
    assert conn_copy.read_bytes() == before
    twice = tmp_path / "r.csv"
    assert_one_error_line(run_cli("identify", *good, "--csv", twice, "--summary-csv", twice), twice,
                          "given as two outputs")
    gif = tmp_path / "p.gif"
    assert_one_error_line(run_cli("identify", *good, "--plot", gif), gif, "plot format must be .png, .svg or .pdf")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["conn.uff"]


# ---------------------------------------------------------------------- batch: bad datasets in order, others go on
def test_batch_reports_each_bad_dataset_in_order_and_goes_on(files: dict[str, Path], tmp_path: Path) -> None:
    c, f = files["conn.uff"], files["free.uff"]
    rows = [
        (c, f, None),
        (BAD / "truncated.uff", f, ("truncated.uff", "ends inside dataset 3")),
        (c, f, None),
        (files["frf_wrong_shape.h5"], files["free.h5"], ("frf_wrong_shape.h5", "has shape [60, 3, 2]")),
        (c, files["free_61_lines.uff"], (str(c), "frequency grid differs")),
        (c, files["free_furlong.uff"], ("free_furlong.uff", "not recognised")),
        (BAD / "empty.uff", f, ("empty.uff", "file is empty")),
        (c, f, None),
    ]
    manifest = tmp_path / "manifest.txt"
    manifest.write_text("".join(f"{a} {b}\n" for a, b, _ in rows))
    one, two = run_cli("batch", manifest), run_cli("batch", manifest, "--jobs", "2")
    assert one.code == two.code == 2
    assert one.stdout == two.stdout  # byte-identical whatever the number of processes
    assert "Traceback" not in one.stderr + two.stderr
    lines = [json.loads(ln) for ln in one.stdout.splitlines()]
    assert len(lines) == len(rows)
    for n, (line, (a, b, expected)) in enumerate(zip(lines, rows, strict=True), start=1):
        if expected is None:
            assert line["schema"] == "frfid.report/2" and "error" not in line
            assert line["inputs"]["connected"]["path"] == str(a) and line["inputs"]["line"] == n
            assert stiffness(line) == pytest.approx({k: v[0] for k, v in TRUTH.items()}, rel=0.05)
        else:
            assert set(line) == {"inputs", "error"}
            # one shape with the success records: {"path": ...} objects, and the manifest line
            assert line["inputs"] == {"connected": {"path": str(a)}, "free": [{"path": str(b)}], "line": n}
            assert "\n" not in line["error"] and all(e in line["error"] for e in expected), line["error"]


def test_no_test_file_is_left_unused() -> None:
    """Every file in tests/data/bad is used by a case (or is a good partner / the generator / the README)."""
    used = {"good.uff", "good_free.uff", "fortran_d.uff", "make_bad_files.py", "README.md"}
    listed = set()
    for _, build, _ in CASES:
        if build.__closure__:
            for cell in build.__closure__:
                if isinstance(cell.cell_contents, str):
                    listed.add(cell.cell_contents)
    assert {p.name for p in BAD.iterdir() if p.is_file()} - used <= listed
    assert os.path.getsize(BAD / "good.uff") < 10_000
