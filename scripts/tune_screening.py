"""The Monte Carlo behind the screening constants of frfid/engine/screen.py.

Each constant is run at half, its value and twice its value (the threshold ladder scaled as a whole) on cases
where screening matters — a very stiff grounded spring whose connected FRFs sink into the noise floor (the
validation's 1e8 N/m spring, coherence model), the paper's tube on 1e6 lbf/in (Fig. 7, coherence model) and a
shaker test of a bar on a 5e7 N/m spring without coherence (floor model) — and the table prints, per setting,
the worst |bias| / sd, the worst coverage of the 95 % intervals, the number of not-determined results and the
scatter relative to the value's own (efficiency). Usage:

    .venv/bin/python scripts/tune_screening.py [runs]      # default 40 runs per cell (≈ 10 min on one core)

tests/test_screening_constants.py asserts the decisive cells with fewer runs.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import frfid.engine.parameters as parameters
import frfid.engine.screen as screen
from frfid.shaker import ShakerTest

CONSTANTS = ("HAUSMAN_Z", "PEAK_RATIO", "REL_ERROR_MAX", "THRESHOLD_LADDER")


def set_constant(name: str, factor: float) -> Callable[[], None]:
    """Scale one screening constant in place; returns the function that restores it."""
    old = getattr(screen, name)
    new = tuple(factor * x for x in old) if isinstance(old, tuple) else factor * old
    setattr(screen, name, new)
    extra = []
    if name == "THRESHOLD_LADDER":
        for mod in (screen, parameters):
            extra.append((mod, mod.ENTRY_NONLINEARITY_MAX))
            mod.ENTRY_NONLINEARITY_MAX = new[0]

    def restore() -> None:
        setattr(screen, name, old)
        for mod, v in extra:
            mod.ENTRY_NONLINEARITY_MAX = v

    return restore


def cases() -> list[tuple[str, Callable[[int, int], list[tuple[float, float, bool, bool]]]]]:
    """(name, run(n, seed) -> per result and parameter: (rel. error, rel. se, covered, determined))."""
    from tests import shaker_cases as sc
    from tests.validation import montecarlo as mc

    def from_mc(scenario, noise):
        def run(n: int, seed: int):
            r = mc.run(scenario, noise, n, seed=seed)
            out = []
            for pr in r:
                ok = np.isfinite(pr.se)
                cov = np.abs(0.5 * (pr.lo + pr.hi) - pr.truth) <= 0.5 * (pr.hi - pr.lo)
                for i in range(n):
                    out.append(((pr.value[i] - pr.truth) / pr.truth, pr.se[i] / abs(pr.truth), bool(cov[i]),
                                bool(ok[i]), pr.connection + "." + pr.parameter))
            return out
        return run

    def shaker(n: int, seed: int):
        r = sc.monte_carlo(sc.grounded(), ShakerTest(response_noise=sc.NOISY, coherence=False), n, seed=seed)
        out = []
        for (c, p), t in r.tallies.items():
            for e, s, cv in zip(t.err, t.se, t.covered, strict=True):
                out.append((e, s, cv, True, f"{c}.{p}"))
            out += [(np.nan, np.inf, False, False, f"{c}.{p}")] * t.undetermined
        return out

    fig7 = mc.Noise("coherence", 0.01, floor=0.002, averages=20)
    return [("grounded 1e8 N/m, coherence", from_mc(mc.grounded(), mc.COHERENCE)),
            ("paper tube on 1e6 lbf/in (Fig. 7), coherence", from_mc(mc.paper_fe(1e6), fig7)),
            ("shaker bar on 5e7 N/m, no coherence", shaker)]


def summarise(rows: list) -> dict[str, float]:
    by: dict[str, list] = {}
    for r in rows:
        by.setdefault(r[4], []).append(r)
    worst_bias, worst_cov, und, sd = 0.0, 1.0, 0, []
    for v in by.values():
        a = np.array([(e, s, c) for e, s, c, ok, _ in v if ok], dtype=float)
        und += sum(not ok for *_, ok, _ in v)
        if a.shape[0] < 3:
            continue
        worst_bias = max(worst_bias, abs(a[:, 0].mean()) / a[:, 0].std())
        worst_cov = min(worst_cov, a[:, 2].mean())
        sd.append(a[:, 0].std())
    return {"bias/sd": worst_bias, "coverage": worst_cov, "undetermined": und,
            "sd": float(np.exp(np.mean(np.log(sd)))) if sd else np.nan}


def main(runs: int) -> None:
    table = []
    for cname, run in cases():
        base = summarise(run(runs, 11))
        for name in CONSTANTS:
            for factor in (0.5, 1.0, 2.0):
                if factor == 1.0:
                    s = base
                else:
                    restore = set_constant(name, factor)
                    try:
                        s = summarise(run(runs, 11))
                    finally:
                        restore()
                table.append((cname, name, factor, s, s["sd"] / base["sd"]))
                print(f"| {cname} | {name} × {factor:g} | {s['bias/sd']:.2f} | {100 * s['coverage']:.1f} | "
                      f"{s['undetermined']} | {s['sd'] / base['sd']:.2f} |", flush=True)


if __name__ == "__main__":
    print("| case | constant | worst \\|bias\\| / sd | worst coverage [%] | not determined | sd / sd at the value |")
    print("|---|---|---|---|---|---|")
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)
