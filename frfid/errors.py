"""The one input-error type frfid raises for bad files, bad options and unusable data."""

from __future__ import annotations

import os


class InputError(Exception):
    """Bad input: a file that cannot be read as claimed, or data that cannot give a result.

    Parameters
    ----------
    message
        What is wrong, in one line (no file name; it is added by ``str()``).
    path
        The file concerned, if any.
    """

    def __init__(self, message: str, path: str | os.PathLike[str] | None = None) -> None:
        self.message = " ".join(str(message).split())
        self.path = os.fspath(path) if path is not None else None
        super().__init__(str(self))

    def __str__(self) -> str:
        return f"{self.path}: {self.message}" if self.path else self.message
