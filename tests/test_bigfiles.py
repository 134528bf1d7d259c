"""Issue 26: header-only description, reading only the DOFs a run uses, and damage outside them still reported.

The truths here are the full read itself (every value parsed, then selected): the header scan and the selective
read must give the very same description and arrays, and a damaged dataset the very same error.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from frfid.describe import describe
from frfid.errors import InputError
from frfid.io import read, read_header, write

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = sorted((ROOT / "sample_data").glob("*.uff")) + sorted((ROOT / "sample_data").glob("*.h5"))
VENDOR = sorted((ROOT / "tests" / "data" / "vendor-uff").glob("*.uff"))
BAD = sorted((ROOT / "tests" / "data" / "bad").glob("*.uff"))
VALUE_ONLY = {"absurd_magnitude.uff"}
"""Damage only the values show (a magnitude no structure has): the header scan does not see it, by design."""


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or abs(a - b) <= 1e-12 * max(abs(a), abs(b))
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


@pytest.mark.parametrize("path", SAMPLES + VENDOR + BAD, ids=lambda p: p.name)
def test_header_only_description_equals_the_full_one(path: Path) -> None:
    if path.name in VALUE_ONLY:
        pytest.skip("value-only damage")
    try:
        full = describe(read(path), quality=False)
    except InputError as exc:
        with pytest.raises(InputError) as info:
            read_header(path)
        assert str(info.value) == str(exc)  # the same one-line error: the damage is found without the values
        return
    header = read_header(path)
    assert header.metadata == read(path).metadata
    head = describe(header)
    assert head.keys() == full.keys()
    for key in full:
        assert _same(head[key], full[key]), key
    assert head["quality"] is None and head["dofs"]


def test_value_only_damage_is_found_by_the_full_read() -> None:
    path = ROOT / "tests" / "data" / "bad" / "absurd_magnitude.uff"
    read_header(path)
    with pytest.raises(InputError, match="not a physical FRF"):
        read(path)


def test_header_keeps_each_datasets_id_lines() -> None:
    head = read_header(ROOT / "sample_data" / "mounts_conn.uff")
    assert len(head.datasets) == 32  # 16 FRFs and 16 coherences
    first = head.datasets[0]
    assert first["number"] >= 1 and first["function_type"] in (4, 6) and len(first["id_lines"]) == 5


def _assert_same_data(a, b) -> None:
    assert a.responses == b.responses and a.references == b.references
    np.testing.assert_array_equal(a.frequency, b.frequency)
    np.testing.assert_array_equal(a.values, b.values)
    if a.coherence is None:
        assert b.coherence is None
    else:
        np.testing.assert_array_equal(a.coherence, b.coherence)
    assert (a.quantity, a.units, a.notices, a.averages, a.function_types, a.metadata) == \
        (b.quantity, b.units, b.notices, b.averages, b.function_types, b.metadata)


@pytest.mark.parametrize("fmt", ["uff58", "uff58b", "hdf5"])
@pytest.mark.parametrize("dofs", [["3Z+", "19Z+"], ["9Z+"], ["19Z+", "3Z+", "15Z+"]])
def test_selective_read_equals_full_read_then_select(tmp_path: Path, fmt: str, dofs: list[str]) -> None:
    source = read(ROOT / "sample_data" / "mounts_conn.uff")
    path = tmp_path / ("f.h5" if fmt == "hdf5" else "f.uff")
    write(source, path, format=fmt)
    full = read(path)
    _assert_same_data(read(path, dofs=dofs), full.select_dofs(dofs))
    assert full.select_dofs(dofs).values.shape[1:] == (len(dofs), len(dofs))


def test_selective_read_of_a_rectangular_file_keeps_the_file_order(tmp_path: Path) -> None:
    """Responses where a selected DOF first appears with an unselected reference keep the full read's order."""
    full = read(ROOT / "sample_data" / "bushing_conn.uff")
    pick = [full.dofs[k].name for k in (20, 3, 0, 11, 30)]
    _assert_same_data(read(ROOT / "sample_data" / "bushing_conn.uff", dofs=pick), full.select_dofs(pick))


def _damage(text: str, number: int, how: str) -> str:
    """Dataset ``number`` (1-based) of a universal file with one data line garbled or dropped."""
    parts = text.split("    -1\n")
    # parts: '', body1, '', body2, ... (each dataset between an opening and a closing delimiter)
    body = parts[2 * number - 1].split("\n")
    line = 14  # the second data line (13 header lines after the type line's split)
    if how == "nan":
        body[line] = body[line][:20].replace(body[line][1:20], "                NaN") + body[line][20:]
    else:
        del body[line]
    parts[2 * number - 1] = "\n".join(body)
    return "    -1\n".join(parts)


@pytest.mark.parametrize("how", ["nan", "drop"])
def test_damage_outside_the_selection_is_still_reported(tmp_path: Path, how: str) -> None:
    src = ROOT / "sample_data" / "mounts_conn.uff"
    full = read(src)
    text = src.read_text()
    # the dataset of the pair 15Z+/9Z+ (outside the selection 3Z+, 19Z+)
    head = read_header(src)
    number = next(d["number"] for d in head.datasets if (d["response"], d["reference"], d["function_type"])
                  == ("15Z+", "9Z+", 4))
    bad = tmp_path / "bad.uff"
    bad.write_text(_damage(text, number, how))
    with pytest.raises(InputError) as whole:
        read(bad)
    assert f"dataset {number}" in str(whole.value)
    for reader in (lambda: read(bad, dofs=["3Z+", "19Z+"]), lambda: read_header(bad)):
        with pytest.raises(InputError) as selective:
            reader()
        assert str(selective.value) == str(whole.value)
    assert read(src, dofs=["3Z+", "19Z+"]).values.shape == (full.n_lines, 2, 2)


def test_a_selection_the_file_does_not_hold_is_refused() -> None:
    with pytest.raises(InputError, match="none of the DOFs selected"):
        read(ROOT / "sample_data" / "mounts_conn.uff", dofs=["77Z+"])


def test_identify_on_selected_dofs_equals_identify_on_files_holding_only_them(tmp_path: Path) -> None:
    """--only-dofs 3Z+,19Z+ on the 4-DOF mounts files = the run on files written with only those DOFs (truth: the
    sample's k = 2e5 and 5e5 N/m within the run's own intervals, and bit-identical numbers both ways)."""
    from frfid.pipeline import IdentifyOptions, identify_files

    conn, free = ROOT / "sample_data" / "mounts_conn.uff", ROOT / "sample_data" / "mounts_free.uff"
    pick = ("3Z+", "19Z+")
    small = []
    for p in (conn, free):
        target = tmp_path / p.name
        write(read(p).select_dofs(pick), target)
        small.append(target)
    a = identify_files(conn, [free], IdentifyOptions(only_dofs=pick, ground=pick))
    b = identify_files(small[0], small[1:], IdentifyOptions(ground=pick))
    got = [[c[p]["value"], *c[p]["ci"]] for c in a.report["connections"] for p in ("stiffness", "damping")]
    want = [[c[p]["value"], *c[p]["ci"]] for c in b.report["connections"] for p in ("stiffness", "damping")]
    assert np.allclose(got, want, rtol=1e-8, atol=0)  # the small files hold the values to 12 digits
    for (k, lo, hi), truth in zip(got[::2], (2e5, 5e5), strict=True):
        assert lo < truth < hi or abs(k - truth) < 0.01 * truth
    assert a.report["settings"]["only_dofs"] == list(pick)


def test_info_reads_values_only_with_quality() -> None:
    from frfid.cli import main

    path = str(ROOT / "sample_data" / "mounts_conn.uff")
    plain = json.loads(CliRunner().invoke(main, ["info", "--json", path]).stdout)
    full = json.loads(CliRunner().invoke(main, ["info", "--json", "--quality", path]).stdout)
    assert plain["quality"] is None and full["quality"]["matrix"]["complete"]
    assert {k: v for k, v in plain.items() if k != "quality"} == {k: v for k, v in full.items() if k != "quality"}
    text = CliRunner().invoke(main, ["info", path]).stdout
    assert "values not read (header scan); --quality reads them" in text


def test_sharded_batch_outputs_merged_by_manifest_line_equal_one_run(tmp_path: Path, monkeypatch) -> None:
    """The recipe of docs/performance.md: `--shard I/N` parts (a Slurm array, a CI matrix, GNU parallel) merged by
    each report's `inputs.line` are the unsharded run, line for line."""
    from frfid.cli import main

    monkeypatch.chdir(ROOT)
    manifest = tmp_path / "m.txt"
    manifest.write_text("sample_data/paper_conn.uff sample_data/paper_free.uff --units file\n# a comment\n"
                        "sample_data/paper_noisy_conn.uff sample_data/paper_noisy_free.uff\n"
                        "sample_data/paper_conn.uff sample_data/paper_noisy_free.uff --band 20:900\n")
    whole = CliRunner().invoke(main, ["batch", str(manifest)]).stdout.splitlines()
    parts = [CliRunner().invoke(main, ["batch", str(manifest), "--shard", f"{i}/3"]).stdout.splitlines()
             for i in (1, 2, 3)]
    assert [len(p) for p in parts] == [1, 1, 1] and len(whole) == 3
    merged = sorted((line for p in reversed(parts) for line in p), key=lambda t: json.loads(t)["inputs"]["line"])
    assert merged == whole
    assert [json.loads(t)["inputs"]["line"] for t in whole] == [1, 3, 4]


def _random_uff(path: Path, n_lines: int, f_max: float, n_dofs: int, seed: int) -> Path:
    """A receptance file of random FRFs, ``n_dofs`` × ``n_dofs`` over ``n_lines`` lines from 1 Hz to ``f_max``."""
    from frfid.frf import FRFData

    f = np.linspace(1.0, f_max, n_lines)
    rng = np.random.default_rng(seed)
    shape = (n_lines, n_dofs, n_dofs)
    v = 1e-6 * (rng.standard_normal(shape) + 1j * rng.standard_normal(shape))
    dofs = [f"{i + 1}Z+" for i in range(n_dofs)]
    write(FRFData(f, v, dofs, dofs), path)
    return path


@pytest.fixture(scope="module")
def long_uff(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2 x 2 receptance file of 9,000 lines: datasets of ~365 kB, which the scan jumps over (jump.JUMP_MIN)."""
    return _random_uff(tmp_path_factory.mktemp("long") / "long.uff", 9000, 900.0, 2, 7)


@pytest.fixture(scope="module")
def small_uff(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3 x 3 receptance file of 300 lines: datasets of ~12 kB, which the scan checks many at a time."""
    return _random_uff(tmp_path_factory.mktemp("small") / "small.uff", 300, 300.0, 3, 8)


def _general_search(monkeypatch: pytest.MonkeyPatch) -> None:
    import frfid.io.uff.jump as jump

    monkeypatch.setattr(jump, "ENABLED", False)  # no dataset jumped over: the whole-file search


def test_the_jump_finds_what_the_general_search_finds(long_uff: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import mmap

    from frfid.io.uff import jump, scan

    with long_uff.open("rb") as fh:
        raw = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        found = jump.jump_delimiters(raw, scan._region_search)
        assert found is not None and len(found[1]) == 4  # every dataset jumped over, its data checked
        assert found[0] == [p for p in scan._minus_ones(raw) if raw[p - 4:p] == b"    "]
    jumped = read(long_uff)
    _general_search(monkeypatch)
    _assert_same_data(jumped, read(long_uff))


def _garble(path: Path, target: Path, how: str) -> None:
    text = path.read_bytes()
    second = text.index(b"    -1\n    58", text.index(b"    58") + 10)  # dataset 3 (after the 164 and one 58)
    line = text.index(b"\n", text.index(b"\n", second) + 2000) + 1  # a data line well inside it
    end = text.index(b"\n", line) + 1
    if how == "nan":
        new = text[:line] + b"                 NaN" + text[line + 20:]
    elif how == "drop":
        new = text[:line] + text[end:]
    else:  # a non-standard '-1' line in the middle of the data
        new = text[:line] + b"  -1\n" + text[line:]
    target.write_bytes(new)


def test_the_jump_checks_small_datasets_as_the_general_search_does(small_uff: Path,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    import mmap

    from frfid.io.uff import jump, scan

    with small_uff.open("rb") as fh:
        raw = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        found = jump.jump_delimiters(raw, scan._region_search)
        assert found is not None and len(found[1]) == 9  # every dataset's data lines checked, many at a time
        assert found[0] == [p for p in scan._minus_ones(raw) if raw[p - 4:p] == b"    "]
        assert len(found[2]) == 9  # and its header lines split once
    jumped = read(small_uff)
    _general_search(monkeypatch)
    _assert_same_data(jumped, read(small_uff))


def _reformat(text: bytes, number: int, digits: int) -> bytes:
    """Dataset ``number`` (1-based, in file order) with every E20.12 field written with ``digits`` fraction
    digits instead, in the same 20 columns."""
    parts = text.split(b"    -1\n")
    lines = parts[2 * number - 1].split(b"\n")
    for i in range(12, len(lines)):
        fields = [lines[i][k:k + 20] for k in range(0, len(lines[i]), 20)]
        lines[i] = b"".join(f"{float(x):20.{digits}e}".encode() for x in fields if x.strip())
    parts[2 * number - 1] = b"\n".join(lines)
    return b"    -1\n".join(parts)


def test_datasets_that_pass_alone_but_not_side_by_side_are_checked_one_by_one(small_uff: Path, tmp_path: Path,
                                                                               monkeypatch: pytest.MonkeyPatch
                                                                               ) -> None:
    """Two precisions in one file (a file merged from two writers): the decimal points of datasets 2 and 3 are
    in different columns, so their columns' byte ranges taken together are in no E form; each alone is."""
    import mmap

    from frfid.io.uff import jump, scan

    mixed = tmp_path / "mixed.uff"
    mixed.write_bytes(_reformat(small_uff.read_bytes(), 3, 10))
    with mixed.open("rb") as fh:
        raw = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        found = jump.jump_delimiters(raw, scan._region_search)
        assert found is not None and len(found[1]) == 9
    got = read(mixed)
    assert not np.array_equal(got.values, read(small_uff).values)  # dataset 3 was rounded: the file differs
    np.testing.assert_allclose(got.values, read(small_uff).values, rtol=1e-9)
    _general_search(monkeypatch)
    _assert_same_data(got, read(mixed))


def test_runs_of_equally_laid_out_datasets_are_taken_as_the_jump_takes_each(tmp_path: Path,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """The datasets after a short one that repeat its layout are found with numpy (samelayout.follow_run): the
    same delimiters, header lines and checked spans as one at a time, also where a run breaks and starts again
    (an ID line with a '-1', one of another length) and where a last data line holds a '-1'."""
    import mmap

    from frfid.io.uff import jump, samelayout, scan

    path = _random_uff(tmp_path / "many.uff", 301, 300.0, 4, 9)  # 16 datasets with a short last line
    parts = path.read_bytes().split(b"    -1\n")
    for number, edit in ((5, "minus-one id"), (9, "short id"), (12, "minus-one last")):
        lines = parts[2 * number - 1].split(b"\n")
        if edit == "minus-one id":
            lines[2] = b"run 3, gain -1 dB".ljust(80)
        elif edit == "short id":
            lines[3] = b"NONE"
        else:
            lines[-2] = b"-1.00000000000e+00".rjust(20) + lines[-2][20:]
        parts[2 * number - 1] = b"\n".join(lines)
    path.write_bytes(b"    -1\n".join(parts))
    odd = []  # inside a run, a line pyuff or the line rule takes for a delimiter: its last data line, an ID line
    for number, at, line in ((14, -2, b"    -1"), (7, 2, b"ends like a delimiter".ljust(74) + b"    -1"),
                             (12, -2, b"NaN".rjust(20)), (4, 3, b"NONE".ljust(40) + b"\n" + b" " * 39)):
        lines = parts[2 * number - 1].split(b"\n")
        edited = [*lines[:at], line.ljust(len(lines[at])), *lines[at + 1:]]
        odd.append(tmp_path / f"odd{number}.uff")
        odd[-1].write_bytes(b"    -1\n".join([*parts[:2 * number - 1], b"\n".join(edited), *parts[2 * number:]]))
    taken = []
    original = samelayout.follow_run
    monkeypatch.setattr(samelayout, "follow_run", lambda raw, t: taken.append(len((r := original(raw, t))[0])) or r)
    with path.open("rb") as fh:
        raw = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        found = jump.jump_delimiters(raw, scan._region_search)
        assert found is not None and len(found[1]) == 16 and len(found[2]) == 16
        assert found[0] == [p for p in scan._minus_ones(raw) if raw[p - 4:p] == b"    "]
        monkeypatch.setattr(samelayout, "follow_run", lambda raw, t: (np.zeros(0, dtype=np.int64),) * 3)
        one_by_one = jump.jump_delimiters(raw, scan._region_search)
        assert one_by_one is not None and one_by_one[1] == found[1]
        assert {k: v[1] for k, v in one_by_one[2].items()} == {k: v[1] for k, v in found[2].items()}
        assert all(one_by_one[2][k][0] == found[2][k][0] for k in found[2])
    # the 58s after the units: 3-8 after 2; 9 (its ID line shorter) one by one, without a look (six taken, fewer
    # than jump.RUN_WORTH: the next look waits a dataset); 11-17 after 10
    assert taken == [6, 7]
    monkeypatch.setattr(samelayout, "follow_run", original)
    jumped = read(path)
    outcomes = [_outcome(bad, dofs) for bad in odd for dofs in (None, ["1Z+"])]  # whole; the edit left unread
    assert all(isinstance(x, str) for x in outcomes[:6])
    _general_search(monkeypatch)
    _assert_same_data(jumped, read(path))
    for got, expected in zip(outcomes, [_outcome(bad, dofs) for bad in odd for dofs in (None, ["1Z+"])],
                             strict=True):
        if isinstance(expected, str):
            assert got == expected
        else:
            assert not isinstance(got, str)
            _assert_same_data(got, expected)


def test_alternating_layouts_are_taken_as_rows_of_two(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """FRF and coherence datasets in turn (frfid's own writer): no dataset repeats the layout of the one before,
    but each pair repeats the pair before it. The runs are taken as rows of two datasets, with the delimiters,
    headers and checked spans of one at a time, also where a run breaks (a coherence dataset's shorter ID line)
    and where an ID line holds a '-1'; damage inside a run (a NaN, a pyuff delimiter in an ID line) gives the
    general search's outcome, whole and selective."""
    import mmap

    from frfid.frf import FRFData
    from frfid.io.uff import jump, samelayout, scan

    n, f = 6, np.linspace(1.0, 300.0, 301)
    rng = np.random.default_rng(3)
    H = 1e-6 * (rng.standard_normal((301, n, n)) + 1j * rng.standard_normal((301, n, n)))
    path = tmp_path / "alternating.uff"
    names = [f"{i + 1}Z+" for i in range(n)]
    write(FRFData(f, H, names, names, coherence=rng.uniform(0.5, 1.0, H.shape)), path)
    parts = path.read_bytes().split(b"    -1\n")  # dataset number d (file order, the units first) is part 2d - 1

    def edited(edits: list[tuple[int, int, bytes, bool]]) -> bytes:
        out = list(parts)
        for number, at, line, pad in edits:
            lines = out[2 * number - 1].split(b"\n")
            lines[at] = line.ljust(len(lines[at])) if pad else line
            out[2 * number - 1] = b"\n".join(lines)
        return b"    -1\n".join(out)

    # an FRF's ID line with a '-1'; a coherence dataset's ID line shorter (the run breaks there)
    path.write_bytes(edited([(9, 2, b"run 3, gain -1 dB", True), (31, 3, b"NONE", False)]))
    looks = []
    original = samelayout.follow_run
    monkeypatch.setattr(samelayout, "follow_run",
                        lambda raw, t: looks.append((len(t), len((r := original(raw, t))[0]))) or r)
    with path.open("rb") as fh:
        raw = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        found = jump.jump_delimiters(raw, scan._region_search)
        assert found is not None and len(found[1]) == 2 * n * n and len(found[2]) == 2 * n * n
        assert found[0] == [p for p in scan._minus_ones(raw) if raw[p - 4:p] == b"    "]
        monkeypatch.setattr(samelayout, "follow_run", lambda raw, t: (np.zeros(0, dtype=np.int64),) * 3)
        one_by_one = jump.jump_delimiters(raw, scan._region_search)
        assert one_by_one is not None and one_by_one[1] == found[1] and one_by_one[3] == found[3]
        assert {k: v for k, v in one_by_one[2].items()} == found[2]
    # (templates, rows): the first FRF and the pair (coherence 1, FRF 2) find nothing one by one; the pair takes
    # datasets 5-30 as 13 rows of two; 31 (shorter ID line) breaks it; from 33 on, 20 rows again
    assert looks == [(1, 0), (1, 0), (2, 13), (1, 0), (1, 0), (2, 20)]
    monkeypatch.setattr(samelayout, "follow_run", original)
    jumped = read(path)
    bad = []
    for number, at, line in ((21, -2, b"NaN".rjust(20)), (14, 2, b"ends like a delimiter".ljust(74) + b"    -1")):
        bad.append(tmp_path / f"bad{number}.uff")
        bad[-1].write_bytes(edited([(number, at, line, True)]))
    outcomes = [_outcome(b, dofs) for b in bad for dofs in (None, ["1Z+"])]
    assert all(isinstance(x, str) for x in outcomes)
    _general_search(monkeypatch)
    _assert_same_data(jumped, read(path))
    assert outcomes == [_outcome(b, dofs) for b in bad for dofs in (None, ["1Z+"])]


def _outcome(path: Path, dofs: list[str] | None) -> object:
    """What reading ``path`` gives: the data, or the error's message."""
    try:
        return read(path, dofs=dofs)
    except InputError as exc:
        return str(exc)


@pytest.mark.parametrize("line", [b"run 3, gain -1 dB", b"ends like a delimiter    -1"])
def test_a_header_line_holding_minus_one_is_searched_as_before(small_uff: Path, tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch,
                                                               line: bytes) -> None:
    """An ID line with a '-1' is not jumped over: the general search decides (a harmless one passes, one that
    pyuff would take for a delimiter gives the general search's error)."""
    text = small_uff.read_bytes()
    at = text.index(b"\n", text.index(b"    58", text.index(b"    58") + 10)) + 1  # dataset 3's ID line 1
    odd = tmp_path / "odd.uff"
    odd.write_bytes(text[:at] + line.ljust(80) .rstrip() + text[text.index(b"\n", at):])
    try:
        expected: object = read(odd)
    except InputError as exc:
        expected = str(exc)
    _general_search(monkeypatch)
    try:
        general: object = read(odd)
    except InputError as exc:
        general = str(exc)
    if isinstance(expected, str):
        assert expected == general and b"    -1" in line
    else:
        assert not isinstance(general, str) and b"    -1" not in line
        _assert_same_data(expected, general)  # type: ignore[arg-type]


@pytest.mark.parametrize("size", ["long", "small"])
@pytest.mark.parametrize("how", ["nan", "drop", "odd-delimiter"])
def test_damage_inside_a_jumped_dataset_gives_the_general_searchs_error(long_uff: Path, small_uff: Path,
                                                                       tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch,
                                                                       how: str, size: str) -> None:
    bad = tmp_path / "bad.uff"
    _garble(long_uff if size == "long" else small_uff, bad, how)
    messages = []
    for reader in (lambda: read(bad), lambda: read_header(bad), lambda: read(bad, dofs=["2Z+"])):
        with pytest.raises(InputError) as info:
            reader()
        messages.append(str(info.value))
    _general_search(monkeypatch)
    with pytest.raises(InputError) as general:
        read(bad)
    assert messages == [str(general.value)] * 3
    assert "dataset" in messages[0] or "line" in messages[0]


def test_input_digests_computed_in_the_background_are_the_files_sha256(tmp_path: Path) -> None:
    import hashlib

    from frfid.digests import Digests

    a, b = tmp_path / "a.bin", tmp_path / "b.bin"
    a.write_bytes(bytes(range(256)) * 9000)  # over two of the thread's blocks
    b.write_bytes(b"free state")
    with Digests([a, b, a]) as digests:
        assert digests.get(b) == hashlib.sha256(b"free state").hexdigest()
        assert digests.get(str(a)) == hashlib.sha256(a.read_bytes()).hexdigest()
    missing = tmp_path / "gone.uff"
    with Digests([missing]) as digests, pytest.raises(OSError):
        digests.get(missing)  # asked again in the caller, which says what is wrong


def _generic_h5(path: Path, H: np.ndarray, f: np.ndarray, names: list[str], lines_last: bool,
                coherence: np.ndarray | None) -> Path:
    import h5py

    with h5py.File(path, "w") as fh:
        ds = fh.create_dataset("frf", data=np.moveaxis(H, 0, 2) if lines_last else H)
        ds.attrs["quantity"] = "receptance"
        ds.attrs["units"] = "mm/N"
        fh.create_dataset("freq", data=f)
        fh.create_dataset("dofs", data=names, dtype=h5py.string_dtype())
        if coherence is not None:
            fh.create_dataset("coherence", data=np.moveaxis(coherence, 0, 2) if lines_last else coherence)
    return path


def _square(n_lines: int = 40, n: int = 7) -> tuple[np.ndarray, np.ndarray, list[str], np.ndarray]:
    rng = np.random.default_rng(11)
    H = rng.standard_normal((n_lines, n, n)) + 1j * rng.standard_normal((n_lines, n, n))
    f = np.linspace(10.0, 400.0, n_lines)
    names = [f"{10 + i}{'Z-' if i == 2 else 'Y+'}" for i in range(n)]
    return H, f, names, rng.uniform(0.5, 1.0, H.shape)


@pytest.mark.parametrize("lines_last", [False, True])
@pytest.mark.parametrize("with_coherence", [False, True])
def test_generic_hdf5_selected_by_hyperslab_equals_whole_read_then_select(tmp_path: Path, lines_last: bool,
                                                                          with_coherence: bool) -> None:
    import frfid.io.hdf5 as hdf5

    H, f, names, coh = _square()
    path = _generic_h5(tmp_path / "g.h5", H, f, names, lines_last, coh if with_coherence else None)
    pick = ["16Y+", "12Z+", "10Y+", "99Z+"]  # 12Z- in the file: stored under 12Z+, sign flipped
    full = read(path)
    rows_read: list[int] = []
    original = hdf5.NamedDatasetReader.logical_row

    def spy(self, ds, axis, i):
        rows_read.append(i)
        return original(self, ds, axis, i)

    hdf5.NamedDatasetReader.logical_row = spy  # type: ignore[method-assign]
    try:
        part = read(path, dofs=pick)
    finally:
        hdf5.NamedDatasetReader.logical_row = original  # type: ignore[method-assign]
    assert sorted(set(rows_read)) == [0, 2, 6]  # only the selected responses' hyperslabs
    _assert_same_data(part, full.select_dofs(pick))
    k = [d.name for d in part.responses].index("12Z+")
    np.testing.assert_array_equal(part.values[:, k, k], H[:, 2, 2] * 1e-3)  # (-1)(-1) and mm/N to m/N


def test_matlab_v73_selected_by_hyperslab_equals_whole_read_then_select(tmp_path: Path) -> None:
    from tests.matfiles import write_mat73

    H, f, names, coh = _square()
    path = tmp_path / "test.mat"
    write_mat73(path, {"H": H, "f": f, "dofs": names, "coherence": coh, "quantity": "receptance",
                       "units": "m/N"})
    pick = ["13Y+", "11Y+"]
    full = read(path)
    _assert_same_data(read(path, dofs=pick), full.select_dofs(pick))
    np.testing.assert_array_equal(read(path, dofs=pick).values[:, 1, 0], H[:, 3, 1])
