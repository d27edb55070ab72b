"""The one exception family of mvbench: every user-facing failure is an MvbenchError."""
from __future__ import annotations

from os import PathLike


class MvbenchError(Exception):
    """A user-facing error; the message names the file, the line or record, and what to do.

    The CLI prints it as one line on stderr and exits with status 2.
    """

    def __init__(self, message: str, path: str | PathLike | None = None,
                 line: int | str | None = None, hint: str | None = None):
        self.path = None if path is None else str(path)
        self.line = line
        self.hint = hint
        self.detail = message
        super().__init__(self._format())

    def _format(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path
            if self.line is not None:
                where += f":{self.line}" if isinstance(self.line, int) else f" ({self.line})"
            where += ": "
        text = where + self.detail
        if self.hint:
            text += f" ({self.hint})"
        return text.replace("\n", " ")


class DataError(MvbenchError):
    """A dataset file (annotation, calibration, image folder) is missing or malformed."""


class CalibrationError(DataError):
    """A calibration file is missing, malformed, or physically implausible."""


class FormatError(MvbenchError):
    """A detection / ground-truth / mask file cannot be read as the requested format."""


class UsageError(MvbenchError):
    """Options that contradict each other or name something that does not exist."""


class OutputExistsError(MvbenchError):
    """Refusing to overwrite an existing output without --force."""
