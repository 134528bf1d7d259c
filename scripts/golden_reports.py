"""The golden JSON reports: frfid's reports of sample_data/ and examples/ as they stand, to hold a refactor to
"behaviour unchanged" (tests/test_golden_reports.py compares a fresh run with the stored files).

Usage (from the repository root)::

    python scripts/golden_reports.py tests/data/golden        # write the stored reports anew
    python scripts/golden_reports.py OUTDIR                   # or write them elsewhere, to compare

Re-write the stored files only for a change that is meant to change a report, and say why in its commit.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

S = "sample_data/"
RUNS: dict[str, list[str]] = {
    "paper": ["identify", S + "paper_conn.uff", S + "paper_free.uff", "--units", "file"],
    "paper_h5": ["identify", S + "paper_conn.h5", S + "paper_free.h5"],
    "paper_noisy": ["identify", S + "paper_noisy_conn.uff", S + "paper_noisy_free.uff", "--units", "file"],
    "paper_noisy_budget": ["identify", S + "paper_noisy_conn.uff", S + "paper_noisy_free.uff", "--calibration",
                           "0.01", "--calibration-free", "0.005", "--type-b", "0.0035", "--bootstrap", "200"],
    "paper_noisy_model_cov": ["identify", S + "paper_noisy_conn.uff", S + "paper_noisy_free.uff", "--covariance",
                              "model", "--noise", "relative", "--band", "10:600", "--exclude", "100:120"],
    "mounts": ["identify", S + "mounts_conn.uff", S + "mounts_free.uff", "--ground", "3Z+", "--ground", "19Z+"],
    "mounts_default": ["identify", S + "mounts_conn.uff", S + "mounts_free.uff"],
    "mounts_kdm": ["identify", S + "mounts_conn.uff", S + "mounts_free.uff", "--ground", "3Z+", "--ground", "19Z+",
                   "--model", "kdm", "--no-robust"],
    "joined": ["identify", S + "joined_conn.uff", S + "joined_free_a.uff", S + "joined_free_b.uff", "--pair",
               "11Z+:101Z+"],
    "joined_discover": ["identify", S + "joined_conn.uff", S + "joined_free_a.uff", S + "joined_free_b.uff"],
    "joined_insitu": ["identify", S + "joined_conn.uff", "--in-situ", "--pair", "11Z+:101Z+"],
    "mount_bands": ["identify", S + "mount_conn.uff", S + "mount_free.uff", "--bands", "third-octave"],
    "mount_hysteretic_octave": ["identify", S + "mount_conn.uff", S + "mount_free.uff", "--model", "hysteretic",
                                "--bands", "octave", "--covariance", "model"],
    "mount_fractional": ["identify", S + "mount_conn.uff", S + "mount_free.uff", "--model", "fractional"],
    "rotjoint_full": ["identify", S + "rotjoint_conn.uff", S + "rotjoint_free_a.uff", S + "rotjoint_free_b.uff",
                      "--joint", "21:101", "--joint-matrix", "full"],
    "rotjoint_diagonal": ["identify", S + "rotjoint_conn.uff", S + "rotjoint_free_a.uff", S + "rotjoint_free_b.uff",
                          "--joint", "21:101"],
    "rotjoint_insitu": ["identify", S + "rotjoint_conn.uff", "--in-situ", "--joint", "21:101", "--joint-matrix",
                        "full"],
}
CHECKS = {"lab_checks": "examples/lab-checks.toml", "mount_checks": "examples/mount-checks.toml"}


def run(args: list[str]) -> str:
    """stdout of ``frfid ARGS`` in this process (exit codes 0 and 1 are both reports)."""
    from click.testing import CliRunner

    from frfid.cli import main

    res = CliRunner().invoke(main, args, catch_exceptions=False)
    if res.exit_code not in (0, 1):
        raise SystemExit(f"frfid {' '.join(args)}: exit {res.exit_code}\n{res.output}")
    return res.stdout


def reports() -> dict[str, str]:
    """Every golden report, by name, as the JSON text frfid writes."""
    out = {name: run([*args, "-q", "-o", "-"]) for name, args in RUNS.items()}
    out.update({name: run(["check", path, "--json", "-"]) for name, path in CHECKS.items()})
    return out


def main(outdir: str) -> None:
    os.makedirs(outdir, exist_ok=True)
    for name, text in reports().items():
        json.loads(text)
        Path(outdir, f"{name}.json").write_text(text, encoding="utf-8")
    print(f"{len(RUNS) + len(CHECKS)} reports written to {outdir}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/golden")
