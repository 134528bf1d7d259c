"""Shaker-test cases (:mod:`frfid.shaker`) with a known truth, and a Monte Carlo runner over them.

Run as a script for the table of docs/noise.md (which ``scripts/validate.py --block shaker`` prints and checks):
``.venv/bin/python tests/shaker_cases.py [runs]``.
"""

from __future__ import annotations

import functools
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from frfid.engine import Connection, identify
from frfid.frf import FRFData
from frfid.shaker import ShakerTest
from frfid.simulate import Structure, steel_bar

LAB = 0.03
"""Response noise of a good laboratory test (median coherence ≈ 0.999 with 29 averages)."""
NOISY = 0.1
"""A noisier test (median coherence ≈ 0.99)."""


@dataclass
class ShakerCase:
    """A structure in two states measured by a shaker test; the truth of its connections."""

    name: str
    connected: Structure
    free_parts: list[tuple[Structure, list[str]]]
    dofs: list[str]
    frequency: np.ndarray
    connections: list[Connection]
    truth: dict[str, dict[str, float]]
    options: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._exact: dict[tuple, list[np.ndarray]] = {}
        self._floors: dict[tuple[str, float], float] = {}

    def exact(self, test: ShakerTest) -> list[np.ndarray]:
        """Exact receptances of the connected state and each free part on the test's grid (computed once)."""
        key = (test.excitation, test.pad, test.averages if test.excitation == "random" else 0)
        if key not in self._exact:
            f = self.frequency
            self._exact[key] = ([test.exact(self.connected, f, self.dofs)] +
                                [test.exact(s, f, d) for s, d in self.free_parts])
        return self._exact[key]

    def draw(self, test: ShakerTest, rng: np.random.Generator, repeats: int = 1) -> tuple[FRFData, list[FRFData]]:
        """One shaker test of both states (the same sensors: the same absolute noise floor); ``repeats`` runs of
        each state kept as its records."""
        key = (test.quantity, test.response_noise)
        if key not in self._floors:
            self._floors[key] = test.floor_for([s for s, _ in self.free_parts], [d for _, d in self.free_parts],
                                               self.frequency)
        floor = self._floors[key]
        f = self.frequency
        exact = self.exact(test)
        conn = test.measure_receptance(exact[0], f, self.dofs, rng, floor, f"{self.name}_conn", repeats)
        frees = [test.measure_receptance(H, f, d, rng, floor, f"{self.name}_free{i}", repeats)
                 for i, (H, (_, d)) in enumerate(zip(exact[1:], self.free_parts, strict=True))]
        return conn, frees


def heavy_bar(first_node: int = 1, length: float = 1.0, n_elements: int = 20):
    """A 50 × 20 mm steel bar, 7.85 kg per metre."""
    return steel_bar(first_node, length, n_elements, width=0.05, height=0.02)


@functools.cache
def grounded(n_lines: int = 1024) -> ShakerCase:
    """A 7.9 kg steel bar (1 m, 50 × 20 mm) on three grounded spring–dampers: 2e5 and 1e6 N/m and a stiff
    5e7 N/m, measured at the three connection DOFs, 5–805 Hz."""
    truth = {"3Z+": (2e5, 40.0), "11Z+": (1e6, 100.0), "19Z+": (5e7, 2000.0)}
    s = Structure([heavy_bar()])
    for d, (k, c) in truth.items():
        s.ground(d, k, c)
    dofs = list(truth)
    return ShakerCase("grounded", s, [(s.without_connections(), dofs)], dofs, np.linspace(5.0, 805.0, n_lines),
                      [Connection.ground(d) for d in dofs],
                      {d: {"stiffness": k, "damping": c} for d, (k, c) in truth.items()})


@functools.cache
def joined(n_lines: int = 1024) -> ShakerCase:
    """Two steel bars (0.6 m and 0.8 m, 50 × 20 mm) joined by a soft (3e5 N/m) and a stiff (2e7 N/m)
    spring–damper, each bar's free state measured on its own, 4–1000 Hz."""
    a, b = heavy_bar(1, 0.6, 12), heavy_bar(101, 0.8, 16)
    truth = {"13Z+:117Z+": (3e5, 60.0), "9Z+:111Z+": (2e7, 800.0)}
    s = Structure([a, b])
    for name, (k, c) in truth.items():
        p, q = name.split(":")
        s.pair(p, q, k, c)
    da, db = ["9Z+", "13Z+"], ["111Z+", "117Z+"]
    return ShakerCase("joined", s, [(Structure([a]), da), (Structure([b]), db)], da + db,
                      np.linspace(4.0, 1000.0, n_lines), [Connection.pair(*n.split(":")) for n in truth],
                      {n: {"stiffness": k, "damping": c} for n, (k, c) in truth.items()})


@dataclass
class Tally:
    """Monte Carlo outcome of one parameter: relative errors, relative standard errors, coverage flags."""

    err: list[float] = field(default_factory=list)
    se: list[float] = field(default_factory=list)
    covered: list[bool] = field(default_factory=list)
    undetermined: int = 0
    half: list[bool] = field(default_factory=list)
    """Does the interval shrunk to half its width about its centre hold the truth (honest: ≈ 67 %)?"""

    def add(self, est, true: float) -> None:
        """Record one estimate (:class:`frfid.engine.result.Estimate`) of the true value ``true``."""
        if not np.isfinite(est.std_error):
            self.undetermined += 1
            return
        self.err.append((est.value - true) / true)
        self.se.append(est.std_error / true)
        self.covered.append(est.contains(true))
        self.half.append(abs(true - 0.5 * (est.ci[0] + est.ci[1])) <= 0.25 * (est.ci[1] - est.ci[0]))

    @property
    def n(self) -> int:
        return len(self.err)

    @property
    def coverage(self) -> float:
        return float(np.mean(self.covered)) if self.covered else float("nan")

    def __str__(self) -> str:
        e, s = np.array(self.err), np.array(self.se)
        if e.size == 0:
            return f"undetermined {self.undetermined}"
        return (f"cover {self.coverage:.3f}  bias {e.mean():+.2e}  sd {e.std():.2e}  se {np.sqrt(np.mean(s**2)):.2e}"
                f"  undetermined {self.undetermined}")


UNKNOWN_H1 = "H1 estimator's bias"
"""In the warning that the H1 bias cannot be estimated (no coherence): true of these files, never a false alarm."""


@dataclass
class ShakerRun:
    """All tallies of a Monte Carlo run, and the count of results carrying warnings (but the H1 one)."""

    tallies: dict[tuple[str, str], Tally]
    warned: int
    runs: int
    warnings: list[str]
    noise_models: set[str]


def monte_carlo(case: ShakerCase, test: ShakerTest, runs: int, seed: int = 0, **kw) -> ShakerRun:
    """Identify ``runs`` independent shaker tests of ``case``."""
    rng = np.random.default_rng(seed)
    tallies: dict[tuple[str, str], Tally] = {}
    warned = 0
    seen: list[str] = []
    models: set[str] = set()
    for _ in range(runs):
        conn, frees = case.draw(test, rng)
        res = identify(conn, frees, case.connections, **{**case.options, **kw})
        models.add(res.noise_model)
        w = list(res.warnings) + [x for c in res.connections for x in c.warnings]
        warned += any(UNKNOWN_H1 not in x for x in w)  # the H1 warning without coherence is true, not an alarm
        seen += w
        for cr in res.connections:
            for p, true in case.truth[cr.connection.name].items():
                tallies.setdefault((cr.connection.name, p), Tally()).add(cr.parameters[p], true)
    return ShakerRun(tallies, warned, runs, seen, models)


CELLS = [(grounded, LAB, False, "auto"), (grounded, LAB, False, "relative"), (grounded, LAB, True, "auto"),
         (grounded, NOISY, False, "auto"), (grounded, NOISY, False, "relative"), (grounded, NOISY, True, "auto"),
         (joined, LAB, False, "auto"), (joined, LAB, False, "relative"), (joined, LAB, True, "auto"),
         (joined, NOISY, False, "auto"), (joined, NOISY, False, "relative"), (joined, NOISY, True, "auto")]
"""(case, response noise, coherence written, noise option) of the table in docs/noise.md."""


HEADER = ("| case | noise | coherence in file | model used | connection | coverage k / d [%] | se / sd k / d | "
          "not determined | runs warned |\n|---|---|---|---|---|---|---|---|---|")


def table_rows(runs: int, seed: int = 1):
    """Rows of :func:`markdown_table`, one cell at a time: per cell the noise model used, coverage of the 95 %
    intervals, predicted se / observed sd, not-determined results and results carrying a warning."""
    for make, level, coh, noise in CELLS:
        case = make()
        r = monte_carlo(case, ShakerTest(response_noise=level, coherence=coh), runs, seed=seed, noise=noise)
        tag = "lab" if level == LAB else "noisy"
        rows = []
        for c in case.truth:
            k, d = r.tallies[(c, "stiffness")], r.tallies[(c, "damping")]
            rows.append(f"| {case.name} | {tag} | {'yes' if coh else 'no'} | {'/'.join(sorted(r.noise_models))} | "
                        f"`{c}` | {_cov(k)} / {_cov(d)} | {_ratio(k)} / {_ratio(d)} | {k.undetermined} of {runs} | "
                        f"{r.warned} |")
        yield "\n".join(rows)


def _ratio(t: Tally) -> str:
    return "—" if t.n < 3 else f"{np.sqrt(np.mean(np.square(t.se))) / np.std(t.err):.2f}"


def _cov(t: Tally) -> str:
    return "—" if t.n == 0 else f"{100 * t.coverage:.1f}"


def markdown_table(runs: int, seed: int = 1) -> str:
    """The table of docs/noise.md (Markdown)."""
    return "\n".join([HEADER, *table_rows(runs, seed)])


def _main(argv: list[str]) -> None:  # pragma: no cover - the table of docs/noise.md
    runs = int(argv[0]) if argv else 150
    t0 = time.perf_counter()
    print(HEADER, flush=True)
    for rows in table_rows(runs):
        print(rows, flush=True)
    print(f"\n<!-- tests/shaker_cases.py {runs}: {time.perf_counter() - t0:.0f} s -->")


if __name__ == "__main__":  # pragma: no cover
    _main(sys.argv[1:])
