"""The minimal script a user would write instead of frfid: pyuff to read, numpy to invert and average.

Usage: python bench/baseline_script.py CONN.uff FREE.uff
"""

import sys

import numpy as np
import pyuff


def load(path):
    sets = pyuff.UFF(path).read_sets()
    sets = [sets] if isinstance(sets, dict) else sets
    frfs = [s for s in sets if s.get("func_type") == 4]
    dofs = sorted({s["rsp_node"] for s in frfs} | {s["ref_node"] for s in frfs})
    idx = {d: i for i, d in enumerate(dofs)}
    f = np.asarray(frfs[0]["x"])
    H = np.zeros((f.size, len(dofs), len(dofs)), complex)
    for s in frfs:
        H[:, idx[s["rsp_node"]], idx[s["ref_node"]]] = s["data"]
    return f, H


f, Hc = load(sys.argv[1])
_, Hf = load(sys.argv[2])
keep = f > 0
Zc = np.linalg.inv(Hc[keep]) - np.linalg.inv(Hf[keep])
w = 2 * np.pi * f[keep]
k = np.median(Zc.real.diagonal(axis1=1, axis2=2), axis=0)
d = np.median(Zc.imag.diagonal(axis1=1, axis2=2) / w[:, None], axis=0)
print(k, d)
