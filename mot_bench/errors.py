"""The project's exception types.

Every error a user can cause by giving bad input derives from :class:`MotBenchError`; the CLI prints
its message as one line and exits with :attr:`MotBenchError.exit_code` instead of showing a traceback.
Messages name the file, line or argument at fault and say what is wrong with it.
"""
from __future__ import annotations

from pathlib import Path


class MotBenchError(Exception):
    """Base class of user-facing errors (printed as one line by the CLI)."""

    exit_code: int = 2


class DatasetFormatError(MotBenchError, ValueError):
    """A data file, folder or dataset spec is missing, unreadable or malformed."""

    def __init__(self, message: str, path: str | Path | None = None, line: int | None = None) -> None:
        self.path = None if path is None else str(path)
        self.line = line
        self.problem = message
        where = ""
        if self.path is not None:
            where = self.path if line is None else f"{self.path}:{line}"
            where += ": "
        super().__init__(where + message)


class ActionError(MotBenchError, ValueError):
    """A tracker's action (boxes and ids for a frame) is invalid; nothing is scored from it."""


class PluginError(MotBenchError):
    """A plug-in could not be found, imported, built or called as its API requires."""


class ConfigError(MotBenchError, ValueError):
    """A command-line argument or configuration value is invalid."""
