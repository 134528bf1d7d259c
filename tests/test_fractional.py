"""The fractional Zener model and the stiffness table, against simulated mounts of known law."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from frfid.cli import main
from frfid.engine import identify
from frfid.engine.fractional import zener as zener_law
from frfid.io import write
from tests.bands_cases import ZENER, ZENER_SOFT, fractional_coverage, grounded_mount, pair_mount, zener
from tests.coverage_checks import interval_failures


@pytest.mark.parametrize("truth", [ZENER, ZENER_SOFT])
def test_exact_data_give_the_law(truth: dict[str, float]) -> None:
    case = grounded_mount(zener(**truth), "exact", n_lines=400)
    conn, free = case.draw(np.random.default_rng(0), 0.0, False)
    res = identify(conn, free, [case.connection], model="fractional")
    p = res.connections[0].parameters
    assert res.model == "fractional"
    for key, value in truth.items():
        assert p[key].value == pytest.approx(value, rel=1e-4), key


def test_noisy_pair_mount_within_intervals() -> None:
    case = pair_mount(zener(), "pair", n_lines=500)
    conn, free = case.draw(np.random.default_rng(1), 0.02, True)
    res = identify(conn, free, [case.connection], model="fractional")
    p = res.connections[0].parameters
    for key, value in ZENER.items():
        assert abs(p[key].value - value) < 4 * p[key].std_error, key
    assert 0 < p["alpha"].value <= 1 and p["tau"].ci[0] > 0
    assert not any("depends on frequency" in w for w in res.warnings)  # the model describes the curve


def test_fractional_intervals_cover() -> None:
    """A small Monte Carlo (the big one: tests/validation/test_bands_coverage.py, make validate)."""
    cov = fractional_coverage(grounded_mount(zener(), "z", n_lines=400), ZENER, 30, 0.02, False, seed=3)
    assert cov.pop("misfit") <= 0.1  # the law is right: (almost) never flagged
    failures = interval_failures({k: (cov[k], 30) for k in ZENER}, {k: (cov[f"half:{k}"], 30) for k in ZENER})
    assert not failures, "; ".join(failures)


def test_misfit_flagged_when_the_law_is_not_zener() -> None:
    """A stiffness with a notch the Zener law cannot follow: the fit says so instead of reporting tight numbers."""
    base = zener()

    def law(w: np.ndarray) -> np.ndarray:
        f = w / (2 * np.pi)
        return base(w) * (1.0 + 0.5 * np.exp(-((f - 300.0) / 40.0) ** 2))

    case = grounded_mount(law, "bump", n_lines=400)
    conn, free = case.draw(np.random.default_rng(2), 0.01, False)
    res = identify(conn, free, [case.connection], model="fractional")
    assert any("fractional model does not describe the data" in w for w in res.warnings)


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("frac")
    case = grounded_mount(zener(), "z", n_lines=400)
    conn, free = case.draw(np.random.default_rng(4), 0.02, True)
    write(conn, d / "conn.uff")
    write(free[0], d / "free.uff")
    return {"conn": d / "conn.uff", "free": d / "free.uff"}


def run(*args: object) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)
    return r.exit_code, r.stdout, r.stderr


def test_cli_fractional_report_and_table(files: dict[str, Path], tmp_path: Path) -> None:
    rep_p, tab_p = tmp_path / "r.json", tmp_path / "k.csv"
    code, _, _ = run("identify", files["conn"], files["free"], "--ground", "3Z+", "--model", "fractional", "-o", rep_p,
                     "--stiffness-table", tab_p, "--expect", "k0=1.7e5:2.3e5")  # k0 = 2e5, ±9 %
    assert code == 0
    rep = json.loads(rep_p.read_text())
    c = rep["connections"][0]
    assert rep["settings"]["model"] == "fractional" and rep["units"]["tau"] == "s"
    assert c["k0"]["ci"][0] < ZENER["k0"] < c["k0"]["ci"][1] and abs(c["k0"]["value"] / ZENER["k0"] - 1) < 0.1
    assert "bands" not in c  # not asked for
    rows = list(csv.DictReader(io.StringIO(tab_p.read_text())))
    f = np.array([float(r["frequency_hz"]) for r in rows])
    assert np.all(np.diff(np.log(f)) > 0) and rows[0]["source"] == "fractional"
    k = np.array([float(r["storage_stiffness"]) for r in rows])
    eta = np.array([float(r["loss_factor"]) for r in rows])
    p = [c[key]["value"] for key in ("k0", "k_inf", "tau", "alpha")]
    true = zener_law(2 * np.pi * f, *p)
    assert np.allclose(k, true.real, rtol=1e-8) and np.allclose(eta, true.imag / true.real, rtol=1e-8)
    lo, hi = (np.array([float(r[key]) for r in rows]) for key in ("storage_stiffness_ci_low",
                                                                  "storage_stiffness_ci_high"))
    assert np.all(lo < k) and np.all(k < hi)


def test_cli_band_and_constant_tables(files: dict[str, Path], tmp_path: Path) -> None:
    tab_p = tmp_path / "b.csv"
    assert run("identify", files["conn"], files["free"], "--ground", "3Z+", "--bands", "octave",
               "--stiffness-table", tab_p, "-q")[0] == 0
    rows = list(csv.DictReader(io.StringIO(tab_p.read_text())))
    assert rows and all(r["source"].startswith("band ") for r in rows)
    assert float(rows[-1]["storage_stiffness"]) > 1.4 * float(rows[0]["storage_stiffness"])
    tab2 = tmp_path / "c.csv"
    assert run("identify", files["conn"], files["free"], "--ground", "3Z+", "--model", "hysteretic",
               "--stiffness-table", tab2, "-q")[0] == 0
    rows = list(csv.DictReader(io.StringIO(tab2.read_text())))
    assert len({r["storage_stiffness"] for r in rows}) == 1 and rows[0]["source"] == "hysteretic"
