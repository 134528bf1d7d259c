"""Frequency-dependent mounts with a known truth, and a Monte Carlo runner for per-band and fractional fits.

Run as a script for the validation numbers: ``.venv/bin/python tests/bands_cases.py [runs]``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from frfid.engine import Connection, identify
from frfid.frf import FRFData
from frfid.simulate import (
    Structure,
    add_noise,
    fractional_zener,
    kelvin_voigt,
    noise_with_coherence,
    steel_bar,
    to_frfdata,
)

ZENER = {"k0": 2e5, "k_inf": 8e5, "tau": 1e-3, "alpha": 0.5}
"""The issue's fractional Zener mount: stiffness rising ~2.4× over 10–1000 Hz, loss factor 0.15–0.3."""
ZENER_SOFT = {"k0": 1e5, "k_inf": 6e5, "tau": 3e-4, "alpha": 0.35}
"""A second mount: lower order, shorter relaxation time."""
KV = (3e5, 60.0)
"""A constant Kelvin–Voigt spring–damper, N/m and N s/m."""


AVERAGES = 20
"""Averages behind the simulated H1 estimates with coherence (:meth:`MountCase.draw`)."""

@dataclass
class MountCase:
    """Exact FRFs of a bar on one frequency-dependent connection, and the connection's law."""

    name: str
    frequency: np.ndarray
    dofs: list[str]
    H_conn: np.ndarray
    H_free: list[np.ndarray]
    free_dofs: list[list[str]]
    connection: Connection
    law: Callable[[np.ndarray], np.ndarray]

    def draw(self, rng: np.random.Generator, level: float, coherence: bool) -> tuple[FRFData, list[FRFData]]:
        """Noisy connected and free data: relative complex noise, or noise with a floor and its coherence."""

        def one(H: np.ndarray, dofs: list[str], src: str) -> FRFData:
            if coherence:
                floor = 0.002 * float(np.median(np.abs(H)))
                Hn, coh = noise_with_coherence(H, level, floor, AVERAGES, rng)
                return to_frfdata(self.frequency, Hn, dofs, coherence=coh, averages=AVERAGES, source=src)
            return to_frfdata(self.frequency, add_noise(H, level, rng), dofs, source=src)

        return (one(self.H_conn, self.dofs, "conn"),
                [one(H, d, f"free{i}") for i, (H, d) in enumerate(zip(self.H_free, self.free_dofs, strict=True))])


def grounded_mount(law: Callable[[np.ndarray], np.ndarray], name: str, n_lines: int = 700,
                   fmin: float = 10.0, fmax: float = 1000.0) -> MountCase:
    """A 1 m steel bar, free–free, on one grounded mount at ``3Z+``; measured at three DOFs."""
    s = Structure([steel_bar(n_elements=20)]).ground("3Z+", law)
    f = np.linspace(fmin, fmax, n_lines)
    dofs = ["3Z+", "9Z+", "15Z+"]
    return MountCase(name, f, dofs, s.receptance(f, dofs), [s.without_connections().receptance(f, dofs)], [dofs],
                     Connection.ground("3Z+"), law)


def pair_mount(law: Callable[[np.ndarray], np.ndarray], name: str, n_lines: int = 700) -> MountCase:
    """Two bars (0.6 m and 0.8 m) joined by one mount between ``11Z+`` and ``101Z+``; free states apart."""
    a, b = steel_bar(1, 0.6, 10), steel_bar(101, 0.8, 10)
    a_dofs, b_dofs = ["6Z+", "11Z+"], ["101Z+", "106Z+"]
    s = Structure([a, b]).pair("11Z+", "101Z+", law)
    f = np.linspace(10.0, 1000.0, n_lines)
    return MountCase(name, f, a_dofs + b_dofs, s.receptance(f, a_dofs + b_dofs),
                     [Structure([a]).receptance(f, a_dofs), Structure([b]).receptance(f, b_dofs)],
                     [a_dofs, b_dofs], Connection.pair("11Z+", "101Z+"), law)


@dataclass
class ShakerMount:
    """A mount case measured by the shaker simulator (:mod:`frfid.shaker`: H1 from Hann-windowed frames,
    additive sensor noise, force noise, coherence estimated from the frames): ``level`` of :meth:`draw` is the
    response noise (:attr:`frfid.shaker.ShakerTest.response_noise`: 0.03 lab, 0.1 noisy)."""

    name: str
    case: Any
    connection: Connection
    law: Callable[[np.ndarray], np.ndarray]
    test: Any = None

    @property
    def frequency(self) -> np.ndarray:
        return self.case.frequency

    def draw(self, rng: np.random.Generator, level: float, coherence: bool) -> tuple[FRFData, list[FRFData]]:
        from dataclasses import replace as _replace

        from frfid.shaker import ShakerTest

        test = _replace(self.test or ShakerTest(), response_noise=level, coherence=coherence)
        return self.case.draw(test, rng)


def shaker_mount(law: Callable[[np.ndarray], np.ndarray], name: str, pair: bool = False, n_lines: int = 700,
                 test: Any = None) -> ShakerMount:
    """:func:`grounded_mount` (or :func:`pair_mount`) measured by shaker tests (:class:`ShakerMount`)."""
    from tests.shaker_cases import ShakerCase

    f = np.linspace(10.0, 1000.0, n_lines)
    if pair:
        a, b = steel_bar(1, 0.6, 10), steel_bar(101, 0.8, 10)
        a_dofs, b_dofs = ["6Z+", "11Z+"], ["101Z+", "106Z+"]
        s = Structure([a, b]).pair("11Z+", "101Z+", law)
        conn = Connection.pair("11Z+", "101Z+")
        case = ShakerCase(name, s, [(Structure([a]), a_dofs), (Structure([b]), b_dofs)], a_dofs + b_dofs, f,
                          [conn], {})
    else:
        s = Structure([steel_bar(n_elements=20)]).ground("3Z+", law)
        dofs = ["3Z+", "9Z+", "15Z+"]
        conn = Connection.ground("3Z+")
        case = ShakerCase(name, s, [(s.without_connections(), dofs)], dofs, f, [conn], {})
    return ShakerMount(name, case, conn, law, test)


def zener(**kw: float) -> Callable[[np.ndarray], np.ndarray]:
    p = {**ZENER, **kw}
    return fractional_zener(p["k0"], p["k_inf"], p["tau"], p["alpha"])


def model_force_noise(level: float) -> float:
    """The force-noise ratio ``S_nn/S_FF`` behind :meth:`MountCase.draw`'s noise with coherence at ``level``: its
    relative part is force-channel noise (:func:`frfid.simulate.noise_with_coherence`), ``AVERAGES × level²`` —
    0.8 % at 2 %, 5 % at 5 %, which H1 carries as a bias of that size."""
    return AVERAGES * level**2


def band_coverage(case: MountCase, runs: int, level: float, coherence: bool, seed: int = 0,
                  bands: str = "third-octave", force_noise: float | None = None) -> dict[str, np.ndarray]:
    """Per-band coverage of the true band values (Re k and Im k) over ``runs`` noisy datasets, and the share of
    runs with a frequency-trend warning. ``force_noise``: declared to the engine (None: estimated from the
    coherence where it can be).

    Returns
    -------
    ``{"k": (n_bands,), "imag": (n_bands,), "count": (n_bands,), "trend": float, "centre": (n_bands,)}``, and
    ``"k_half"``, ``"imag_half"``: the coverage of the intervals shrunk to half their width (honest: ≈ 67 %).
    """
    rng = np.random.default_rng(seed)
    hit_k = hit_i = count = half_k = half_i = None
    trend = 0
    centres = None
    for _ in range(runs):
        conn, free = case.draw(rng, level, coherence)
        res = identify(conn, free, [case.connection], bands=(bands, ()), force_noise=force_noise)
        trend += any("depends on frequency" in w for w in res.warnings)
        bs = res.bands
        truth = bs.true_values([case.law])[:, 0]
        rows = bs.estimates[case.connection.name]
        if hit_k is None:
            hit_k, hit_i, count, half_k, half_i = (np.zeros(len(rows)) for _ in range(5))
            centres = np.array([b.band.nominal for b in rows])
        for b, be in enumerate(rows):
            if be.status == "too_few_lines" or be.status == "not_determined":
                continue
            count[b] += 1
            hit_k[b] += be.parameters["stiffness"].contains(truth[b].real)
            hit_i[b] += be.parameters["imag"].contains(truth[b].imag)
            half_k[b] += _half(be.parameters["stiffness"], truth[b].real)
            half_i[b] += _half(be.parameters["imag"], truth[b].imag)
    with np.errstate(invalid="ignore"):
        return {"k": hit_k / count, "imag": hit_i / count, "count": count, "trend": trend / runs,
                "centre": centres, "k_half": half_k / count, "imag_half": half_i / count}


def _half(est, x: float) -> bool:
    """Does the interval of ``est``, shrunk to half its width about its centre, hold ``x``?"""
    return bool(abs(x - 0.5 * (est.ci[0] + est.ci[1])) <= 0.25 * (est.ci[1] - est.ci[0]))


def trend_rate(case: MountCase, runs: int, level: float, coherence: bool, seed: int = 0) -> float:
    """Share of ``runs`` noisy datasets whose whole-band kd fit warns that stiffness depends on frequency."""
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(runs):
        conn, free = case.draw(rng, level, coherence)
        res = identify(conn, free, [case.connection])
        hits += any("depends on frequency" in w for w in res.warnings)
    return hits / runs


def coverage_summary(r: dict[str, np.ndarray], runs: int) -> tuple[np.ndarray, np.ndarray, int, int, float]:
    """Of :func:`band_coverage`'s result: the per-band coverage of Re k and Im k over the bands estimated in
    ≥ 90 % of the runs, how many such bands, how many band values fall outside 92–98 %, and how many a true 95 %
    leaves there by chance (binomial, the runs each band was estimated in)."""
    from scipy.stats import binom

    live = r["count"] >= 0.9 * runs  # bands estimated in (nearly) every run
    k, im, n = r["k"][live], r["imag"][live], r["count"][live]
    cov, nn = np.concatenate([k, im]), np.concatenate([n, n])
    outside = int(np.sum((cov < 0.92) | (cov > 0.98)))
    chance = float(np.sum(binom.cdf(np.ceil(0.92 * nn) - 1, nn, 0.95) + binom.sf(np.floor(0.98 * nn), nn, 0.95)))
    return k, im, int(live.sum()), outside, chance


def main(runs: int) -> None:
    """Print the per-band coverage per configuration (the validation numbers of docs/bands.md).

    Per configuration: the lowest and highest per-band coverage and their mean over the bands estimated in ≥ 90 %
    of the runs, and how many of those band values (Re k and Im k) fall outside 92–98 % against how many a true
    95 % would leave there by chance (binomial, the runs each band was estimated in).
    """

    cases = [grounded_mount(zener(), "zener grounded"), pair_mount(zener(), "zener pair"),
             grounded_mount(kelvin_voigt(*KV), "kelvin-voigt grounded")]
    for case in cases:
        for level in (0.02, 0.05):
            for coh in (False, True):
                r = band_coverage(case, runs, level, coh)
                k, im, _, outside, chance = coverage_summary(r, runs)
                cov = np.concatenate([k, im])
                print(f"{case.name:24s} noise {level:.0%} coherence {coh!s:5s}: per-band coverage k "
                      f"{k.min():.3f}–{k.max():.3f} (mean {k.mean():.3f}), Im k {im.min():.3f}–{im.max():.3f} "
                      f"(mean {im.mean():.3f}); outside 92–98 %: {outside} of {cov.size} (chance {chance:.1f}); "
                      f"trend warnings {r['trend']:.1%}", flush=True)


def fractional_coverage(case: MountCase, truth: dict[str, float], runs: int, level: float, coherence: bool,
                        seed: int = 0, force_noise: float | None = None) -> dict[str, float]:
    """Share of ``runs`` noisy datasets whose fractional-model interval holds each true parameter, the same for
    the intervals shrunk to half their width (keys ``"half:k0"``, …; honest: ≈ 67 %), and (key ``"misfit"``) the
    share flagged as not described by the model. ``force_noise``: declared to the engine (None: estimated from
    the coherence where it can be)."""
    rng = np.random.default_rng(seed)
    hits = dict.fromkeys([*truth, *(f"half:{k}" for k in truth), "misfit"], 0)
    for _ in range(runs):
        conn, free = case.draw(rng, level, coherence)
        res = identify(conn, free, [case.connection], model="fractional", force_noise=force_noise)
        p = res.connections[0].parameters
        for key, value in truth.items():
            hits[key] += p[key].contains(value)
            hits[f"half:{key}"] += _half(p[key], value)
        hits["misfit"] += any("fractional model does not describe" in w for w in res.warnings)
    return {k: v / runs for k, v in hits.items()}


def fractional_table(runs: int) -> None:
    """Print the fractional model's coverage per configuration (the validation numbers of docs/bands.md)."""
    for case in (grounded_mount(zener(), "zener grounded"), pair_mount(zener(), "zener pair")):
        for level in (0.02, 0.05):
            for coh in (False, True):
                cov = fractional_coverage(case, ZENER, runs, level, coh, seed=200)
                print(f"fractional, {case.name}, noise {level:.0%} coherence {coh!s:5s}: "
                      + ", ".join(f"{k} {v:.3f}" for k, v in cov.items()), flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
    fractional_table(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
