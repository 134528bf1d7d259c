"""Simulated identification cases with a known truth, and a Monte Carlo runner, for the engine tests.

Run as a script for the validation table: ``.venv/bin/python tests/engine_cases.py [runs]``.
"""

from __future__ import annotations

import functools
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from frfid.engine import Connection, identify
from frfid.frf import FRFData
from frfid.simulate import (
    PAPER_K,
    Structure,
    add_noise,
    noise_with_coherence,
    paper_beam,
    paper_modal_series,
    steel_bar,
    to_frfdata,
)
from frfid.units import make_units

IN_LBF = make_units("in", "lbf", "receptance")
LBF_PER_IN = IN_LBF.stiffness_to_si  # N/m per lbf/in




@dataclass
class Case:
    """Exact FRFs of both states and the truth; ``draw`` adds noise."""

    name: str
    frequency: np.ndarray
    dofs_conn: list[str]
    H_conn: np.ndarray
    free_parts: list[tuple[list[str], np.ndarray]]
    connections: list[Connection]
    truth: dict[str, dict[str, float]]
    units: object = None
    to_si: float = 1.0  # stiffness factor file units -> SI (damping scales the same way)
    kwargs: dict = field(default_factory=dict)

    def draw(self, level: float, rng: np.random.Generator | None, kind: str = "complex",
             coherence: tuple[float, int] | None = None) -> tuple[FRFData, list[FRFData]]:
        """Noisy data: ``level`` relative noise of ``kind``, or with ``coherence=(floor_fraction, averages)``
        measurement-like noise: relative ``level`` plus an absolute floor (the same instrument in both states)
        of ``floor_fraction`` × the median |H| of the free state."""
        floor = coherence[0] * float(np.median(np.abs(self.free_parts[0][1]))) if coherence else 0.0

        def noisy(H: np.ndarray, dofs: list[str], src: str) -> FRFData:
            if rng is None or (level == 0 and coherence is None):
                return to_frfdata(self.frequency, H, dofs, units=self.units, source=src)
            if coherence is not None:
                Hn, coh = noise_with_coherence(H, level, floor, coherence[1], rng)
                return to_frfdata(self.frequency, Hn, dofs, units=self.units, coherence=coh, source=src,
                                  averages=coherence[1])
            return to_frfdata(self.frequency, add_noise(H, level, rng, kind), dofs, units=self.units, source=src)

        conn = noisy(self.H_conn, self.dofs_conn, f"{self.name}_conn")
        frees = [noisy(H, d, f"{self.name}_free{i}") for i, (d, H) in enumerate(self.free_parts)]
        return conn, frees

    def errors(self, result) -> dict[str, dict[str, tuple[float, float, bool, bool]]]:
        """Per connection and parameter: (relative error, relative std error, interval covers the truth, the
        interval shrunk to half its width about its centre covers it)."""
        out = {}
        for cr in result.connections:
            row = {}
            for p, true in self.truth[cr.connection.name].items():
                est = cr.parameters[p]
                scale = self.to_si if p in ("stiffness", "damping") else 1.0
                t = true * scale
                ref = abs(t) if t != 0 else 1.0
                centre, half = 0.5 * (est.ci[0] + est.ci[1]), 0.5 * (est.ci[1] - est.ci[0])
                row[p] = ((est.value - t) / ref, est.std_error / ref, est.contains(t), abs(t - centre) <= 0.5 * half)
            out[cr.connection.name] = row
        return out


@functools.cache
def one_spring(n_lines: int = 800) -> Case:
    """One grounded spring–damper at the end of a steel bar, measured at that DOF only
    (docs/method.md, "Weights and noise propagation")."""
    s = Structure([steel_bar()]).ground("1Z+", 5e5, 100.0)
    f = np.linspace(5, 805, n_lines)
    d = ["1Z+"]
    return Case("one_spring", f, d, s.receptance(f, d), [(d, s.without_connections().receptance(f, d))],
                [Connection.ground("1Z+")], {"1Z+": {"stiffness": 5e5, "damping": 100.0}})


@functools.cache
def three_springs(n_lines: int = 800, extra: bool = False) -> Case:
    """A steel bar on three grounded spring–dampers, soft to very stiff (2e5, 1e6, 5e7 N/m), 5–805 Hz.

    ωd/k ranges over ~0.6–25 % (2e5 with d = 40), ~0.3–50 % (1e6 with d = 100), ~0.1–2 % (5e7 with d = 2000)
    in the band, which holds the first seven or so modes.
    """
    truth = {"3Z+": (2e5, 40.0), "11Z+": (1e6, 100.0), "19Z+": (5e7, 2000.0)}
    s = Structure([steel_bar()])
    for dof, (k, dd) in truth.items():
        s.ground(dof, k, dd)
    f = np.linspace(5, 805, n_lines)
    d = list(truth) + (["7Z+", "15Z+"] if extra else [])
    return Case("three_springs" + ("_extra" if extra else ""), f, d, s.receptance(f, d),
                [(d, s.without_connections().receptance(f, d))], [Connection.ground(x) for x in truth],
                {k: {"stiffness": v[0], "damping": v[1]} for k, v in truth.items()})


@functools.cache
def joined(n_lines: int = 997) -> Case:
    """Two steel bars joined by one spring–damper (11Z+ to 101Z+); each bar's free FRFs in its own dataset."""
    a, b = steel_bar(1, 0.6, 10), steel_bar(101, 0.8, 10)
    k, dd = 3e5, 60.0
    s = Structure([a, b]).pair("11Z+", "101Z+", k, dd)
    f = np.linspace(4, 1000, n_lines)
    da, db = ["6Z+", "11Z+"], ["101Z+", "106Z+"]
    return Case("joined", f, da + db, s.receptance(f, da + db),
                [(da, Structure([a]).receptance(f, da)), (db, Structure([b]).receptance(f, db))],
                [Connection.pair("11Z+", "101Z+")], {"11Z+:101Z+": {"stiffness": k, "damping": dd}})


@functools.cache
def paper(n_lines: int = 4000) -> Case:
    """The paper's modal series (eq. 15), 1 … 4000 rad/s, in/lbf; undamped, k = 1000 lbf/in."""
    w = np.arange(1, n_lines + 1, dtype=float)
    f = w / (2 * np.pi)
    hc = paper_modal_series(w, "connected")[:, None, None]
    hf = paper_modal_series(w, "free")[:, None, None]
    return Case("paper", f, ["1Z+"], hc, [(["1Z+"], hf)], [Connection.ground("1Z+")],
                {"1Z+": {"stiffness": PAPER_K, "damping": 0.0}}, IN_LBF, LBF_PER_IN)


@functools.cache
def paper_fe(k: float = PAPER_K, n_lines: int = 1280) -> Case:
    """The paper's tube as an FE model on one grounded spring ``k`` (lbf/in), 0.5–640 Hz, in/lbf."""
    s = paper_beam(k)
    f = np.arange(1, n_lines + 1) * 0.5
    d = ["1Z+"]
    return Case(f"paper_fe_{k:g}", f, d, s.receptance(f, d), [(d, s.without_connections().receptance(f, d))],
                [Connection.ground("1Z+")], {"1Z+": {"stiffness": k, "damping": 0.0}}, IN_LBF, LBF_PER_IN)


@dataclass
class MCStats:
    """Monte Carlo summary of one parameter (relative to the truth; ``undetermined`` runs have no interval and
    are left out of the other numbers)."""

    bias: float
    sd: float
    mean_se: float
    coverage: float
    max_abs: float
    undetermined: float = 0.0
    half_coverage: float = float("nan")
    """Coverage of the intervals shrunk to half their width (honest 95 % intervals: ≈ 67 %)."""
    n: int = 0
    """Datasets with an interval (the coverage's denominator)."""

    @property
    def cells(self) -> tuple[tuple[float, int], tuple[float, int]]:
        """``(coverage, n)`` of the intervals and of the half-width ones (:mod:`tests.coverage_checks`)."""
        return (self.coverage, self.n), (self.half_coverage, self.n)

    def __str__(self) -> str:
        und = f" undetermined {self.undetermined:.3f}" if self.undetermined else ""
        return (f"bias {self.bias:+.4f} sd {self.sd:.4f} se {self.mean_se:.4f} cover {self.coverage:.3f} "
                f"max|err| {self.max_abs:.4f}{und}")


def monte_carlo(case: Case, level: float, runs: int, seed: int = 1, kind: str = "complex",
                coherence: tuple[float, int] | None = None,
                run: Callable | None = None, **kw) -> dict[str, dict[str, MCStats]]:
    """Identify ``runs`` noisy datasets; relative errors and interval coverage per connection and parameter."""
    rng = np.random.default_rng(seed)
    run = run or identify
    rows: dict[tuple[str, str], list[tuple[float, float, bool, bool]]] = {}
    for _ in range(runs):
        conn, frees = case.draw(level, rng, kind, coherence)
        res = run(conn, frees, case.connections, **{**case.kwargs, **kw})
        for c, params in case.errors(res).items():
            for p, v in params.items():
                rows.setdefault((c, p), []).append(v)
    out: dict[str, dict[str, MCStats]] = {}
    for (c, p), v in rows.items():
        a = np.array(v, dtype=float)
        det = np.isfinite(a[:, 1])
        d = a[det] if det.any() else np.full((1, 4), np.nan)
        out.setdefault(c, {})[p] = MCStats(float(d[:, 0].mean()), float(d[:, 0].std()), float(d[:, 1].mean()),
                                           float(d[:, 2].mean()), float(np.abs(d[:, 0]).max()),
                                           float(1.0 - det.mean()), float(d[:, 3].mean()), int(det.sum()))
    return out


def _table(runs: int) -> None:  # pragma: no cover - the validation table of the report
    cases = [
        ("one spring, 5% complex", one_spring(), 0.05, "complex", None),
        ("one spring, 2% complex", one_spring(), 0.02, "complex", None),
        ("three springs, 5% complex", three_springs(), 0.05, "complex", None),
        ("three springs, 2% complex", three_springs(), 0.02, "complex", None),
        ("three springs, 2 more DOFs measured, 5%", three_springs(extra=True), 0.05, "complex", None),
        ("... same, extra_dofs=True (over-determined)", three_springs(extra=True), 0.05, "complex", None, True),
        ("joined, 2% complex", joined(), 0.02, "complex", None),
        ("paper series, ±10% magnitude", paper(), 0.10, "magnitude", None),
        ("three springs, coherence (1% + floor)", three_springs(), 0.01, "complex", (0.01, 20)),
    ]
    for name, case, level, kind, coh, *extra in cases:
        t0 = time.perf_counter()
        res = monte_carlo(case, level, runs, kind=kind, coherence=coh, extra_dofs=bool(extra))
        dt = time.perf_counter() - t0
        print(f"{name}  ({runs} runs, {dt:.1f} s)")
        for c, params in res.items():
            for p, st in params.items():
                print(f"   {c:12s} {p:10s} {st}")


if __name__ == "__main__":  # pragma: no cover
    _table(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
