"""Print the numbers docs/virtual-points.md quotes, measured on the 3-D bushing bench (frfid/simulate3d.py).

Usage: ``.venv/bin/python scripts/vpt_numbers.py`` (about a minute on a shared two-core machine).
"""

from __future__ import annotations

import time

import numpy as np

from frfid.engine import identify
from frfid.engine.joints import JointSpec, resolve_joints
from frfid.frf import FRFData
from frfid.simulate3d import DIRS, bushing_bench, joint_entry
from frfid.vpt import transform, transform_states

F = np.linspace(20.0, 800.0, 60)


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def exact() -> None:
    for block in ("rigid", "elastic"):
        b = bushing_bench(block)
        m = b.measure(F)
        for st, d in m.items():
            r = transform(d, b.geometry())
            worst = min(float(np.nanmin(s.overall)) for s in r.consistency.sensors.values())
            print(f"{block:7s} {st:9s} VP FRF error {rel(r.data.values, b.vp_receptance(F, st).values):.3g} "
                  f"(of the largest entry); min sensor consistency {worst:.9f}; findings {len(r.consistency.findings)}")
        if block == "rigid":
            joint(b, m)


def joint(b, m) -> None:
    conn, fa, fb = (r.data for r in transform_states([m["assembled"], m["free_a"], m["free_b"]], b.geometry(),
                                                     consistency=False))
    for matrix in ("diagonal", "full"):
        js = resolve_joints([JointSpec.parse_joint("100:200")], [set(conn.dofs), set(fa.dofs) | set(fb.dofs)],
                            matrix)
        conns = [c for j in js for c in j.connections]
        res = identify(conn, [fa, fb], conns, robust=False)
        worst = 0.0
        for c in conns:
            i, j = joint_entry(c)
            for name, M in (("stiffness", b.K), ("damping", b.C)):
                if M[i, j]:
                    worst = max(worst, abs(res[c.name][name].value - M[i, j]) / abs(M[i, j]))
        print(f"joint {matrix:8s}: worst relative error of a non-zero K, C entry {worst:.3g}")


def pyfbs() -> None:
    try:
        import pandas as pd
        from pyfbs.interface.vpt import VPT
    except ImportError:
        print("pyFBS not installed: skipped")
        return
    b = bushing_bench()
    d = b.measure(F, ["assembled"])["assembled"]
    g = b.geometry()
    mine = transform(d, g, consistency=False).data.values

    def frame(kind, dofs):
        rows = []
        for x in dofs:
            ch = g.channel(x, kind)
            grp = 1 if any(x.node in v.members for v in g.virtual_points if v.node == 100) else 2
            rows.append({"Grouping": grp, "Quantity": "Acceleration",
                         **{f"Position_{k + 1}": ch.position[k] for k in range(3)},
                         **{f"Direction_{k + 1}": ch.direction[k] for k in range(3)}})
        return pd.DataFrame(rows)

    def vps(labels):
        return pd.DataFrame([{"Grouping": q, "Description": lab, "Position_1": 0.0, "Position_2": 0.0,
                              "Position_3": 0.0} for q in (1, 2) for lab in labels])

    v = VPT(frame("sensor", d.responses), frame("impact", d.references), vps(["ux", "uy", "uz", "rx", "ry", "rz"]),
            vps(["fx", "fy", "fz", "mx", "my", "mz"]))
    v.apply_vpt(F, d.values)
    print(f"pyFBS VPT against frfid: {rel(mine, v.frf):.3g} (of the largest entry)")


def diagnosis() -> None:
    cases = [("reversed 102Y+", dict(reversed=["102Y+"]), "rigid"),
             ("sensor 103 10 mm off along Y", dict(offsets={103: (0.0, 0.01, 0.0)}), "rigid"),
             ("elastic block, 101Z+ reversed", dict(reversed=["101Z+"]), "elastic"),
             ("±1 mm, ±2° on every sensor", dict(position=0.001, orientation=2.0, seed=3), "rigid")]
    for label, kw, block in cases:
        b = bushing_bench(block).perturbed(**kw)
        r = transform(b.measure(F, ["free_a"])["free_a"], b.geometry())
        s = r.consistency.sensors[100]
        found = "; ".join(f.detail for f in r.consistency.findings) or "nothing named"
        print(f"{label}: consistency median {np.nanmedian(s.overall):.6f}: {found}")
    rng = np.random.default_rng(4)
    b = bushing_bench()
    d = b.measure(F, ["free_a"])["free_a"]
    for level in (0.01, 0.05):
        n = (rng.standard_normal(d.values.shape) + 1j * rng.standard_normal(d.values.shape)) / np.sqrt(2)
        r = transform(FRFData(F, d.values * (1 + level * n), d.responses, d.references), b.geometry())
        print(f"{level:.0%} noise: consistency median {np.nanmedian(r.consistency.sensors[100].overall):.6f}, "
              f"findings {len(r.consistency.findings)}")


def timing() -> None:
    b = bushing_bench()
    d = b.measure(np.linspace(20, 800, 50), ["assembled"])["assembled"]
    big = FRFData(np.arange(1.0, 6401.0), np.tile(d.values, (128, 1, 1)), d.responses, d.references)
    for cons in (False, True):
        best = np.inf
        for _ in range(3):
            t = time.perf_counter()
            transform(big, b.geometry(), consistency=cons)
            best = min(best, time.perf_counter() - t)
        print(f"2 VPs × 18 channels × 18 impacts × 6,400 lines: {best:.3f} s (consistency {cons})")


def geometry_errors() -> None:
    """Exact data, ±1 mm and ±2° on every sensor (same in all states): the bias of the identified joint."""
    for seed in (3, 5, 8):
        b = bushing_bench().perturbed(position=0.001, orientation=2.0, seed=seed)
        m = b.measure(F)
        conn, fa, fb = (r.data for r in transform_states([m["assembled"], m["free_a"], m["free_b"]], b.geometry(),
                                                         consistency=False))
        js = resolve_joints([JointSpec.parse_joint("100:200")], [set(conn.dofs), set(fa.dofs) | set(fb.dofs)], "full")
        conns = [c for j in js for c in j.connections]
        res = identify(conn, [fa, fb], conns)
        out = []
        for c in conns:
            i, j = joint_entry(c)
            if b.K[i, j]:
                out.append(f"{DIRS[i]}{DIRS[j]} {100 * (res[c.name]['stiffness'].value / b.K[i, j] - 1):+.2f} %")
        print(f"±1 mm, ±2°, seed {seed}: stiffness error {', '.join(out)}")


def systematic() -> None:
    """The systematic-residual indicator: its null distribution on a rigid block (15 noise draws) and one
    realisation each with geometry errors and an elastic block (400 lines, 1 % complex noise)."""
    from dataclasses import replace

    f = np.linspace(5.0, 800.0, 400)
    rng = np.random.default_rng(3)

    def noisy(d):
        n = 0.01 * np.abs(d.values) * (rng.standard_normal(d.values.shape)
                                       + 1j * rng.standard_normal(d.values.shape)) / np.sqrt(2)
        return replace(d, values=d.values + n, notices=[])

    base = bushing_bench()
    m = base.measure(f, ["free_a"])["free_a"]
    zs = []
    for _ in range(15):
        c = transform(noisy(m), base.geometry()).consistency
        zs += [side.systematic_z for side in (*c.sensors.values(), *c.impacts.values())]
    print(f"systematic residual, rigid block, 15 draws: z mean {np.mean(zs):+.2f}, sd {np.std(zs):.2f}, "
          f"max {np.max(zs):.2f}")
    for label, bench in (("±1 mm, ±2°", base.perturbed(seed=1, position=1e-3, orientation=2.0)),
                         ("±0.25 mm, ±0.5°", base.perturbed(seed=2, position=2.5e-4, orientation=0.5)),
                         ("elastic block", bushing_bench("elastic"))):
        r = transform(noisy(bench.measure(f, ["free_a"])["free_a"]), base.geometry())
        for kind, side in (("sensors", r.consistency.sensors[100]), ("impacts", r.consistency.impacts[100])):
            print(f"systematic residual, {label}, {kind}: share {side.systematic:.3f}, z {side.systematic_z:.3g}, "
                  f"bias ~{side.bias_share:.2g} se, rigid {side.rigid}")


if __name__ == "__main__":
    systematic()
    geometry_errors()
    exact()
    pyfbs()
    diagnosis()
    timing()
