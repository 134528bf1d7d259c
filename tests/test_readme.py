"""README.md and docs/*.md: every example runs as written, every output shown is what frfid prints, every link
leads somewhere.

Rules:

- a command is a line of a ``sh`` block that starts with ``frfid `` (after an optional ``$ `` and a
  ``COLUMNS=N `` width); lines with a pipe, a redirection or a shell variable are shell recipes and are not run;
- a command runs "on the repository's own files" when every input path it names exists in the repository
  (outputs — ``-o``, ``--csv``, ``--plot``, ``convert``'s target … — are written into a scratch folder); the
  others (``conn.uff``, ``edges.txt``: placeholders for the reader's files) are not run;
- each runs as written and exits 0, or with the code a trailing ``# exit N`` comment states;
- an ``sh`` block holding one command, followed by a ``text`` block, is that command's output: every line shown
  (but ``…``) must be a line it prints (stripped; ``identify`` as a table, at ``COLUMNS=200`` unless the line
  states its width);
- a table with an ``example`` column holds one command per row in that column, run by the same rules;
- every ``python`` block of docs/api.md runs.
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import pytest
from click.testing import CliRunner

from frfid.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
OUTPUT_OPTIONS = {"-o", "--output", "--csv", "--summary-csv", "--bands-csv", "--stiffness-table", "--plot",
                  "--html", "--junit", "--png"}
"""Options whose value is a file frfid writes (``check --json PATH`` and ``trend --json PATH`` too; ``info --json`` is
a flag)."""
PATHLIKE = re.compile(r".*[A-Za-z_].*/.*|.*/.*[A-Za-z_].*|.*\.[A-Za-z][A-Za-z0-9]{0,4}")


@dataclass(frozen=True)
class Command:
    doc: Path
    line: str
    args: list[str]
    columns: str | None
    exit_code: int
    shown: str | None
    """The text block that follows the command's sh block, if any."""


def _outputs(args: list[str]) -> set[int]:
    """Indices of the arguments that name files frfid writes."""
    out = set()
    for i in range(1, len(args)):
        if args[i - 1] in OUTPUT_OPTIONS or (args[0] in ("check", "trend") and args[i - 1] == "--json"):
            out.add(i)
    if args[0] == "convert":
        positional = [i for i, a in enumerate(args[1:], 1) if not a.startswith("-") and
                      not args[i - 1].startswith("--to")]
        out.update(positional[1:2])
    return out


def _own_files(args: list[str]) -> bool:
    outs = _outputs(args)
    if any(re.fullmatch(r"[A-Z][A-Z_]+", a) for a in args[1:]):  # a placeholder: CONN, FREE, FILE
        return False
    return all((ROOT / a).exists() for i, a in enumerate(args) if i and i not in outs and not a.startswith("-")
               and PATHLIKE.fullmatch(a) and a != "-")


def _table_examples(text: str) -> list[str]:
    """The commands in the ``example`` column of the document's tables."""
    out = []
    col = None
    for line in text.splitlines():
        if not line.startswith("|"):
            col = None
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
        if col is None and "example" in cells:
            col = cells.index("example")
        elif col is not None and len(cells) > col:
            m = re.fullmatch(r"`(frfid [^`]*)`", cells[col])
            if m:
                out.append(m.group(1))
    return out


def commands(doc: Path) -> tuple[list[Command], list[str]]:
    """The commands of ``doc`` that run on the repository's own files, and the lines left out."""
    text = doc.read_text(encoding="utf-8")
    out, skipped = [], []
    found = [(m.group(1), m.group(2)) for m in re.finditer(r"```sh\n(.*?)```(?:\n\n```text\n(.*?)```)?", text, re.S)]
    found += [(ex + "\n", None) for ex in _table_examples(text)]
    for block, shown in found:
        lines = [ln for ln in block.splitlines() if ln.strip()]
        for raw in lines:
            line, _, comment = raw.partition("  #")
            line = line.strip().removeprefix("$ ")
            columns = None
            if line.startswith("COLUMNS="):
                width, line = line.split(" ", 1)
                columns = width.removeprefix("COLUMNS=")
            if not line.startswith("frfid ") or any(c in line for c in "|$><"):
                continue
            args = shlex.split(line)[1:]
            if not _own_files(args):
                skipped.append(line)
                continue
            code = re.match(r"\s*exit (\d+)", comment)
            out.append(Command(doc, line, args, columns, int(code.group(1)) if code else 0,
                               shown if len(lines) == 1 else None))
    return out, skipped


def _in_a_clone(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("sample_data", "examples"):
        (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)


def _run(cmd: Command) -> None:
    args = list(cmd.args)
    if cmd.shown is not None and args[0] == "identify":
        args += ["--format", "table"]
    columns = cmd.columns or ("200" if cmd.shown is not None else None)
    r = CliRunner().invoke(main, args, env={"COLUMNS": columns} if columns else None)
    where = f"{cmd.doc.relative_to(ROOT)}: {cmd.line}"
    assert r.exit_code == cmd.exit_code, f"{where}: exit {r.exit_code}\n{r.output}"
    if cmd.shown is None:
        return
    printed = {ln.strip() for ln in r.stdout.splitlines()}
    for line in cmd.shown.splitlines():
        if line.strip() and line.strip() != "…":
            assert line.strip() in printed, f"{where}: the docs show {line!r}, frfid prints:\n{r.stdout}"


@pytest.mark.parametrize("doc", DOCS, ids=[str(d.relative_to(ROOT)) for d in DOCS])
def test_every_command_runs_as_written_and_prints_what_is_shown(doc: Path, tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    cmds, _ = commands(doc)
    _in_a_clone(tmp_path, monkeypatch)
    for cmd in cmds:
        _run(cmd)
    if doc == ROOT / "README.md":
        assert len(cmds) >= 8 and sum(c.shown is not None for c in cmds) >= 3
        assert (tmp_path / "report.html").is_file() and (tmp_path / "check.png").is_file()
        assert {c.args[0] for c in cmds} >= {"identify", "batch", "info", "convert", "check"}


def test_the_docs_run_their_examples() -> None:
    """Enough of the docs' commands run (a rule that skipped them all would test nothing)."""
    run = {str(d.relative_to(ROOT)): commands(d)[0] for d in DOCS}
    assert sum(len(v) for v in run.values()) >= 25
    assert sum(c.shown is not None for v in run.values() for c in v) >= 7
    for name in ("bands.md", "joints.md", "checks.md"):
        assert run[f"docs/{name}"], name
    assert any(c.columns == "80" and "--bands" in c.line for c in run["docs/bands.md"])
    assert any("--in-situ" in c.line and c.shown for c in run["docs/joints.md"])


def test_the_rules_pick_the_right_commands(tmp_path: Path) -> None:
    doc = tmp_path / "x.md"
    doc.write_text("```sh\nfrfid identify conn.uff free.uff\nfrfid info sample_data/paper_conn.uff  # exit 3\n"
                   "frfid batch - < list.txt\n$ frfid convert sample_data/paper_conn.uff out/new.h5\n```\n\n"
                   "```sh\nCOLUMNS=80 frfid info sample_data/mounts_conn.uff\n```\n\n```text\nlines: 800\n```\n\n"
                   "| command | example |\n|---|---|\n| batch | `frfid batch sample_data/manifest.txt` |\n"
                   "| identify | `frfid identify CONN FREE` |\n",
                   encoding="utf-8")
    cmds, skipped = commands(doc)
    assert skipped == ["frfid identify conn.uff free.uff", "frfid identify CONN FREE"]
    assert [(c.args[0], c.exit_code, c.columns, c.shown) for c in cmds] == [
        ("info", 3, None, None), ("convert", 0, None, None), ("info", 0, "80", "lines: 800\n"),
        ("batch", 0, None, None)]


def test_check_file_in_the_docs_is_the_example_and_passes(monkeypatch: pytest.MonkeyPatch) -> None:
    example = (ROOT / "examples" / "lab-checks.toml").read_text(encoding="utf-8")
    assert example in (ROOT / "docs" / "checks.md").read_text(encoding="utf-8")
    monkeypatch.chdir(ROOT)
    r = CliRunner().invoke(main, ["check", "examples/lab-checks.toml"])
    assert r.exit_code == 0, r.output
    rows = [ln.split("\t") for ln in r.stdout.strip().splitlines()[1:]]
    verdicts = [row[-1] for row in rows if len(row) == 6]  # then the datasets' warnings and the summary line
    assert len(verdicts) == 9 and set(verdicts) == {"PASS"}
    assert r.stdout.strip().splitlines()[-1].startswith("9 passed, 0 failed, 0 errors")


def test_library_examples_run(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(encoding="utf-8"), re.S)
    assert len(blocks) >= 3
    monkeypatch.chdir(ROOT)
    spaces = []
    for i, code in enumerate(blocks):
        ns: dict = {}
        exec(compile(code, f"docs/api.md, example {i + 1}", "exec"), ns)  # the docs' own examples
        spaces.append(ns)
    k = spaces[0]["k"]
    assert k.value == pytest.approx(3.0e5, rel=0.01)  # sample_data/README.md: k = 3e5 N/m
    assert k.contains(3.0e5) and 0 < k.std_error < 0.01 * 3.0e5
    assert spaces[1]["stiffness"]["value"] == pytest.approx(2.0e5, rel=0.01)  # 3Z+: k = 2e5 N/m
    assert spaces[2]["s"] is not None and "500" in capsys.readouterr().out  # k = 5e5 N/m, printed


# ---------------------------------------------------------------------- links
def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    h = re.sub(r"[`*_]", "", heading.strip().lower())
    h = re.sub(r"[^\w\- ]", "", h)
    return h.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6} (.+)$", text, re.M)}


def test_every_relative_link_leads_to_a_file_and_heading() -> None:
    bad = []
    for doc in DOCS:
        text = re.sub(r"```.*?```", "", doc.read_text(encoding="utf-8"), flags=re.S)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target):
                continue
            file, _, anchor = target.partition("#")
            path = (doc.parent / file).resolve() if file else doc
            if not path.exists():
                bad.append(f"{doc.relative_to(ROOT)}: {target}: no such file")
            elif anchor and path.suffix == ".md" and anchor not in _anchors(path):
                bad.append(f"{doc.relative_to(ROOT)}: {target}: no such heading")
    assert not bad, "\n".join(bad)


def test_docs_index_lists_every_page() -> None:
    index = (ROOT / "docs" / "README.md").read_text(encoding="utf-8")
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for page in (ROOT / "docs").glob("*.md"):
        if page.name != "README.md":
            assert f"]({page.name})" in index, f"docs/README.md does not link {page.name}"
            assert f"](docs/{page.name})" in readme, f"README.md does not link docs/{page.name}"
