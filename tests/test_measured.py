"""The published-numbers machinery (scripts/blocks.py, scripts/registry.py): blocks are found, a number that
moved beyond its tolerance fails naming the block and the number, one within it passes, a changed text fails,
--write rewrites in place; every block of the docs is registered, and the cheap deterministic ones hold now."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from scripts import blocks as bl
from scripts.registry import REGISTRY

ROOT = Path(__file__).resolve().parents[1]


def _registry(make) -> dict[str, bl.Block]:
    return {"demo": bl.Block("demo", make, 0.0, "a test block")}


def _doc(tmp_path: Path, content: str, name: str = "demo") -> Path:
    p = tmp_path / "doc.md"
    p.write_text(f"# A page\n\nBefore.\n\n<!-- measured: {name} -->\n{content}<!-- /measured -->\n\nAfter.\n",
                 encoding="utf-8")
    return p


def _coverage_text(p: float, n: int = 400) -> bl.Text:
    se = math.sqrt(p * (1 - p) / n)
    return bl.Text().line("| case | coverage [%] | estimate |").line("|---|---|---|").line(
        "| grounded | {} | {} |", bl.num(p, ".1f", bl.MonteCarlo(100 * se), 100), bl.num(999.97, ".2f"))


def test_blocks_are_found_with_their_lines(tmp_path: Path) -> None:
    p = _doc(tmp_path, "x\n")
    text = p.read_text(encoding="utf-8")
    (f,) = bl.find_blocks(p, text)
    assert (f.name, f.line, f.content(text)) == ("demo", 5, "x\n")


@pytest.mark.parametrize("text,message", [
    ("<!-- measured: a -->\nx\n", "not closed"),
    ("x\n<!-- /measured -->\n", "without an opening marker"),
    ("<!-- measured: a -->\n<!-- measured: b -->\n<!-- /measured -->\n", "holds another one"),
])
def test_malformed_markers_are_errors(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(bl.BlockSyntaxError, match=message):
        bl.find_blocks(tmp_path / "x.md", text)


def test_the_tolerance_rule() -> None:
    n = bl.num(0.95, ".1f", bl.MonteCarlo(1.0), 100)  # 95.0 %, standard error 1 point
    assert n.text == "95.0" and n.tol.allows("97.9", n) and n.tol.allows("92.1", n)  # within 3 se (+ half a digit)
    assert not n.tol.allows("98.2", n) and not n.tol.allows("91.8", n)
    e = bl.num(999.97, ".2f")
    assert e.tol.allows("999.97", e) and not e.tol.allows("999.98", e)  # deterministic: the same text
    r = bl.num(1.64, ".2f", bl.Relative(0.05))
    assert r.tol.allows("1.70", r) and not r.tol.allows("1.75", r)
    t = bl.num(0.502, ".3f", bl.MACHINE)
    assert t.tol.allows("12.345", t)  # a time: never compared
    missing = bl.num(math.nan, ".2f", bl.MonteCarlo(1.0))
    assert missing.text == "—" and missing.tol.allows("—", missing) and not missing.tol.allows("1.0", missing)


def test_a_moved_number_fails_and_names_the_block_and_the_number(tmp_path: Path) -> None:
    reg = _registry(lambda: _coverage_text(0.95))
    published = bl.wrap(reg["demo"].render(_coverage_text(0.95)).render())
    p = _doc(tmp_path, published)
    assert bl.check(bl.scan([p]), reg) == []  # as written: holds
    # the engine changed: coverage 95.0 % -> 93.5 %, 1.5 points with se 1.09: within 3 se, passes
    assert bl.check(bl.scan([p]), _registry(lambda: _coverage_text(0.935))) == []
    # coverage -> 90.0 %: 5 points, beyond 3 se: fails, naming the block, the line and both numbers
    (msg,) = bl.check(bl.scan([p]), _registry(lambda: _coverage_text(0.90)))
    assert f"{p}:5: block demo:" in msg and "published 95.0, now 90.0" in msg and "| grounded |" in msg


def test_a_changed_text_fails(tmp_path: Path) -> None:
    p = _doc(tmp_path, bl.wrap(_registry(None)["demo"].render(_coverage_text(0.95)).render()))
    changed = bl.Text().line("| case | coverage [%] | estimate |").line("|---|---|---|").line(
        "| lap joint | {} | {} |", bl.num(0.95, ".1f", bl.MonteCarlo(1.0), 100), bl.num(999.97, ".2f"))
    head, *diff = bl.check(bl.scan([p]), _registry(lambda: changed))[0].split("\n")
    assert "the text changed" in head and any("lap joint" in d for d in diff)


def test_verdicts_are_text_but_not_judged_on_a_busy_machine(tmp_path: Path) -> None:
    def table(ratio: float, judged: bool = True) -> bl.Text:
        return bl.Text().line("| end to end | {} | <= 1.1 | {} |", bl.num(ratio, ".2f", bl.MACHINE),
                              bl.verdict(ratio, "<= 1.1", judged))

    assert [bl.verdict(r, "<= 1.1").word for r in (0.8, 1.08, 1.13, 1.3)] == ["met", "at the edge", "at the edge",
                                                                                 "not met"]
    assert bl.verdict(0.3, "< 1").word == "met" and bl.verdict(1.9, ">= 1.7").word == "met"
    p = _doc(tmp_path, bl.wrap(_registry(None)["demo"].render(table(0.85)).render()))
    assert bl.check(bl.scan([p]), _registry(lambda: table(0.95))) == []  # the seconds moved, the verdict did not
    (msg,) = bl.check(bl.scan([p]), _registry(lambda: table(1.4)))
    assert "verdict published 'met', now 'not met'" in msg
    notes: list[str] = []
    assert bl.check(bl.scan([p]), _registry(lambda: table(1.4, judged=False)), notes=notes) == []
    assert len(notes) == 1 and "busy" in notes[0]


def test_free_words_are_not_compared() -> None:
    t = bl.Text().line("Machine: {}.", bl.Free("x86_64, 2 cores; load average 6.6"))
    assert bl.compare("Machine: arm64, 8 cores; load average 0.1.\n", t) == []
    assert bl.compare("Computer: arm64.\n", t)


def test_write_rewrites_the_block_in_place(tmp_path: Path) -> None:
    p = _doc(tmp_path, "stale\n")
    reg = _registry(lambda: _coverage_text(0.95))
    assert bl.check(bl.scan([p]), reg)  # the stale text fails
    assert bl.write(bl.scan([p]), reg) == [p]
    text = p.read_text(encoding="utf-8")
    assert text.startswith("# A page\n\nBefore.\n\n<!-- measured: demo -->\n| case |") and text.endswith("After.\n")
    assert "| grounded | 95.0 | 999.97 |" in text and reg["demo"].command in text
    assert bl.check(bl.scan([p]), reg) == []
    assert bl.write(bl.scan([p]), reg) == []  # nothing changed: nothing written


def test_unknown_and_unshown_blocks_are_reported(tmp_path: Path) -> None:
    p = _doc(tmp_path, "x\n", name="nobody")
    msgs = bl.check(bl.scan([p]), _registry(lambda: bl.Text()))
    assert any("'nobody' is not in scripts/registry.py" in m for m in msgs)
    assert any("'demo' is registered but no document shows it" in m for m in msgs)


def test_wrapping_keeps_what_a_check_sees() -> None:
    t = bl.Text().f("word " * 30 + "the estimate is {} lbf/in and " + "more " * 30 + "\n", bl.num(1003.6, ".1f"))
    wrapped = bl.wrap(t.render(), width=60)
    assert max(len(x) for x in wrapped.splitlines()) <= 60 and bl.compare(wrapped, t) == []


def test_every_block_in_the_docs_is_registered_and_shown() -> None:
    found = bl.scan(bl.documents(ROOT))
    seen = {f.name for _, fs in found.values() for f in fs}
    assert seen == set(REGISTRY), (seen ^ set(REGISTRY))
    for b in REGISTRY.values():
        assert b.command.endswith(f"--block {b.name}")


@pytest.mark.parametrize("name", ["paper-fig4", "paper-fig5"])
def test_the_deterministic_paper_blocks_hold(name: str) -> None:
    """Exact data: the published numbers are what the engine computes now (seconds)."""
    found = bl.scan(bl.documents(ROOT))
    assert bl.check(found, REGISTRY, [name]) == []
