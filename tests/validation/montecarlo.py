"""Validation scenarios with a known truth and the Monte Carlo machinery shared by the tests and
``scripts/validate.py``.

A :class:`Scenario` holds exact FRFs of both states (in its own file units) and the true connection parameters;
:func:`run` identifies many noisy copies of it and keeps every estimate, standard error and interval, from which
:class:`ParamRuns` gives bias, scatter and coverage. :func:`coverage_bounds` turns "the 95 % intervals cover the
truth 95 % of the time" into an acceptance range for a finite number of datasets (binomial distribution).

The FE scenarios are not the engine's own test cases (``tests/engine_cases.py``): other beams, materials, DOFs,
bands and connection values. They were not held out from the engine's development, though: the stiff
connections here (Fig. 7's 1e6 lbf/in, the 1e8 N/m spring) drove changes of the entry screening
(docs/validation.md says which).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from frfid.engine import Connection, Result, identify
from frfid.frf import FRFData
from frfid.simulate import (
    PAPER_K,
    Beam,
    Structure,
    add_noise,
    noise_with_coherence,
    paper_beam,
    paper_modal_series,
    steel_bar,
    to_frfdata,
)
from frfid.units import Units, make_units

IN_LBF = make_units("in", "lbf", "receptance")
"""File units of the paper's example (receptance in/lbf)."""
SI = make_units("m", "N", "receptance")


# ---------------------------------------------------------------------- noise
@dataclass(frozen=True)
class Noise:
    """How a dataset is contaminated.

    Attributes
    ----------
    kind
        ``"none"``; ``"complex"`` (circular complex Gaussian, std ``level`` relative to |H|); ``"magnitude"``
        (the paper's ``H (1 + α)``, ``|α| ≤ level`` uniform); ``"coherence"`` (relative ``level`` plus an absolute
        floor, with the coherence an H1 estimate would report, see :func:`frfid.simulate.noise_with_coherence`).
    level
        Relative noise level.
    floor
        ``"coherence"`` only: the absolute noise floor as a fraction of the median |H| of the free state(s) (the
        same instrument measures both states).
    averages
        ``"coherence"`` only: number of averages behind the FRF estimate.
    """

    kind: str = "complex"
    level: float = 0.0
    floor: float = 0.0
    averages: int = 20

    @property
    def label(self) -> str:
        if self.kind == "none" or (self.level == 0 and self.kind != "coherence"):
            return "exact"
        if self.kind == "magnitude":
            return f"±{100 * self.level:g} % magnitude"
        if self.kind == "coherence":
            return f"{100 * self.level:g} % + floor {100 * self.floor:g} % (coherence, {self.averages} avg.)"
        return f"{100 * self.level:g} % complex"


EXACT = Noise("none")
COHERENCE = Noise("coherence", 0.01, floor=0.001, averages=20)
"""Measurement-like noise of the coherence case: 1 % relative plus a floor of 0.1 % of the free state's median |H|."""


# ---------------------------------------------------------------------- scenarios
@dataclass
class Scenario:
    """Exact FRFs of both states and the truth.

    Attributes
    ----------
    name, description
        Short name and a sentence for the tables.
    frequency
        Hz.
    conn_dofs
        DOFs of the connected-state FRF matrix.
    H_conn
        Connected-state receptance in :attr:`units`, ``(n, m, m)``.
    free_parts
        ``[(dofs, H)]``: free-state receptance, one entry per separately measured substructure.
    connections
        What to identify.
    truth
        ``{connection name: {parameter: value}}`` in file units (force/length, force s/length); only these
        parameters are evaluated.
    units
        File units of the FRFs.
    options
        Extra keyword arguments of :func:`frfid.engine.identify`.
    """

    name: str
    description: str
    frequency: np.ndarray
    conn_dofs: list[str]
    H_conn: np.ndarray
    free_parts: list[tuple[list[str], np.ndarray]]
    connections: list[Connection]
    truth: dict[str, dict[str, float]]
    units: Units = SI
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def to_si(self) -> float:
        """SI value = file value × this, for stiffness and viscous damping alike."""
        return self.units.stiffness_to_si

    def truth_si(self, connection: str, parameter: str) -> float:
        return self.truth[connection][parameter] * self.to_si

    def data(self, noise: Noise = EXACT, rng: np.random.Generator | None = None) -> tuple[FRFData, list[FRFData]]:
        """Connected and free :class:`FRFData` (SI inside, file units recorded), noisy as ``noise`` says."""
        if noise.kind != "none" and rng is None:
            raise ValueError("a noisy dataset needs a random generator")
        floor = 0.0
        if noise.kind == "coherence":
            floor = noise.floor * float(np.median(np.concatenate([np.abs(H).ravel() for _, H in self.free_parts])))

        def make(H: np.ndarray, dofs: list[str], src: str) -> FRFData:
            coh, avg = None, None
            if noise.kind in ("complex", "magnitude"):
                H = add_noise(H, noise.level, rng, kind=noise.kind)
            elif noise.kind == "coherence":
                H, coh = noise_with_coherence(H, noise.level, floor, noise.averages, rng)
                avg = noise.averages
            return to_frfdata(self.frequency, H, dofs, units=self.units, coherence=coh, source=src, averages=avg)

        conn = make(self.H_conn, self.conn_dofs, f"{self.name}_conn")
        frees = [make(H, d, f"{self.name}_free{i}") for i, (d, H) in enumerate(self.free_parts)]
        return conn, frees

    def identify(self, noise: Noise = EXACT, rng: np.random.Generator | None = None, **kw: Any) -> Result:
        conn, frees = self.data(noise, rng)
        return identify(conn, frees, self.connections, **{**self.options, **kw})


def aluminium_beam(first_node: int = 1, length: float = 1.2, n_elements: int = 24) -> Beam:
    """50 x 8 mm aluminium bar (E = 70 GPa, 2700 kg/m³), light Rayleigh damping, SI."""
    b, h = 0.05, 0.008
    return Beam(length, 70e9 * b * h**3 / 12, 2700 * b * h, n_elements=n_elements, first_node=first_node,
                rayleigh=(1.0, 1e-6))


def steel_beam(first_node: int = 1, length: float = 0.7, n_elements: int = 14) -> Beam:
    """30 x 12 mm steel bar (E = 210 GPa, 7850 kg/m³), light Rayleigh damping, SI."""
    return steel_bar(first_node, length, n_elements, width=0.03, height=0.012)


GROUNDED_TRUTH: dict[str, tuple[float, float]] = {
    "1Z+": (2.0e4, 8.0), "7Z+": (3.0e5, 60.0), "15Z+": (3.0e6, 300.0), "25Z+": (1.0e8, 5000.0)}
"""DOF -> (k N/m, d N s/m) of the grounded scenario: soft to very stiff."""
LAP_TRUTH: dict[str, tuple[float, float]] = {"15Z+:101Z+": (4.0e5, 40.0), "13Z+:103Z+": (2.0e6, 150.0)}
"""Pair -> (k N/m, d N s/m) of the lap-joint scenario."""


@functools.cache
def grounded(n_lines: int = 600) -> Scenario:
    """A free-free aluminium bar (1.2 m) on four grounded spring–dampers, soft (2e4 N/m) to very stiff
    (1e8 N/m), measured at the four connection DOFs, 10–1000 Hz."""
    s = Structure([aluminium_beam()])
    for dof, (k, d) in GROUNDED_TRUTH.items():
        s.ground(dof, k, d)
    f = np.linspace(10.0, 1000.0, n_lines)
    dofs = list(GROUNDED_TRUTH)
    return Scenario("grounded", "aluminium bar on 4 grounded spring–dampers, 2e4 … 1e8 N/m", f, dofs,
                    s.receptance(f, dofs), [(dofs, s.without_connections().receptance(f, dofs))],
                    [Connection.ground(d) for d in dofs],
                    {d: {"stiffness": k, "damping": c} for d, (k, c) in GROUNDED_TRUTH.items()})


@functools.cache
def lap_joint(n_lines: int = 800) -> Scenario:
    """Two substructures, a steel bar (0.7 m, nodes 1–15) and an aluminium bar (0.9 m, nodes 101–119), joined by
    two spring–dampers (a lap joint with two fasteners); each bar's free FRFs in its own dataset; three DOFs
    measured on each bar, 5–1000 Hz."""
    a, b = steel_beam(1, 0.7, 14), aluminium_beam(101, 0.9, 18)
    s = Structure([a, b])
    for name, (k, d) in LAP_TRUTH.items():
        p, q = name.split(":")
        s.pair(p, q, k, d)
    f = np.linspace(5.0, 1000.0, n_lines)
    da, db = ["8Z+", "13Z+", "15Z+"], ["101Z+", "103Z+", "110Z+"]
    return Scenario("lap joint", "steel and aluminium bars joined by 2 spring–dampers, free states in 2 files", f,
                    da + db, s.receptance(f, da + db),
                    [(da, Structure([a]).receptance(f, da)), (db, Structure([b]).receptance(f, db))],
                    [Connection.pair(*n.split(":")) for n in LAP_TRUTH],
                    {n: {"stiffness": k, "damping": c} for n, (k, c) in LAP_TRUTH.items()})


PAPER_OMEGA = np.arange(1.0, 4001.0)
"""The paper's grid: 4000 lines over 0–4000 rad/s, 0 left out (rigid-body modes)."""


@functools.cache
def paper_series(resonance_error: tuple[int, float] | None = None) -> Scenario:
    """The paper's eq. (15) modal series, 1 … 4000 rad/s, in/lbf, k = 1000 lbf/in (undamped: only k is
    evaluated); ``resonance_error`` shifts a connected-state natural frequency (its Fig. 5)."""
    w = PAPER_OMEGA
    hc = paper_modal_series(w, "connected", resonance_error)[:, None, None]
    hf = paper_modal_series(w, "free")[:, None, None]
    tag = "" if resonance_error is None else f", mode {resonance_error[0]} off by {100 * resonance_error[1]:g} %"
    return Scenario("paper series" + tag, "the paper's eq. (15) modal series" + tag, w / (2 * np.pi), ["1Z+"], hc,
                    [(["1Z+"], hf)], [Connection.ground("1Z+")], {"1Z+": {"stiffness": PAPER_K}}, IN_LBF)


@functools.cache
def paper_fe(k: float = PAPER_K, n_lines: int = 1280) -> Scenario:
    """The paper's steel tube as frfid's FE model (:func:`frfid.simulate.paper_beam`) on one grounded spring
    ``k`` lbf/in, 0.5–640 Hz (≈ 3–4000 rad/s), in/lbf; the connection is undamped: only k is evaluated."""
    s = paper_beam(k)
    f = np.arange(1, n_lines + 1) * (640.0 / n_lines)
    d = ["1Z+"]
    return Scenario(f"paper FE k={k:g}", f"the paper's tube (FE) on {k:g} lbf/in", f, d, s.receptance(f, d),
                    [(d, s.without_connections().receptance(f, d))], [Connection.ground("1Z+")],
                    {"1Z+": {"stiffness": k}}, IN_LBF)


ACCURACY_LEVELS = (0.005, 0.02, 0.05)
"""Noise levels of the accuracy table."""
FLOORS: dict[tuple[str, float], tuple[float, float]] = {
    **{("grounded", lv): (0.02, 0.15) for lv in ACCURACY_LEVELS},
    ("lap joint", 0.005): (0.01, 0.05), ("lap joint", 0.02): (0.01, 0.05), ("lap joint", 0.05): (0.02, 0.15),
}
"""(scenario name, noise level) -> floors on every dataset's |relative error| of (k, d)."""


# ---------------------------------------------------------------------- Monte Carlo
@dataclass
class ParamRuns:
    """Every dataset's estimate of one parameter (SI), with the truth.

    ``se`` is infinite for runs the engine reported as not determined; those are counted in
    :attr:`undetermined` and left out of the other statistics.
    """

    connection: str
    parameter: str
    truth: float
    value: np.ndarray
    se: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @property
    def _ok(self) -> np.ndarray:
        return np.isfinite(self.se)

    @property
    def n(self) -> int:
        return int(self._ok.sum())

    @property
    def undetermined(self) -> int:
        return int((~self._ok).sum())

    @property
    def rel_err(self) -> np.ndarray:
        return (self.value[self._ok] - self.truth) / abs(self.truth)

    @property
    def rel_se(self) -> np.ndarray:
        return self.se[self._ok] / abs(self.truth)

    @property
    def bias(self) -> float:
        return float(self.rel_err.mean())

    @property
    def sd(self) -> float:
        return float(self.rel_err.std(ddof=1)) if self.n > 1 else math.nan

    @property
    def rms(self) -> float:
        return float(np.sqrt(np.mean(self.rel_err**2)))

    @property
    def max_abs(self) -> float:
        return float(np.abs(self.rel_err).max())

    def quantile_abs(self, q: float = 0.95) -> float:
        return float(np.quantile(np.abs(self.rel_err), q))

    @property
    def mean_se(self) -> float:
        """Root-mean-square predicted standard error (relative): compare with :attr:`sd`."""
        return float(np.sqrt(np.mean(self.rel_se**2)))

    def covered(self, scale: float = 1.0) -> np.ndarray:
        """Per run: does the interval, its half-width scaled by ``scale``, contain the truth?"""
        ok = self._ok
        centre = 0.5 * (self.lo[ok] + self.hi[ok])
        half = 0.5 * (self.hi[ok] - self.lo[ok]) * scale
        return np.abs(centre - self.truth) <= half

    def coverage(self, scale: float = 1.0) -> float:
        return float(self.covered(scale).mean())


@dataclass
class MCRun:
    """The outcome of :func:`run`."""

    scenario: Scenario
    noise: Noise
    n: int
    seed: int
    seconds: float
    params: dict[tuple[str, str], ParamRuns]
    warned: int
    """Number of datasets whose result carried at least one warning."""
    used_lines: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    """Per dataset: the number of lines the fit used (of ``scenario.frequency.size``)."""

    @property
    def collapsed(self) -> int:
        """Datasets whose fit kept fewer than a tenth of the lines."""
        return int(np.sum(self.used_lines < 0.1 * self.scenario.frequency.size))

    def __getitem__(self, key: tuple[str, str]) -> ParamRuns:
        return self.params[key]

    def __iter__(self):
        return iter(self.params.values())


def run(scenario: Scenario, noise: Noise, n: int, seed: int = 0, **kw: Any) -> MCRun:
    """Identify ``n`` independently noisy datasets of ``scenario`` (seeded)."""
    rng = np.random.default_rng(seed)
    keys = [(c, p) for c, ps in scenario.truth.items() for p in ps]
    rows = {k: np.zeros((n, 4)) for k in keys}
    warned = 0
    used = np.zeros(n, int)
    t0 = time.perf_counter()
    for i in range(n):
        res = scenario.identify(noise, rng, **kw)
        warned += bool(res.warnings or any(c.warnings for c in res.connections))
        used[i] = res.lines["used"]
        for c, p in keys:
            est = res[c].parameters[p]
            rows[(c, p)][i] = (est.value, est.std_error, est.ci[0], est.ci[1])
    dt = time.perf_counter() - t0
    params = {(c, p): ParamRuns(c, p, scenario.truth_si(c, p), *rows[(c, p)].T) for c, p in keys}
    return MCRun(scenario, noise, n, seed, dt, params, warned, used)


def coverage_bounds(n: int, p: float = 0.95, alpha: float = 0.002) -> tuple[float, float]:
    """Acceptance range of an observed coverage fraction over ``n`` datasets when the true coverage is ``p``:
    outside it with probability ``alpha`` at most (two-sided, binomial)."""
    from scipy.stats import binom

    lo = binom.ppf(alpha / 2, n, p)
    hi = binom.isf(alpha / 2, n, p)
    return float(lo) / n, float(hi) / n



def calibration_failures(coverage: Sequence[float], counts: Sequence[int], labels: Sequence[str], p: float = 0.95,
                         alpha: float = 0.002) -> list[str]:
    """What is wrong with many coverage fractions at once (e.g. every band of a Monte Carlo cell), if anything.

    Two tests, each of which a true coverage ``p`` fails with probability at most about ``alpha``:

    * each fraction inside its binomial acceptance range at the family-wise level ``alpha`` (Bonferroni: the
      range of :func:`coverage_bounds` at ``alpha / m`` for ``m`` fractions). A per-value range at ``alpha``
      would fail a perfect method in ``1 − (1 − alpha)^m`` of the runs: ~6 % of them for 30 band values;
    * the fractions scatter about ``p`` no more than binomial noise allows: ``Σ n_i (c_i − p)² / (p (1 − p))``
      below the ``1 − alpha`` quantile of χ² on ``m`` degrees of freedom. This keeps the power the wider
      per-value ranges give up: several bands off by a little fail it together.

    Returns
    -------
    One message per failure (empty: calibrated).
    """
    from scipy.stats import binom, chi2

    cov, n = np.asarray(coverage, dtype=float), np.asarray(counts, dtype=float)
    m = int(cov.size)
    a = alpha / max(m, 1)
    lo, hi = binom.ppf(a / 2, n, p) / n, binom.isf(a / 2, n, p) / n  # coverage_bounds, for all at once
    out = [f"{label}: coverage {c:.3f} outside {lo_i:.3f}–{hi_i:.3f} (family-wise {alpha:g} over {m})"
           for c, lo_i, hi_i, label in zip(cov, lo, hi, labels, strict=True) if not lo_i <= c <= hi_i]
    x = float(np.sum(n * (cov - p) ** 2) / (p * (1.0 - p)))
    limit = float(chi2.isf(alpha, m)) if m else math.inf
    if x > limit:
        out.append(f"coverages scatter about {p:g} beyond binomial noise: χ² = {x:.1f} > {limit:.1f} on {m} dof")
    return out

# ---------------------------------------------------------------------- tables (Markdown)
def _pct(x: float, digits: int = 2) -> str:
    return "—" if not math.isfinite(x) else f"{100 * x:.{digits}f}"


def _g(x: float) -> str:
    return f"{x:.3g}"


def accuracy_table(runs: Sequence[MCRun]) -> str:
    """Markdown: per scenario, noise level and connection, the relative errors of k and d."""
    head = ("| case | noise | connection | k true [N/m] | k: bias / sd / max \\|err\\| [%] | d true [N s/m] | "
            "d: bias / sd / max \\|err\\| [%] |\n|---|---|---|---|---|---|---|")
    lines = [head]
    for r in runs:
        for c in r.scenario.truth:
            k, d = r.params.get((c, "stiffness")), r.params.get((c, "damping"))

            def cell(pr: ParamRuns | None) -> str:
                if pr is None:
                    return "—"
                return f"{_pct(pr.bias, 3)} / {_pct(pr.sd, 3)} / {_pct(pr.max_abs, 2)}"

            lines.append(f"| {r.scenario.name} | {r.noise.label} | `{c}` | {_g(k.truth) if k else '—'} | {cell(k)} | "
                         f"{_g(d.truth) if d else '—'} | {cell(d)} |")
    return "\n".join(lines)


def coverage_table(runs: Sequence[MCRun]) -> str:
    """Markdown: coverage of the 95 % intervals, and the predicted standard error against the observed scatter."""
    lines = ["| case | noise | datasets | connection | parameter | coverage [%] | predicted se / observed sd | "
             "bias / sd |", "|---|---|---|---|---|---|---|---|"]
    for r in runs:
        for pr in r:
            ratio = pr.mean_se / pr.sd if pr.sd > 0 else math.nan
            und = f" ({pr.undetermined} undetermined)" if pr.undetermined else ""
            lines.append(f"| {r.scenario.name} | {r.noise.label} | {r.n}{und} | `{pr.connection}` | {pr.parameter} | "
                         f"{100 * pr.coverage():.1f} | {ratio:.2f} | {pr.bias / pr.sd:+.2f} |")
    return "\n".join(lines)


def accuracy_summary(runs: Sequence[MCRun], floors: dict[tuple[str, float], tuple[float, float]] | None = None) -> str:
    """Markdown, one row per scenario and noise level: the worst connection's sd and max |error| of k and d."""
    lines = ["| case | noise | datasets | k: worst sd / max \\|err\\| [%] | d: worst sd / max \\|err\\| [%] | "
             "floor k / d [%] |", "|---|---|---|---|---|---|"]
    for r in runs:
        cells = []
        for p in ("stiffness", "damping"):
            prs = [pr for pr in r if pr.parameter == p]
            cells.append(f"{_pct(max(pr.sd for pr in prs))} / {_pct(max(pr.max_abs for pr in prs))}")
        fl = (floors or {}).get((r.scenario.name, r.noise.level))
        fcell = f"{100 * fl[0]:g} / {100 * fl[1]:g}" if fl else "—"
        lines.append(f"| {r.scenario.name} | {r.noise.label} | {r.n} | {cells[0]} | {cells[1]} | {fcell} |")
    return "\n".join(lines)


def coverage_summary(runs: Sequence[MCRun]) -> str:
    """Markdown, one row per case: the range of coverage and of predicted se / observed sd over its parameters."""
    lines = ["| case | noise | datasets | coverage of k [%] | coverage of d [%] | predicted se / observed sd | "
             "max \\|bias\\| / sd |", "|---|---|---|---|---|---|---|"]
    def span(r: MCRun, p: str) -> str:
        c = [100 * pr.coverage() for pr in r if pr.parameter == p]
        return f"{min(c):.1f}–{max(c):.1f}"

    for r in runs:
        ratio = [pr.mean_se / pr.sd for pr in r]
        bias = max(abs(pr.bias) / pr.sd for pr in r)
        lines.append(f"| {r.scenario.name} | {r.noise.label} | {r.n} | {span(r, 'stiffness')} | {span(r, 'damping')} | "
                     f"{min(ratio):.2f}–{max(ratio):.2f} | {bias:.2f} |")
    return "\n".join(lines)
