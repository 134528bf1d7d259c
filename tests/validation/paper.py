"""What the source paper's Figs 4–7 show, as numbers: antiresonances of its modal series, the peaks of the
per-line k(ω), and the per-line averages it discusses (plain mean, median, the weighted mean of docs/method.md,
section 3).

The ``fig*`` functions compute what the tests assert and ``scripts/validate.py`` prints."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from frfid.engine import identify
from frfid.frf import FRFData
from frfid.simulate import PAPER_K, paper_modal_series
from tests.validation import montecarlo as mc

K = PAPER_K
W = mc.PAPER_OMEGA
FIG6_NOISE = mc.Noise("magnitude", 0.10)
FIG7_NOISE = mc.Noise("coherence", 0.01, floor=0.002, averages=20)
"""Fig. 7's noise: 1 % relative plus a floor of 0.2 % of the free state's median |H| (20 averages). The stiff
spring clamps the tube, so its connected FRF sinks towards the floor."""


def antiresonances(state: str, resonance_error: tuple[int, float] | None = None, wmax: float = 4000.0,
                   step: float = 0.01) -> np.ndarray:
    """Zeros (rad/s) of the paper's point receptance below ``wmax``.

    Between two poles the undamped series rises monotonically (dh/dω² = Σ φ²/(ωn² − ω²)² > 0) from −∞ to +∞, so
    on a fine grid a zero is a − to + sign change and a pole a + to − one; each zero is then refined.
    """
    w = np.arange(step, wmax, step)
    h = paper_modal_series(w, state, resonance_error)
    up = np.nonzero((h[:-1] < 0) & (h[1:] > 0))[0]

    def f(x: float) -> float:
        return float(paper_modal_series(np.array([x]), state, resonance_error)[0])

    return np.array([brentq(f, w[i], w[i + 1], xtol=1e-10) for i in up])


def pole_crossings(omega: np.ndarray, k: np.ndarray, big: float) -> np.ndarray:
    """Where per-line k(ω) changes sign through infinity (|k| > ``big`` on both lines): a pole of k(ω), i.e. one
    peak of the paper's plots. Returns the mid-points (rad/s) between the two lines."""
    s = np.sign(k)
    i = np.nonzero((s[:-1] != s[1:]) & (np.abs(k[:-1]) > big) & (np.abs(k[1:]) > big))[0]
    return 0.5 * (omega[i] + omega[i + 1])


def per_line_k(res, scenario: mc.Scenario) -> np.ndarray:
    """Per-line k(ω) of the single connection, file units."""
    return res.per_line.stiffness[:, 0] / scenario.to_si


def k_hat(res, scenario: mc.Scenario) -> float:
    return res["1Z+"]["stiffness"].value / scenario.to_si


# ---------------------------------------------------------------------- Fig. 4
@dataclass(frozen=True)
class Fig4:
    k: np.ndarray
    """Per-line k(ω), lbf/in."""
    k_hat: float
    se: float
    within: dict[float, float]
    """Tolerance -> fraction of lines within it of 1000 lbf/in."""
    zeros: np.ndarray
    """Antiresonances of H_free, rad/s."""
    off_dist: float
    """Largest distance (rad/s) from an antiresonance of the lines off by more than 5 %."""
    n_off: int
    """Lines off by more than 5 %."""
    lines: dict
    fe_max_dev: float
    """The FE model's largest per-line relative deviation."""


def fig4() -> Fig4:
    sc = mc.paper_series()
    res = sc.identify()
    k = per_line_k(res, sc)
    dev = np.abs(k / K - 1.0)
    zeros = antiresonances("free")
    off = dev > 0.05
    dist = np.abs(W[off][:, None] - zeros[None, :]).min(axis=1)
    fe = mc.paper_fe(K)
    kf = per_line_k(fe.identify(), fe)
    return Fig4(k, k_hat(res, sc), res["1Z+"]["stiffness"].std_error / sc.to_si,
                {t: float(np.mean(dev < t)) for t in (0.001, 0.01, 0.02, 0.05)}, zeros, float(dist.max()),
                int(off.sum()), res.lines, float(np.abs(kf / K - 1.0).max()))


# ---------------------------------------------------------------------- Fig. 5
@dataclass(frozen=True)
class Fig5:
    mode: int
    k: np.ndarray
    k_hat: float
    ci: tuple[float, float]
    zero_free: float
    """The antiresonance the error moves most: H_free's, rad/s ..."""
    zero_conn: float
    """... and H_conn's (with the error)."""
    poles: np.ndarray
    """Pole crossings of k(ω) within 30 rad/s of them."""
    lines: dict


def fig5(mode: int, error: float = 0.01) -> Fig5:
    sc = mc.paper_series((mode, error))
    res = sc.identify()
    k = per_line_k(res, sc)
    zf, zc = antiresonances("free"), antiresonances("connected", (mode, error))
    i = int(np.argmax(np.abs(zc - zf)))
    a, b = sorted((zf[i], zc[i]))
    window = (W > a - 30) & (W < b + 30)
    est = res["1Z+"]["stiffness"]
    return Fig5(mode, k, k_hat(res, sc), (est.ci[0] / sc.to_si, est.ci[1] / sc.to_si), float(zf[i]), float(zc[i]),
                pole_crossings(W[window], k[window], big=100 * K), res.lines)


# ---------------------------------------------------------------------- Fig. 6
@dataclass(frozen=True)
class LineAverages:
    """Per-line averages of k(ω) = Re(H_conn⁻¹ − H_free⁻¹) at one DOF (file units), computed from the data
    without the engine: what the paper's Fig. 6 invites (docs/method.md, section 3)."""

    plain_mean: float
    median: float
    weighted: float
    """Weighted by 1/(|Zc|² + |Zf|²), the weights from the same noisy data."""

    @classmethod
    def of(cls, connected: FRFData, free: FRFData, to_si: float) -> LineAverages:
        zc = 1.0 / connected.values[:, 0, 0]
        zf = 1.0 / free.values[:, 0, 0]
        k = (zc - zf).real / to_si
        w = 1.0 / (np.abs(zc) ** 2 + np.abs(zf) ** 2)
        return cls(float(k.mean()), float(np.median(k)), float(np.sum(w * k) / np.sum(w)))


FIG6_COLUMNS = ("plain mean of k(ω)", "median of k(ω)", "weighted by 1/(|Zc|² + |Zf|²)", "frfid")


def fig6(reps: int, seed: int) -> np.ndarray:
    """Per repetition of the paper's ±10 % magnitude noise: plain mean, median and weighted mean of k(ω), frfid's
    estimate (lbf/in), its standard error, whether its interval covers 1000, whether the result warns, whether
    the stiffness interval is marked unreliable."""
    sc = mc.paper_series()
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(reps):
        conn, frees = sc.data(FIG6_NOISE, rng)
        res = identify(conn, frees, sc.connections)
        avg = LineAverages.of(conn, frees[0], sc.to_si)
        est = res["1Z+"]["stiffness"]
        rows.append((avg.plain_mean, avg.median, avg.weighted, est.value / sc.to_si, est.std_error / sc.to_si,
                     est.contains(K * sc.to_si), bool(res.warnings), "stiffness" in res["1Z+"].unreliable))
    return np.array(rows, dtype=float)


# ---------------------------------------------------------------------- Fig. 7
def fig7(k: float, n: int, seed: int) -> tuple[mc.ParamRuns, mc.MCRun]:
    """``n`` datasets of the FE tube on ``k`` lbf/in with :data:`FIG7_NOISE`: the stiffness estimates, and the run."""
    run = mc.run(mc.paper_fe(k), FIG7_NOISE, n, seed=seed)
    return run[("1Z+", "stiffness")], run
