"""Batch manifest and shard parsing."""

from __future__ import annotations

import pytest

from frfid.batch import parse_manifest, parse_shard


def test_manifest() -> None:
    text = "# header\n\na/conn.uff a/free.uff  # trailing comment\n'b c/conn.uff' b/f1.uff b/f2.uff\nlonely.uff\n"
    entries = parse_manifest(text)
    assert [(e.line, e.connected, e.free, e.problem is None) for e in entries] == [
        (3, "a/conn.uff", ("a/free.uff",), True),
        (4, "b c/conn.uff", ("b/f1.uff", "b/f2.uff"), True),
        (5, "lonely.uff", (), False),
    ]
    assert "line 5" in entries[2].problem


def test_shard() -> None:
    assert parse_shard("2/4") == (2, 4)
    for bad in ("0/4", "5/4", "x", "1/0", "1/2/3"):
        with pytest.raises(ValueError):
            parse_shard(bad)
    items = list(range(10))
    i, n = parse_shard("2/3")
    assert items[i - 1::n] == [1, 4, 7]


def test_manifest_lines_split_at_newlines_only() -> None:
    text = "a\fb.uff free.uff\r\nc\u2028d.uff free.uff\n\x85e.uff f.uff"
    entries = parse_manifest(text)
    assert [(e.line, e.connected) for e in entries] == [(1, "a\fb.uff"), (2, "c\u2028d.uff"), (3, "\x85e.uff")]


def test_manifest_line_options_use_the_command_line_rules() -> None:
    from frfid.cli import _line_parser

    base = {"ground": (), "pair": (), "band": None, "exclude": (), "model": "kd", "confidence": 0.95,
            "averages": None, "noise": "auto", "quantity": None, "units": "si", "common_lines": False,
            "no_robust": False, "bootstrap": 0, "h5_frf": None, "h5_freq": None, "h5_dofs": None, "expect": (),
            "max_rel_ci": (), "calibration": 0.0, "calibration_connected": 0.0, "calibration_free": 0.0,
            "type_b": 0.0, "bands": None}
    text = ("conn.uff free.uff\n"
            "conn.uff a.uff b.uff --pair 21Z+:101Z+ --units file\n"
            "conn.uff free.uff --band 5:1500 --model=kdm --expect k=1:2\n"
            "conn.uff free.uff --pair\n"
            "conn.uff free.uff --bogus 1\n"
            "conn.uff free.uff --band 5-1500\n"
            "conn.uff --ground 3Z+\n"
            "-- -odd.uff free.uff\n")
    e = parse_manifest(text, _line_parser({**base, "units": "si", "confidence": 0.9}))
    assert e[0].options is None and e[0].problem is None  # no options of its own: the run's apply
    assert (e[1].connected, e[1].free) == ("conn.uff", ("a.uff", "b.uff"))
    assert e[1].options.pair == ("21Z+:101Z+",) and e[1].options.units == "file"
    assert e[1].options.confidence == 0.9  # the command line's value where the line says nothing
    assert e[2].options.band == (5.0, 1500.0) and e[2].options.model == "kdm"
    assert e[2].options.expect[0].parameter == "stiffness"
    assert e[3].problem == "manifest line 4: Option '--pair' requires an argument."
    assert e[4].problem.startswith("manifest line 5: No such option") and "--bogus" in e[4].problem
    assert "manifest line 6" in e[5].problem and "not a frequency band FMIN:FMAX in Hz (e.g. 5:1500)" in e[5].problem
    assert e[6].problem == "manifest line 7: expected CONN FREE [FREE ...] [OPTIONS], got 1 file(s)"
    assert (e[7].connected, e[7].problem) == ("-odd.uff", None)  # '--' ends the options, as in a shell


def test_shard_zero_based_hint() -> None:
    with pytest.raises(ValueError, match=r"for a 0-based task id .* give \$\(\(SLURM_ARRAY_TASK_ID\+1\)\)/8"):
        parse_shard("0/8")
