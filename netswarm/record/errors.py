"""Errors of the recording layer, importable without loading foxglove-sdk or the MCAP reader."""

from __future__ import annotations

__all__ = ["LogError", "RecordingError"]


class RecordingError(Exception):
    """The log cannot be written; ``str()`` is one line. ``bad_input`` marks an unusable path."""

    # Both values live in ``args``: SimPy re-raises a process's exception as ``type(e)(*e.args)``.
    def __init__(self, message: str, bad_input: bool = False) -> None:
        super().__init__(message, bad_input)
        self.bad_input = bad_input

    def __str__(self) -> str:
        return str(self.args[0])


class LogError(ValueError):
    """The file is not a netswarm log this version can read; ``str()`` is one line."""
