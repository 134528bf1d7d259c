"""Shaker Monte Carlo of the FRF estimator's own systematic errors (docs/noise.md, "Systematic errors").

Realistic tests (:mod:`frfid.shaker`): continuous random excitation cut into Hann-windowed frames (the window
stated in the files, as dataset 1858 does), force noise 30 dB below the force, white sensor noise on every
channel, H1 and coherence from 29 frames. Per cell: coverage of every k and d by the headline interval and by
the statistical one alone, the frequency-trend warning on these constant springs (a false alarm), the FRF-level
check's warning (a false alarm), and the estimated force-noise ratio against the truth.

Run as a script for the tables of docs/noise.md: ``PYTHONPATH=. .venv/bin/python tests/systematic_cases.py
[runs] [core|before|variants|bands|band-status|missing]`` (``before``: the core cells with the corrections switched
off).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field, replace

import numpy as np

from frfid.engine import identify
from frfid.shaker import ShakerTest
from tests.shaker_cases import LAB, NOISY, ShakerCase, Tally, grounded, joined

FORCE_DB = -30.0
REALISTIC = ShakerTest(excitation="random", window="hann", force_noise=10 ** (FORCE_DB / 20))
"""The realistic test of the core cells (response noise and coherence set per cell)."""


@dataclass
class SystematicRun:
    """Outcome of :func:`monte_carlo`."""

    headline: dict[tuple[str, str], Tally]
    statistical: dict[tuple[str, str], Tally]
    runs: int
    trend: int = 0
    frf_alarm: int = 0
    eps_ratios: list[float] = field(default_factory=list)
    warned: int = 0


def monte_carlo(case: ShakerCase, test: ShakerTest, runs: int, seed: int = 0, repeats: int = 1,
                connections=None, **kw) -> SystematicRun:
    """Identify ``runs`` independent shaker tests of ``case`` (``repeats`` runs of each state per test)."""
    rng = np.random.default_rng(seed)
    out = SystematicRun({}, {}, runs)
    eps = test.force_noise**2
    for _ in range(runs):
        conn, frees = case.draw(test, rng, repeats)
        res = identify(conn, frees, connections or case.connections, **kw)
        out.trend += any("depends on frequency" in w for w in res.warnings)
        out.frf_alarm += any("do not reproduce the measured connected FRFs" in w for w in res.warnings)
        out.warned += bool(res.warnings or any(c.warnings for c in res.connections))
        h1 = (res.diagnostics.get("h1_bias") or {}).get("states") or {}
        out.eps_ratios += [c["ratio"] / eps for st in h1.values() for ds in st for c in ds
                           if c["method"] in ("coherence", "repeats")]
        for cr in res.connections:
            for p, true in case.truth.get(cr.connection.name, {}).items():
                stat = getattr(cr, "statistical", {}).get(p, cr.parameters[p])
                for tallies, est in ((out.headline, cr.parameters[p]), (out.statistical, stat)):
                    tallies.setdefault((cr.connection.name, p), Tally()).add(est, true)
    return out


CORE = [(grounded, LAB, True), (grounded, LAB, False), (grounded, NOISY, True), (grounded, NOISY, False),
        (joined, LAB, True), (joined, LAB, False), (joined, NOISY, True), (joined, NOISY, False)]
"""(case, response noise, coherence in the files) of the core table."""

VARIANTS = {
    "force noise −20 dB": {"test": {"force_noise": 0.1}},
    "force noise −50 dB": {"test": {"force_noise": 10 ** (-50 / 20)}},
    "pink force": {"test": {"spectrum": "pink"}},
    "flat-top window": {"test": {"window": "flattop"}},
    "512 lines (frames half as long)": {"lines": 512},
    "periodic excitation": {"test": {"excitation": "periodic"}},
    "window not stated": {"test": {"states_window": False}},
    "3 repeated runs, no coherence": {"test": {"coherence": False}, "repeats": 3},
}
"""Variations of the lab, with-coherence grounded cell."""


def _cov(t: Tally) -> str:
    return "—" if t.n == 0 else f"{100 * t.coverage:.1f}"


def _eps(r: SystematicRun) -> str:
    x = np.array(r.eps_ratios)
    if x.size == 0:
        return "—"
    within = np.mean((x >= 0.5) & (x <= 2.0))
    return f"{np.median(x):.2f} ({100 * within:.0f} %)"


HEADER = ("| case | noise | coherence | connection | coverage k / d [%] | statistical alone k / d [%] | "
          "trend alarms | FRF-check alarms | ε̂/ε median (within ×2) |\n|---|---|---|---|---|---|---|---|---|")


def rows(case: ShakerCase, r: SystematicRun, label: str) -> list[str]:
    out = []
    for c in case.truth:
        k, d = r.headline[(c, "stiffness")], r.headline[(c, "damping")]
        sk, sd = r.statistical[(c, "stiffness")], r.statistical[(c, "damping")]
        out.append(f"| {label} | `{c}` | {_cov(k)} / {_cov(d)} | {_cov(sk)} / {_cov(sd)} | {r.trend} of {r.runs} | "
                   f"{r.frf_alarm} of {r.runs} | {_eps(r)} |")
    return out


BEFORE = {"force_noise": 0.0, "window": "rect"}
"""Identify options that switch the corrections off (no H1 correction, no smoothing undone or carried): the engine
as it was before them, on the same data."""


def core_table(runs: int, seed: int = 1, **kw):
    """The core cells, one at a time (Markdown rows); ``kw``: identify options (:data:`BEFORE`)."""
    for make, level, coh in CORE:
        case = make()
        r = monte_carlo(case, replace(REALISTIC, response_noise=level, coherence=coh), runs, seed=seed, **kw)
        label = f"{case.name} | {'lab' if level == LAB else 'noisy'} | {'yes' if coh else 'no'}"
        yield "\n".join(rows(case, r, label))


def variant_table(runs: int, seed: int = 2, only: str | None = None):
    for name, v in VARIANTS.items():
        if only is not None and name != only:
            continue
        case = grounded(v.get("lines", 1024))
        test = replace(REALISTIC, **{"response_noise": LAB, "coherence": True, **v.get("test", {})})
        r = monte_carlo(case, test, runs, seed=seed, repeats=v.get("repeats", 1))
        yield "\n".join(rows(case, r, f"{name} | lab | {'yes' if test.coherence else 'no'}"))


def missing_connection(runs: int, seed: int = 3) -> str:
    """The grounded bar identified without its stiff spring (19Z+): how often the FRF-level check says so."""
    case = grounded()
    r = monte_carlo(case, replace(REALISTIC, response_noise=LAB), runs, seed=seed,
                    connections=case.connections[:2])
    return f"missing 5e7 N/m spring: FRF-level check warned in {r.frf_alarm} of {r.runs} runs"


def bands_table(runs: int, seed: int = 4):
    """Per-band coverage of the Zener mount's band values (Re k, Im k) through the shaker simulator (lab response
    noise, force noise −30 dB, Hann frames stated): grounded and pair, with and without coherence. Per
    configuration, the lowest, highest and mean coverage over the bands estimated in ≥ 90 % of the runs, and how
    many band values fall outside 92–98 % against how many a true 95 % leaves there by chance."""
    from tests.bands_cases import band_coverage, coverage_summary, shaker_mount, zener

    test = replace(REALISTIC, response_noise=LAB)
    for pair in (False, True):
        case = shaker_mount(zener(), "zener pair" if pair else "zener grounded", pair=pair, test=test)
        for coh in (True, False):
            r = band_coverage(case, runs, LAB, coh, seed=seed)
            k, im, live, outside, chance = coverage_summary(r, runs)
            yield (f"| {case.name} | {'yes' if coh else 'no'} | {live} | "
                   f"{100 * k.min():.1f}–{100 * k.max():.1f} ({100 * k.mean():.1f}) | "
                   f"{100 * im.min():.1f}–{100 * im.max():.1f} ({100 * im.mean():.1f}) | "
                   f"{outside} of {2 * k.size} ({chance:.1f}) | {100 * r['trend']:.1f} % |")


def band_status(runs: int, pair: bool = False, coherence: bool = True, seed: int = 4):
    """The Zener mount's band values through the shaker split by band status: per band and status, how often it
    had that status, its coverage (Re k, Im k) and the mean and spread of (Re k − truth) / se."""
    from tests.bands_cases import shaker_mount, zener

    case = shaker_mount(zener(), "m", pair=pair, test=replace(REALISTIC, response_noise=LAB))
    rng = np.random.default_rng(seed)
    tally: dict[tuple[float, str], list] = {}
    for _ in range(runs):
        conn, free = case.draw(rng, LAB, coherence)
        bs = identify(conn, free, [case.connection], bands=("third-octave", ())).bands
        truth = bs.true_values([case.law])[:, 0]
        for b, be in enumerate(bs.estimates[case.connection.name]):
            if be.status in ("too_few_lines", "not_determined"):
                continue
            t = tally.setdefault((be.band.nominal, be.status), [0, 0, 0, []])
            k, im = be.parameters["stiffness"], be.parameters["imag"]
            t[0], t[1], t[2] = t[0] + 1, t[1] + k.contains(truth[b].real), t[2] + im.contains(truth[b].imag)
            t[3].append((k.value - truth[b].real) / k.std_error)
    for (f, st), (n, hk, hi, z) in sorted(tally.items()):
        z = np.array(z)
        yield (f"| {f:g} | {st} | {n} | {100 * hk / n:.1f} | {100 * hi / n:.1f} | {z.mean():+.2f} | "
               f"{z.std():.2f} |")


BANDS_HEADER = ("| mount | coherence | bands | Re k coverage min–max (mean) [%] | Im k coverage [%] | outside 92–98 % "
                "(by chance) | trend warnings |\n|---|---|---|---|---|---|---|")


def _main(argv: list[str]) -> None:  # pragma: no cover - the tables of docs/noise.md
    runs = int(argv[0]) if argv else 150
    what = argv[1] if len(argv) > 1 else "core"
    t0 = time.perf_counter()
    if what in ("core", "variants", "before"):
        print(HEADER, flush=True)
        rows_ = {"core": lambda: core_table(runs), "before": lambda: core_table(runs, **BEFORE),
                 "variants": lambda: variant_table(runs, only=argv[2] if len(argv) > 2 else None)}[what]()
        for row in rows_:
            print(row, flush=True)
    elif what == "bands":
        print(BANDS_HEADER, flush=True)
        for row in bands_table(runs):
            print(row, flush=True)
    elif what == "band-status":
        print("| band [Hz] | status | runs | Re k coverage [%] | Im k coverage [%] | mean z | sd z |\n"
              "|---|---|---|---|---|---|---|", flush=True)
        for row in band_status(runs):
            print(row, flush=True)
    elif what == "missing":
        print(missing_connection(runs))
    print(f"\n<!-- tests/systematic_cases.py {runs} {what}: {time.perf_counter() - t0:.0f} s -->")


if __name__ == "__main__":  # pragma: no cover
    _main(sys.argv[1:])
