"""frfid — identify structural connection stiffness and damping from FRFs.

The package imports nothing heavy at start-up; the public API is loaded on first use::

    import frfid
    conn = frfid.read("conn.uff")
    free = frfid.read("free.uff")
    result = frfid.identify(conn, [free])
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "read": ("frfid.io", "read"),
    "write": ("frfid.io", "write"),
    "FRFData": ("frfid.frf", "FRFData"),
    "DOF": ("frfid.dof", "DOF"),
    "InputError": ("frfid.errors", "InputError"),
    "identify": ("frfid.engine", "identify"),
    "Connection": ("frfid.engine", "Connection"),
    "Options": ("frfid.engine", "Options"),
    "identify_files": ("frfid.pipeline", "identify_files"),
    "IdentifyOptions": ("frfid.pipeline", "IdentifyOptions"),
    "report_html": ("frfid.htmlreport", "report_html"),
    "plot": ("frfid.plot", None),
    "export": ("frfid.export", None),
    "trend": ("frfid.trend", None),
}
"""Public names and where they live (``None``: the module itself; ``frfid.plot.plot_run`` draws a run,
``frfid.export.nastran_deck`` and ``joint_table_csv`` export a report, ``frfid.trend.trend`` follows many)."""

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        mod = importlib.import_module(module)
        return mod if attr is None else getattr(mod, attr)
    raise AttributeError(f"module 'frfid' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public API (what a notebook's tab completion should offer), not the module's helpers."""
    return sorted(__all__)
