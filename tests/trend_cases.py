"""Simulated production batches for the trend tests: N parts of one design, each a bar on one grounded
spring–damper whose stiffness scatters from part to part, identified through frfid's engine (files written,
``identify_files``, the JSON report written) — the reports a lab's end-of-line station would make. The parts
are those of the sample batch (scripts/make_trend_sample.py, sample_data/trend_batch.jsonl).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from frfid.report import dumps
from scripts.make_trend_sample import D_NOMINAL, K_NOMINAL, PART_SCATTER, part_reports, part_stiffness

__all__ = ["D_NOMINAL", "K_NOMINAL", "PART_SCATTER", "make_batch", "part_stiffness"]


def make_batch(folder: Path, k_true: np.ndarray, seed: int, noise: float = 0.01) -> list[Path]:
    """One report file per entry of ``k_true`` (``part01.json`` …, beside the parts' FRF files)."""
    paths = []
    for i, report in enumerate(part_reports(folder, k_true, seed, noise), start=1):
        out = folder / f"part{i:02d}.json"
        out.write_text(dumps(report), encoding="utf-8")
        paths.append(out)
    return paths
