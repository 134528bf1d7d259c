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
    assert k.contains(3.0e5) and 0 < k.std_error < 0.01 * 3.0e5
    assert os.path.isfile(ROOT / "sample_data" / "joined_conn.uff")


def _sh_commands() -> list[str]:
    """Every frfid command line in README's sh blocks that runs on the repository's own files."""
    out = []
    for block in re.findall(r"```sh\n(.*?)```", README, re.S):
        for line in block.splitlines():
            line = line.split("  #")[0].strip().removeprefix("$ ")
            if line.startswith("frfid ") and not any(c in line for c in "|$>"):
                out.append(line)
    return out


def _in_a_clone(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("sample_data", "examples"):
        (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)


def test_every_readme_command_runs_as_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import shlex

    commands = _sh_commands()
    assert len(commands) >= 10 and any("--html" in c for c in commands)
    _in_a_clone(tmp_path, monkeypatch)
    for cmd in commands:
        r = CliRunner().invoke(main, shlex.split(cmd)[1:])
        assert r.exit_code == 0, f"{cmd}\n{r.output}"
    assert (tmp_path / "report.html").is_file() and (tmp_path / "check.png").is_file()


def test_readme_outputs_are_what_the_commands_print(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each sh block followed by a text block: every line shown (but '…') is in the command's output."""
    import shlex

    pairs = re.findall(r"```sh\n((?:COLUMNS=\d+ )?frfid [^\n]*)\n```\n\n```text\n(.*?)```", README, re.S)
    assert len(pairs) >= 4 and any(cmd.startswith("COLUMNS=80 ") and "--bands" in cmd for cmd, _ in pairs)
    _in_a_clone(tmp_path, monkeypatch)
    for cmd, shown in pairs:
        columns = "200"  # warnings unwrapped, as shown; a block may state its width (the band table at 80)
        if cmd.startswith("COLUMNS="):
            width, cmd = cmd.split(" ", 1)
            columns = width.removeprefix("COLUMNS=")
        args = shlex.split(cmd)[1:]
        if args[0] == "identify":
            args += ["--format", "table"]
        r = CliRunner().invoke(main, args, env={"COLUMNS": columns})
        assert r.exit_code == 0, r.output
        printed = {ln.strip() for ln in r.stdout.splitlines()}
        for line in shown.splitlines():
            if line.strip() and line.strip() != "…":
                assert line.strip() in printed, f"{cmd}: README shows {line!r}, frfid prints:\n{r.stdout}"
