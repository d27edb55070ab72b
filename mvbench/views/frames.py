"""Frame lists typed on the command line (``0,5,10-20``) -> the dataset's frame numbers."""
from __future__ import annotations

from mvbench.errors import UsageError


def parse_frames(spec: str | None, available) -> list[int] | None:
    """'0,5,10-20' (inclusive ranges keep the dataset frames inside them) -> sorted frame list;
    None or '' -> None (all). A single frame must be annotated."""
    if spec is None or str(spec).strip() == "":
        return None
    avail = sorted(int(f) for f in available)
    out = []
    for part in str(spec).split(","):
        part = part.strip()
        try:
            if "-" in part:
                a, b = (int(x) for x in part.split("-", 1))
                check_range(a, b, "--frames", part)
                inside = [f for f in avail if a <= f <= b]
                if not inside:
                    raise UsageError(f"--frames {part!r}: no annotated frame in this range",
                                     hint=f"frames run {avail[0]}..{avail[-1]}" if avail else None)
                out.extend(inside)
                continue
            f = int(part)
        except ValueError:
            raise UsageError(f"cannot read frames {spec!r}", hint="write e.g. 0,5,10-20")
        if f not in avail:
            raise UsageError(f"frame {f} is not annotated in this dataset",
                             hint=f"frames run {avail[0]}..{avail[-1]}" if avail else None)
        out.append(f)
    return sorted(set(out))


def check_range(a: int, b: int, option: str, part: str) -> None:
    """The inclusive frame range ``a`` to ``b`` (typed as ``part`` after ``option``): refused
    when it runs backwards, since it would select nothing."""
    if b < a:
        raise UsageError(f"{option} {part.strip()!r}: the range runs backwards and holds no frame",
                         hint=f"write the lower frame first ({b} to {a})")


def select_frames(frames, available) -> list[int] | None:
    """``frames`` as a command takes it: a spec string (see :func:`parse_frames`), None (all) or
    an iterable of frame numbers."""
    if frames is None or isinstance(frames, str):
        return parse_frames(frames, available)
    try:
        return [int(f) for f in frames]
    except (TypeError, ValueError):
        raise UsageError(f"frames must be a spec like 0,5,10-20 or a list of integers, got {frames!r}")
