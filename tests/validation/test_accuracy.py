"""Accuracy on FE examples with a known truth: grounded connections from soft to very stiff, and two substructures
joined by two spring–dampers (free FRFs from two datasets), at 0.5 %, 2 % and 5 % complex noise.

Floors (relative error of every dataset): grounded k < 2 %, d < 15 % up to 5 % noise; the joined pair k < 1 %,
d < 5 % up to 2 % noise (and the grounded floors at 5 %). The fast version identifies 10 datasets per level, the
slow one 200 (``scripts/validate.py`` prints the table).
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.validation import montecarlo as mc

LEVELS = mc.ACCURACY_LEVELS
FLOORS = mc.FLOORS


def _check_floors(runs: list[mc.MCRun]) -> None:
    for r in runs:
        fk, fd = FLOORS[(r.scenario.name, r.noise.level)]
        for pr in r:
            floor = fk if pr.parameter == "stiffness" else fd
            assert pr.undetermined == 0, f"{pr.connection} undetermined in {pr.undetermined} runs"
            assert pr.max_abs < floor, (f"{r.scenario.name} {r.noise.label} {pr.connection} {pr.parameter}: "
                                        f"max |error| {100 * pr.max_abs:.2f} % > {100 * floor:g} %")


def _check_linear_in_noise(runs: list[mc.MCRun]) -> None:
    """First-order propagation holds: the error grows in proportion to the noise, 10x from 0.5 % to 5 %. The runs
    share their random numbers (same seed: the noise differs only by its scale), so the ratio is sharp."""
    by_level = {r.noise.level: r for r in runs}
    lo, hi = by_level[0.005], by_level[0.05]
    for key, pr in lo.params.items():
        ratio = hi[key].rms / pr.rms
        assert 6.0 < ratio < 16.0, f"{key}: rms error grows {ratio:.1f}x from 0.5 % to 5 % noise"


def test_exact_data_are_exact() -> None:
    for sc in (mc.grounded(), mc.lap_joint()):
        res = sc.identify()
        for c, params in sc.truth.items():
            for p in params:
                assert res[c][p].value == pytest.approx(sc.truth_si(c, p), rel=1e-6)


@pytest.mark.parametrize("scenario", [mc.grounded, mc.lap_joint], ids=["grounded", "lap_joint"])
def test_accuracy_floors_10_datasets(scenario) -> None:
    # measured max |error| over 10 datasets at 5 %: grounded k 1.1 % (soft 2e4 N/m), d 7.2 % (3e5 N/m);
    # lap joint k 0.40 %, d 1.4 %
    runs = [mc.run(scenario(), mc.Noise("complex", lv), 10, seed=100) for lv in LEVELS]
    _check_floors(runs)
    _check_linear_in_noise(runs)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", [mc.grounded, mc.lap_joint], ids=["grounded", "lap_joint"])
def test_accuracy_floors_200_datasets(scenario) -> None:
    runs = [mc.run(scenario(), mc.Noise("complex", lv), 200, seed=200) for lv in LEVELS]
    print("\n" + mc.accuracy_table(runs))
    _check_floors(runs)
    _check_linear_in_noise(runs)
    for r in runs:  # no bias beyond the scatter
        for pr in r:
            assert abs(pr.bias) < 0.3 * pr.sd, f"{pr.connection} {pr.parameter}: bias {pr.bias:+.4f} sd {pr.sd:.4f}"


def test_soft_to_very_stiff_spans_the_local_dynamic_stiffness() -> None:
    """The grounded case really is soft to very stiff: k against the free structure's median |H_ii⁻¹| at its DOF
    (measured 0.05, 0.19, 1.9, 261)."""
    sc = mc.grounded()
    hf = sc.free_parts[0][1]
    ratio = [sc.truth[d]["stiffness"] * np.median(np.abs(hf[:, i, i])) for i, d in enumerate(sc.conn_dofs)]
    assert ratio[0] < 0.1 and ratio[-1] > 100
    assert np.all(np.diff(ratio) > 0)
