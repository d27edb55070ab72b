"""The optional extras: which library each command or option needs, and the one-line refusal
when it is missing (asked before anything is read or written, never a traceback)."""
from __future__ import annotations

import importlib.util

from mvbench.errors import UsageError

#: module -> (the name users know it by, the pyproject extra that installs it)
LIBRARIES: dict[str, tuple[str, str]] = {
    "cv2": ("OpenCV", "images"),
    "matplotlib": ("matplotlib", "images"),
    "torch": ("PyTorch", "baseline"),
}


class MissingExtraError(UsageError):
    """A command or option needs a library of an optional extra that is not installed."""


def available(module: str) -> bool:
    """Whether ``module`` can be imported, without importing it."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):        # blocked, or a None left in sys.modules
        return False


def missing_message(what: str, modules) -> str:
    """``<what> needs OpenCV and matplotlib: pip install "mvbench[images]"``."""
    names = [LIBRARIES[m][0] for m in modules]
    extra = "baseline" if any(LIBRARIES[m][1] == "baseline" for m in modules) else "images"
    return f'{what} needs {" and ".join(names)}: pip install "mvbench[{extra}]"'


def require(what: str, *modules: str, instead: str | None = None) -> None:
    """Raise a one-line MissingExtraError naming ``what`` (a command, or a command and its option)
    and the pip command when any of ``modules`` is absent; ``instead`` names a way to do without."""
    gone = [m for m in modules if not available(m)]
    if gone:
        text = missing_message(what, gone)
        raise MissingExtraError(text + (f", or {instead}" if instead else ""))


def extra_of_import_error(exc: BaseException) -> str | None:
    """The top-level module of an optional extra that ``exc`` (an ImportError) failed to import."""
    name = getattr(exc, "name", None) or ""
    top = name.split(".")[0]
    return top if isinstance(exc, ImportError) and top in LIBRARIES else None
