"""The optional extras: which library each command or option needs, the one-line refusal when it
is missing (asked before anything is read or written, never a traceback), and the only places
that import them for images: OpenCV's decoding/encoding and matplotlib's pyplot (the 'images'
extra). torch is imported by mvbench.baseline alone."""
from __future__ import annotations

import importlib.util

import numpy as np

from mvbench.errors import DataError, UsageError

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



# ---- images (OpenCV, the 'images' extra) -------------------------------------------------------
def opencv():
    try:
        import cv2
    except ImportError:
        raise MissingExtraError(missing_message("this", ["cv2"])) from None
    return cv2


def read_image(path) -> np.ndarray:
    """RGB uint8 (H, W, 3)."""
    cv2 = opencv()
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise DataError("cannot decode image", path)
    return img[:, :, ::-1].copy()


def encode_image(rgb: np.ndarray, ext: str, quality: int = 90) -> bytes:
    """Encode an RGB uint8 image as PNG or JPEG bytes (deterministic for the same input)."""
    cv2 = opencv()
    params = [cv2.IMWRITE_JPEG_QUALITY, quality] if ext.lower() in (".jpg", ".jpeg") else [cv2.IMWRITE_PNG_COMPRESSION, 3]
    ok, buf = cv2.imencode(ext, np.ascontiguousarray(rgb[:, :, ::-1]), params)
    if not ok:
        raise UsageError(f"cannot encode image as {ext}")
    return buf.tobytes()


# ---- figures (matplotlib, the 'images' extra; imported only here) ---------------------------
def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend; a UsageError naming the extra if absent."""
    try:
        import matplotlib
        matplotlib.use("Agg", force=True)
        import matplotlib.pyplot as plt
    except ImportError:
        raise MissingExtraError(missing_message("plots", ["matplotlib"])) from None
    return plt


def figure_png(fig, dpi: int = 110) -> bytes:
    """PNG bytes of a matplotlib figure without a timestamp or version stamp (same figure -> same
    bytes); a pyplot figure is closed afterwards."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    try:
        import matplotlib.pyplot as plt
        plt.close(fig)
    except Exception:       # noqa: BLE001 - a Figure() made without pyplot has nothing to close
        pass
    return buf.getvalue()
