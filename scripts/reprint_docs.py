"""Re-print the outputs the docs show: every shown line frfid no longer prints is replaced by the printed line it
stands for (the one sharing its leading words). Run after a change meant to move the numbers, then read the diff:
``.venv/bin/python scripts/reprint_docs.py [DOC ...]`` (default: README.md and docs/*.md)."""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from click.testing import CliRunner

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from frfid.cli import main  # noqa: E402
from tests.test_readme import DOCS, commands  # noqa: E402


def _match(shown: str, printed: list[str]) -> str | None:
    """The printed line ``shown`` stands for: the most leading words in common (at least one, and the first)."""
    words = shown.split()
    best, score = None, 0
    for p in printed:
        pw = p.split()
        n = 0
        while n < min(len(words), len(pw)) and words[n] == pw[n]:
            n += 1
        if n > score and len(pw) == len(words):
            best, score = p, n
    return best


def reprint(doc: Path) -> int:
    text = doc.read_text()
    cmds, _ = commands(doc)
    changed = 0
    for cmd in cmds:
        if cmd.shown is None:
            continue
        args = list(cmd.args) + (["--format", "table"] if cmd.args[0] == "identify" else [])
        r = CliRunner().invoke(main, args, env={"COLUMNS": cmd.columns or "200"})
        lines = [ln.rstrip() for ln in r.stdout.splitlines()]
        stripped = {ln.strip() for ln in lines}
        for line in cmd.shown.splitlines():
            if not line.strip() or line.strip() == "…" or line.strip() in stripped:
                continue
            new = _match(line.strip(), lines)
            if new is None:
                print(f"{doc.name}: no printed line for {line!r}")
                continue
            indent = line[: len(line) - len(line.lstrip())]
            text = text.replace(line + "\n", indent + new.strip() + "\n", 1)
            changed += 1
    doc.write_text(text)
    return changed


if __name__ == "__main__":
    docs = [Path(a).resolve() for a in sys.argv[1:]] or DOCS
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("sample_data", "examples"):
            (Path(tmp) / name).symlink_to(ROOT / name)
        os.chdir(tmp)
        for d in docs:
            n = reprint(d)
            if n:
                print(f"{d.relative_to(ROOT)}: {n} line(s) re-printed")
