"""The residual-based covariance's lag kernel: flat (frfid's) against Bartlett (Newey–West) kernels, on frfid's
shaker simulator (H1 from Hann frames, lab and noisy response noise, grounded springs and a pair connection).

Usage (from the repository root; ~30 min on one free core at 100 runs)::

    .venv/bin/python scripts/kernel_study.py [runs]

Prints, per kernel, the mean coverage of the 95 % intervals over every parameter and cell, the smallest cell, the
geometric mean of (predicted se / observed sd), and how often the flat kernel's eigenvalue clipping acted.
frfid/engine/hac.py's Notes record the outcome.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import frfid.engine.hac as hac
from frfid.engine import identify
from tests.shaker_cases import LAB, NOISY, ShakerTest, grounded, joined

FLAT = hac._meat
CLIPPED = {"calls": 0, "clipped": 0}


def bartlett(bandwidth):
    """A Bartlett-kernel middle of the sandwich with ``bandwidth(lags, n_lines)`` lags (weights 1 − k/(B+1))."""

    def meat(ga: np.ndarray, gb: np.ndarray, idx: np.ndarray, lags: int) -> np.ndarray:
        bw = bandwidth(lags, idx.size)
        M = ga.T @ gb
        for k in range(1, bw + 1):
            a, b = hac._lag_pairs(idx, k)
            M += (1.0 - k / (bw + 1.0)) * (ga[a].T @ gb[b] + ga[b].T @ gb[a])
        return M

    return meat


KERNELS = {
    "flat over the significant lags (frfid)": FLAT,
    "Bartlett, bandwidth L": bartlett(lambda L, n: L),
    "Bartlett, bandwidth 2L+1": bartlett(lambda L, n: 2 * L + 1 if L else 0),
    "Bartlett, bandwidth 4L+3": bartlett(lambda L, n: 4 * L + 3 if L else 0),
    "Bartlett, Newey-West 4(n/100)^(2/9)": bartlett(lambda L, n: int(np.ceil(4 * (n / 100) ** (2 / 9))) if L else 0),
}


def _counting_psd(C: np.ndarray, _psd=hac._psd) -> np.ndarray:
    CLIPPED["calls"] += 1
    if C.size and np.linalg.eigvalsh(0.5 * (C + C.T)).min() < 0:
        CLIPPED["clipped"] += 1
    return _psd(C)


def main(runs: int) -> None:
    tallies: dict[tuple[str, str], list[tuple[float, float, bool]]] = {}
    for make in (grounded, joined):
        case = make()
        for level in (LAB, NOISY):
            rng = np.random.default_rng(123)
            for _ in range(runs):
                conn, frees = case.draw(ShakerTest(response_noise=level, coherence=False), rng)
                for name, meat in KERNELS.items():
                    hac._meat = meat
                    hac._psd = _counting_psd if meat is FLAT else hac._psd
                    res = identify(conn, frees, case.connections, **case.options)
                    for cr in res.connections:
                        for p, true in case.truth[cr.connection.name].items():
                            est = cr.parameters[p]
                            cell = f"{make.__name__}/{level}/{cr.connection.name}/{p}"
                            tallies.setdefault((name, cell), []).append(
                                ((est.value - true) / true, est.std_error / true, est.contains(true)))
    hac._meat = FLAT
    for name in KERNELS:
        cov, ratio = [], []
        for (k, _), rows in tallies.items():
            if k == name:
                a = np.array(rows, dtype=float)
                cov.append(a[:, 2].mean())
                ratio.append(np.sqrt(np.mean(a[:, 1] ** 2)) / np.std(a[:, 0]))
        print(f"{name:40s} coverage mean {np.mean(cov):.3f}, lowest cell {min(cov):.2f}; "
              f"se/sd {np.exp(np.mean(np.log(ratio))):.3f}")
    print(f"flat kernel: eigenvalue clipping acted in {CLIPPED['clipped']} of {CLIPPED['calls']} covariances")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100)
