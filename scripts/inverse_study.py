"""When does a regularised inverse (``--inverse tsvd:REL`` / ``tikhonov:REL``) help, and when is the weighted fit
with the exact inverse already better? Monte Carlo on two ill-conditioned cases:

- three grounded springs, 2e5 / 1e6 / 5e7 N/m, on a steel bar (tests/engine_cases.py), 2 % complex noise: the
  connected state's matrix is ill-conditioned by the 5e7 N/m spring;
- the 3-D bushing through virtual points (frfid/simulate3d.py), full 6 × 6 joint, 1 % channel noise: the
  virtual-point matrices mix translations and rotations.

Usage (from the repository root; ~20 min on one free core)::

    .venv/bin/python scripts/inverse_study.py [datasets]

Prints per case, inverse and parameter the bias and scatter (relative to the truth) and the coverage of the 95 %
intervals. docs/virtual-points.md quotes the output.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from frfid.engine import identify
from frfid.engine.joints import JointSpec, resolve_joints
from frfid.simulate3d import DIRS, bushing_bench
from frfid.vpt.transformation import transform
from tests.engine_cases import three_springs

INVERSES = ("exact", "tsvd:1e-06", "tsvd:0.001", "tikhonov:1e-06", "tikhonov:0.001")


def springs(datasets: int, rng: np.random.Generator) -> dict:
    case = three_springs()
    out: dict = {}
    for _ in range(datasets):
        conn, frees = case.draw(0.02, rng, "complex", None)
        for inv in INVERSES:
            res = identify(conn, frees, case.connections, inverse=inv)
            for c, params in case.truth.items():
                for p, true in params.items():
                    est = res[c][p]
                    out.setdefault((inv, c, p), []).append((est.value / true - 1, est.contains(true)))
    return out


def bushing(datasets: int, rng: np.random.Generator) -> dict:
    b = bushing_bench()
    f = np.linspace(5.0, 800.0, 200)
    m = b.measure(f)
    out: dict = {}
    for _ in range(datasets):
        vps = []
        for key in ("assembled", "free_a", "free_b"):
            d = m[key]
            sd = 0.01 * np.abs(d.values)
            noisy = d.values + sd * (rng.standard_normal(sd.shape) + 1j * rng.standard_normal(sd.shape)) / np.sqrt(2)
            vps.append(transform(replace(d, values=noisy, notices=[]), b.geometry(), variance=sd**2,
                                 consistency=False).data)
        conn, fa, fb = vps
        joints = resolve_joints([JointSpec.parse_joint("100:200")], [set(conn.dofs), set(fa.dofs) | set(fb.dofs)],
                                "full")
        conns = [c for j in joints for c in j.connections]
        for inv in INVERSES:
            res = identify(conn, [fa, fb], conns, inverse=inv)
            for c in conns[:6]:
                i = DIRS.index(c.dofs[0].direction)
                est = res[c.name]["stiffness"]
                out.setdefault((inv, c.name, "stiffness"), []).append((est.value / b.K[i, i] - 1,
                                                                       est.contains(b.K[i, i])))
    return out


def show(title: str, tallies: dict) -> None:
    print(f"\n{title}")
    print(f"{'inverse':16s} {'connection':16s} {'parameter':10s} {'bias':>9s} {'sd':>9s} {'coverage':>9s}")
    for (inv, c, p), rows in tallies.items():
        a = np.array(rows, dtype=float)
        print(f"{inv:16s} {c:16s} {p:10s} {a[:, 0].mean():+9.4f} {a[:, 0].std():9.4f} {a[:, 1].mean():9.2f}")


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
    rng = np.random.default_rng(2026)
    show("three grounded springs, 2 % noise", springs(n, rng))
    show("bushing through virtual points, full joint, 1 % channel noise", bushing(n, rng))


if __name__ == "__main__":
    main()
