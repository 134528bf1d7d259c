"""What the export tests share: the sample data's reports, the CLI runner, the hand conversion constants and the
mounts' Zener laws (scripts/make_sample_data.py)."""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

from frfid.cli import main

SAMPLE = Path(__file__).resolve().parent.parent / "sample_data"
LBF_IN = 175.126835  # N/m per lbf/in (hand constant, 9 digits)
LBF_IN_MOMENT = 0.112984829  # N·m per lbf·in
LBF = 4.44822162  # N per lbf
MOUNT = {"3Z+": (2.0e5, 8.0e5, 1.0e-3, 0.5), "19Z+": (1.0e5, 6.0e5, 3.0e-4, 0.35)}
"""k0, k∞ (N/m), τ (s), α of each sample mount's Zener law."""
JOINT = [SAMPLE / "rotjoint_conn.uff", SAMPLE / "rotjoint_free_a.uff", SAMPLE / "rotjoint_free_b.uff", "--joint",
         "21:101", "--joint-matrix", "full"]
REPORT_RUNS = {
    "paper": [SAMPLE / "paper_conn.uff", SAMPLE / "paper_free.uff", "--units", "file"],
    "joined": [SAMPLE / "joined_conn.uff", SAMPLE / "joined_free_a.uff", SAMPLE / "joined_free_b.uff", "--pair",
               "11Z+:101Z+"],
    "bands": [SAMPLE / "mount_conn.uff", SAMPLE / "mount_free.uff", "--bands", "third-octave"],
    "fractional": [SAMPLE / "mount_conn.uff", SAMPLE / "mount_free.uff", "--model", "fractional"],
    "joint": JOINT,
}
"""The identify runs behind the reports: paper (in file units, lbf/in), joined bars, mounts with bands and with
the fractional model, the joint with its full matrix."""


def run(*args: object) -> tuple[int, str, str]:
    """``frfid ARGS`` in-process: exit code, stdout, stderr."""
    r = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False, prog_name="frfid")
    return r.exit_code, r.stdout, r.stderr


def make_reports(directory: Path, names: list[str]) -> dict[str, Path]:
    """The JSON reports of :data:`REPORT_RUNS` ``names``, written under ``directory``."""
    out = {}
    for name in names:
        out[name] = directory / f"{name}.json"
        code, _, err = run("identify", *REPORT_RUNS[name], "-o", out[name], "-q")
        assert code == 0, err
    return out
