"""Coverage of the joint intervals identified through virtual points, on the 3-D bushing bench
(frfid/simulate3d.py): channels measured around two interface blocks, 1 % relative plus an additive floor of
noise on every channel, the channels' noise model estimated from the data (the floor model, as `frfid identify
--geometry` does without coherence) and propagated into the virtual-point FRFs.

Cells: exact geometry (one FE solve, new noise per dataset), and sensors off by uniform errors of ±1 mm / ±2° and
±0.25 mm / ±0.5° (a new error draw and FE solve per dataset; the same sensors in every state, as in a lab).

Usage (from the repository root; about an hour on one free core at the defaults)::

    .venv/bin/python scripts/vpt_coverage.py [datasets] [lines] [matrix]

Prints per K and C entry: the coverage of its 95 % interval over the datasets whose joint frfid does not mark
unreliable, how many it kept, and the spread of (error / standard error) — 1 when the intervals are right (the
standard errors differ between datasets: the screening keeps different lines). docs/virtual-points.md quotes the
output.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from frfid.engine import identify
from frfid.engine.joints import JointSpec, resolve_joints
from frfid.simulate3d import bushing_bench, joint_entry
from frfid.vpt.stage import VirtualPoints, channel_variance
from frfid.vpt.transformation import transform

RELATIVE, FLOOR = 0.01, 1e-3
"""Channel noise: relative to |H|, and an additive floor relative to the channel's median |H|."""


def noisy(data, rng: np.random.Generator):
    """Relative plus additive complex noise on every channel."""
    H = data.values
    floor = FLOOR * np.nanmedian(np.abs(H), axis=(0, 2), keepdims=True)
    sd = np.sqrt((RELATIVE * np.abs(H)) ** 2 + floor**2)
    n = sd * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / np.sqrt(2)
    return replace(data, values=H + n, notices=[])


def one(bench, measured, nominal, rng, matrix: str):
    """Identify one noisy dataset as `frfid identify --geometry` does; per entry (estimate, unreliable)."""
    states = [noisy(measured[k], rng) for k in ("assembled", "free_a", "free_b")]
    geo = nominal.geometry()
    vp_states, vp = _transform(states, geo)
    conn, fa, fb = vp_states
    joints = resolve_joints([JointSpec.parse_joint("100:200")], [set(conn.dofs), set(fa.dofs) | set(fb.dofs)],
                            matrix)
    conns = [c for j in joints for c in j.connections]
    res = identify(conn, [fa, fb], conns, noise="variance")
    vp.judge(res)
    out = {}
    for c in conns:
        i, j = joint_entry(c)
        for name, M in (("stiffness", bench.K), ("damping", bench.C)):
            if M[i, j]:
                out[(c.name, name)] = (res[c.name][name], M[i, j], not res[c.name].interval_reliable)
    return out


def _transform(states, geo):
    """Each state's virtual-point FRFs with the channels' estimated noise propagated (as the pipeline does)."""
    results = []
    for d in states:
        _, var, _ = channel_variance(d, "auto", None)
        results.append(transform(d, geo, variance=var))
    return [r.data for r in results], VirtualPoints(results, "floor", [])


def cell(label: str, datasets: int, lines: int, matrix: str, position: float, orientation: float) -> None:
    f = np.linspace(5.0, 800.0, lines)
    nominal = bushing_bench()
    rng = np.random.default_rng(20261221)
    tallies: dict = {}
    measured = nominal.measure(f) if not position else None
    for k in range(datasets):
        bench = nominal.perturbed(seed=k, position=position, orientation=orientation) if position else nominal
        m = measured if measured is not None else bench.measure(f)
        for key, (est, true, flagged) in one(bench, m, nominal, rng, matrix).items():
            t = tallies.setdefault(key, {"covered": [], "flagged": 0, "err": [], "se": []})
            if flagged:
                t["flagged"] += 1
                continue
            t["covered"].append(est.contains(true))
            t["err"].append(est.value - true)
            t["se"].append(est.std_error)
    print(f"\n{label} ({datasets} datasets, {lines} lines, {matrix} joint)")
    print(f"{'entry':34s} {'parameter':10s} {'coverage':>9s} {'unflagged':>9s} {'sd(err/se)':>10s}")
    for (name, p), t in tallies.items():
        n = len(t["covered"])
        cov = f"{np.mean(t['covered']):.3f}" if n else "—"
        spread = f"{np.std(np.array(t['err']) / np.array(t['se'])):.2f}" if n > 2 else "—"
        print(f"{name:34s} {p:10s} {cov:>9s} {n:>4d}/{datasets:<4d} {spread:>10s}")


def main() -> None:
    datasets = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    lines = int(sys.argv[2]) if len(sys.argv) > 2 else 400
    matrix = sys.argv[3] if len(sys.argv) > 3 else "full"
    cell("exact geometry", datasets, lines, matrix, 0.0, 0.0)
    cell("sensors off by ±0.25 mm, ±0.5°", datasets, lines, matrix, 2.5e-4, 0.5)
    cell("sensors off by ±1 mm, ±2°", datasets, lines, matrix, 1e-3, 2.0)


if __name__ == "__main__":
    main()
