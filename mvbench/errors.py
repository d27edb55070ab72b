"""The one exception family of mvbench: every user-facing failure is an MvbenchError."""
from __future__ import annotations

import re
from os import PathLike

#: numpy scalar reprs (``np.float64(0.5)``, ``np.int64(3)``, ``np.True_``, ``np.str_('a')``)
#: and the Python literal each stands for.
_NUMPY_REPR = re.compile(r"\bnp\.(?:(?:u?int|float|complex|longdouble|str|bytes)\w*\(([^()]*)\)|(True|False)_)")


def plain_numbers(text: str) -> str:
    """``text`` with every numpy scalar repr replaced by the plain literal it holds: messages
    show numbers as numbers (``got 0.5``), whatever type the caller's value had."""
    return _NUMPY_REPR.sub(lambda m: m.group(1) if m.group(1) is not None else m.group(2), text)


def shortened(text: str, most: int = 200) -> str:
    """``text`` as a one-line message shows it: at most about ``most`` characters, its middle
    replaced by how long it is (a 3 000-character path or a 400-digit number from a damaged file)."""
    if len(text) <= most:
        return text
    return f"{text[:most // 2]}...({len(text)} characters)...{text[-(most // 4):]}"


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
        return plain_numbers(text.replace("\n", " "))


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
