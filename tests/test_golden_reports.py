"""Every JSON report of sample_data/ and examples/ is what it was when the stored copies were written
(scripts/golden_reports.py): a refactor that changes no behaviour changes none of them.

Text, structure and integers must match exactly; floating-point numbers to 1e-10 relative (a reordered sum may
move the last bits on another machine's BLAS, a change of method moves far more)."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "data" / "golden"
RTOL = 1e-10

sys.path.insert(0, str(ROOT / "scripts"))
import golden_reports  # noqa: E402


def _diff(a: object, b: object, where: str = "") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        if list(a) != list(b):
            return f"{where}: keys {sorted(set(a) ^ set(b)) or 'in another order'}"
        for k in a:
            d = _diff(a[k], b[k], f"{where}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{where}: {len(a)} items, stored {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            d = _diff(x, y, f"{where}[{i}]")
            if d:
                return d
        return None
    if isinstance(a, float) and isinstance(b, float):
        if a == b or (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=RTOL, abs_tol=1e-300):
            return None
        return f"{where}: {a!r}, stored {b!r}"
    if type(a) is not type(b) or a != b:
        return f"{where}: {a!r}, stored {b!r}"
    return None


@pytest.fixture(scope="module")
def fresh() -> dict[str, str]:
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        return golden_reports.reports()
    finally:
        os.chdir(cwd)


@pytest.mark.parametrize("name", [*golden_reports.RUNS, *golden_reports.CHECKS])
def test_report_unchanged(fresh: dict[str, str], name: str) -> None:
    stored = json.loads((GOLDEN / f"{name}.json").read_text(encoding="utf-8"))
    d = _diff(json.loads(fresh[name]), stored, name)
    assert d is None, f"report changed: {d} (scripts/golden_reports.py rewrites the stored copies)"


def test_diff_sees_a_change() -> None:
    """The comparison fails on a changed number, a changed word and a missing key."""
    base = {"a": [1.0, {"b": "x"}], "c": 3}
    assert _diff(base, base) is None
    assert _diff({"a": [1.0 + 1e-9, {"b": "x"}], "c": 3}, base)
    assert _diff({"a": [1.0, {"b": "y"}], "c": 3}, base)
    assert _diff({"a": [1.0, {"b": "x"}]}, base)
    assert _diff({"a": [1.0 + 1e-13, {"b": "x"}], "c": 3}, base) is None
