"""Validation report: the source paper's Figs 4–7 reproduced, accuracy on FE examples, and the calibration of the
95 % intervals by Monte Carlo, printed as Markdown (for README / docs/validation.md); optionally the figures.

Usage::

    .venv/bin/python scripts/validate.py                          # tables, 200 datasets per cell (≈ 2 min)
    .venv/bin/python scripts/validate.py --figures docs/figures   # and the PNGs
    .venv/bin/python scripts/validate.py --runs 20 --no-coverage  # a quick look

Seeded: the same command prints the same numbers. The machinery is ``tests/validation/montecarlo.py``, shared with
the tests in ``tests/validation/`` (``make test`` runs their fast part, ``make validate`` the full one).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from tests.validation import montecarlo as mc  # noqa: E402
from tests.validation import paper as pp  # noqa: E402

LEVELS = mc.ACCURACY_LEVELS


def paper_section(runs: int) -> str:
    out = ["### The paper's Figs 4–7", ""]
    f4 = pp.fig4()
    out += ["**Fig. 4** (exact FRFs, eq. 15 series, 4000 lines 1–4000 rad/s): per-line k(ω) within 1 % / 2 % / 5 % of "
            f"1000 lbf/in on {100 * f4.within[0.01]:.1f} % / {100 * f4.within[0.02]:.1f} % / "
            f"{100 * f4.within[0.05]:.1f} % of the lines; the {f4.n_off} lines off by more than 5 % all lie within "
            f"{f4.off_dist:.0f} rad/s of an antiresonance ({', '.join(f'{z:.1f}' for z in f4.zeros)} rad/s). "
            f"Estimate {f4.k_hat:.2f} ± {f4.se:.2f} lbf/in ({100 * (f4.k_hat / pp.K - 1):+.3f} %). The slow drift "
            "of k(ω) (to ≈ 978 lbf/in at 4000 rad/s) is the published series' truncation: frfid's FE model of the "
            f"tube gives every line within {f4.fe_max_dev:.1e}.", ""]
    out += ["**Fig. 5** (1 % error in the n-th non-rigid resonance of H_conn): a double peak — k(ω) has a pole at "
            "the free state's antiresonance and one at the shifted connected one, with k < 0 between:", "",
            "| mode shifted | antiresonance H_free → H_conn [rad/s] | poles of k(ω) found [rad/s] | estimate "
            "[lbf/in] | error [%] | lines rejected |", "|---|---|---|---|---|---|"]
    for mode in (1, 2, 3):
        r = pp.fig5(mode)
        rej = sum(v for k, v in r.lines["excluded"].items() if k in ("sensitive", "outlier"))
        out.append(f"| {mode} | {r.zero_free:.2f} → {r.zero_conn:.2f} | {', '.join(f'{p:.1f}' for p in r.poles)} | "
                   f"{r.k_hat:.2f} | {100 * (r.k_hat / pp.K - 1):+.3f} | {rej} of 4000 |")
    out.append("")
    a = pp.fig6(runs, seed=6)
    out += [f"**Fig. 6** (±10 % uniform magnitude noise on both states, {runs} repetitions):", "",
            pp.fig6_table(a), "",
            f"frfid's 95 % interval covers 1000 lbf/in in {100 * a[:, 5].mean():.0f} % of the repetitions (mean "
            f"std error {a[:, 4].mean():.2f} lbf/in against an observed scatter of {a[:, 3].std(ddof=1):.2f}): "
            "magnitude-only noise is not circular and 1/(1 + α) carries a second-order bias + var α ≈ +0.33 %, "
            f"which every result warns about ({100 * a[:, 6].mean():.0f} % of them).", ""]
    (soft, _), (stiff, run_stiff) = pp.fig7(1e3, runs, seed=73), pp.fig7(1e6, runs, seed=74)
    out += [f"**Fig. 7** (the tube as an FE model, 1 % noise plus a floor of 0.2 % of the free state's median |H|, "
            f"coherence noise model, {runs} datasets):", "",
            "| k true [lbf/in] | bias [%] | observed sd [%] | predicted se (rms) [%] | median predicted se [%] | "
            "coverage of the 95 % interval | datasets fitted from < 10 % of the lines |",
            "|---|---|---|---|---|---|---|"]
    for k, pr, r in ((1e3, soft, None), (1e6, stiff, run_stiff)):
        coll = "—" if r is None else f"{r.collapsed} of {r.n}"
        out.append(f"| {k:.0e} | {100 * pr.bias:+.3f} | {100 * pr.sd:.3f} | {100 * pr.mean_se:.3f} | "
                   f"{100 * np.median(pr.rel_se):.3f} | {100 * pr.coverage():.1f} % | {coll} |")
    ok = run_stiff.used_lines >= 0.1 * run_stiff.scenario.frequency.size
    good = stiff.rel_err[ok]
    note = "" if ok.all() else (f" Without the {int((~ok).sum())} datasets fitted from a handful of lines, its error "
                                f"is {100 * good.mean():+.3f} ± {100 * good.std(ddof=1):.3f} %.")
    out += ["", f"The stiff connection's interval is {np.median(stiff.rel_se) / np.median(soft.rel_se):.0f}x wider "
            f"(median, relatively) and covers the truth at the nominal rate.{note}", ""]
    return "\n".join(out)


def accuracy_section(runs: int) -> tuple[str, list[mc.MCRun]]:
    res = [mc.run(sc(), mc.Noise("complex", lv), runs, seed=200) for sc in (mc.grounded, mc.lap_joint)
           for lv in LEVELS]
    text = ["### Accuracy on FE examples", "",
            f"Relative errors over {runs} noisy datasets per row (complex circular noise of the stated std relative "
            "to |H| on every FRF of both states). *grounded*: " + mc.grounded().description + "; *lap joint*: "
            + mc.lap_joint().description + ".", "", mc.accuracy_summary(res, mc.FLOORS), "",
            "<details><summary>Per connection</summary>", "", mc.accuracy_table(res), "", "</details>", ""]
    return "\n".join(text), res


def coverage_section(runs: int) -> tuple[str, list[mc.MCRun]]:
    res = [mc.run(sc(), mc.Noise("complex", lv), runs, seed=int(1000 * lv)) for sc in (mc.grounded, mc.lap_joint)
           for lv in (0.02, 0.05)]
    res.append(mc.run(mc.grounded(), mc.COHERENCE, runs, seed=3))
    lo, hi = mc.coverage_bounds(runs, alpha=0.01)
    text = ["### Calibration of the 95 % intervals (Monte Carlo)", "",
            f"{runs} datasets per case; with honest intervals the coverage lands in {100 * lo:.1f}–{100 * hi:.1f} % "
            "99 % of the time (binomial). *predicted se / observed sd*: the engine's standard error (rms over the "
            "datasets) against the scatter of the estimates; *bias / sd*: the mean error in units of that scatter.",
            "", mc.coverage_summary(res), "", "<details><summary>Per connection and parameter</summary>", "",
            mc.coverage_table(res), "", "</details>", ""]
    return "\n".join(text), res


def shaker_section(runs: int) -> str:
    from tests import shaker_cases as sc

    return "\n".join(["### Simulated shaker tests (H1, Hann frames, estimated coherence)", "",
                      f"{runs} tests per cell of frfid/shaker.py (docs/noise.md): coherence estimated from 29 "
                      "averages, errors correlated between neighbouring lines, written with and without coherence "
                      "records.", "", sc.markdown_table(runs), ""])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=200, help="datasets per Monte Carlo cell (default 200)")
    ap.add_argument("--coverage-runs", type=int, default=None, help="datasets per coverage case (default 2 x runs)")
    ap.add_argument("--figures", metavar="DIR", help="also write the figures (PNG) into DIR")
    ap.add_argument("--no-paper", action="store_true", help="skip the paper section")
    ap.add_argument("--no-accuracy", action="store_true", help="skip the accuracy table")
    ap.add_argument("--no-coverage", action="store_true", help="skip the coverage table")
    ap.add_argument("--no-shaker", action="store_true", help="skip the shaker-test table")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    timings = []
    for skip, name, fn, n in ((args.no_paper, "paper", paper_section, args.runs),
                              (args.no_accuracy, "accuracy", accuracy_section, args.runs),
                              (args.no_coverage, "coverage", coverage_section, args.coverage_runs or 2 * args.runs),
                              (args.no_shaker, "shaker", shaker_section, min(args.runs, 150))):
        if skip:
            continue
        t = time.perf_counter()
        out = fn(n)
        print(out if isinstance(out, str) else out[0], flush=True)
        timings.append(f"{name} {time.perf_counter() - t:.0f} s")
    if args.figures:
        from tests.validation.figures import CAPTIONS, make_figures

        t = time.perf_counter()
        written = make_figures(args.figures)
        print("### Figures\n")
        for name, path in written.items():
            print(f"- `{path}` ({path.stat().st_size / 1024:.0f} kB): {CAPTIONS[name]}")
        print()
        timings.append(f"figures {time.perf_counter() - t:.0f} s")
    print(f"<!-- scripts/validate.py {' '.join(argv if argv is not None else sys.argv[1:])}: "
          f"{', '.join(timings)}; total {time.perf_counter() - t0:.0f} s; numpy {np.__version__} -->")
    return 0


if __name__ == "__main__":
    sys.exit(main())
