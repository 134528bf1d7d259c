"""The validation figures of docs/validation.md, drawn by frfid itself: each dataset is written with
:func:`frfid.io.write` (frfid HDF5, full precision), identified with :func:`frfid.pipeline.identify_files` in the
files' units (lbf/in) and plotted with :func:`frfid.plot.plot_run` — the same path as
``frfid identify … --units file --plot``."""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from frfid.io import write
from frfid.pipeline import IdentifyOptions, Run, identify_files
from frfid.plot import plot_run
from tests.validation import montecarlo as mc
from tests.validation.paper import FIG6_NOISE, FIG7_NOISE

ZOOM_HZ = {"paper_fig5": (1100.0 / (2 * np.pi), 1300.0 / (2 * np.pi))}
"""The paper's Fig. 5(d) zoom: 1100–1300 rad/s."""


def _run(scenario: mc.Scenario, noise: mc.Noise, seed: int | None, workdir: Path, tag: str) -> Run:
    rng = None if seed is None else np.random.default_rng(seed)
    conn, frees = scenario.data(noise, rng)
    paths = [workdir / f"{tag}_conn.h5"] + [workdir / f"{tag}_free{i}.h5" for i in range(len(frees))]
    for data, p in zip([conn, *frees], paths, strict=True):
        write(data, p)
    return identify_files(paths[0], paths[1:], IdentifyOptions(units="file"))


FIGURES: dict[str, tuple[Callable[[], mc.Scenario], mc.Noise, int | None]] = {
    "paper_fig4": (mc.paper_series, mc.EXACT, None),
    "paper_fig5": (lambda: mc.paper_series((3, 0.01)), mc.EXACT, None),
    "paper_fig6": (mc.paper_series, FIG6_NOISE, 6),
    "paper_fig7": (lambda: mc.paper_fe(1e6), FIG7_NOISE, 7),
}
"""Figure name -> (scenario, noise, seed)."""


CAPTIONS = {
    "paper_fig4": "Fig. 4, exact FRFs (the paper's eq. 15 series): k(ω) = 1000 lbf/in except the peaks at the three "
                  "antiresonances; the slow drift to ≈ 978 lbf/in at 4000 rad/s (637 Hz) is the published "
                  "series' truncation after 11 modes (frfid's FE model of the tube is exact on every line).",
    "paper_fig5": "Fig. 5(d), 1 % error in the 3rd non-rigid resonance of H_conn, zoomed to 1100–1300 rad/s "
                  "(175–207 Hz) of the 4000-line run: the double peak — poles at the free (1199.9 rad/s) and "
                  "the shifted connected (1209.8 rad/s) antiresonance, a sign-reversed band between (triangles: "
                  "beyond the axis) — excluded from the fit, which stays within 0.1 %.",
    "paper_fig6": "Fig. 6, ±10 % uniform magnitude noise on both states: the per-line values scatter wildly near "
                  "the antiresonances (excluded as sensitive, orange); the weighted fit is within 0.5 %.",
    "paper_fig7": "Fig. 7, k = 10⁶ lbf/in (FE model of the tube), 1 % noise plus a noise floor: the clamped "
                  "tube's connected FRF sinks towards the floor, and the interval widens accordingly (±1.2 % "
                  "against ±0.08 % at 1000 lbf/in).",
}


def _shrink(path: Path) -> None:
    """Re-save a PNG with a 256-colour palette (a third of the size, no visible change)."""
    from PIL import Image

    with Image.open(path) as im:
        small = im.convert("RGB").quantize(256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    small.save(path, optimize=True)


def make_figures(outdir: str | Path, names: list[str] | None = None) -> dict[str, Path]:
    """Write ``<name>.png`` into ``outdir`` for each figure (all by default); returns the paths."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, (scenario, noise, seed) in FIGURES.items():
            if names is not None and name not in names:
                continue
            run = _run(scenario(), noise, seed, Path(tmp), name)
            path = out / f"{name}.png"
            zoom = ZOOM_HZ.get(name)
            plot_run(run, path, "png", frequency_range=zoom)
            _shrink(path)
            written[name] = path
    return written
