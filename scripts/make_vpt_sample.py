"""Write sample_data/bushing_*: a 6-DOF bushing between two substructures, measured as a lab does — three
tri-axial sensors (one mounted rotated) and nine impacts on the interface block of each side, in the assembled
state and each substructure alone. Deterministic (seeded). Truth in sample_data/README.md ("Bushing between two
substructures").

Files:

- ``bushing_conn.uff``, ``bushing_free_a.uff``, ``bushing_free_b.uff``: sensor channels × impacts, binary UFF 58b
  (receptance, m/N), each file opening with its geometry — dataset 2420 (the rotated sensor's coordinate system)
  and 2411 (every sensor and impact node, each measuring in its own displacement coordinate system) — as an
  analyser's export carries it;
- ``bushing_vps.csv``: the two virtual points and which nodes belong to each (a UFF file has no notion of one);
- ``bushing_channels.csv``: the same geometry as a plain channel table in mm, for tools that export FRFs
  without geometry.

Usage: ``python scripts/make_vpt_sample.py [OUT_DIR]`` (default ``sample_data``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from frfid.frf import FRFData
from frfid.io import write
from frfid.io.geometry_table import table_csv
from frfid.io.geometry_uff import uff_geometry_sets
from frfid.simulate3d import bushing_bench

SEED = 20261221
NOISE = 0.01
"""Complex relative noise on every measured FRF (1 %)."""
FREQUENCY = np.arange(5.0, 805.0, 5.0)
"""5 … 800 Hz, 160 lines."""


def _with_geometry(path: Path, data: FRFData, sets: list[dict]) -> None:
    """Write ``data`` as UFF 58b, then put the geometry datasets in front of it."""
    import pyuff

    write(data, path, format="uff58b")
    frf = path.read_bytes()
    geo = path.with_suffix(".geometry.tmp")
    try:
        pyuff.UFF(str(geo)).write_sets(sets, mode="add")
        path.write_bytes(geo.read_bytes() + frf)
    finally:
        geo.unlink(missing_ok=True)


def vp_table(bench) -> str:
    """The virtual points alone, as a CSV table (positions in mm)."""
    rows = ["kind,node,x,y,z,members,unit"]
    for vp in bench.geometry().virtual_points:
        rows.append(f"vp,{vp.node},{vp.position[0] * 1e3:g},{vp.position[1] * 1e3:g},{vp.position[2] * 1e3:g},"
                    f"{' '.join(map(str, sorted(vp.members)))},mm")
    return "\n".join(rows) + "\n"


def main(out: Path) -> None:
    bench = bushing_bench("elastic")
    geo = bench.geometry()
    rng = np.random.default_rng(SEED)
    states = bench.measure(FREQUENCY)
    names = {"assembled": "bushing_conn", "free_a": "bushing_free_a", "free_b": "bushing_free_b"}
    for state, data in states.items():
        noise = (rng.standard_normal(data.values.shape) + 1j * rng.standard_normal(data.values.shape)) / np.sqrt(2)
        noisy = FRFData(data.frequency, data.values * (1 + NOISE * noise), data.responses, data.references,
                        source=names[state], window="rect")  # simulated transfer functions: nothing smoothed
        nodes = sorted({d.node for d in (*data.responses, *data.references)})
        _with_geometry(out / f"{names[state]}.uff", noisy, uff_geometry_sets(geo, nodes))
    conn = states["assembled"]
    (out / "bushing_channels.csv").write_text(table_csv(geo, list(conn.responses), list(conn.references), "mm"))
    (out / "bushing_vps.csv").write_text(vp_table(bench))


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "sample_data"))
