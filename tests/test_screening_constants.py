"""The screening constants of frfid/engine/screen.py against the Monte Carlo that placed them.

``scripts/tune_screening.py`` prints the full table (each constant at ½×, 1×, 2× on three cases where screening
matters); these tests keep the cells where a 2× change does damage. Measured (30 runs per cell, seed 11):

- ``THRESHOLD_LADDER`` × ½: the paper's tube on 1e6 lbf/in (Fig. 7) is *not determined* in 30 of 30 runs (0 at
  the value); on the 1e8 N/m grounded spring the scatter grows 1.39×. × 2: no cell moved beyond its noise.
- ``PEAK_RATIO`` × ½: Fig. 7's k is biased by 0.65 sd (0.07 at the value), coverage 86.7 % (93.3 %); × 2: no
  cell moved.
- ``HAUSMAN_Z`` and ``REL_ERROR_MAX``: no cell moved at ½× or 2× (they are safety nets for cases these runs do
  not contain); no test here can fail for them, and docs/noise.md says so.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from tests.validation import montecarlo as mc

FIG7 = mc.Noise("coherence", 0.01, floor=0.002, averages=20)


def _tuner():
    path = Path(__file__).resolve().parents[1] / "scripts" / "tune_screening.py"
    spec = importlib.util.spec_from_file_location("tune_screening", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


@pytest.fixture()
def scaled():
    """``scaled(name, factor)`` sets a screening constant for the test; restored afterwards."""
    tuner = _tuner()
    restore = []

    def apply(name: str, factor: float) -> None:
        restore.append(tuner.set_constant(name, factor))

    yield apply
    for r in reversed(restore):
        r()


def test_a_ladder_twice_as_strict_leaves_the_stiff_spring_undetermined(scaled) -> None:
    sc = mc.paper_fe(1e6)
    assert mc.run(sc, FIG7, 3, seed=11)[("1Z+", "stiffness")].undetermined == 0
    scaled("THRESHOLD_LADDER", 0.5)
    assert mc.run(sc, FIG7, 3, seed=11)[("1Z+", "stiffness")].undetermined == 3


def test_a_peak_ratio_half_as_large_biases_the_stiff_spring(scaled) -> None:
    # measured (40 runs, seed 21): bias / sd −0.04 at the value, −0.44 at half of it
    sc = mc.paper_fe(1e6)
    at_value = mc.run(sc, FIG7, 40, seed=21)[("1Z+", "stiffness")]
    assert abs(at_value.bias) < 0.2 * at_value.sd
    scaled("PEAK_RATIO", 0.5)
    half = mc.run(sc, FIG7, 40, seed=21)[("1Z+", "stiffness")]
    assert abs(half.bias) > 0.3 * half.sd


def test_the_tuner_restores_what_it_changes() -> None:
    import frfid.engine.screen as screen

    tuner = _tuner()
    before = {n: getattr(screen, n) for n in tuner.CONSTANTS}
    for name in tuner.CONSTANTS:
        restore = tuner.set_constant(name, 2.0)
        now = getattr(screen, name)
        assert np.all(np.asarray(now) == 2.0 * np.asarray(before[name]))
        restore()
    assert {n: getattr(screen, n) for n in tuner.CONSTANTS} == before
    assert screen.ENTRY_NONLINEARITY_MAX == screen.THRESHOLD_LADDER[0]
