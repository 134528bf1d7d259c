"""Are the 95 % intervals calibrated? Monte Carlo over many noisy datasets of known truth.

Fast (``make test``): 200 datasets of smaller versions of the grounded and lap-joint cases at 2 % noise, accepted
when every parameter's coverage, and its half-width intervals', lies in the two-sided binomial range a true 95 %
leaves with probability 0.2 % at most over the run's parameters together (tests/coverage_checks.py); the same
machinery must reject intervals 40 % too narrow; and 100 datasets with the coherence noise model. Slow (``make
validate``): the full cases, 400 datasets, at 2 % and 5 % complex noise and with the coherence noise model (1 %
relative plus a noise floor), with the same two-sided ranges.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.validation import montecarlo as mc


def _check(run: mc.MCRun) -> None:
    """Every parameter's coverage, and that of its intervals shrunk to half their width, in the two-sided binomial
    ranges of a true 95 % (family-wise over the run's parameters: tests/coverage_checks.py)."""
    from tests.coverage_checks import interval_failures

    failures = interval_failures({f"{pr.connection} {pr.parameter}": (pr.coverage(), pr.n) for pr in run},
                                 {f"{pr.connection} {pr.parameter}": (pr.coverage(0.5), pr.n) for pr in run})
    assert not failures, f"{run.scenario.name} {run.noise.label}: " + "; ".join(failures)
    for pr in run:
        tag = f"{run.scenario.name} {run.noise.label} {pr.connection} {pr.parameter}"
        assert pr.undetermined == 0, f"{tag}: undetermined in {pr.undetermined} runs"
        # the width is right, not just the hit rate: predicted std error against the observed scatter
        assert 0.8 < pr.mean_se / pr.sd < 1.25, f"{tag}: predicted se {pr.mean_se:.2e} vs sd {pr.sd:.2e}"
        assert abs(pr.bias) < 0.3 * pr.sd, f"{tag}: bias {pr.bias:+.2e} vs sd {pr.sd:.2e}"


def test_binomial_bounds() -> None:
    assert mc.coverage_bounds(200) == (0.895, 0.99)
    assert mc.coverage_bounds(400, alpha=0.01) == (0.92, 0.975)


def test_calibration_failures() -> None:
    """The family-wise test passes a true 95 % at its false-alarm rate and catches one bad value or many
    slightly bad ones."""
    rng = np.random.default_rng(5)
    n, m = 200, 30
    false = sum(bool(mc.calibration_failures(rng.binomial(n, 0.95, m) / n, [n] * m, [str(i) for i in range(m)]))
                for _ in range(500))
    assert false <= 5  # ≤ 1 % of 500 cells (designed ≈ 0.2–0.4 %); per-value ranges at 0.2 % fail ~6 %
    one_bad = np.full(m, 0.95)
    one_bad[3] = 0.85
    assert any(msg.startswith("3:") for msg in mc.calibration_failures(one_bad, [n] * m, [str(i) for i in range(m)]))
    slightly = np.full(m, 0.98)  # each inside its own range, together far too wide
    msgs = mc.calibration_failures(slightly, [n] * m, [str(i) for i in range(m)])
    assert len(msgs) == 1 and "beyond binomial noise" in msgs[0]
    assert not mc.calibration_failures(np.full(m, 0.95), [n] * m, [str(i) for i in range(m)])


@pytest.mark.parametrize("scenario,n_lines", [(mc.grounded, 300), (mc.lap_joint, 400)],
                         ids=["grounded", "lap_joint"])
def test_coverage_2_percent_200_datasets(scenario, n_lines: int) -> None:
    # the relative noise model on relative noise (the floor model's calibration: tests/test_noise_floor.py)
    # measured: grounded coverage 95.0–98.0 % (k) and 95.0–97.0 % (d) over its 4 connections, predicted se / sd
    # 1.00–1.10; lap joint 94.0–95.5 %, se / sd 0.95–1.02
    sc = scenario(n_lines)
    sc = dataclasses.replace(sc, options={**sc.options, "noise": "relative"})
    run = mc.run(sc, mc.Noise("complex", 0.02), 200, seed=1)
    lo, _ = mc.coverage_bounds(run.n)
    _check(run)
    # the test has teeth: intervals 40 % too narrow (true coverage ≈ 75 %) fall below the range
    for pr in run:
        assert pr.coverage(0.6) < lo


def test_coverage_coherence_noise_model_100_datasets() -> None:
    # measured: coverage 92–95 %, predicted se / sd 0.87–1.03 over the 8 parameters
    run = mc.run(mc.grounded(), mc.COHERENCE, 100, seed=5)
    assert run.scenario.identify(mc.COHERENCE, np.random.default_rng(0)).noise_model == "coherence"
    _check(run)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", [mc.grounded, mc.lap_joint], ids=["grounded", "lap_joint"])
@pytest.mark.parametrize("level", [0.02, 0.05], ids=["2%", "5%"])
def test_coverage_400_datasets(scenario, level: float) -> None:
    sc = dataclasses.replace(scenario(), options={"noise": "relative"})  # the relative model on relative noise
    run = mc.run(sc, mc.Noise("complex", level), 400, seed=int(1000 * level))
    print("\n" + mc.coverage_table([run]))
    _check(run)


@pytest.mark.slow
def test_coverage_coherence_noise_model_400_datasets() -> None:
    """1 % relative noise plus an absolute floor of 0.1 % of the free state's median |H| (20 averages): the
    coherence noise model. The floor makes the very stiff spring's (1e8 N/m) connected FRFs the noisiest."""
    run = mc.run(mc.grounded(), mc.COHERENCE, 400, seed=3)
    print("\n" + mc.coverage_table([run]))
    assert run.scenario.identify(mc.COHERENCE, np.random.default_rng(0)).noise_model == "coherence"
    _check(run)
