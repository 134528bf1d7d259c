"""Mutation testing of the engine, the HDF5 guard and the escaping of text from files (``make mutate``).

mutmut (pinned in the ``dev`` extra) generates the mutants into ``mutants/`` (a copy of the repository whose
mutated functions dispatch on ``MUTANT_UNDER_TEST``) and records, in one serial run of the fast suite, which tests
call which function (cached in ``mutants/`` until a source file changes). Running the fast suite per mutant over
thousands of mutants is out of reach on a 2-core machine, so this script runs a seeded random sample of them,
stratified by file (``MUTATE_SAMPLE``, ``MUTATE_SEED``), each against only the tests that call the mutated
function, fastest first, stopping at the first failure, two mutants at a time. It reports the kill rate with its
binomial (Clopper–Pearson) 95 % interval, per file, and every surviving mutant with its file, line and diff, so
a developer can write the missing test (docs/testing.md).

Scope: ``frfid/engine/``, ``frfid/io/h5guard.py`` and ``frfid/display.py`` whole; in ``frfid/htmlreport.py``,
``frfid/terminal.py`` and ``frfid/checkrun.py`` only mutants on a line that escapes text
(``escape(``, ``printable(``). Mutants listed in ``tests/mutation_equivalent.txt`` (one per line: mutant name, then
the reason it has no observable effect) are left out and counted apart.

Usage: ``python scripts/mutate.py [--sample N] [--seed S] [--jobs J] [--report PATH] [--only MUTANT ...]``
(``--only``: run the named mutants, e.g. a report's survivors once a test was written for them).
"""

from __future__ import annotations

import argparse
import os
import random
import re
import subprocess
import sys
import time
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WHOLE = ("frfid/engine/", "frfid/io/h5guard.py", "frfid/display.py")
ESCAPING = ("frfid/htmlreport.py", "frfid/terminal.py", "frfid/checkrun.py")
ESCAPE_LINE = re.compile(r"\b(escape|printable)\(")
EQUIVALENT = ROOT / "tests" / "mutation_equivalent.txt"


@dataclass
class Mutant:
    name: str
    path: str
    tests: list[str]
    diff: str = ""
    line: int = 0
    status: str = "not run"
    seconds: float = 0.0
    killer: str = ""
    reason: str = field(default="", repr=False)


def _prepare(jobs: int) -> tuple[list[Mutant], dict[str, float]]:
    """Generate the mutants and the test ↔ function map (mutmut's own steps; the map is cached)."""
    os.chdir(ROOT)
    import mutmut.__main__ as mm
    from mutmut.mutation.trampoline import set_mutant_under_test
    from mutmut.state import state
    from mutmut.utils.format_utils import mangled_name_from_mutant_name
    from mutmut.workers.isolation import get_mutant_runner

    set_mutant_under_test("mutant_generation")
    os.makedirs("mutants", exist_ok=True)
    mm.copy_src_dir()
    mm.copy_also_copy_files()
    mm.setup_source_paths()
    mm.store_lines_covered_by_tests()
    mm.create_mutants(jobs)
    # byte-compile the mutated copy once: the mutated modules are large (every mutant of every function), and with
    # PYTHONDONTWRITEBYTECODE each test process would compile them again (~20 s of CPU per process)
    subprocess.run([sys.executable, "-m", "compileall", "-q", "mutants/frfid", "mutants/tests"], check=False,
                   stdout=subprocess.DEVNULL)
    runner = get_mutant_runner(1)
    mm.collect_or_load_stats(runner, apply_config_invalidation=True)
    mutants, _ = mm.collect_source_file_mutation_data(mutant_names=())
    out = []
    for data, name, _result in mutants:
        name = name.replace("__init__.", "")
        tests = sorted(state().tests_by_mangled_function_name.get(mangled_name_from_mutant_name(name), set()))
        out.append(Mutant(name, str(data.path), tests))
    return out, dict(state().duration_by_test)


def _locate(m: Mutant) -> None:
    """The mutant's diff (mutmut's) and the line of the source file it changes."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    os.chdir(ROOT)
    m.diff = get_diff_for_mutant(m.name, path=m.path)
    lines = m.diff.splitlines()
    old = next((ln[1:] for ln in lines[2:] if ln.startswith("-")), None)
    head = next((ln for ln in lines if ln.startswith("@@")), "")
    func = m.name.rsplit(".", 1)[-1].split("__mutmut_")[0]
    func = func.split("ǁ")[-1] if "ǁ" in func else func.removeprefix("x_")
    src = (ROOT / m.path).read_text(encoding="utf-8").splitlines()
    start = next((i for i, ln in enumerate(src) if re.match(rf"\s*(async\s+)?def {re.escape(func)}\(", ln)), 0)
    if old is not None:
        stripped = old.strip()
        hit = [i for i, ln in enumerate(src) if ln.strip() == stripped and i >= start]
        m.line = (hit[0] + 1) if hit else start + 1
    else:
        match = re.match(r"@@ -(\d+)", head)
        m.line = start + (int(match.group(1)) if match else 1)


def _in_scope(m: Mutant) -> bool:
    if m.path.startswith(WHOLE):
        return True
    if m.path in ESCAPING:
        changed = [ln for ln in m.diff.splitlines()[2:] if ln.startswith(("-", "+"))]
        return any(ESCAPE_LINE.search(ln) for ln in changed)
    return False


def _equivalent() -> dict[str, str]:
    out = {}
    if EQUIVALENT.is_file():
        for ln in EQUIVALENT.read_text(encoding="utf-8").splitlines():
            ln = ln.strip()
            if ln and not ln.startswith("#"):
                name, _, why = ln.partition(" ")
                if not why.strip():
                    raise SystemExit(f"{EQUIVALENT}: {name}: an equivalent mutant needs its reason")
                out[name] = why.strip()
    return out


def _sample(mutants: list[Mutant], n: int, seed: int) -> list[Mutant]:
    """``n`` mutants, stratified by file (each file's share of the scope, at least one per file), seeded."""
    by_file: dict[str, list[Mutant]] = defaultdict(list)
    for m in sorted(mutants, key=lambda x: x.name):
        by_file[m.path].append(m)
    total = sum(len(v) for v in by_file.values())
    rng = random.Random(seed)
    out = []
    for path in sorted(by_file):
        pool = by_file[path]
        k = min(len(pool), max(1, round(n * len(pool) / total)))
        out += rng.sample(pool, k)
    rng.shuffle(out)  # files interleaved: a run stopped early is still a random sample of the scope
    return out


def _run(m: Mutant, durations: dict[str, float]) -> Mutant:
    """The mutant against the tests that call its function, fastest first, stopping at the first failure."""
    if not m.tests:
        m.status = "no test"
        return m
    tests = sorted(m.tests, key=lambda t: durations.get(t, 0.0))
    longest = max(durations.get(t, 0.0) for t in tests)
    budget = 120.0 + 10.0 * sum(durations.get(t, 0.0) for t in tests)
    env = {**os.environ, "MUTANT_UNDER_TEST": m.name, "PY_IGNORE_IMPORTMISMATCH": "1"}
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-p", "no:randomly",
           "--rootdir=.", f"--timeout={int(max(60.0, 10.0 * longest))}", *tests]
    t0 = time.monotonic()
    try:
        r = subprocess.run(cmd, cwd=ROOT / "mutants", env=env, capture_output=True, text=True, timeout=budget)
    except subprocess.TimeoutExpired:
        m.status, m.seconds = "killed", time.monotonic() - t0  # hung past 10x the tests' own time: detected
        m.killer = "timeout (the tests ran past 10x their own time)"
        return m
    m.seconds = time.monotonic() - t0
    if r.returncode == 0:
        m.status = "survived"
    elif r.returncode == 1:
        m.status = "killed"
        failed = re.search(r"^FAILED (\S+)", r.stdout, re.M)
        m.killer = failed.group(1) if failed else ""
    else:
        m.status = f"error (pytest exit {r.returncode})"
        m.killer = (r.stdout + r.stderr).strip().splitlines()[-1:][0] if (r.stdout + r.stderr).strip() else ""
    return m


def _interval(k: int, n: int) -> tuple[float, float]:
    """Clopper–Pearson 95 % interval of a proportion ``k / n``."""
    from scipy.stats import beta

    lo = float(beta.ppf(0.025, k, n - k + 1)) if k > 0 else 0.0
    hi = float(beta.ppf(0.975, k + 1, n - k)) if k < n else 1.0
    return lo, hi


def _report(done: list[Mutant], scope: int, excluded: dict[str, str], n_equivalent_in_scope: int, seed: int,
            seconds: float) -> str:
    judged = [m for m in done if m.status in ("killed", "survived", "no test")]
    killed = sum(m.status == "killed" for m in judged)
    lo, hi = _interval(killed, len(judged)) if judged else (0.0, 1.0)
    out = ["# make mutate", "",
           f"{len(done)} mutants run of a sample (seed {seed}, stratified by file, in random order) of {scope} in "
           "scope; "
           f"{n_equivalent_in_scope} listed as equivalent left out; {seconds / 60:.1f} min.", "",
           f"**Kill rate {killed}/{len(judged)} = {100 * killed / max(len(judged), 1):.1f} % "
           f"(95 % interval {100 * lo:.1f}–{100 * hi:.1f} %)**; a mutant no test calls counts as survived.", "",
           "| file | sampled | killed | survived | no test | errors |", "|---|---|---|---|---|---|"]
    by_file: dict[str, list[Mutant]] = defaultdict(list)
    for m in done:
        by_file[m.path].append(m)
    for path in sorted(by_file):
        ms = by_file[path]
        out.append(f"| {path} | {len(ms)} | {sum(m.status == 'killed' for m in ms)} | "
                   f"{sum(m.status == 'survived' for m in ms)} | {sum(m.status == 'no test' for m in ms)} | "
                   f"{sum(m.status.startswith('error') for m in ms)} |")
    bad = [m for m in done if m.status not in ("killed",)]
    if bad:
        out += ["", "## Not killed", ""]
        for m in sorted(bad, key=lambda x: (x.path, x.line)):
            body = "\n".join(ln for ln in m.diff.splitlines()[2:] if ln.startswith(("-", "+")))
            out += [f"- `{m.path}:{m.line}` {m.status} — `{m.name}` ({len(m.tests)} tests, {m.seconds:.0f} s)",
                    "", "  ```diff", *("  " + ln for ln in body.splitlines()), "  ```"]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sample", type=int, default=int(os.environ.get("MUTATE_SAMPLE", "100")))
    ap.add_argument("--seed", type=int, default=int(os.environ.get("MUTATE_SEED", "1")))
    ap.add_argument("--jobs", type=int, default=int(os.environ.get("MUTATE_JOBS", "2")))
    ap.add_argument("--report", type=Path, default=ROOT / "mutants" / "report.md")
    ap.add_argument("--only", nargs="+", default=None, metavar="MUTANT",
                    help="run these mutants (e.g. the survivors of a report) instead of a sample")
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    mutants, durations = _prepare(args.jobs)
    for m in mutants:
        if m.path in ESCAPING:  # the diff decides whether the mutant touches the escaping
            _locate(m)
    excluded = _equivalent()
    scope = [m for m in mutants if _in_scope(m)]
    equivalent_in_scope = [m for m in scope if m.name in excluded]
    pool = [m for m in scope if m.name not in excluded]
    sample = _sample(pool, args.sample, args.seed) if args.only is None else [m for m in pool if m.name in args.only]
    for m in sample:
        if not m.diff:
            _locate(m)
    print(f"{len(mutants)} mutants generated, {len(scope)} in scope ({len(equivalent_in_scope)} equivalent), "
          f"running {len(sample)}", flush=True)
    done: list[Mutant] = []
    args.report.parent.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool_ex:
        for i, m in enumerate(pool_ex.map(lambda x: _run(x, durations), sample), 1):
            done.append(m)
            print(f"[{i}/{len(sample)}] {m.status:9s} {m.seconds:6.1f} s  {m.path}:{m.line}  {m.name}", flush=True)
            # the report so far after every mutant: a run stopped early still says what it measured
            text = _report(done, len(scope), excluded, len(equivalent_in_scope), args.seed, time.monotonic() - t0)
            args.report.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
