"""The validation figures of docs/validation.md come out of frfid's own pipeline and plot, small enough for a page."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("PIL")

from tests.validation import figures
from tests.validation import paper as pp

MAX_BYTES = 200_000


def _check_png(path: Path) -> None:
    from PIL import Image

    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size < MAX_BYTES
    with Image.open(path) as im:
        w, h = im.size
        assert w > 800 and h > 300
        assert len(np.unique(np.asarray(im.convert("L")))) > 20  # not blank


def test_fig4_figure(tmp_path: Path) -> None:
    out = figures.make_figures(tmp_path, ["paper_fig4"])
    assert list(out) == ["paper_fig4"]
    _check_png(out["paper_fig4"])


def test_figure_runs_read_back_in_file_units(tmp_path: Path) -> None:
    run = figures._run(figures.mc.paper_series(), figures.mc.EXACT, None, tmp_path, "t")
    c = run.report["connections"][0]
    assert run.units.stiffness == "lbf/in"
    assert c["stiffness"]["value"] == pytest.approx(pp.fig4().k_hat, rel=1e-9)  # files keep full precision


@pytest.mark.slow
def test_all_figures(tmp_path: Path) -> None:
    out = figures.make_figures(tmp_path)
    assert set(out) == set(figures.CAPTIONS)
    for p in out.values():
        _check_png(p)
