"""Tests written for the mutants ``make mutate`` found surviving (docs/testing.md): each pins a result the rest of
the suite did not look at, against a value computed here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frfid.engine.bands import Band, BandEstimate, BandSet, band_parameters


def test_band_parameters_are_the_delta_method_of_re_k_and_im_k() -> None:
    """k = 3, h = 4 (|k| = 5) with a full covariance: every derived parameter and its variance by hand."""
    vk, vh, ckh, w, tq = 0.04, 0.09, 0.012, 2 * math.pi * 100.0, 2.0
    p = band_parameters(3.0, 4.0, vk, vh, ckh, w, tq)
    eta = 4.0 / 3.0
    vm = (9 * vk + 24 * ckh + 16 * vh) / 25
    c = 20 / math.log(10)
    want = {"stiffness": (3.0, vk), "imag": (4.0, vh), "loss_factor": (eta, (vh - 2 * eta * ckh + eta**2 * vk) / 9),
            "magnitude": (5.0, vm), "level": (20 * math.log10(5.0), c * c * vm / 25), "damping": (4.0 / w, vh / w**2)}
    assert set(p) == set(want)
    for name, (value, var) in want.items():
        est = p[name]
        assert est.value == pytest.approx(value, rel=1e-12), name
        assert est.std_error == pytest.approx(math.sqrt(var), rel=1e-12), name
        if name == "magnitude":  # |k|'s interval from log |k|: |k| e^{±t se/|k|}, positive however wide
            r = tq * math.sqrt(var) / value
            assert est.ci == pytest.approx((value * math.exp(-r), value * math.exp(r)), rel=1e-12), name
            continue
        assert est.ci == pytest.approx((value - tq * math.sqrt(var), value + tq * math.sqrt(var)), rel=1e-12), name


def test_band_parameters_of_a_zero_stiffness() -> None:
    """Re k = Im k = 0: no loss factor (NaN, no interval), |k| = 0 and L_k = −∞ without intervals."""
    p = band_parameters(0.0, 0.0, 1.0, 1.0, 0.0, 10.0, 2.0)
    assert math.isnan(p["loss_factor"].value) and p["loss_factor"].std_error == math.inf
    assert p["magnitude"].value == 0.0 and p["magnitude"].std_error == math.inf
    assert p["magnitude"].ci == (-math.inf, math.inf)
    assert p["level"].value == -math.inf and p["level"].std_error == math.inf
    q = band_parameters(0.0, 2.0, 1.0, 1.0, 0.0, 10.0, 2.0)  # |k| > 0 with Re k = 0: still no loss factor
    assert math.isnan(q["loss_factor"].value) and q["magnitude"].value == 2.0
    bad = band_parameters(1.0, 1.0, -1.0, math.nan, 0.0, 10.0, 2.0)  # a negative or undefined variance: no interval
    assert bad["stiffness"].std_error == math.inf and bad["stiffness"].ci == (-math.inf, math.inf)
    assert bad["imag"].std_error == math.inf


def test_a_band_estimate_as_json() -> None:
    band = Band(10.0, 20.0, math.sqrt(200.0), 14.0)
    est = BandEstimate(band, 12, 9, "misfit", "why", {}, partial=True)
    assert est.to_dict() == {"f_lo": 10.0, "f_hi": 20.0, "f_centre": math.sqrt(200.0), "f_nominal": 14.0,
                             "lines_total": 12, "lines_used": 9, "partial": True, "status": "misfit",
                             "reason": "why", "parameters": {}}


def test_a_band_set_without_its_fit_cannot_give_true_values() -> None:
    bs = BandSet("octave", [], {}, (math.nan, math.nan), 0.0, 0.0, 0.95)
    with pytest.raises(ValueError, match=r"^no fit state kept$"):
        bs.true_values([lambda w: np.ones_like(w)])
