"""README examples run as written."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from frfid.cli import main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _section(title: str) -> str:
    start = README.index(f"## {title}")
    nxt = README.find("\n## ", start + 3)
    return README[start: nxt if nxt > 0 else None]


def test_check_file_in_readme_is_the_example_and_passes(monkeypatch: pytest.MonkeyPatch) -> None:
    example = (ROOT / "examples" / "lab-checks.toml").read_text(encoding="utf-8")
    assert example in _section("Using frfid in CI")
    monkeypatch.chdir(ROOT)
    r = CliRunner().invoke(main, ["check", "examples/lab-checks.toml"])
    assert r.exit_code == 0, r.output
    rows = [ln.split("\t") for ln in r.stdout.strip().splitlines()[1:]]
    verdicts = [row[-1] for row in rows if len(row) == 6]  # then the datasets' warnings and the summary line
    assert len(verdicts) == 9 and set(verdicts) == {"PASS"}
    assert r.stdout.strip().splitlines()[-1].startswith("9 passed, 0 failed, 0 errors")


def test_library_example_runs(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    code = re.search(r"```python\n(.*?)```", _section("Library use"), re.S).group(1)
    monkeypatch.chdir(ROOT)
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)  # the README's own example
    k = ns["k"]
    assert k.value == pytest.approx(3.0e5, rel=0.01)  # sample_data/README.md: k = 3e5 N/m
    assert k.ci[0] < 3.0e5 < k.ci[1] or abs(k.value - 3.0e5) < 3 * k.std_error
    assert os.path.isfile(ROOT / "sample_data" / "joined_conn.uff")
