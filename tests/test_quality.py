"""frfid.quality against data whose answer is known by construction."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from frfid.frf import FRFData
from frfid.quality import assess, matrix_summary, noise_floor, reciprocity_summary, resolution_summary


def _sdof(f: np.ndarray, fn: float = 100.0, zeta: float = 0.01, k: float = 1e5) -> np.ndarray:
    m = k / (2 * np.pi * fn) ** 2
    w = 2 * np.pi * f
    return 1.0 / (k - m * w**2 + 2j * zeta * math.sqrt(k * m) * w)


def test_coherence_min_median_and_share_below() -> None:
    f = np.arange(1.0, 11.0)
    coh = np.ones((10, 1, 1))
    coh[:3, 0, 0] = [0.5, 0.8, 0.89]  # 3 of 10 lines below 0.9
    q = assess(FRFData(f, np.ones((10, 1, 1)) * (1 + 1j), ["1Z+"], ["1Z+"], coherence=coh))
    assert q["coherence"] == [{"pair": "1Z+/1Z+", "min": 0.5, "median": 1.0, "below_limit": 0.3}]
    assert assess(FRFData(f, np.ones((10, 1, 1)), ["1Z+"], ["1Z+"]))["coherence"] is None


def test_reciprocity_error_where_both_directions_were_measured() -> None:
    f = np.arange(1.0, 101.0)
    h = _sdof(f)
    v = np.stack([np.stack([h, h], -1), np.stack([1.05 * h, h], -1)], 1)  # H_21 = 1.05 H_12
    r = reciprocity_summary(FRFData(f, v, ["1Z+", "2Z+"], ["1Z+", "2Z+"]))
    assert [x["pair"] for x in r] == ["1Z+/2Z+"]
    assert r[0]["median"] == pytest.approx(0.05 / 1.025, rel=1e-12)
    assert r[0]["p95"] == pytest.approx(0.05 / 1.025, rel=1e-12)


def test_noise_floor_from_line_to_line_roughness() -> None:
    rng = np.random.default_rng(3)
    f = np.linspace(10.0, 1000.0, 4000)
    sigma = 1e-8  # m/N, circular: E|δ|² = σ²
    h = _sdof(f, fn=2000.0)[:, None, None]  # smooth over the band: far below resonance
    noise = sigma / math.sqrt(2) * (rng.standard_normal(h.shape) + 1j * rng.standard_normal(h.shape))
    (est,) = noise_floor(FRFData(f, h + noise, ["1Z+"], ["1Z+"]))
    assert est["channel"] == "1Z+"
    assert est["floor_si"] == pytest.approx(sigma, rel=0.05)
    assert est["relative"] == pytest.approx(sigma / np.median(np.abs(h)), rel=0.06)
    assert est["near_floor"] == 0.0  # |H| ≈ 1e-5 m/N is 1000× the floor


def test_matrix_completeness_names_filled_and_missing_pairs() -> None:
    f = np.arange(1.0, 5.0)
    v = np.ones((4, 2, 1))  # responses 1Z+, 2Z+; reference 1Z+ only
    m = matrix_summary(FRFData(f, v, ["1Z+", "2Z+"], ["1Z+"]))
    assert m == {"complete": False, "size": 4, "measured": 2, "filled_by_reciprocity": ["1Z+/2Z+"],
                 "missing": ["2Z+/2Z+"]}
    full = matrix_summary(FRFData(f, np.ones((4, 2, 2)), ["1Z+", "2Z+"], ["1Z+", "2Z+"]))
    assert full["complete"] and full["measured"] == 4 and not full["filled_by_reciprocity"]


@pytest.mark.parametrize(("step", "risk"), [(0.02, False), (1.0, True)])
def test_resolution_against_the_half_power_bandwidth(step: float, risk: bool) -> None:
    f = np.arange(50.0, 150.0, step)
    res = resolution_summary(FRFData(f, _sdof(f)[:, None, None], ["1Z+"], ["1Z+"]))
    assert res["resonances"] == 1 and res["frequency_hz"] == pytest.approx(100.0, abs=step)
    assert res["step_hz"] == pytest.approx(step)
    if not risk:  # half-power bandwidth of a lightly damped mode: 2 ζ fn = 2 Hz
        assert res["bandwidth_hz"] == pytest.approx(2.0, rel=0.01)
        assert res["lines_per_bandwidth"] == pytest.approx(100.0, rel=0.01)
    assert res["leakage_risk"] is risk


def test_info_prints_and_returns_the_quality_summary() -> None:
    from pathlib import Path

    from frfid.cli import main

    path = str(Path(__file__).resolve().parents[1] / "sample_data" / "mounts_conn.uff")
    r = CliRunner().invoke(main, ["info", "--json", "--quality", path])
    q = json.loads(r.stdout)["quality"]
    assert len(q["coherence"]) == 16 and len(q["reciprocity"]) == 6 and len(q["noise_floor"]) == 4
    assert q["matrix"]["complete"] and q["noise_floor_unit"] == "g/N"
    # sample_data/README.md: 1 % relative noise on every FRF; reciprocal pairs differ by about √2 × that
    assert all(0.005 < x["median"] < 0.03 for x in q["reciprocity"])
    text = CliRunner().invoke(main, ["info", "--quality", path]).stdout
    assert "reciprocity 3Z+/9Z+: |Hij − Hji|/|H| median" in text
    assert "matrix: complete: all 16 pairs measured" in text and "noise floor 19Z+:" in text


@pytest.mark.parametrize("columns", ["0", "20"])
def test_info_on_a_terminal_of_any_width_prints_everything(columns: str, monkeypatch: pytest.MonkeyPatch,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    import sys
    from pathlib import Path

    from frfid.describe import describe
    from frfid.io import read
    from frfid.terminal import print_info

    desc = describe(read(Path(__file__).resolve().parents[1] / "sample_data" / "mounts_conn.uff"))
    monkeypatch.setenv("COLUMNS", columns)
    monkeypatch.setattr(sys.stdout, "isatty", lambda: True)
    print_info(desc)
    out = capsys.readouterr().out
    assert "matrix: complete: all 16 pairs measured" in out and "…" not in out
    assert "reciprocity 15Z+/19Z+: |Hij − Hji|/|H| median 1.2 %, 95th percentile 2.7 %" in out


def test_many_frfs_show_the_worst_with_a_count() -> None:
    from frfid.quality import summary_lines

    coh = [{"pair": f"{i}Z+/1Z+", "min": 0.5, "median": 0.99, "below_limit": i / 100} for i in range(1, 31)]
    q = {"coherence": coh, "reciprocity": [], "noise_floor": [], "noise_floor_unit": "m/N",
         "matrix": {"complete": True, "size": 900, "measured": 900, "filled_by_reciprocity": [], "missing": []},
         "resolution": {"step_hz": None}}
    rows = summary_lines(q, limit=3)
    assert [r[0] for r in rows[:4]] == ["coherence 30Z+/1Z+", "coherence 29Z+/1Z+", "coherence 28Z+/1Z+",
                                        "coherence"]
    assert rows[3][1] == "the 3 worst of 30 FRFs shown; all in frfid info --json"
    assert len([r for r in summary_lines(q) if r[0].startswith("coherence ")]) == 30
