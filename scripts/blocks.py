"""Measured blocks: the published numbers of README.md and docs/*.md, recomputed and checked.

A measured table or paragraph sits in the Markdown between two markers::

    <!-- measured: NAME -->
    ... text made by the block NAME, ending with the command that prints it ...
    <!-- /measured -->

``scripts/registry.py`` maps NAME to the function that recomputes it. The function returns a :class:`Text`: its
literal words and its numbers, each number with the tolerance its kind of result warrants (:class:`Exact`,
:class:`MonteCarlo`, :class:`Relative`, :class:`Machine`). ``scripts/validate.py --check`` recomputes every
block and compares the numbers in the document with the new ones; ``--write`` rewrites the blocks in place.

Notes
-----
The comparison is positional: the new text's literal parts must match the published block's (whitespace may
differ) and each number in the document is judged against the number recomputed in its place. A change of a
literal word (a verdict such as "met", a label, a row) is reported as a changed text, never passed. Numbers
are read as printed, so the tolerance is widened by half a unit in the last printed digit.

Tolerances, by kind of result:

- deterministic results (exact data, a fixed input file): the same printed text (:class:`Exact`);
- seeded Monte Carlo results: within ``Z = 3`` Monte Carlo standard errors of the number itself
  (:class:`MonteCarlo`; the block function gives the standard error: ``sqrt(p (1 − p) / n)`` for a coverage,
  ``sd / sqrt(n)`` for a mean, ``sd / sqrt(2 (n − 1))`` for a standard deviation ...). The same seed on an
  unchanged engine reproduces every number exactly; a changed engine moves them, and beyond three standard
  errors the move is not Monte Carlo noise;
- timings (seconds, time ratios): machine-dependent, never compared as numbers (:class:`Machine`); what is
  checked is the verdict printed beside a ratio ("met", "not met", "at the edge" of its target), which is literal
  text;
- memory ratios (tracemalloc peaks): :class:`Relative` (a few per cent: allocator and library versions).
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

OPEN = re.compile(r"<!-- measured: ([A-Za-z0-9_.-]+) -->\n")
CLOSE = "<!-- /measured -->"
NUMBER = r"([−+-]?(?:\d[\d,]*(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|—|nan|inf)"
"""What a printed number looks like (``—`` stands for a number that could not be computed)."""
Z = 3.0
"""Monte Carlo tolerance, in standard errors of the number."""


# ---------------------------------------------------------------------- tolerances
class Tolerance:
    """How far a published number may lie from the recomputed one."""

    def allows(self, published: str, num: Num) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError

    def describe(self, num: Num) -> str:  # pragma: no cover - abstract
        raise NotImplementedError


def _value(text: str) -> float:
    t = text.replace("−", "-").replace(",", "")
    if t == "—":
        return math.nan
    return float(t)


def _half_ulp(text: str) -> float:
    """Half a unit in the last printed digit of ``text`` (0 for an integer without a decimal point)."""
    t = text.replace("−", "-").replace(",", "")
    mant, _, exp = t.lower().partition("e")
    digits = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (-digits) * 10.0 ** (int(exp) if exp else 0)


class Exact(Tolerance):
    """A deterministic result: the published text must be the recomputed text."""

    def allows(self, published: str, num: Num) -> bool:
        return published.replace("−", "-") == num.text.replace("−", "-")

    def describe(self, num: Num) -> str:
        return "exact (deterministic)"


@dataclass(frozen=True)
class MonteCarlo(Tolerance):
    """A Monte Carlo result with standard error ``se``: within :data:`Z` standard errors."""

    se: float

    def allows(self, published: str, num: Num) -> bool:
        old, new = _value(published), num.value
        if math.isnan(old) or math.isnan(new):
            return math.isnan(old) and math.isnan(new)
        if not math.isfinite(self.se):
            return True
        return abs(old - new) <= Z * self.se + _half_ulp(published)

    def describe(self, num: Num) -> str:
        return f"±{Z * self.se:.3g} ({Z:g} Monte Carlo standard errors)"


@dataclass(frozen=True)
class Relative(Tolerance):
    """Within a relative ``rel`` of the recomputed value (e.g. memory ratios: allocator versions)."""

    rel: float

    def allows(self, published: str, num: Num) -> bool:
        old, new = _value(published), num.value
        if math.isnan(old) or math.isnan(new):
            return math.isnan(old) and math.isnan(new)
        return abs(old - new) <= self.rel * abs(new) + _half_ulp(published)

    def describe(self, num: Num) -> str:
        return f"±{100 * self.rel:g} %"


class Machine(Tolerance):
    """A machine-dependent number (a time, a time ratio): never compared; its verdict is literal text."""

    def allows(self, published: str, num: Num) -> bool:
        return True

    def describe(self, num: Num) -> str:
        return "machine-dependent: not compared"


EXACT = Exact()
MACHINE = Machine()


# ---------------------------------------------------------------------- numbers and texts
@dataclass(frozen=True)
class Num:
    """A number as printed, its value and its tolerance."""

    value: float
    text: str
    tol: Tolerance


def num(value: float, fmt: str, tol: Tolerance = EXACT, scale: float = 1.0) -> Num:
    """``value × scale`` printed with ``format(…, fmt)``; a non-finite value prints as ``—``."""
    v = float(value) * scale
    if not math.isfinite(v):
        text = "—"
    else:
        text = format(round(v), fmt) if fmt.endswith("d") else format(v, fmt)
    if re.fullmatch(NUMBER, text) is None:
        raise ValueError(f"{text!r} does not read back as a number")
    return Num(_value(text) if text != "—" else math.nan, text, tol)


VERDICTS = ("met", "not met", "at the edge", "informs")
"""The words a timing's verdict may take."""
EDGE = 0.05
"""A ratio within this fraction of its target is "at the edge" of it, whichever side."""


@dataclass(frozen=True)
class Verdict:
    """A ratio's verdict against its target, as a word of :data:`VERDICTS`. ``judged`` is False when the machine
    was too busy for the ratio to mean anything: a check then reports a changed verdict without failing."""

    word: str
    judged: bool = True

    @property
    def text(self) -> str:
        return self.word


def verdict(ratio: float, target: str, judged: bool = True) -> Verdict:
    """``ratio`` against ``target`` (``"<= 1.1"``, ``"< 1"``, ``">= 1.7"``, ``"informs"``)."""
    target = target.strip()
    if target == "informs":
        return Verdict("informs", judged)
    m = re.fullmatch(r"(<=|<|>=|>)\s*([0-9.]+)", target)
    if m is None:
        raise ValueError(f"target {target!r} is not of the form '<= x', '< x', '>= x', '> x' or 'informs'")
    op, x = m.group(1), float(m.group(2))
    if abs(ratio - x) <= EDGE * x:
        return Verdict("at the edge", judged)
    ok = ratio < x if op.startswith("<") else ratio > x
    return Verdict("met" if ok else "not met", judged)


@dataclass(frozen=True)
class Free:
    """Words that describe the run rather than its result (the machine, its load, a cost estimate): printed, never
    compared."""

    text: str


Part = str | Num | Verdict | Free


@dataclass
class Text:
    """Literal text, numbers and verdicts, in order."""

    parts: list[Part] = field(default_factory=list)

    def add(self, *parts: Part | Text) -> Text:
        for p in parts:
            if isinstance(p, Text):
                self.parts += p.parts
            else:
                self.parts.append(p)
        return self

    def f(self, template: str, *nums: Num | Verdict | Free) -> Text:
        """Append ``template`` with each ``{}`` replaced by the next number."""
        pieces = template.split("{}")
        if len(pieces) != len(nums) + 1:
            raise ValueError(f"{len(pieces) - 1} placeholders for {len(nums)} numbers: {template!r}")
        for piece, n in zip(pieces, [*nums, None], strict=True):
            if piece:
                self.parts.append(piece)
            if n is not None:
                self.parts.append(n)
        return self

    def line(self, template: str = "", *nums: Num | Verdict | Free) -> Text:
        return self.f(template + "\n", *nums)

    def render(self) -> str:
        return "".join(p if isinstance(p, str) else p.text for p in self.parts)

    @property
    def numbers(self) -> list[Num]:
        return [p for p in self.parts if isinstance(p, Num)]

    def pattern(self) -> re.Pattern[str]:
        """A regular expression matching this text with any number in each number's place (whitespace free)."""
        out = []
        for p in self.parts:
            if isinstance(p, Num):
                out.append(NUMBER)
            elif isinstance(p, Verdict):
                out.append("(" + "|".join(re.escape(w) for w in sorted(VERDICTS, key=len, reverse=True)) + ")")
            elif isinstance(p, Free):
                out.append(r"([\s\S]*?)")
            else:
                out.append(r"\s+".join(re.escape(w) for w in re.split(r"\s+", p)))
        return re.compile(r"\s*" + "".join(out) + r"\s*\Z")


# ---------------------------------------------------------------------- blocks in documents
@dataclass(frozen=True)
class Found:
    """One measured block in a document."""

    path: Path
    name: str
    start: int
    """Offset of the block's content (after the opening marker's newline)."""
    end: int
    """Offset of the closing marker."""
    line: int
    """Line of the opening marker (1-based)."""

    def content(self, text: str) -> str:
        return text[self.start: self.end]


class BlockSyntaxError(ValueError):
    """A marker without its partner, or blocks inside blocks."""


def _mask_code(text: str) -> str:
    """``text`` with the inside of its fenced code blocks blanked (same length, newlines kept): markers shown as
    examples in code are not blocks."""
    return re.sub(r"```.*?```", lambda m: re.sub(r"[^\n]", " ", m.group(0)), text, flags=re.S)


def find_blocks(path: Path, text: str) -> list[Found]:
    """Every measured block of a document, in order (markers inside fenced code are examples, not blocks)."""
    text = _mask_code(text)
    out = []
    pos = 0
    while True:
        m = OPEN.search(text, pos)
        close = text.find(CLOSE, pos)
        if m is None:
            if close >= 0:
                raise BlockSyntaxError(f"{path}:{text.count(chr(10), 0, close) + 1}: {CLOSE} without an opening marker")
            return out
        if 0 <= close < m.start():
            raise BlockSyntaxError(f"{path}:{text.count(chr(10), 0, close) + 1}: {CLOSE} without an opening marker")
        line = text.count("\n", 0, m.start()) + 1
        end = text.find(CLOSE, m.end())
        if end < 0:
            raise BlockSyntaxError(f"{path}:{line}: measured block {m.group(1)!r} is not closed ({CLOSE})")
        inner = OPEN.search(text, m.end(), end)
        if inner is not None:
            raise BlockSyntaxError(f"{path}:{line}: measured block {m.group(1)!r} holds another one "
                                   f"({inner.group(1)!r})")
        out.append(Found(path, m.group(1), m.end(), end, line))
        pos = end + len(CLOSE)


def _context(parts: Sequence[Part], i: int) -> str:
    """The words before number ``i`` on its line, to name it in a message."""
    before = "".join(p if isinstance(p, str) else p.text for p in parts[:i])
    tail = before.rsplit("\n", 1)[-1].strip()
    tail = re.sub(r"\s+", " ", tail)
    return ("…" + tail[-50:]) if len(tail) > 50 else tail


def compare(published: str, new: Text, notes: list[str] | None = None) -> list[str]:
    """Why ``published`` (a block's content in a document) is not ``new`` within tolerance; empty when it is.
    A changed verdict that could not be judged goes to ``notes`` instead."""
    m = new.pattern().match(published)
    if m is None:
        mask = re.compile(NUMBER)
        a = [mask.sub("#", ln).rstrip() for ln in published.strip().splitlines()]
        b = [mask.sub("#", ln).rstrip() for ln in new.render().strip().splitlines()]
        diff = [d for d in difflib.unified_diff(a, b, "published", "recomputed", n=0, lineterm="")][2:8]
        return ["\n    ".join(["the text changed, not only its numbers (numbers shown as #):", *diff])]
    out = []
    nums = [(i, p) for i, p in enumerate(new.parts) if not isinstance(p, str)]
    for (i, n), old in zip(nums, m.groups(), strict=True):
        if isinstance(n, Free):
            continue
        if isinstance(n, Verdict):
            if old != n.word:
                msg = f"{_context(new.parts, i)} [{old}]: verdict published {old!r}, now {n.word!r}"
                if n.judged:
                    out.append(msg)
                elif notes is not None:
                    notes.append(msg + " (not judged: the machine was busy)")
        elif not n.tol.allows(old, n):
            out.append(f"{_context(new.parts, i)} [{old}]: published {old}, now {n.text} "
                       f"(tolerance {n.tol.describe(n)})")
    return out


@dataclass(frozen=True)
class Block:
    """A registered block: how to recompute it and how long that takes."""

    name: str
    make: Callable[[], Text]
    minutes: float
    """Rough cost on one idle core of this project's 2-core development machine."""
    what: str
    group: str = ""
    """Blocks of one group share their Monte Carlo runs and are computed in one process; ``"timing"`` blocks run
    alone, after the others."""

    @property
    def command(self) -> str:
        return f".venv/bin/python scripts/validate.py --block {self.name}"

    def footer(self) -> Text:
        """The command that prints the block, and its rough cost (free words: a new estimate is no new result)."""
        cost = "seconds" if self.minutes < 1 else f"≈ {self.minutes:g} min"
        return Text().f(f"\n*Printed by `{self.command}` ({{}}); checked by `make validate`.*\n", Free(cost))

    def render(self, text: Text) -> Text:
        """The block as it stands in a document: the text, then the command that prints it."""
        body = text.render()
        return Text(list(text.parts)).add("" if body.endswith("\n") else "\n", self.footer())


WIDTH = 115
"""Prose lines of a written block are wrapped at this width (tables and other structured lines are not)."""


def wrap(text: str, width: int = WIDTH) -> str:
    """Wrap the prose paragraphs of ``text`` at ``width``, never starting a line with what Markdown would read as
    a list marker or a heading. Comparison ignores whitespace, so wrapping changes nothing a check sees."""
    risky = re.compile(r"(\d+[.)]|[-+*#>]|\|)\Z")
    out = []
    for line in text.split("\n"):
        if len(line) <= width or line.lstrip().startswith(("|", "<", "#", "```", "    ", "*Printed by")):
            out.append(line)
            continue
        indent = re.match(r"\s*(?:[-*] )?", line).group(0)
        words, cur = re.findall(r"(?:± )?\S+", line[len(indent):]), indent  # "± 0.16" stays on one line
        lead = " " * len(indent)
        for i, w in enumerate(words):
            if i and len(cur) + 1 + len(w) > width and not risky.match(w):
                out.append(cur)
                cur = lead + w
            else:
                cur = f"{cur} {w}" if i else cur + w
        out.append(cur)
    return "\n".join(out)


def documents(root: Path) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def scan(paths: Iterable[Path]) -> dict[Path, tuple[str, list[Found]]]:
    return {p: (t := p.read_text(encoding="utf-8"), find_blocks(p, t)) for p in paths}


def check(found: dict[Path, tuple[str, list[Found]]], registry: dict[str, Block], names: Sequence[str] | None = None,
          computed: Callable[[Block], Text] | None = None, notes: list[str] | None = None) -> list[str]:
    """Failures of every block (or those named): unknown names, registered blocks no document shows, numbers
    that moved beyond their tolerance, texts that changed."""
    make = computed or (lambda b: b.make())
    out: list[str] = []
    seen = {f.name for _, fs in found.values() for f in fs}
    for name in sorted(seen - set(registry)):
        where = [f"{f.path}:{f.line}" for _, fs in found.values() for f in fs if f.name == name]
        out.append(f"{', '.join(where)}: block {name!r} is not in scripts/registry.py")
    if names is None:
        out += [f"block {n!r} is registered but no document shows it" for n in sorted(set(registry) - seen)]
    cache: dict[str, Text] = {}
    for path, (text, fs) in found.items():
        for f in fs:
            if f.name not in registry or (names is not None and f.name not in names):
                continue
            b = registry[f.name]
            if f.name not in cache:
                cache[f.name] = b.render(make(b))
            for msg in compare(f.content(text), cache[f.name], notes):
                out.append(f"{path}:{f.line}: block {f.name}: {msg}")
    return out


def write(found: dict[Path, tuple[str, list[Found]]], registry: dict[str, Block], names: Sequence[str] | None = None,
          computed: Callable[[Block], Text] | None = None) -> list[Path]:
    """Rewrite every block (or those named) in place; returns the documents changed."""
    make = computed or (lambda b: b.make())
    cache: dict[str, str] = {}
    changed = []
    for path, (text, fs) in found.items():
        new, pos = [], 0
        for f in fs:
            if f.name not in registry or (names is not None and f.name not in names):
                continue
            b = registry[f.name]
            if f.name not in cache:
                cache[f.name] = wrap(b.render(make(b)).render())
            new += [text[pos: f.start], cache[f.name]]
            pos = f.end
        out = "".join(new) + text[pos:]
        if out != text:
            tmp = path.with_name(f".{path.name}.tmp")
            tmp.write_text(out, encoding="utf-8")
            tmp.replace(path)
            changed.append(path)
    return changed
