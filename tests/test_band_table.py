"""The per-band table of ``--bands`` on a terminal: numbers by the results table's rule, never cut or wrapped."""

from __future__ import annotations

from typing import Any

import pytest

from frfid.terminal import band_columns, print_bands


def _est(value: float, half: float) -> dict[str, Any]:
    return {"value": value, "ci": [value - half, value + half]}


def _band(nominal: float, lo: float, hi: float, used: int, total: int, status: str = "ok", reason: str = "",
          partial: bool = False, values: tuple[float, ...] | None = None) -> dict[str, Any]:
    b: dict[str, Any] = {"f_lo": lo, "f_hi": hi, "f_nominal": nominal, "lines_used": used, "lines_total": total,
                         "partial": partial, "status": status, "reason": reason}
    keys = ("stiffness", "loss_factor", "magnitude", "level")
    for i, key in enumerate(keys):
        b[key] = None if values is None else _est(values[2 * i], values[2 * i + 1])
    return b


REPORT = {
    "settings": {"confidence": 0.95},
    "bands": {"kind": "third-octave", "units": {"stiffness": "N/m", "magnitude": "N/m", "loss_factor": "1",
                                                "level": "dB re 1 N/m"}},
    "connections": [{"name": "3Z+", "bands": [
        _band(8, 7.0795, 8.9125, 3, 3, "too_few_lines", "3 usable line(s), fewer than 5: not estimated", True),
        _band(100, 89.125, 112.20, 46, 46, values=(458823.4, 987.2, 0.265612, 0.00191, 474731.0, 981.0,
                                                   113.5291, 0.01801)),
        _band(1000, 891.25, 1122.0, 184, 218, "misfit", "residuals 2.02× the pooled noise",
              values=(638214.0, 31022.0, 0.16712, 0.04311, 647034.0, 30990.0, 116.2189, 0.4198)),
    ]}],
}


def test_band_columns_follow_the_numbers_rule() -> None:
    cols, notes = band_columns(REPORT, REPORT["connections"][0])
    assert [(n, u) for n, u, _ in cols] == [("centre", "Hz"), ("band", "Hz"), ("lines", ""), ("Re k", "kN/m"),
                                            ("η", ""), ("|k|", "kN/m"), ("L_k", "dB re 1 N/m"), ("status", "")]
    assert cols[1][2] == ["7.08–8.912*", "89.12–112.2", "891.2–1122"]
    assert cols[3][2] == ["—", "458.82 ± 0.99", "   638 ±   31"]  # one scale, aligned on the ±
    assert cols[4][2] == ["—", "0.2656 ± 0.0019", " 0.167 ±  0.043"]
    assert notes == ["8 Hz: too_few_lines: 3 usable line(s), fewer than 5: not estimated",
                     "1000 Hz: misfit: residuals 2.02× the pooled noise",
                     "* partial band: the data cover only part of it"]


def _printed(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], columns: str) -> str:
    monkeypatch.setenv("COLUMNS", columns)
    print_bands(REPORT, "table")
    return capsys.readouterr().out


def test_band_table_at_80_columns(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    out = _printed(monkeypatch, capsys, "80")
    assert max(len(line) for line in out.splitlines()) <= 80
    assert out == EXPECTED_80


def test_band_table_splits_then_goes_vertical(monkeypatch: pytest.MonkeyPatch,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    out = _printed(monkeypatch, capsys, "60")
    assert max(len(line) for line in out.splitlines()) <= 60
    assert out.count("centre") == 3 and "0.2656 ± 0.0019" in out and "113.529 ± 0.018" in out
    for columns in ("20", "0"):
        assert _printed(monkeypatch, capsys, columns) == EXPECTED_20


EXPECTED_80 = (
    '3Z+ · third-octave bands · 95% intervals\n'
    '                                                                  \n'
    ' centre   band                             Re k                   \n'
    '   [Hz]   [Hz]            lines          [kN/m]                 η \n'
    ' ──────────────────────────────────────────────────────────────── \n'
    '      8   7.08–8.912*       3/3               —                 — \n'
    '    100   89.12–112.2     46/46   458.82 ± 0.99   0.2656 ± 0.0019 \n'
    '   1000   891.2–1122    184/218      638 ±   31    0.167 ±  0.043 \n'
    '                                                                  \n'
    '                                                          \n'
    ' centre             |k|               L_k                 \n'
    '   [Hz]          [kN/m]     [dB re 1 N/m]   status        \n'
    ' ──────────────────────────────────────────────────────── \n'
    '      8               —                 —   too_few_lines \n'
    '    100   474.73 ± 0.98   113.529 ± 0.018   ok            \n'
    '   1000      647 ±   31    116.22 ±  0.42   misfit        \n'
    '                                                          \n'
    '8 Hz: too_few_lines: 3 usable line(s), fewer than 5: not estimated\n'
    '1000 Hz: misfit: residuals 2.02× the pooled noise\n'
    '* partial band: the data cover only part of it\n'
)

EXPECTED_20 = (
    '3Z+ · third-octave bands · 95% intervals\n'
    '8 Hz\n'
    '  band    7.08–8.912* Hz\n'
    '  lines   3/3\n'
    '  status  too_few_lines\n'
    '100 Hz\n'
    '  band    89.12–112.2 Hz\n'
    '  lines   46/46\n'
    '  Re k    458.82 ± 0.99 kN/m\n'
    '  η       0.2656 ± 0.0019\n'
    '  |k|     474.73 ± 0.98 kN/m\n'
    '  L_k     113.529 ± 0.018 dB re 1 N/m\n'
    '  status  ok\n'
    '1000 Hz\n'
    '  band    891.2–1122 Hz\n'
    '  lines   184/218\n'
    '  Re k    638 ± 31 kN/m\n'
    '  η       0.167 ± 0.043\n'
    '  |k|     647 ± 31 kN/m\n'
    '  L_k     116.22 ± 0.42 dB re 1 N/m\n'
    '  status  misfit\n'
    '8 Hz: too_few_lines: 3 usable line(s), fewer than 5: not estimated\n'
    '1000 Hz: misfit: residuals 2.02× the pooled noise\n'
    '* partial band: the data cover only part of it\n'
)
