"""Per-band estimates, the frequency-trend check and the band outputs, against frequency-dependent mounts."""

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
from frfid.engine.bands import band_index, edge_bands, make_bands, parse_bands, standard_bands
from frfid.errors import InputError
from frfid.io import write
from frfid.simulate import kelvin_voigt
from tests.bands_cases import KV, ZENER, band_coverage, grounded_mount, pair_mount, trend_rate, zener


def test_third_octave_bands_follow_iec_61260() -> None:
    bands = standard_bands("third-octave", 10.0, 1000.0)
    nominal = [b.nominal for b in bands]
    assert nominal[:4] == [10.0, 12.5, 16.0, 20.0] and 31.5 in nominal and nominal[-1] == 1000.0
    for b in bands:
        assert b.hi / b.lo == pytest.approx(10 ** 0.1)
        assert b.centre == pytest.approx(np.sqrt(b.lo * b.hi))
        assert abs(b.centre / b.nominal - 1) < 0.03
    assert [b.nominal for b in standard_bands("octave", 30.0, 300.0)] == [31.5, 63.0, 125.0, 250.0]


def test_band_edges_parsed_from_list_or_file(tmp_path: Path) -> None:
    assert parse_bands("10, 20,40") == ("edges", (10.0, 20.0, 40.0))
    p = tmp_path / "edges.txt"
    p.write_text("# edges in Hz\n10\n20\n40 80\n")
    assert parse_bands(str(p)) == ("edges", (10.0, 20.0, 40.0, 80.0))
    for bad in ("20,10", "10", "10,abc", "0,10"):
        with pytest.raises(InputError):
            parse_bands(bad)
    b = edge_bands([10, 20, 40])
    idx = band_index(np.array([9.9, 10.0, 19.99, 20.0, 40.0, 40.1]), b)
    assert idx.tolist() == [-1, 0, 0, 1, 1, -1]  # an edge line goes to the band above; the last band is closed
    assert len(make_bands("edges", [1, 2, 30, 40], np.array([5.0, 25.0]))) == 1  # only bands with lines


@pytest.fixture(scope="module")
def zener_case():
    return grounded_mount(zener(), "zener", n_lines=500)


def test_zener_mount_band_values_follow_the_curve(zener_case) -> None:
    rng = np.random.default_rng(3)
    conn, free = zener_case.draw(rng, 0.02, False)
    res = identify(conn, free, [zener_case.connection], bands=("third-octave", ()))
    rows = res.bands.estimates["3Z+"]
    truth = res.bands.true_values([zener_case.law])[:, 0]
    ok = [(be, t) for be, t in zip(rows, truth, strict=True) if be.status in ("ok", "weakly_determined")]
    assert len(ok) >= 12
    assert sum(be.status == "ok" for be, _ in ok) >= 8
    # the band values rise with frequency as the law does, each within a few intervals of its true value
    ks = np.array([be.parameters["stiffness"].value for be, _ in ok])
    assert ks[-1] > 1.4 * ks[0]
    for be, t in ok:
        k, eta = be.parameters["stiffness"], be.parameters["loss_factor"]
        assert abs(k.value - t.real) < 4 * k.std_error
        assert abs(eta.value - t.imag / t.real) < 4 * eta.std_error + 1e-3
        lk = be.parameters["level"].value
        assert lk == pytest.approx(20 * np.log10(abs(complex(k.value, be.parameters["imag"].value))))
    # the whole-band constant fit says it does not describe the data
    assert any("stiffness depends on frequency; see --bands or --model fractional" in w for w in res.warnings)


def test_true_band_value_is_the_fits_weighted_average(zener_case) -> None:
    conn, free = zener_case.draw(np.random.default_rng(4), 0.0, False)
    res = identify(conn, free, [zener_case.connection], bands=("octave", ()))
    truth = res.bands.true_values([zener_case.law])[:, 0]
    for be, t in zip(res.bands.estimates["3Z+"], truth, strict=True):
        if be.status in ("ok", "weakly_determined"):  # exact data: the estimate is its target to round-off
            assert be.parameters["stiffness"].value == pytest.approx(t.real, rel=1e-6)
            assert be.parameters["imag"].value == pytest.approx(t.imag, rel=1e-5)
            f = np.linspace(be.band.lo, be.band.hi, 50)
            k = zener_case.law(2 * np.pi * f).real
            assert k.min() * 0.999 <= t.real <= k.max() * 1.001


def test_band_with_too_few_lines_is_reported_not_estimated(zener_case) -> None:
    conn, free = zener_case.draw(np.random.default_rng(5), 0.02, False)
    f = zener_case.frequency
    edges = (f[10] - 0.1, f[13] + 0.1, 300.0, 900.0)  # the first band holds 4 lines
    res = identify(conn, free, [zener_case.connection], bands=("edges", edges))
    first, second = res.bands.estimates["3Z+"][:2]
    assert first.lines_total == 4 and first.status == "too_few_lines" and not first.parameters
    assert "fewer than 5" in first.reason
    assert second.status == "ok" and second.parameters["stiffness"].std_error > 0


def test_band_intervals_cover_the_true_band_values(zener_case) -> None:
    """A small Monte Carlo (the big one is tests/validation/test_bands_coverage.py, make validate)."""
    from tests.coverage_checks import interval_failures

    r = band_coverage(zener_case, 40, 0.02, False, seed=11)
    live = np.nonzero(r["count"] >= 30)[0]
    assert live.size >= 12
    full = {f"{r['centre'][b]:g} Hz {key}": (r[key][b], int(r["count"][b])) for key in ("k", "imag") for b in live}
    half = {f"{r['centre'][b]:g} Hz {key}": (r[f"{key}_half"][b], int(r["count"][b])) for key in ("k", "imag")
            for b in live}
    failures = interval_failures(full, half)
    assert not failures, "; ".join(failures)


def test_wide_band_intervals_match_the_scatter(zener_case) -> None:
    """Decade-wide bands, over which the Zener stiffness rises ~40 %: the intervals follow the estimates' scatter
    over 40 datasets (the change of k inside a band is no noise: it entered the noise scale and the adjacent-line
    correlation and made these intervals ~3× too wide, sd / se ≈ 0.3)."""
    rng = np.random.default_rng(12)
    err, se = [], []
    for _ in range(40):
        conn, free = zener_case.draw(rng, 0.02, False)
        bs = identify(conn, free, [zener_case.connection], bands=("edges", (10.0, 100.0, 1000.0))).bands
        truth = bs.true_values([zener_case.law])[:, 0]
        rows = bs.estimates["3Z+"]
        assert "misfit" not in [b.status for b in rows]  # a smooth change inside a band is not a misfit
        assert rows[1].status == "ok"  # (the first holds the bar's rigid-body resonances: weakly determined)
        err.append([b.parameters[k].value - getattr(t, part) for b, t in zip(rows, truth, strict=True)
                    for k, part in (("stiffness", "real"), ("imag", "imag"))])
        se.append([b.parameters[k].std_error for b in rows for k in ("stiffness", "imag")])
    ratio = np.std(err, axis=0) / np.sqrt(np.mean(np.square(se), axis=0))
    assert np.all((ratio > 0.75) & (ratio < 1.3)), ratio  # sd of a sd from 40 runs: ~11 %


def test_pair_mount_bands() -> None:
    case = pair_mount(zener(), "pair", n_lines=500)
    conn, free = case.draw(np.random.default_rng(6), 0.02, True)
    res = identify(conn, free, [case.connection], bands=("octave", ()))
    truth = res.bands.true_values([case.law])[:, 0]
    ok = [(be, t) for be, t in zip(res.bands.estimates[case.connection.name], truth, strict=True)
          if be.status in ("ok", "weakly_determined")]
    assert len(ok) >= 4
    for be, t in ok:
        k = be.parameters["stiffness"]
        assert abs(k.value - t.real) < 4 * k.std_error


def test_trend_check_quiet_on_a_constant_spring() -> None:
    """False-alarm rate of the frequency-trend warning on a constant Kelvin–Voigt spring: ≤ 5 % of 100."""
    case = grounded_mount(kelvin_voigt(*KV), "kv", n_lines=400)
    assert trend_rate(case, 100, 0.05, False, seed=21) <= 0.05


def test_trend_check_fires_on_a_modest_rise() -> None:
    """A mount whose stiffness rises ~40 % across the band is not reported as one number without a warning."""
    law = zener(k0=4e5, k_inf=6e5, tau=1e-3, alpha=0.5)
    k = law(2 * np.pi * np.array([10.0, 1000.0])).real
    assert 1.25 < k[1] / k[0] < 1.5
    case = grounded_mount(law, "modest", n_lines=400)
    assert trend_rate(case, 5, 0.02, False, seed=22) == 1.0


# ---------------------------------------------------------------------------------------------------- CLI
@pytest.fixture(scope="module")
def mount_files(tmp_path_factory, zener_case) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("mount")
    conn, free = zener_case.draw(np.random.default_rng(8), 0.02, True)
    out = {"conn": d / "conn.uff", "free": d / "free.uff"}
    write(conn, out["conn"])
    write(free[0], out["free"])
    return out


def run(*args: object) -> tuple[int, str, str]:
    r = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)
    return r.exit_code, r.stdout, r.stderr


def test_cli_bands_outputs(mount_files: dict[str, Path], tmp_path: Path) -> None:
    rep_p, csv_p = tmp_path / "r.json", tmp_path / "bands.csv"
    code, stdout, _ = run("identify", mount_files["conn"], mount_files["free"], "--ground", "3Z+", "--bands",
                          "third-octave", "-o", rep_p, "--bands-csv", csv_p, "--format", "plain")
    assert code == 0
    rep = json.loads(rep_p.read_text())
    bands = rep["connections"][0]["bands"]
    assert rep["bands"]["kind"] == "third-octave" and rep["bands"]["units"]["level"] == "dB re 1 N/m"
    ok = [b for b in bands if b["status"] in ("ok", "weakly_determined")]
    assert len(ok) >= 12 and all(b["lines_used"] >= 5 for b in ok)
    assert ok[-1]["magnitude"]["value"] > 1.4 * ok[0]["magnitude"]["value"]
    rows = list(csv.DictReader(io.StringIO(csv_p.read_text())))
    assert len(rows) == len(bands) and rows[0]["connection"] == "3Z+"
    assert float(rows[-1]["f_nominal_hz"]) == bands[-1]["f_nominal"]
    assert "# bands (third-octave) of 3Z+" in stdout and "L_k [dB]" in stdout


def test_cli_bands_bad_input(mount_files: dict[str, Path], tmp_path: Path) -> None:
    code, _, err = run("identify", mount_files["conn"], mount_files["free"], "--bands", "40,20")
    assert code == 2 and err.startswith("error: ") and "increase" in err
    code, _, err = run("identify", mount_files["conn"], mount_files["free"], "--bands-csv", tmp_path / "x.csv")
    assert code == 2 and "--bands" in err and not (tmp_path / "x.csv").exists()
    code, _, err = run("identify", mount_files["conn"], mount_files["free"], "--bands", "2000,3000")
    assert code == 2 and "no band of --bands holds a frequency line" in err
    code, _, err = run("identify", mount_files["conn"], mount_files["free"], "--bands", "nonsense")
    assert code == 2 and "expected third-octave, octave" in err and len(err.strip().splitlines()) == 1


def test_partial_bands_marked(zener_case) -> None:
    conn, free = zener_case.draw(np.random.default_rng(9), 0.02, False)
    res = identify(conn, free, [zener_case.connection], band=(30.0, 400.0), bands=("third-octave", ()))
    rows = res.bands.estimates["3Z+"]
    assert rows[0].band.nominal == 31.5 and rows[0].partial  # 28.2–35.5 Hz, lines from 30 Hz
    assert rows[-1].band.nominal == 400 and rows[-1].partial
    assert not any(r.partial for r in rows[1:-1])


def test_zener_truth_constants() -> None:
    k = zener()(2 * np.pi * np.array([5.0, 1000.0]))
    assert 2.0 < k[1].real / k[0].real < 3.0  # the "rising 2–3× across 5–1000 Hz"
    eta = (k.imag / k.real)
    assert 0.1 < eta.min() and eta.max() < 0.3
    assert ZENER["alpha"] == 0.5


def test_cli_band_plot(mount_files: dict[str, Path], tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    png = tmp_path / "b.png"
    code, _, _ = run("identify", mount_files["conn"], mount_files["free"], "--ground", "3Z+", "--bands", "octave",
                     "--plot", png, "--plot-log", "-q")
    assert code == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from frfid.pipeline import IdentifyOptions, identify_files
    from frfid.plot import plot_bands

    r = identify_files(mount_files["conn"], [mount_files["free"]], IdentifyOptions(ground=("3Z+",), bands="octave"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    captured = {}
    real = plt.Figure.savefig

    def grab(self, *a, **k):  # inspect the figure: boxes per band, three panels, log axis
        captured["axes"] = self.axes
        return real(self, *a, **k)

    plt.Figure.savefig = grab
    try:
        plot_bands(r, tmp_path / "c.png", log_x=True)
    finally:
        plt.Figure.savefig = real
    axes = captured["axes"]
    assert len(axes) == 6 and all(ax.get_xscale() == "log" for ax in axes)  # 3 band panels, the FRF check's row
    assert axes[3].get_title().startswith("FRF check 3Z+/3Z+")
    n_ok = sum(1 for b in r.result.bands.estimates["3Z+"] if b.parameters)
    assert len(axes[0].patches) == n_ok and axes[1].get_ylabel().startswith("L_k")


def test_simulator_frequency_dependent_connections() -> None:
    """A callable law, the same law as an array per line, and a pair mount: Zc recovers k(ω) exactly."""
    from frfid.simulate import Structure, fractional_zener, steel_bar

    law = fractional_zener(**ZENER)
    f = np.linspace(5.0, 1000.0, 60)
    w = 2 * np.pi * f
    dofs = ["3Z+", "9Z+"]
    s1 = Structure([steel_bar()]).ground("3Z+", law)
    s2 = Structure([steel_bar()]).ground("3Z+", law(w))
    H1, H2 = s1.receptance(f, dofs), s2.receptance(f, dofs)
    assert np.allclose(H1, H2, rtol=1e-12)
    Hf = s1.without_connections().receptance(f, dofs)
    Z = np.linalg.inv(H1) - np.linalg.inv(Hf)
    assert np.allclose(Z[:, 0, 0], law(w), rtol=1e-7)
    assert np.max(np.abs(Z[:, 1, 1])) < 1e-6 * np.max(np.abs(law(w)))
    a, b = steel_bar(1, 0.6, 10), steel_bar(101, 0.8, 10)
    sp = Structure([a, b]).pair("11Z+", "101Z+", law)
    Hp = sp.receptance(f, ["11Z+", "101Z+"])
    Hfp = np.zeros_like(Hp)
    Hfp[:, :1, :1] = Structure([a]).receptance(f, ["11Z+"])
    Hfp[:, 1:, 1:] = Structure([b]).receptance(f, ["101Z+"])
    Zp = np.linalg.inv(Hp) - np.linalg.inv(Hfp)
    assert np.allclose(Zp[:, 0, 1], -law(w), rtol=1e-7) and np.allclose(Zp[:, 0, 0], law(w), rtol=1e-7)
    with pytest.raises(ValueError, match="frequency lines"):
        Structure([steel_bar()]).ground("3Z+", law(w[:5])).receptance(f, dofs)
    K, _, _ = s1.matrices()  # the constant part only: the law is added per line
    assert np.allclose(K, Structure([steel_bar()]).matrices()[0])
