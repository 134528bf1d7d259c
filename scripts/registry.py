"""The measured blocks of README.md and docs/*.md: NAME -> the function that recomputes it.

Each function returns a :class:`scripts.blocks.Text` whose numbers carry their tolerance (``scripts/blocks.py``
says which kind gets which). Monte Carlo runs shared by several blocks are computed once per process
(``functools.cache``). Print one block with ``.venv/bin/python scripts/validate.py --block NAME``; check them all
with ``scripts/validate.py --check`` (``make validate``).
"""

from __future__ import annotations

import functools
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from scripts.blocks import (  # noqa: E402
    EXACT,
    MACHINE,
    Block,
    Free,
    MonteCarlo,
    Num,
    Relative,
    Text,
    Verdict,
    num,
    verdict,
)

REGISTRY: dict[str, Block] = {}


def block(name: str, minutes: float, what: str, group: str | None = None
          ) -> Callable[[Callable[[], Text]], Callable[[], Text]]:
    """Register ``fn`` as the block ``name``. ``minutes``: its rough cost on one idle core; ``group``: blocks that
    share a Monte Carlo run are computed in one process (default: the block alone); ``"timing"`` blocks are
    computed last, alone on the machine."""

    def deco(fn: Callable[[], Text]) -> Callable[[], Text]:
        if name in REGISTRY:
            raise ValueError(f"block {name!r} registered twice")
        REGISTRY[name] = Block(name, fn, minutes, what, group or name)
        return fn

    return deco


# ---------------------------------------------------------------------- Monte Carlo standard errors
def se_coverage(p: float, n: int) -> float:
    """Standard error of a coverage fraction ``p`` over ``n`` datasets (Agresti–Coull: never 0)."""
    pt = (p * n + 2.0) / (n + 4.0)
    return math.sqrt(pt * (1.0 - pt) / (n + 4.0))


def se_mean(sd: float, n: int) -> float:
    return sd / math.sqrt(n)


def se_sd(sd: float, n: int) -> float:
    """Standard error of a standard deviation (normal errors); also of a ratio se / sd, relative to it."""
    return sd / math.sqrt(2.0 * max(n - 1, 1))


def se_max(sd: float) -> float:
    """Spread of the largest |error| of a few hundred normal errors of scatter ``sd`` (≈ 0.4 sd: Gumbel)."""
    return 0.4 * sd


def pct(x: float, digits: int, se: float | None = None) -> Num:
    """A fraction printed in per cent; ``se`` (of the fraction) makes it a Monte Carlo number."""
    return num(x, f".{digits}f", EXACT if se is None else MonteCarlo(100 * se), scale=100.0)


def mcn(x: float, fmt: str, se: float, scale: float = 1.0) -> Num:
    return num(x, fmt, MonteCarlo(se * scale), scale=scale)


def ex(x: float, fmt: str, scale: float = 1.0) -> Num:
    return num(x, fmt, EXACT, scale=scale)


# ====================================================================== docs/validation.md: the paper
@functools.cache
def _fig4():
    from tests.validation import paper as pp

    return pp.fig4()


@block("paper-fig4", 0.1, "the paper's Fig. 4: exact FRFs")
def paper_fig4() -> Text:
    from tests.validation import montecarlo as mc
    from tests.validation import paper as pp

    f4 = _fig4()
    sc = mc.paper_series()
    est = sc.identify()["1Z+"]["stiffness"]
    lo, hi = est.ci[0] / sc.to_si, est.ci[1] / sc.to_si
    t = Text()
    t.f("**Fig. 4 — exact FRFs.** Per-line k(ω) is within 1 % / 2 % / 5 % of 1000 lbf/in on {} % / {} % / {} % of "
        "the lines; the {} lines off by more than 5 % all lie within {} rad/s of an antiresonance ({}, {}, {} rad/s — "
        "the same in both states: the zeros of a point receptance are the resonances with that DOF held, whatever "
        "the spring on it). Estimate **{} lbf/in** ({} %), 95 % interval {}–{} lbf/in (± {}). The slow drift of "
        "k(ω) to {} lbf/in at 4000 rad/s is the published series' truncation after 11 modes: frfid's FE model of "
        "the same tube gives every line within {} (relative) of 1000.\n",
        pct(f4.within[0.01], 1), pct(f4.within[0.02], 1), pct(f4.within[0.05], 1), ex(f4.n_off, "d"),
        ex(f4.off_dist, ".0f"), *(ex(z, ".1f") for z in f4.zeros), ex(f4.k_hat, ".2f"),
        ex(f4.k_hat / pp.K - 1, "+.3f", 100), ex(lo, ".2f"), ex(hi, ".2f"), ex(0.5 * (hi - lo), ".2f"),
        ex(f4.k[-1], ".0f"), ex(f4.fe_max_dev, ".0e"))
    return t


@block("paper-fig5", 0.1, "the paper's Fig. 5: 1 % error in one resonance")
def paper_fig5() -> Text:
    from tests.validation import paper as pp

    t = Text()
    t.line("| mode shifted | antiresonance H_free → H_conn [rad/s] | poles of k(ω) found [rad/s] | estimate [lbf/in] "
           "| error [%] | lines rejected |")
    t.line("|---|---|---|---|---|---|")
    for mode in (1, 2, 3):
        r = pp.fig5(mode)
        rej = sum(v for k, v in r.lines["excluded"].items() if k in ("sensitive", "outlier"))
        t.f(f"| {mode} | {{}} → {{}} | {', '.join(['{}'] * len(r.poles))} | {{}} | {{}} | {{}} of 4000 |\n",
            ex(r.zero_free, ".2f"), ex(r.zero_conn, ".2f"), *(ex(p, ".1f") for p in r.poles), ex(r.k_hat, ".2f"),
            ex(r.k_hat / pp.K - 1, "+.3f", 100), ex(rej, "d"))
    return t


FIG6_SEED, FIG6_REFERENCE_SEED, FIG6_REPS = 6, 7, 200


@functools.cache
def _fig6() -> np.ndarray:
    from tests.validation import paper as pp

    return pp.fig6(FIG6_REPS, seed=FIG6_SEED)


@functools.cache
def _fig6_reference() -> np.ndarray:
    """The per-line averages of 200 other repetitions (another seed): no engine involved."""
    from tests.validation import montecarlo as mc
    from tests.validation import paper as pp

    sc = mc.paper_series()
    rng = np.random.default_rng(FIG6_REFERENCE_SEED)
    rows = []
    for _ in range(FIG6_REPS):
        conn, frees = sc.data(pp.FIG6_NOISE, rng)
        a = pp.LineAverages.of(conn, frees[0], sc.to_si)
        rows.append((a.plain_mean, a.median, a.weighted))
    return np.array(rows)


@block("paper-fig6", 2, "the paper's Fig. 6: ±10 % magnitude noise, 200 repetitions")
def paper_fig6() -> Text:
    from tests.validation import paper as pp

    a, ref = _fig6(), _fig6_reference()
    n = a.shape[0]
    t = Text()
    t.line(f"| estimator of k (true 1000 lbf/in), {n} repetitions | mean [lbf/in] | std [lbf/in] | max \\|error\\| [%] "
           "| mean, std of another 200 repetitions [lbf/in] |")
    t.line("|---|---|---|---|---|")
    for j, name in enumerate(pp.FIG6_COLUMNS):
        col = a[:, j]
        sd = float(col.std(ddof=1))
        cell = name.replace("|", "\\|")
        t.f(f"| {cell} | {{}} | {{}} | {{}} | ", mcn(col.mean(), ".1f", se_mean(sd, n)), mcn(sd, ".1f", se_sd(sd, n)),
            mcn(np.abs(col / pp.K - 1).max(), ".2f", se_max(sd / pp.K), 100))
        if j < ref.shape[1]:
            r = ref[:, j]
            t.line("{}, {} |", ex(r.mean(), ".1f"), ex(r.std(ddof=1), ".1f"))
        else:
            t.line("— |")
    k, se, cov, warned, marked = a[:, 3], a[:, 4], a[:, 5].mean(), a[:, 6].mean(), a[:, 7].mean()
    sd = float(k.std(ddof=1))
    t.line()
    t.f("frfid's standard error is right ({} lbf/in predicted, {} observed), but its 95 % interval covers 1000 "
        "lbf/in in only {} % of the repetitions: magnitude-only noise is real, not circular, and 1/(1 + α) carries "
        "a second-order bias of + var α = +0.33 % that a first-order interval does not contain (the mean estimate is "
        "{} % high, {} standard errors). {} % of these results say so in a warning, and {} % mark the stiffness "
        "interval unreliable (its bias bound reaches half a standard error), so `--expect` and `--max-rel-ci` fail "
        "on them. With circular complex noise (what an FFT analyser's H1 estimate has) there is no such bias (next "
        "sections).\n",
        mcn(np.sqrt(np.mean(se**2)), ".2f", se_sd(sd, n)), mcn(sd, ".2f", se_sd(sd, n)),
        pct(cov, 0, se_coverage(cov, n)), mcn(k.mean() / pp.K - 1, "+.2f", se_mean(sd / pp.K, n), 100),
        mcn((k.mean() - pp.K) / np.mean(se), ".1f", 1 / math.sqrt(n)), pct(warned, 0, se_coverage(warned, n)),
        pct(marked, 0, se_coverage(marked, n)))
    return t


@functools.cache
def _fig7():
    from tests.validation import paper as pp

    return pp.fig7(1e3, 200, seed=73), pp.fig7(1e6, 200, seed=74)


@block("paper-fig7", 1.5, "the paper's Fig. 7: a very stiff connection, 200 datasets")
def paper_fig7() -> Text:
    from tests.validation import montecarlo as mc
    from tests.validation.figures import FIGURES

    (soft, _), (stiff, run) = _fig7()
    t = Text()
    t.line("| k true [lbf/in] | bias [%] | observed sd [%] | predicted se (rms) [%] | median predicted se [%] | "
           "coverage of the 95 % interval | datasets fitted from < 10 % of the lines |")
    t.line("|---|---|---|---|---|---|---|")
    for k, pr, r in ((1e3, soft, None), (1e6, stiff, run)):
        n = pr.n
        t.f(f"| {k:.0e} | {{}} | {{}} | {{}} | {{}} | {{}} % | ", mcn(pr.bias, "+.3f", se_mean(pr.sd, n), 100),
            mcn(pr.sd, ".3f", se_sd(pr.sd, n), 100), mcn(pr.mean_se, ".3f", se_sd(pr.mean_se, n), 100),
            mcn(np.median(pr.rel_se), ".3f", se_sd(pr.mean_se, n), 100), pct(pr.coverage(), 1,
                                                                                se_coverage(pr.coverage(), n)))
        if r is None:
            t.line("— |")
        else:
            t.line("{} of {} |", mcn(r.collapsed, "d", math.sqrt(max(r.collapsed, 1))), ex(r.n, "d"))
    scen, noise, seed = FIGURES["paper_fig7"]
    sc = scen()
    res = sc.identify(noise, np.random.default_rng(seed))
    err = res["1Z+"]["stiffness"].value / sc.truth_si("1Z+", "stiffness") - 1
    half = [1.96 * float(np.median(p.rel_se)) for p in (stiff, soft)]
    t.line()
    t.f("The single estimate can be off by a percent or two (the figure's dataset: {} %) — the paper's \"slightly "
        "higher estimation\" — and the interval says so: it is {}× wider, relatively, than at 1000 lbf/in (median "
        "95 % half-width ± {} % against ± {} %) and covers the truth at the nominal rate.\n",
        ex(err, "+.2f", 100), mcn(half[0] / half[1], ".0f", half[0] / half[1] / math.sqrt(2 * stiff.n)),
        mcn(half[0], ".1f", se_sd(half[0], stiff.n), 100), mcn(half[1], ".2f", se_sd(half[1], soft.n), 100))
    del mc
    return t


# ====================================================================== docs/validation.md: FE examples
ACCURACY_RUNS = 200


@functools.cache
def _accuracy():
    from tests.validation import montecarlo as mc

    return [mc.run(sc(), mc.Noise("complex", lv), ACCURACY_RUNS, seed=200) for sc in (mc.grounded, mc.lap_joint)
            for lv in mc.ACCURACY_LEVELS]


@block("accuracy", 5, "accuracy on the FE examples: 200 datasets per row")
def accuracy() -> Text:
    from tests.validation import montecarlo as mc

    runs = _accuracy()
    t = Text()
    t.line("| case | noise | datasets | k: worst sd / max \\|err\\| [%] | d: worst sd / max \\|err\\| [%] | "
           "floor k / d [%] |")
    t.line("|---|---|---|---|---|---|")
    for r in runs:
        cells = []
        for p in ("stiffness", "damping"):
            prs = [pr for pr in r if pr.parameter == p]
            sd = max(pr.sd for pr in prs)
            cells += [mcn(sd, ".2f", se_sd(sd, r.n), 100), mcn(max(pr.max_abs for pr in prs), ".2f", se_max(sd), 100)]
        fk, fd = mc.FLOORS[(r.scenario.name, r.noise.level)]
        t.line(f"| {r.scenario.name} | {r.noise.label} | {r.n} | {{}} / {{}} | {{}} / {{}} | {100 * fk:g} / "
               f"{100 * fd:g} |", *cells)
    t.line()
    t.line("<details><summary>Per connection</summary>")
    t.line()
    t.line("| case | noise | connection | k true [N/m] | k: bias / sd / max \\|err\\| [%] | d true [N s/m] | "
           "d: bias / sd / max \\|err\\| [%] |")
    t.line("|---|---|---|---|---|---|---|")
    for r in runs:
        for c in r.scenario.truth:
            cells = []
            for p in ("stiffness", "damping"):
                pr = r[(c, p)]
                cells += [mcn(pr.bias, ".3f", se_mean(pr.sd, pr.n), 100), mcn(pr.sd, ".3f", se_sd(pr.sd, pr.n), 100),
                          mcn(pr.max_abs, ".2f", se_max(pr.sd), 100)]
            k, d = r[(c, "stiffness")].truth, r[(c, "damping")].truth
            t.line(f"| {r.scenario.name} | {r.noise.label} | `{c}` | {k:.3g} | {{}} / {{}} / {{}} | {d:.3g} | "
                   "{} / {} / {} |", *cells)
    t.line()
    t.line("</details>")
    lo = {r.scenario.name: r for r in runs if r.noise.level == 0.005}
    hi = {r.scenario.name: r for r in runs if r.noise.level == 0.05}
    ratios = [hi[s][key].rms / pr.rms for s, r in lo.items() for key, pr in r.params.items()]
    t.line()
    t.f("The error grows in proportion to the noise: from 0.5 % to 5 % noise the rms error of every parameter grows "
        "{}–{}× (the runs share their random numbers; `make validate` asserts 6–16×): first-order noise propagation "
        "holds over this range. The soft grounded spring's damping is the least determined (its ωd is small against "
        "the bar's own dynamic stiffness at the connection).\n",
        mcn(min(ratios), ".1f", 0.05 * min(ratios)), mcn(max(ratios), ".1f", 0.05 * max(ratios)))
    return t


COVERAGE_RUNS = 400


@functools.cache
def _coverage(covariance: str = "empirical", runs: int = COVERAGE_RUNS, relative: bool = False):
    import dataclasses

    from tests.validation import montecarlo as mc

    def sc(make):
        s = make()
        opts = {**s.options, "covariance": covariance, **({"noise": "relative"} if relative else {})}
        return dataclasses.replace(s, options=opts)

    out = [mc.run(sc(make), mc.Noise("complex", lv), runs, seed=int(1000 * lv)) for make in (mc.grounded, mc.lap_joint)
           for lv in (0.02, 0.05)]
    if not relative:
        out.append(mc.run(sc(mc.grounded), mc.COHERENCE, runs, seed=3))
    return out


def _cov_cells(pr, n: int) -> list[Num]:
    ratio = pr.mean_se / pr.sd
    return [pct(pr.coverage(), 1, se_coverage(pr.coverage(), n)), mcn(ratio, ".2f", se_sd(ratio, n)),
            mcn(pr.bias / pr.sd, "+.2f", 1 / math.sqrt(n))]


def _span(values: list[tuple[float, float]], fmt: str, scale: float = 1.0) -> list[Num]:
    """The smallest and largest of (value, standard error) pairs, each with its own standard error."""
    lo, hi = min(values), max(values)
    return [mcn(lo[0], fmt, lo[1], scale), mcn(hi[0], fmt, hi[1], scale)]


@block("coverage", 9, "coverage of the 95 % intervals: 400 datasets per case", "coverage")
def coverage() -> Text:
    from tests.validation import montecarlo as mc

    runs = _coverage()
    lo, hi = mc.coverage_bounds(COVERAGE_RUNS, alpha=0.01)
    t = Text()
    t.f(f"Do the intervals cover the truth 95 % of the time? {COVERAGE_RUNS} noisy datasets per case; with honest "
        "intervals the observed coverage lands in {}–{} % 99 % of the time (binomial). *predicted se / observed sd*: "
        "the engine's standard error (rms over the datasets) against the actual scatter of the estimates — the "
        "interval's width is right, not just its hit rate; *max |bias| / sd*: the largest mean error in units of "
        "that scatter.\n", ex(lo, ".1f", 100), ex(hi, ".1f", 100))
    t.line()
    t.line("| case | noise | datasets | coverage of k [%] | coverage of d [%] | predicted se / observed sd | "
           "max \\|bias\\| / sd |")
    t.line("|---|---|---|---|---|---|---|")
    for r in runs:
        cells = []
        for p in ("stiffness", "damping"):
            cells += _span([(pr.coverage(), se_coverage(pr.coverage(), pr.n)) for pr in r if pr.parameter == p],
                           ".1f", 100)
        ratios = [(pr.mean_se / pr.sd, se_sd(pr.mean_se / pr.sd, pr.n)) for pr in r]
        cells += _span(ratios, ".2f")
        cells.append(mcn(max(abs(pr.bias) / pr.sd for pr in r), ".2f", 1 / math.sqrt(r.n)))
        t.line(f"| {r.scenario.name} | {r.noise.label} | {r.n} | {{}}–{{}} | {{}}–{{}} | {{}}–{{}} | {{}} |", *cells)
    t.line()
    t.line("<details><summary>Per connection and parameter</summary>")
    t.line()
    t.line("| case | noise | datasets | connection | parameter | coverage [%] | predicted se / observed sd | "
           "bias / sd |")
    t.line("|---|---|---|---|---|---|---|---|")
    for r in runs:
        for pr in r:
            t.line(f"| {r.scenario.name} | {r.noise.label} | {r.n} | `{pr.connection}` | {pr.parameter} | "
                   "{} | {} | {} |", *_cov_cells(pr, pr.n))
    t.line()
    t.line("</details>")
    return t


MODEL_COVERAGE_RUNS = 200


@block("coverage-model", 6, "coverage with the model-based covariance, for comparison: 200 datasets per case",
       "coverage")
def coverage_model() -> Text:
    t = Text()
    cells = []
    for relative in (True, False):
        runs = _coverage("model", MODEL_COVERAGE_RUNS, relative)
        prs = [pr for r in runs for pr in r]
        cells += _span([(pr.coverage(), se_coverage(pr.coverage(), pr.n)) for pr in prs], ".1f", 100)
        cells += _span([(pr.mean_se / pr.sd, se_sd(pr.mean_se / pr.sd, pr.n)) for pr in prs], ".2f")
    t.f(f"With the model-based covariance (`--covariance model`, {MODEL_COVERAGE_RUNS} datasets per case) the same "
        "cases give {}–{} % (se / sd {}–{}) under the relative noise model (the complex-noise cases) and {}–{} % "
        "({}–{}) under the floor model (all five): on these independent, exactly modelled errors the two "
        "covariances agree, as they should.\n", *cells)
    return t


@block("limits-floor", 1, "a connection buried in the noise floor: 20 datasets")
def limits_floor() -> Text:
    import dataclasses

    from frfid.simulate import Structure
    from tests.validation import montecarlo as mc

    noise = mc.Noise("coherence", 0.01, floor=0.01, averages=20)
    base = mc.grounded()

    def softened() -> mc.Scenario:
        s = Structure([mc.aluminium_beam()])
        truth = {**mc.GROUNDED_TRUTH, "25Z+": (3.0e6, 300.0)}
        for dof, (k, d) in truth.items():
            s.ground(dof, k, d)
        f, dofs = base.frequency, base.conn_dofs
        return dataclasses.replace(base, H_conn=s.receptance(f, dofs),
                                   truth={d: {"stiffness": k, "damping": c} for d, (k, c) in truth.items()})

    n = 20
    out = []
    for sc in (base, softened()):
        r = mc.run(sc, noise, n, seed=41)
        out.append(r)
    stiff, soft = out
    und = {c: stiff[(c, "stiffness")].undetermined for c in ("25Z+", "15Z+")}
    err15 = soft[("15Z+", "stiffness")]
    half15 = 1.96 * float(np.sqrt(np.mean(err15.rel_se ** 2)))
    t = Text()
    t.f(f"On the grounded bar with a noise floor of 1 % of the free state's median |H| (1 % relative noise, "
        f"coherence, {n} datasets), the fit keeps a median of {{}} of {base.frequency.size} lines; the 1e8 N/m "
        f"spring is not determined in {{}} of {n} datasets and the 3e6 N/m one in {{}} of {n}. With that spring at "
        f"3e6 N/m instead (same free state, same floor) a median of {{}} lines is used and the other 3e6 N/m spring "
        "comes out with a 95 % half-width of ± {} % (rms over the datasets).\n",
        mcn(np.median(stiff.used_lines), ".0f", 0.1 * np.median(stiff.used_lines) + 1),
        mcn(und["25Z+"], "d", math.sqrt(n) / 2), mcn(und["15Z+"], "d", math.sqrt(n) / 2),
        mcn(np.median(soft.used_lines), ".0f", 0.1 * np.median(soft.used_lines) + 1),
        mcn(half15, ".2f", se_sd(half15, n), 100))
    return t


# ====================================================================== docs/noise.md
SHAKER_RUNS = 150


@functools.cache
def _shaker() -> list:
    """Every cell of tests/shaker_cases.CELLS: (case, level, coherence written, noise option, ShakerRun)."""
    from frfid.shaker import ShakerTest
    from tests import shaker_cases as sc

    out = []
    for make, level, coh, noise in sc.CELLS:
        case = make()
        r = sc.monte_carlo(case, ShakerTest(response_noise=level, coherence=coh), SHAKER_RUNS, seed=1, noise=noise)
        out.append((case, level, coh, noise, r))
    return out


@functools.cache
def _shaker_model() -> list:
    """The grounded cells with the default noise model, fitted with ``covariance="model"``."""
    from frfid.shaker import ShakerTest
    from tests import shaker_cases as sc

    out = []
    for make, level, coh, noise in sc.CELLS:
        if make is sc.grounded and noise == "auto":
            r = sc.monte_carlo(make(), ShakerTest(response_noise=level, coherence=coh), SHAKER_RUNS, seed=1,
                               noise=noise, covariance="model")
            out.append((level, coh, r))
    return out


def _tally(t) -> dict:
    """Coverage, se / sd and bias of a shaker tally, each with its Monte Carlo standard error."""
    n = t.n
    if n < 3:
        return {}
    e, s = np.array(t.err), np.array(t.se)
    sd = float(e.std())
    ratio = float(np.sqrt(np.mean(s**2)) / sd)
    return {"cov": (t.coverage, se_coverage(t.coverage, n)), "ratio": (ratio, se_sd(ratio, n)),
            "bias": (float(e.mean()), se_mean(sd, n)), "bias_sd": (float(e.mean()) / sd, 1 / math.sqrt(n))}


@block("shaker", 14, "simulated shaker tests: 150 per cell, the three noise models", "shaker")
def shaker() -> Text:
    from tests import shaker_cases as sc

    t = Text()
    t.line(sc.HEADER)
    for case, level, coh, _noise, r in _shaker():
        tag = "lab" if level == sc.LAB else "noisy"
        for c in case.truth:
            k, d = _tally(r.tallies[(c, "stiffness")]), _tally(r.tallies[(c, "damping")])
            cells = []
            for key, fmt, scale in (("cov", ".1f", 100), ("ratio", ".2f", 1)):
                for x in (k, d):
                    cells.append(mcn(x[key][0], fmt, x[key][1], scale) if x else num(math.nan, ".1f"))
            und = r.tallies[(c, "stiffness")].undetermined
            t.line(f"| {case.name} | {tag} | {'yes' if coh else 'no'} | {'/'.join(sorted(r.noise_models))} | `{c}` | "
                   f"{{}} / {{}} | {{}} / {{}} | {{}} of {SHAKER_RUNS} | {{}} |", *cells,
                   mcn(und, "d", math.sqrt(und) + 1), mcn(r.warned, "d", math.sqrt(r.warned) + 1))
    return t


@block("shaker-reading", 4, "what the shaker table shows, and the model-based covariance on the same tests",
       "shaker")
def shaker_reading() -> Text:
    from tests import shaker_cases as sc

    cells = _shaker()
    n = SHAKER_RUNS

    def tallies(pred):
        return [(case, level, coh, c, p, r.tallies[(c, p)], r) for case, level, coh, noise, r in cells
                if pred(case, level, coh, noise, r) for c in case.truth for p in ("stiffness", "damping")]

    rel = tallies(lambda case, lv, coh, noise, r: noise == "relative")
    rel_g_noisy = [x for x in rel if x[0].name == "grounded" and x[1] == sc.NOISY]
    rel_g_lab = [x for x in rel if x[0].name == "grounded" and x[1] == sc.LAB and x[4] == "stiffness"]
    rel_det = [_tally(x[5]) for x in rel if x[5].n >= 3]
    good = [_tally(x[5]) for x in tallies(lambda case, lv, coh, noise, r: noise == "auto")]
    und_noisy = min(x[5].undetermined for x in rel_g_noisy)
    und_lab = [x[5].undetermined for x in rel_g_lab]
    t = Text()
    t.f("- **Without coherence, the relative model fails**: at the noisier level every connection of the grounded "
        f"case is *not determined* in at least {{}} of {n} runs, and at lab noise {{}}–{{}} of {n}. Where it does "
        "determine them, the residual-based intervals (below) rescue much of its coverage ({}–{} %), but it raises "
        "warnings on most runs (the trend check sees its band values disagree). The floor model determines every "
        "connection in every run.\n",
        mcn(und_noisy, "d", math.sqrt(und_noisy) + 1), mcn(min(und_lab), "d", math.sqrt(min(und_lab)) + 1),
        mcn(max(und_lab), "d", math.sqrt(max(und_lab)) + 1), *_span([x["cov"] for x in rel_det], ".0f", 100))
    t.f("- **With and without coherence alike**: the floor model, estimated from the FRFs alone, does as well as the "
        "coherence model with the analyser's coherence records (itself estimated from 29 averages): coverage "
        "{}–{} % in every cell, stiff and soft, grounded and pair, with predicted se / observed sd {}–{}.\n",
        *_span([x["cov"] for x in good], ".1f", 100), *_span([x["ratio"] for x in good], ".2f"))
    model = _shaker_model()
    soft = [(lv, coh, _tally(r.tallies[(c, p)])) for lv, coh, r in model for c in ("3Z+", "11Z+")
            for p in ("stiffness", "damping")]
    k11 = {(lv, coh): _tally(r.tallies[("11Z+", "stiffness")])["ratio"] for lv, coh, r in model}
    t.f("- **The covariance matters as much as the noise model.** These intervals are the default residual-based "
        "ones (`--covariance empirical`, [method.md](method.md) §4). With the noise-model sandwich (`--covariance "
        "model`: one noise scale for all connections, AR(1) inflation for correlated lines) the same tests of the "
        "grounded bar give the soft springs (3Z+, 11Z+) intervals {}–{}× the observed scatter (coverage {}–{} %; "
        "11Z+ k: se / sd {} at lab noise, {} at the noisier level, {} and {} with coherence).\n",
        *_span([x[2]["ratio"] for x in soft], ".2f"), *_span([x[2]["cov"] for x in soft], ".0f", 100),
        *(mcn(k11[key][0], ".2f", k11[key][1]) for key in ((sc.LAB, False), (sc.NOISY, False), (sc.LAB, True),
                                                          (sc.NOISY, True))))
    warned = {}
    for _case, _level, coh, noise, r in cells:
        key = "relative" if noise == "relative" else ("coherence" if coh else "floor")
        warned.setdefault(key, []).append(r.warned)
    t.f(f"- **False alarms** on these correct set-ups: {{}}–{{}} of {n} runs carry any warning with the floor model, "
        "{}–{} with the coherence model (the untouched-entries topology check), against {}–{} with the relative "
        "model.\n", *(mcn(f(warned[k]), "d", math.sqrt(f(warned[k])) + 1) for k in ("floor", "coherence", "relative")
                      for f in (min, max)))
    lab = next(r for case, level, coh, noise, r in cells if case.name == "grounded" and level == sc.LAB and not coh
               and noise == "auto")
    b = _tally(lab.tallies[("11Z+", "stiffness")])
    t.f("- **Bias**: H1's systematic errors show as a small bias, e.g. {} % ({} sd) on the 1e6 N/m spring at lab "
        "noise: force-channel noise makes H1 low and k high by about its power ratio, and leakage adds to it.\n",
        mcn(b["bias"][0], "+.3f", b["bias"][1], 100), mcn(b["bias_sd"][0], "+.2f", b["bias_sd"][1]))
    return t


@block("relative-noise", 1, "the floor model on purely relative noise: one spring, 200 datasets")
def relative_noise() -> Text:
    from tests.engine_cases import monte_carlo, one_spring

    n = 200
    floor = monte_carlo(one_spring(400), 0.02, n, seed=1)["1Z+"]
    rel = monte_carlo(one_spring(400), 0.02, n, seed=1, noise="relative")["1Z+"]
    k = floor["stiffness"]
    ratio = k.mean_se / k.sd
    t = Text()
    t.f("Simulated data whose noise *is* proportional to |H| (`frfid.simulate.add_noise`, the test suite's usual "
        f"noise) are handled by the floor model too: it finds (nearly) no floor. One grounded spring, 2 % noise, {n} "
        "datasets: coverage of the 95 % interval {} % for k and {} % for d (the relative model: {} % and {} %), "
        "predicted se / observed sd {} for k.\n",
        pct(k.coverage, 1, se_coverage(k.coverage, n)),
        pct(floor["damping"].coverage, 1, se_coverage(floor["damping"].coverage, n)),
        pct(rel["stiffness"].coverage, 1, se_coverage(rel["stiffness"].coverage, n)),
        pct(rel["damping"].coverage, 1, se_coverage(rel["damping"].coverage, n)), mcn(ratio, ".2f", se_sd(ratio, n)))
    return t


# ====================================================================== docs/joints.md
JOINT_RUNS = 200


@functools.cache
def _joints() -> dict:
    """Per method and joint entry: (coverage flags, z values) of k and d over 200 datasets at 2 % noise
    (tests/test_joints.py's coverage, kept per entry)."""
    from frfid.engine import identify
    from frfid.engine.insitu import identify_in_situ
    from frfid.simulate_joint import two_beam_joint
    from tests.test_joints import ENTRY, JOINT, F, states

    case, diag_case = two_beam_joint(), two_beam_joint(k_ztheta=0.0, d_ztheta=0.0)
    out: dict = {}
    for seed in range(JOINT_RUNS):
        for method, c in (("diagonal", diag_case), ("full", case), ("in-situ", case)):
            conn, fa, fb = states(c, 0.02, seed=10_000 + seed, f=F)
            matrix = "diagonal" if method == "diagonal" else "full"
            conns = JOINT.connections(("Z", "RY"), matrix)
            r = (identify_in_situ(conn, conns, side_a=c.side_a, side_b=c.side_b) if method == "in-situ"
                 else identify(conn, [fa, fb], conns))
            for (row, col), (k, d) in c.truth().items():
                if matrix == "diagonal" and row != col:
                    continue
                cr = r[ENTRY[(row, col)]]
                for p, true in (("stiffness", k), ("damping", d)):
                    est = cr[p]
                    cov, z = out.setdefault((method, row + col, p), ([], []))
                    cov.append(est.contains(true))
                    z.append((est.value - true) / est.std_error)
    return out


@block("joints-coverage", 8, "joints: coverage of the 95 % intervals over 200 datasets, per method and entry")
def joints_coverage() -> Text:
    res = _joints()
    t = Text()
    t.line("| method | parameters per dataset | pooled coverage (nominal 95 %) |")
    t.line("|---|---|---|")
    label = {"diagonal": "`--joint 21:101` (diagonal; truth without coupling)",
             "full": "`--joint 21:101 --joint-matrix full`",
             "in-situ": "`--in-situ --joint 21:101 --joint-matrix full` (assembled state only)"}
    what = {"diagonal": "4 (k, d of Z and RY)", "full": "6 (k, d of Z, RY and the coupling)", "in-situ": "6"}
    for method in ("diagonal", "full", "in-situ"):
        flags = [f for (m, _, _), (cov, _) in res.items() if m == method for f in cov]
        p, n = float(np.mean(flags)), len(flags)
        t.line(f"| {label[method]} | {what[method]} | {{}} % of {n} |", pct(p, 2, se_coverage(p, n)))
    t.line()
    t.line(f"Per entry ({JOINT_RUNS} datasets each; z = (estimate − truth) / standard error, ideally mean 0 and "
           "std 1):")
    t.line()
    t.line("| method | entry | parameter | coverage | mean z | std z |")
    t.line("|---|---|---|---|---|---|")
    for (method, entry, p), (cov, z) in res.items():
        z = np.array(z)
        n = z.size
        c = float(np.mean(cov))
        t.line(f"| {method} | {entry} | {p} | {{}} % | {{}} | {{}} |", pct(c, 1, se_coverage(c, n)),
               mcn(z.mean(), "+.2f", 1 / math.sqrt(n)), mcn(z.std(), ".2f", se_sd(z.std(), n)))
    return t


# ====================================================================== docs/bands.md
BAND_RUNS = 200


@functools.cache
def _bands() -> list:
    """Per configuration of tests/bands_cases.main: (case label, noise label, band_coverage result)."""
    from frfid.simulate import kelvin_voigt
    from tests import bands_cases as bc

    cases = [(bc.grounded_mount(bc.zener(), "zener grounded"), "Zener, grounded"),
             (bc.pair_mount(bc.zener(), "zener pair"), "Zener, pair"),
             (bc.grounded_mount(kelvin_voigt(*bc.KV), "kelvin-voigt grounded"), "Kelvin–Voigt, grounded")]
    out = []
    for case, label in cases:
        for level in (0.02, 0.05):
            for coh in (False, True):
                r = bc.band_coverage(case, BAND_RUNS, level, coh,
                                     force_noise=bc.model_force_noise(level) if coh else None)
                out.append((label, f"{100 * level:g} %, {'coherence' if coh else 'relative'}", r))
    return out


@block("bands-coverage", 15, "per-band coverage on the frequency-dependent mounts: 200 datasets per row")
def bands_coverage() -> Text:
    from scipy.stats import binom

    t = Text()
    t.line("| case | noise | Re k: per-band coverage (mean) | Im k: per-band coverage (mean) | outside 92–98 % "
           "(chance) | trend warning |")
    t.line("|---|---|---|---|---|---|")
    tot_out = tot_n = 0
    tot_chance = 0.0
    means, lowest = [], (2.0, "", (0.0, 1.0))
    for label, noise, r in _bands():
        live = r["count"] >= 0.9 * BAND_RUNS
        k, im, n = r["k"][live], r["imag"][live], r["count"][live]
        cov, nn = np.concatenate([k, im]), np.concatenate([n, n])
        outside = int(np.sum((cov < 0.92) | (cov > 0.98)))
        chance = float(np.sum(binom.cdf(np.ceil(0.92 * nn) - 1, nn, 0.95) + binom.sf(np.floor(0.98 * nn), nn, 0.95)))
        tot_out, tot_n, tot_chance = tot_out + outside, tot_n + cov.size, tot_chance + chance
        se = se_coverage(0.95, BAND_RUNS)
        cells = []
        for x in (k, im):
            cells += [mcn(x.min(), ".3f", se), mcn(x.max(), ".3f", se), mcn(x.mean(), ".3f", se / math.sqrt(x.size))]
            means.append((float(x.mean()), se / math.sqrt(x.size)))
        for key, x in (("Re k", k), ("Im k", im)):
            j = int(np.argmin(x))
            if x[j] < lowest[0]:
                a = 0.002 / cov.size  # the family-wise range of calibration_failures, make validate's test
                lo_hi = (binom.ppf(a / 2, n[j], 0.95) / n[j], binom.isf(a / 2, n[j], 0.95) / n[j])
                lowest = (float(x[j]), f"{key} at {r['centre'][live][j]:g} Hz, {label.lower()}, {noise}", lo_hi)
        trend = r["trend"]
        t.line(f"| {label} | {noise} | {{}}–{{}} ({{}}) | {{}}–{{}} ({{}}) | {{}} of {cov.size} ({{}}) | {{}} % |",
               *cells, mcn(outside, "d", math.sqrt(chance) + 1), mcn(chance, ".1f", 0.1),
               pct(trend, 1, se_coverage(trend, BAND_RUNS)))
    t.line()
    t.f(f"In all, {{}} of the {tot_n} band values lie outside 92–98 %, against {{}} that a true 95 % leaves there by "
        "chance; the row means are {}–{}. The lowest value, {} (" + lowest[1] + "), lies in the family-wise range of "
        "its row, {}–{}, that `make validate` applies (below).\n", mcn(tot_out, "d", math.sqrt(tot_chance) + 1),
        mcn(tot_chance, ".1f", 0.3), *_span(means, ".3f"), mcn(lowest[0], ".3f", se_coverage(0.95, BAND_RUNS)),
        ex(lowest[2][0], ".3f"), ex(lowest[2][1], ".3f"))
    return t


@functools.cache
def _fractional() -> list:
    from tests import bands_cases as bc

    out = []
    for case, label in ((bc.grounded_mount(bc.zener(), "zener grounded"), "grounded"),
                        (bc.pair_mount(bc.zener(), "zener pair"), "pair")):
        for level in (0.02, 0.05):
            for coh in (False, True):
                out.append((label, level, coh, bc.fractional_coverage(
                    case, bc.ZENER, BAND_RUNS, level, coh, seed=200,
                    force_noise=bc.model_force_noise(level) if coh else None)))
    return out


@block("fractional-coverage", 22, "the fractional Zener model's coverage: 200 datasets per cell")
def fractional_coverage() -> Text:
    from tests import bands_cases as bc

    res = _fractional()
    se = se_coverage(0.95, BAND_RUNS)
    t = Text()
    t.line("| mount | 2 %, relative | 2 %, coherence | 5 %, relative | 5 %, coherence |")
    t.line("|---|---|---|---|---|")
    for mount in ("grounded", "pair"):
        cells = [mcn(cov[key], ".3f", se) for label, _, _, cov in res if label == mount for key in bc.ZENER]
        t.line(f"| {mount} | " + " | ".join(["{} / {} / {} / {}"] * 4) + " |", *cells)
    means = {key: float(np.mean([cov[key] for *_, cov in res])) for key in bc.ZENER}
    allc = float(np.mean(list(means.values())))
    n_all = BAND_RUNS * len(res) * len(bc.ZENER)
    low = min(cov[key] for *_, cov in res for key in bc.ZENER)
    below = sum(cov[key] < 0.92 for *_, cov in res for key in bc.ZENER)
    misfit = max(cov["misfit"] for *_, cov in res)
    t.line()
    t.f(f"Means over the {len(res)} cells {{}} / {{}} / {{}} / {{}} (k0 / k∞ / τ / α): over all {n_all:,} intervals "
        f"{{}} % (standard error {{}} %); {{}} of the {len(res) * len(bc.ZENER)} values below 92 % (the lowest "
        "{}); at most {} % of the datasets of a cell flagged as a misfit.\n",
        *(mcn(means[key], ".3f", se / math.sqrt(len(res))) for key in bc.ZENER),
        pct(allc, 1, se_coverage(allc, n_all)), ex(se_coverage(allc, n_all), ".1f", 100),
        mcn(below, "d", math.sqrt(below) + 1), mcn(low, ".3f", se), pct(misfit, 1, se_coverage(misfit, BAND_RUNS)))
    return t


# ====================================================================== docs/performance.md
def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0


def _machine(load: float) -> str:
    import platform

    return (f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy "
            f"{np.__version__}; load average {load:.1f} when the run began")


def _idle(load: float) -> bool:
    """Can a timing made at this load average be judged? Other jobs on the cores make ratios of parallel work (and,
    less, of serial work) meaningless: idle means a load below half the cores."""
    return load < 0.5 * (os.cpu_count() or 1)


@functools.cache
def _bench_rows() -> tuple[list, float]:
    import compileall
    import tempfile

    from bench import run as br

    compileall.compile_dir(str(ROOT / "frfid"), quiet=1)
    load = _load()
    rows: list = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        br.bench_end_to_end(tmp, rows)
        br.bench_engine(rows)
        br.bench_bands(tmp, rows)
        br.bench_joint(rows)
        br.bench_startup(rows)
        br.bench_batch(tmp, rows)
    return rows, max(load, _load())


@block("bench", 6, "make bench's comparisons: frfid against what a user would otherwise run", "timing")
def bench() -> Text:
    rows, load = _bench_rows()
    judged = _idle(load)
    t = Text()
    busy = "" if judged else " — busy: the verdicts of this run are not judged, the batch rows least of all"
    t.line("Machine: {}.", Free(_machine(load) + busy))
    t.line()
    t.line("| comparison | A (s) | B (s) | A/B | target | verdict |")
    t.line("|---|---:|---:|---:|---|---|")
    for name, a, b, target in rows:
        t.line(f"| {name} | {{}} | {{}} | {{}} | {target} | {{}} |", num(a, ".3f", MACHINE), num(b, ".3f", MACHINE),
               num(a / b, ".2f", MACHINE), verdict(a / b, target, judged))
    return t


SCALING_GRID = ((2, 1000), (2, 10000), (6, 1000), (6, 10000), (24, 1000), (24, 16384))
MEMORY_TARGET = 1.5


@block("bench-scaling", 2, "engine time and peak memory against DOFs and lines", "timing")
def bench_scaling() -> Text:
    from bench import run as br

    load = _load()
    t = Text()
    t.line("| DOFs | lines | engine time (s) | time per 1k lines (ms) | input arrays (MB) | peak memory / inputs | "
           f"target ≤ {MEMORY_TARGET:g} at 24 DOFs, many lines |")
    t.line("|---:|---:|---:|---:|---:|---:|---|")
    for m, n in SCALING_GRID:
        (_, _, sec, inputs, extra), = br.bench_scaling([n], [m])
        peak = (inputs + extra) / inputs
        judged = (m, n) == SCALING_GRID[-1]
        t.line(f"| {m} | {n} | {{}} | {{}} | {{}} | {{}} | {{}} |", num(sec, ".3f", MACHINE),
               num(1e3 * sec / (n / 1000), ".2f", MACHINE), ex(inputs / 1e6, ".1f"), num(peak, ".2f", Relative(0.05)),
               verdict(peak, f"<= {MEMORY_TARGET:g}") if judged else Verdict("informs"))
    t.line()
    t.line("Machine: {}.", Free(_machine(load)))
    return t


@block("bench-stages", 1, "where the engine's time goes, stage by stage, on the engine bench case", "timing")
def bench_stages() -> Text:
    from bench import run as br

    load = _load()
    total, stages, script = br.engine_stages()
    inv = dict((fn, sec) for fn, _, sec in stages)["invert"]
    t = Text()
    t.f("On this case the batched script takes {} s and `frfid.identify` {} s, {}× as long; the two inverses per "
        "line that the script computes are {} % of frfid's time. Stage by stage:\n", num(script, ".3f", MACHINE),
        num(total, ".3f", MACHINE), num(total / script, ".0f", MACHINE), num(100 * inv / total, ".0f", MACHINE))
    t.line()
    t.line("| stage (function) | what it does | time (s) | share |")
    t.line("|---|---|---:|---:|")
    for fn, what, sec in stages:
        t.line(f"| `{fn}` | {what} | {{}} | {{}} % |", num(sec, ".3f", MACHINE), num(100 * sec / total, ".0f", MACHINE))
    rest = total - sum(sec for *_, sec in stages)
    t.line("| the rest | loading and symmetrising the FRF chunks, per-line bookkeeping, the result and its "
           "diagnostics | {} | {} % |", num(rest, ".3f", MACHINE), num(100 * rest / total, ".0f", MACHINE))
    t.line("| **frfid.identify** | | {} | 100 % |", num(total, ".3f", MACHINE))
    t.line("| batched `np.linalg.inv` + median script | two inverses over all lines, a median of the diagonal | {} | "
           "{} % |", num(script, ".3f", MACHINE), num(100 * script / total, ".0f", MACHINE))
    t.line()
    t.line("Median of 5 runs, each stage's time exclusive of the stages it calls (`bench/run.py::engine_stages`).")
    t.line()
    t.line("Machine: {}.", Free(_machine(load)))
    return t


# ====================================================================== docs/method.md, docs/performance.md
NAIVE_SEEDS = range(1, 21)


@block("naive-estimators", 0.5, "per-line averages of Zc's diagonal against frfid's joint fit: three springs, 20 seeds")
def naive_estimators() -> Text:
    from frfid.engine import identify
    from tests.engine_cases import three_springs

    case = three_springs()
    k_true = np.array([case.truth[c.name]["stiffness"] for c in case.connections])
    rows = {"median": [], "weighted": [], "frfid": []}
    for seed in NAIVE_SEEDS:
        conn, frees = case.draw(0.05, np.random.default_rng(seed))
        sym = [0.5 * (x.values + np.swapaxes(x.values, 1, 2)) for x in (conn, frees[0])]
        zc, zf = (np.diagonal(np.linalg.inv(h), axis1=1, axis2=2) for h in sym)
        w = 1.0 / (np.abs(zc) ** 2 + np.abs(zf) ** 2)
        rows["weighted"].append(np.sum(w * (zc - zf).real, axis=0) / np.sum(w, axis=0) / k_true - 1)
        rows["median"].append(np.median((zc - zf).real, axis=0) / k_true - 1)
        res = identify(conn, frees, case.connections)
        rows["frfid"].append(np.array([cr["stiffness"].value for cr in res.connections]) / k_true - 1)
    shaker = _naive_shaker()
    n = len(NAIVE_SEEDS)
    label = {"median": "median of the diagonal of Zc over the lines (the `make bench` script)",
             "weighted": "mean of the diagonal weighted by 1 / (\\|Zc\\|² + \\|Zf\\|²) from the same data",
             "frfid": "frfid (joint fit, noise propagated through both inverses)"}
    t = Text()
    t.line(f"| estimator of k, 5 % complex noise, {n} datasets | mean error on 2e5 / 1e6 / 5e7 N/m [%] | "
           "largest \\|error\\| [%] |")
    t.line("|---|---|---|")
    for key, errs in rows.items():
        e = np.array(errs)
        sd = e.std(axis=0, ddof=1)
        t.line(f"| {label[key]} | {{}} / {{}} / {{}} | {{}} |",
               *(mcn(e[:, j].mean(), "+.1f", se_mean(sd[j], n), 100) for j in range(3)),
               mcn(np.abs(e).max(), ".1f", se_max(float(sd.max())), 100))
    t.line()
    t.line(f"| the same on shaker tests (H1, Hann frames, no coherence), {len(shaker['frfid'])} tests | mean error "
           "on 2e5 / 1e6 / 5e7 N/m [%] | largest \\|error\\| [%] |")
    t.line("|---|---|---|")
    for key, errs in shaker.items():
        e = np.array(errs)
        m = e.shape[0]
        sd = e.std(axis=0, ddof=1)
        t.line(f"| {label[key]} | {{}} / {{}} / {{}} | {{}} |",
               *(mcn(e[:, j].mean(), "+.1f", se_mean(sd[j], m), 100) for j in range(3)),
               mcn(np.abs(e).max(), ".1f", se_max(float(sd.max())), 100))
    return t


def _naive_shaker(runs: int = 20) -> dict:
    """The estimators of :func:`naive_estimators` on the grounded shaker case at the noisier level."""
    from frfid.engine import identify
    from frfid.shaker import ShakerTest
    from tests import shaker_cases as sc

    case = sc.grounded()
    test = ShakerTest(response_noise=sc.NOISY, coherence=False)
    k_true = np.array([case.truth[c.name]["stiffness"] for c in case.connections])
    rng = np.random.default_rng(5)
    rows: dict = {"median": [], "weighted": [], "frfid": []}
    for _ in range(runs):
        conn, frees = case.draw(test, rng)
        sym = [0.5 * (v + np.swapaxes(v, 1, 2)) for v in (x.to_receptance().values for x in (conn, frees[0]))]
        zc, zf = (np.diagonal(np.linalg.inv(h), axis1=1, axis2=2) for h in sym)
        w = 1.0 / (np.abs(zc) ** 2 + np.abs(zf) ** 2)
        rows["weighted"].append(np.sum(w * (zc - zf).real, axis=0) / np.sum(w, axis=0) / k_true - 1)
        rows["median"].append(np.median((zc - zf).real, axis=0) / k_true - 1)
        res = identify(conn, frees, case.connections)
        rows["frfid"].append(np.array([cr["stiffness"].value for cr in res.connections]) / k_true - 1)
    return rows


@block("weights", 2, "weights from the line itself against weights from its neighbours: one spring, 200 datasets")
def weights() -> Text:
    import frfid.engine.lines as lines_stage
    from tests.engine_cases import monte_carlo, one_spring

    n = 200
    case = one_spring(1600)
    stats = {}
    old = lines_stage.WEIGHTING
    try:
        for mode in ("naive", "smoothed"):
            lines_stage.WEIGHTING = mode  # the engine's switch (frfid/engine/lines.py::WEIGHTING)
            stats[mode] = monte_carlo(case, 0.05, n, seed=3)["1Z+"]["stiffness"]
    finally:
        lines_stage.WEIGHTING = old
    t = Text()
    t.line(f"| weights of a line, one grounded spring, 5 % complex noise, 1600 lines, {n} datasets | bias of k [%] | "
           "bias / sd | coverage of the 95 % interval [%] |")
    t.line("|---|---|---|---|")
    for mode, label in (("naive", "from the line's own propagated variance"),
                        ("smoothed", "from its neighbours' (the line left out: frfid)")):
        st = stats[mode]
        t.line(f"| {label} | {{}} | {{}} | {{}} |", mcn(st.bias, "+.2f", se_mean(st.sd, n), 100),
               mcn(st.bias / st.sd, "+.1f", 1 / math.sqrt(n)), pct(st.coverage, 1, se_coverage(st.coverage, n)))
    return t


# ====================================================================== docs/checks.md
@block("false-alarms", 2, "false alarms of the checks on correct set-ups: 100 realisations each")
def false_alarms() -> Text:
    from tests.test_setup_checks import FALSE_ALARM_CASES
    from tests.test_setup_checks import false_alarms as count

    n = 100
    t = Text()
    t.line(f"| correct set-up, {n} noisy realisations | runs with any set-up warning, unreliable interval or "
           "undetermined value |")
    t.line("|---|---|")
    for case, what in FALSE_ALARM_CASES.items():
        k = len(count(case, n))
        t.line(f"| {what} | {{}} of {n} |", mcn(k, "d", math.sqrt(k) + 1))
    return t


@block("budget", 1, "the uncertainty budget's total interval against calibration errors: 100 realisations")
def budget() -> Text:
    from tests.test_budget import _coverage

    n = 200  # intervals: 100 realisations x 2 connections
    shared = _coverage({"calibration": 0.01}, lambda e: 1.0 + 0.01 * e, lambda e: 1.0 + 0.01 * e)
    conn = _coverage({"calibration_connected": 0.005}, lambda e: 1.0 + 0.005 * e, lambda e: 1.0)
    t = Text()
    t.f("Measured on two grounded springs, 0.5 % noise, 100 realisations with stratified calibration errors (both "
        "springs: 200 intervals): with a shared calibration error of standard deviation 1 %, the statistical 95 % "
        "interval of k covered the truth in {} % of the cases and the total interval in {} %; with an error of 0.5 % "
        "in the connected state only, {} % and {} % — conservative, because such an error is frequency dependent "
        "(−a H_conn⁻¹), so part of it already shows in the residuals and widens the statistical term.\n",
        *(pct(x, 1, se_coverage(x, n)) for b in (shared, conn) for x in (float(b.stat.mean()), float(b.total.mean()))))
    return t
