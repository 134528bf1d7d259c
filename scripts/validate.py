"""The published numbers: print, check or rewrite the measured blocks of README.md and docs/*.md; draw the
validation figures.

Usage::

    .venv/bin/python scripts/validate.py --list                     # every block, its cost and where it stands
    .venv/bin/python scripts/validate.py --block paper-fig6         # print one block as the docs show it
    .venv/bin/python scripts/validate.py --check                    # recompute every block; fail if a number moved
    .venv/bin/python scripts/validate.py --check -j 2               # the same on two cores (timings still alone)
    .venv/bin/python scripts/validate.py --check accuracy coverage  # only these
    .venv/bin/python scripts/validate.py --write paper-fig6         # rewrite these blocks in place
    .venv/bin/python scripts/validate.py --figures docs/figures     # redraw the validation figures

``--check`` exits 1 naming each block and number that moved beyond its tolerance (``scripts/blocks.py`` says
which kind of number gets which), 0 when every block holds. Seeded: the same engine prints the same numbers.
The blocks are registered in ``scripts/registry.py``; the Monte Carlo machinery is ``tests/validation/``.
"""

from __future__ import annotations

import argparse
import os
import pickle
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    # BLAS on one thread, as the frfid CLI runs it and bench/run.py times it (set before numpy loads)
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from scripts import blocks  # noqa: E402
from scripts.registry import REGISTRY  # noqa: E402


def _names(given: list[str] | None) -> list[str] | None:
    if not given:
        return None
    unknown = [n for n in given if n not in REGISTRY]
    if unknown:
        raise SystemExit(f"error: unknown block(s) {', '.join(unknown)}; --list shows them")
    return given


class Maker:
    """Computes blocks, saying how long each took; with a cache file, keeps what it computed there and reuses it
    (a convenience while editing the docs: delete the file when the engine changes)."""

    def __init__(self, cache: str | None) -> None:
        self.path = Path(cache) if cache else None
        self.store: dict[str, blocks.Text] = {}
        if self.path is not None and self.path.is_file():
            with self.path.open("rb") as fh:
                self.store = pickle.load(fh)

    def __call__(self, b: blocks.Block) -> blocks.Text:
        if b.name not in self.store:
            self.put(_compute([b.name])[b.name], b.name)
        return self.store[b.name]

    def put(self, text: blocks.Text, name: str) -> None:
        self.store[name] = text
        if self.path is not None:
            tmp = self.path.with_name(self.path.name + ".tmp")
            with tmp.open("wb") as fh:
                pickle.dump(self.store, fh)
            tmp.replace(self.path)

    def precompute(self, names: list[str], jobs: int) -> None:
        """Compute the blocks ``names`` not yet known: each group (blocks sharing a Monte Carlo run) in one
        process, ``jobs`` processes at a time, the longest first; the timing blocks last, alone."""
        groups: dict[str, list[str]] = {}
        for n in names:
            if n not in self.store:
                groups.setdefault(REGISTRY[n].group, []).append(n)
        timing = groups.pop("timing", [])
        todo = sorted(groups.values(), key=lambda g: -sum(REGISTRY[n].minutes for n in g))
        if jobs > 1 and len(todo) > 1:
            from concurrent.futures import ProcessPoolExecutor, as_completed

            with ProcessPoolExecutor(jobs) as pool:
                for fut in as_completed([pool.submit(_compute, g) for g in todo]):
                    for n, text in fut.result().items():
                        self.put(text, n)
        else:
            for g in todo:
                for n, text in _compute(g).items():
                    self.put(text, n)
        for n in timing:
            self.put(_compute([n])[n], n)


def _compute(names: list[str]) -> dict[str, blocks.Text]:
    """The blocks ``names``, computed in this process (a group shares its Monte Carlo runs), each timed."""
    out = {}
    for n in names:
        t = time.perf_counter()
        out[n] = REGISTRY[n].make()
        print(f"  {n}: {time.perf_counter() - t:.0f} s", file=sys.stderr, flush=True)
    return out


def _wanted(found: dict, names: list[str] | None) -> list[str]:
    """The registered blocks the documents show (or those named)."""
    shown = [f.name for _, fs in found.values() for f in fs]
    return [n for n in REGISTRY if n in shown and (names is None or n in names)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--list", action="store_true", help="list the registered blocks")
    g.add_argument("--block", nargs="+", metavar="NAME", help="print these blocks ('all': every one)")
    g.add_argument("--check", nargs="*", metavar="NAME", help="recompute every block (or these) and compare")
    g.add_argument("--write", nargs="*", metavar="NAME", help="recompute every block (or these) and rewrite them")
    ap.add_argument("--figures", metavar="DIR", help="also draw the validation figures (PNG) into DIR")
    ap.add_argument("--cache", metavar="FILE", help="keep computed blocks in FILE and reuse them (while editing)")
    ap.add_argument("-j", "--jobs", type=int, default=1, metavar="N",
                    help="compute the blocks in N processes (the timing blocks still run alone, last)")
    args = ap.parse_args(argv)
    found = blocks.scan(blocks.documents(ROOT))
    make = Maker(args.cache)
    status = 0
    if args.list:
        where: dict[str, list[str]] = {}
        for path, (_, fs) in found.items():
            for f in fs:
                where.setdefault(f.name, []).append(f"{path.relative_to(ROOT)}:{f.line}")
        for b in REGISTRY.values():
            print(f"{b.name:24s} {b.minutes:5.1f} min  {b.what}  [{', '.join(where.get(b.name, ['nowhere']))}]")
        print(f"total ≈ {sum(b.minutes for b in REGISTRY.values()):.0f} min on one core")
    elif args.block:
        for name in list(REGISTRY) if args.block == ["all"] else _names(args.block) or []:
            b = REGISTRY[name]
            print(f"<!-- measured: {name} -->\n{blocks.wrap(b.render(make(b)).render())}<!-- /measured -->",
                  flush=True)
    elif args.check is not None:
        t0 = time.perf_counter()
        make.precompute(_wanted(found, _names(args.check)), args.jobs)
        notes: list[str] = []
        failures = blocks.check(found, REGISTRY, _names(args.check), make, notes)
        for msg in failures:
            print(msg)
        for msg in notes:
            print(f"note: {msg}", file=sys.stderr)
        n = len(_names(args.check) or REGISTRY)
        print(f"{n} block(s) checked in {time.perf_counter() - t0:.0f} s: "
              + ("every number holds" if not failures else f"{len(failures)} problem(s)"), file=sys.stderr)
        status = 1 if failures else 0
    elif args.write is not None:
        make.precompute(_wanted(found, _names(args.write)), args.jobs)
        changed = blocks.write(found, REGISTRY, _names(args.write), make)
        for p in changed:
            print(f"rewrote {p.relative_to(ROOT)}")
    if args.figures:
        from tests.validation.figures import CAPTIONS, make_figures

        for name, path in make_figures(args.figures).items():
            print(f"- `{path}` ({path.stat().st_size / 1024:.0f} kB): {CAPTIONS[name]}")
    return status


if __name__ == "__main__":
    sys.exit(main())
