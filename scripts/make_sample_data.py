"""Regenerate sample_data/ with frfid's simulator (``make sample-data``). Deterministic (seeded).

Datasets (true values in sample_data/README.md):

- ``paper_*``: the source paper's steel tube on one grounded spring of 1000 lbf/in at an end, receptance in/lbf,
  noise-free, as UFF58 and frfid HDF5; ``paper_noisy_*`` the same with the paper's ±10 % uniform magnitude
  noise (its Fig. 6);
- ``mounts_*``: a steel bar on two grounded spring–dampers, accelerance in g/N with coherence and noise (20
  averages), measured at four DOFs;
- ``joined_*``: two bars joined by one spring–damper, mobility in (m/s)/N with 1% noise; the free state of each
  bar in its own file;
- ``mount_*``: a steel bar on two frequency-dependent (fractional Zener) rubber mounts, accelerance in (m/s²)/N
  with coherence and noise (20 averages), measured at the two mount DOFs (its own seed: the other datasets do
  not change).;
- ``rotjoint_*``: two bars joined at 21–101 by a joint over Z and RY with a coupling term (k_z, k_θ, k_zθ and
  damping), receptance in in/lbf (rotations in rad, moments in lbf·in) with 1% noise; assembled state and each
  bar alone (its own random stream, so the other files stay byte-identical).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from frfid.io import write
from frfid.simulate import (
    Structure,
    add_noise,
    fractional_zener,
    noise_with_coherence,
    paper_beam,
    steel_bar,
    to_frfdata,
)
from frfid.units import make_units

# true values, also in sample_data/README.md
PAPER_K = 1000.0  # lbf/in
MOUNTS = {"3Z+": (2.0e5, 40.0), "19Z+": (5.0e5, 80.0)}  # N/m, N s/m
JOINT = ("11Z+", "101Z+", 3.0e5, 60.0)  # N/m, N s/m
MOUNT = {"3Z+": (2.0e5, 8.0e5, 1.0e-3, 0.5), "19Z+": (1.0e5, 6.0e5, 3.0e-4, 0.35)}  # k0, k_inf N/m, tau s, alpha
MOUNT_SEED = 20261213

ROT_JOINT = {"k_z": 1e5, "k_theta": 2e3, "k_ztheta": 5e3, "d_z": 20.0, "d_theta": 0.5, "d_ztheta": 1.0}
"""N/m, N·m/rad, N/rad; N·s/m, N·m·s/rad, N·s/rad."""


def paper(out: Path, rng: np.random.Generator) -> None:
    s = paper_beam()
    f = np.arange(1, 1281) * 0.5  # 0.5 … 640 Hz (≈ 0–4000 rad/s, as in the paper)
    units = make_units("in", "lbf", "receptance")
    for state, struct in (("conn", s), ("free", s.without_connections())):
        H = struct.receptance(f, ["1Z+"])
        data = to_frfdata(f, H, ["1Z+"], units=units, source=f"paper_{state}")
        write(data, out / f"paper_{state}.uff")
        write(data, out / f"paper_{state}.h5")
        # the paper's Fig. 6: ±10 % uniformly distributed error in the FRF magnitudes
        noisy = to_frfdata(f, add_noise(H, 0.10, rng, kind="magnitude"), ["1Z+"], units=units,
                           source=f"paper_noisy_{state}")
        write(noisy, out / f"paper_noisy_{state}.uff")


def mounts(out: Path, rng: np.random.Generator) -> None:
    s = Structure([steel_bar()])
    for dof, (k, d) in MOUNTS.items():
        s.ground(dof, k, d)
    f = np.arange(5, 805) * 1.0  # 5 … 804 Hz
    dofs = ["3Z+", "9Z+", "15Z+", "19Z+"]
    units = make_units("g", "N", "accelerance")
    for state, struct in (("conn", s), ("free", s.without_connections())):
        H = struct.receptance(f, dofs)
        floor = 0.002 * float(np.median(np.abs(H)))
        Hn, coh = noise_with_coherence(H, 0.01, floor, 20, rng)
        w2 = (2 * np.pi * f)[:, None, None] ** 2
        # the simulator's receptance in m/N -> accelerance in g/N for the file
        data = to_frfdata(f, Hn / 9.80665, dofs, quantity="accelerance", units=units, coherence=coh,
                          source=f"mounts_{state}", averages=20)
        assert np.allclose(data.values, -w2 * Hn)
        write(data, out / f"mounts_{state}.uff")


def joined(out: Path, rng: np.random.Generator) -> None:
    a, b = steel_bar(1, 0.6, 10), steel_bar(101, 0.8, 10)
    a_dofs, b_dofs = ["6Z+", "11Z+"], ["101Z+", "106Z+"]
    s = Structure([a, b]).pair(JOINT[0], JOINT[1], JOINT[2], JOINT[3])
    f = np.arange(4, 1001) * 1.0
    units = make_units("m/s", "N", "mobility")
    parts = (("conn", s, a_dofs + b_dofs), ("free_a", Structure([a]), a_dofs), ("free_b", Structure([b]), b_dofs))
    for name, struct, dofs in parts:
        H = add_noise(struct.receptance(f, dofs), 0.01, rng)
        write(to_frfdata(f, H, dofs, quantity="mobility", units=units, source=f"joined_{name}"),
              out / f"joined_{name}.uff")


def mount(out: Path) -> None:
    s = Structure([steel_bar()])
    for dof, (k0, k_inf, tau, alpha) in MOUNT.items():
        s.ground(dof, fractional_zener(k0, k_inf, tau, alpha))
    f = np.arange(10, 2001) * 0.5  # 5 … 1000 Hz, 0.5 Hz lines (≥ 5 lines from the 10 Hz third-octave up)
    dofs = list(MOUNT)
    units = make_units("m/s^2", "N", "accelerance")
    rng = np.random.default_rng(MOUNT_SEED)
    for state, struct in (("conn", s), ("free", s.without_connections())):
        H = struct.receptance(f, dofs)
        floor = 0.002 * float(np.median(np.abs(H)))
        Hn, coh = noise_with_coherence(H, 0.01, floor, 20, rng)
        data = to_frfdata(f, Hn, dofs, quantity="accelerance", units=units, coherence=coh, source=f"mount_{state}",
                          averages=20)
        write(data, out / f"mount_{state}.uff")


def rotjoint(out: Path, rng: np.random.Generator) -> None:
    from frfid.dofunits import factor_matrix
    from frfid.simulate_joint import two_beam_joint

    case = two_beam_joint(**ROT_JOINT, measured_nodes=(11,), measured_nodes_b=(111,))
    f = np.arange(1, 401) * 1.0
    units = make_units("in", "lbf", "receptance")
    m = case.measured
    parts = (("conn", case.assembled, m), ("free_a", case.free_a, [d for d in m if d.node in case.side_a]),
             ("free_b", case.free_b, [d for d in m if d.node in case.side_b]))
    for name, struct, dofs in parts:
        H = add_noise(struct.receptance(f, dofs), 0.01, rng)  # SI: m/N, rad/N, m/(N·m), rad/(N·m)
        to_file = factor_matrix(units, dofs, dofs, "receptance")[0]  # file units per entry -> SI
        write(to_frfdata(f, H / to_file, dofs, units=units, source=f"rotjoint_{name}"), out / f"rotjoint_{name}.uff")


def main(out_dir: str) -> None:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(20261212)
    paper(out, rng)
    mounts(out, rng)
    joined(out, rng)
    mount(out)
    rotjoint(out, np.random.default_rng(20261215))
    (out / "manifest.txt").write_text(  # each line with the options its dataset needs
        "# frfid batch manifest: CONN FREE [FREE ...] [identify options for this line]\n"
        "# (run from the repository root: paths are relative to the current directory)\n"
        "sample_data/paper_conn.uff sample_data/paper_free.uff --units file\n"
        "sample_data/paper_noisy_conn.uff sample_data/paper_noisy_free.uff --units file\n"
        "sample_data/mounts_conn.uff sample_data/mounts_free.uff --ground 3Z+ --ground 19Z+\n"
        "sample_data/joined_conn.uff sample_data/joined_free_a.uff sample_data/joined_free_b.uff "
        "--pair 11Z+:101Z+\n"
        "sample_data/mount_conn.uff sample_data/mount_free.uff --model fractional\n",
        encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "sample_data")
