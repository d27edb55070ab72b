"""Calibration files: OpenCV FileStorage XML (plain, base64 binary, bare-text nodes) <-> Camera.

Layouts: ``calibrations/{intrinsic_zero,intrinsic_original,intrinsic}/intr_<name>.xml`` with
``camera_matrix`` and ``distortion_coefficients``; ``calibrations/extrinsic/extr_<name>.xml`` with
``rvec`` and ``tvec``. Wildtrack writes bare ``<rvec>``/``<tvec>`` text in centimetres; MultiviewX
writes opencv-matrix nodes in metres. Inside mvbench, t is always metres.
"""
from __future__ import annotations

import base64
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from mvbench.errors import CalibrationError, UsageError
from mvbench.fileio import read_bytes, write_text
from mvbench.geometry import Camera

_DT = {"u": ("B", 1), "c": ("b", 1), "w": ("H", 2), "s": ("h", 2), "i": ("i", 4), "f": ("f", 4), "d": ("d", 8)}
_HEADER = 24  # OpenCV's base64 header: the dt string padded with spaces to 24 bytes


def _parse_binary(text: str, path: Path, node: str) -> np.ndarray:
    try:
        raw = base64.b64decode("".join(text.split()))
    except (ValueError, TypeError) as e:
        raise CalibrationError(f"node <{node}>: bad base64 binary data ({e})", path)
    dt = raw[:_HEADER].decode("ascii", "replace").strip()
    if not dt or dt[0].isalpha():
        count, code = 1, dt
    else:
        num = "".join(ch for ch in dt if ch.isdigit())
        count, code = int(num), dt[len(num):]
    if code not in _DT or count != 1:
        raise CalibrationError(f"node <{node}>: unsupported binary element type {dt!r}", path)
    fmt, size = _DT[code]
    body = raw[_HEADER:]
    n = len(body) // size
    return np.array(struct.unpack("<" + fmt * n, body[: n * size]), dtype=np.float64)


#: read_opencv_xml's results by the files' bytes (a collection's sequences share their rigs'
#: files: each parsed once per process); at most this many kept
_PARSED: dict[bytes, dict] = {}
_PARSED_MAX = 512


def read_opencv_xml(path) -> dict[str, np.ndarray]:
    """All top-level nodes of an OpenCV FileStorage XML file, each as a float64 array."""
    path = Path(path)
    try:
        raw = read_bytes(path, "calibration file")
    except UsageError as e:
        raise CalibrationError(e.detail, path) from None
    if raw in _PARSED:
        return {k: v.copy() for k, v in _PARSED[raw].items()}
    out = _parse_opencv_xml(raw, path)
    if len(_PARSED) >= _PARSED_MAX:
        _PARSED.clear()
    _PARSED[raw] = {k: v.copy() for k, v in out.items()}
    return out


def _parse_opencv_xml(raw: bytes, path: Path) -> dict[str, np.ndarray]:
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as e:
        raise CalibrationError(f"not a valid XML file ({e})", path, e.position[0] if e.position else None) from None
    except (RecursionError, ValueError) as e:
        raise CalibrationError(f"not a valid XML file ({type(e).__name__})", path) from None
    out: dict[str, np.ndarray] = {}
    for el in root:
        data = el.find("data")
        try:
            if el.get("type_id") == "opencv-matrix" and data is not None:
                rows, cols = int(el.findtext("rows")), int(el.findtext("cols"))
                if data.get("type_id") == "binary":
                    vals = _parse_binary(data.text or "", path, el.tag)
                else:
                    vals = np.array((data.text or "").split(), dtype=np.float64)
                if vals.size != rows * cols:
                    raise CalibrationError(f"node <{el.tag}>: {vals.size} values for a {rows}x{cols} matrix", path)
                out[el.tag] = vals.reshape(rows, cols)
            else:
                out[el.tag] = np.array((el.text or "").split(), dtype=np.float64)
        except (TypeError, ValueError, OverflowError, struct.error) as e:
            raise CalibrationError(f"node <{el.tag}>: non-numeric data ({e})", path) from None
    return out


def _node(nodes: dict, key: str, path: Path, size: int | None = None) -> np.ndarray:
    if key not in nodes:
        raise CalibrationError(f"missing node <{key}> (found: {', '.join(nodes) or 'none'})", path)
    v = nodes[key]
    if size is not None and v.size != size:
        raise CalibrationError(f"node <{key}> has {v.size} values, expected {size}", path)
    return v


def read_intrinsics(path) -> tuple[np.ndarray, np.ndarray]:
    """(K (3,3), distortion (n,)) from an ``intr_*.xml`` file."""
    path = Path(path)
    nodes = read_opencv_xml(path)
    K = _node(nodes, "camera_matrix", path, 9).reshape(3, 3)
    dist = nodes.get("distortion_coefficients", np.zeros(5)).ravel()
    if not np.isfinite(K).all():
        raise CalibrationError("node <camera_matrix> has non-finite values", path)
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise CalibrationError(f"node <camera_matrix>: focal lengths fx={K[0, 0]:g}, fy={K[1, 1]:g} must be "
                               "positive", path)
    if not np.isfinite(dist).all():
        raise CalibrationError("node <distortion_coefficients> has non-finite values", path)
    return K, dist


def read_extrinsics(path, unit: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(rvec (3,), tvec (3,) in metres) from an ``extr_*.xml``; ``unit`` = metres per file unit."""
    path = Path(path)
    nodes = read_opencv_xml(path)
    rvec, tvec = _node(nodes, "rvec", path, 3).ravel(), _node(nodes, "tvec", path, 3).ravel()
    for name, v in (("rvec", rvec), ("tvec", tvec)):
        if not np.isfinite(v).all():
            raise CalibrationError(f"node <{name}> has non-finite values", path)
    return rvec, tvec * unit


def _fmt(a: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in np.asarray(a, dtype=np.float64).ravel())


def _matrix_node(name: str, a: np.ndarray, binary: bool) -> str:
    a = np.atleast_2d(np.asarray(a, dtype=np.float64))
    if binary:
        raw = b"1d".ljust(_HEADER) + struct.pack("<" + "d" * a.size, *a.ravel())
        data = f'<data type_id="binary">\n    {base64.b64encode(raw).decode()}\n    </data>'
    else:
        data = f"<data>\n    {_fmt(a)}</data>"
    return (f'<{name} type_id="opencv-matrix">\n  <rows>{a.shape[0]}</rows>\n  <cols>{a.shape[1]}</cols>\n'
            f"  <dt>d</dt>\n  {data}</{name}>\n")


def write_opencv_xml(path, nodes: dict[str, np.ndarray], style: str = "matrix", force: bool = False,
                     parents: bool = False) -> Path:
    """Write nodes as OpenCV FileStorage XML. style: 'matrix', 'binary' (base64) or 'bare' text.

    Values are written with repr() so that write -> read is exact.
    """
    body = []
    for name, a in nodes.items():
        if style == "bare":
            body.append(f"  <{name}>\n    {_fmt(a)}\n  </{name}>\n")
        else:
            body.append(_matrix_node(name, a, style == "binary"))
    return write_text(path, '<?xml version="1.0"?>\n<opencv_storage>\n' + "".join(body) + "</opencv_storage>\n", force,
                      parents)


def write_camera(root, cam: Camera, intrinsic_dirs=("intrinsic",), unit: float = 1.0,
                 extrinsic_style: str = "matrix", force: bool = False) -> None:
    """Write ``cam`` as intr_<name>.xml in each of ``intrinsic_dirs`` and extr_<name>.xml.

    ``unit`` = metres per file unit for tvec (0.01 writes centimetres, like Wildtrack). The
    'intrinsic_zero' folder gets zero distortion, as in Wildtrack.
    """
    root = Path(root)
    for d in intrinsic_dirs:
        dist = np.zeros(5) if d == "intrinsic_zero" else cam.dist
        write_opencv_xml(root / d / f"intr_{cam.name}.xml",
                         {"camera_matrix": cam.K, "distortion_coefficients": np.asarray(dist).reshape(-1, 1)},
                         force=force, parents=True)
    write_opencv_xml(root / "extrinsic" / f"extr_{cam.name}.xml",
                     {"rvec": cam.rvec.reshape(3, 1), "tvec": (cam.t / unit).reshape(3, 1)},
                     style=extrinsic_style, force=force, parents=True)
