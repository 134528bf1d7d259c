"""Simulated production batches for the trend tests: N parts of one design, each a bar on one grounded
spring–damper whose stiffness scatters from part to part, identified through frfid's engine (files written,
``identify_files``, the JSON report written) — the reports a lab's end-of-line station would make.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

K_NOMINAL = 2.0e5
"""The design's connection stiffness, N/m."""
D_NOMINAL = 40.0
"""Its damping, N s/m."""
PART_SCATTER = 0.01
"""Relative standard deviation of k from part to part (2 kN/m); the measurement's own standard error is about
0.35 kN/m, so the part scatter dominates the run-to-run scatter."""


def part_stiffness(n: int, seed: int, shift_from: int | None = None, shift_sigmas: float = 0.0) -> np.ndarray:
    """True k of parts 1…n (N/m): normal scatter of :data:`PART_SCATTER`, shifted by ``shift_sigmas`` part-scatter
    sigmas from part ``shift_from`` (1-based) on."""
    rng = np.random.default_rng(seed)
    k = K_NOMINAL * (1.0 + PART_SCATTER * rng.standard_normal(n))
    if shift_from is not None:
        k[shift_from - 1:] += shift_sigmas * PART_SCATTER * K_NOMINAL
    return k


def make_batch(folder: Path, k_true: np.ndarray, seed: int, noise: float = 0.01) -> list[Path]:
    """Simulate, write and identify one part per entry of ``k_true``; returns the report paths, part01.json …."""
    from frfid.io import write
    from frfid.pipeline import IdentifyOptions, identify_files
    from frfid.report import dumps
    from frfid.simulate import Structure, add_noise, steel_bar, to_frfdata

    folder.mkdir(parents=True, exist_ok=True)
    f = np.linspace(5.0, 800.0, 200)
    dofs = ["3Z+", "9Z+"]
    options = IdentifyOptions(ground=("3Z+",))
    paths = []
    for i, k in enumerate(k_true, start=1):
        rng = np.random.default_rng([seed, i])
        s = Structure([steel_bar(n_elements=8)]).ground("3Z+", float(k), D_NOMINAL)
        files = []
        for name, st in (("conn", s), ("free", s.without_connections())):
            path = folder / f"part{i:02d}_{name}.h5"
            write(to_frfdata(f, add_noise(st.receptance(f, dofs), noise, rng), dofs), path)
            files.append(path)
        run = identify_files(files[0], [files[1]], options)
        out = folder / f"part{i:02d}.json"
        out.write_text(dumps(run.report), encoding="utf-8")
        paths.append(out)
    return paths
