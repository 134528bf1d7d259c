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
