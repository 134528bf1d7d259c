"""Write sample_data/trend_batch.jsonl: the JSON reports of a simulated production batch of 30 parts, one line
each, as ``frfid batch`` writes them — for ``frfid trend`` (docs/trends.md). Deterministic (seeded).

Each part is a 1 m steel bar (40 × 10 mm, 8 elements) on one grounded spring–damper at ``3Z+``, measured at
``3Z+ 9Z+`` (receptance, 5–800 Hz, 200 lines, 1 % complex relative noise), identified by frfid's engine with
``--ground 3Z+``. Truth: d = 40 N s/m on every part; k scatters from part to part by 1 % (2 kN/m) around
200 kN/m, and from part 21 on every part is 10 kN/m (5 part-scatter sigmas) stiffer — a step in production.
``part_stiffness`` gives the true values; the tests (tests/trend_cases.py) make their batches with the same
functions.

Usage: ``python scripts/make_trend_sample.py [OUT_DIR]`` (default ``sample_data``).
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

K_NOMINAL = 2.0e5
"""The design's connection stiffness, N/m."""
D_NOMINAL = 40.0
"""Its damping, N s/m."""
PART_SCATTER = 0.01
"""Relative standard deviation of k from part to part (2 kN/m); the engine's own standard error of k on one part
is about 0.35 kN/m, so the part scatter dominates the run-to-run scatter."""
SEED, PARTS, STEP_AT, STEP_SIGMAS = 1, 30, 21, 5.0
"""The sample batch: seed, parts, the first part after the step, the step in part-scatter sigmas."""


def part_stiffness(n: int, seed: int, shift_from: int | None = None, shift_sigmas: float = 0.0) -> np.ndarray:
    """True k of parts 1…n (N/m): normal scatter of :data:`PART_SCATTER` around :data:`K_NOMINAL`, shifted by
    ``shift_sigmas`` part-scatter sigmas from part ``shift_from`` (1-based) on."""
    rng = np.random.default_rng(seed)
    k = K_NOMINAL * (1.0 + PART_SCATTER * rng.standard_normal(n))
    if shift_from is not None:
        k[shift_from - 1:] += shift_sigmas * PART_SCATTER * K_NOMINAL
    return k


def part_reports(folder: Path, k_true: np.ndarray, seed: int, noise: float = 0.01) -> list[dict]:
    """Simulate and write each part's two states in ``folder`` (``part01.h5``, ``part01_free.h5``, …) and
    identify it; returns the reports (their input paths relative to ``folder``)."""
    from frfid.io import write
    from frfid.pipeline import IdentifyOptions, identify_files
    from frfid.simulate import Structure, add_noise, steel_bar, to_frfdata

    folder.mkdir(parents=True, exist_ok=True)
    f = np.linspace(5.0, 800.0, 200)
    dofs = ["3Z+", "9Z+"]
    options = IdentifyOptions(ground=("3Z+",))
    reports = []
    here = os.getcwd()
    os.chdir(folder)
    try:
        for i, k in enumerate(k_true, start=1):
            rng = np.random.default_rng([seed, i])
            s = Structure([steel_bar(n_elements=8)]).ground("3Z+", float(k), D_NOMINAL)
            names = (f"part{i:02d}.h5", f"part{i:02d}_free.h5")
            for name, st in zip(names, (s, s.without_connections()), strict=True):
                write(to_frfdata(f, add_noise(st.receptance(f, dofs), noise, rng), dofs), name)
            reports.append(identify_files(names[0], [names[1]], options).report)
    finally:
        os.chdir(here)
    return reports


def main(out_dir: str = "sample_data") -> None:
    from frfid.batch import json_line

    with tempfile.TemporaryDirectory() as tmp:
        reports = part_reports(Path(tmp), part_stiffness(PARTS, SEED, STEP_AT, STEP_SIGMAS), SEED)
    target = Path(out_dir) / "trend_batch.jsonl"
    target.write_text("".join(json_line(r) + "\n" for r in reports), encoding="utf-8")
    print(f"wrote {target} ({len(reports)} reports)")


if __name__ == "__main__":
    main(*sys.argv[1:])
