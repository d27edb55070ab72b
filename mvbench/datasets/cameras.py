"""Camera subsets: ``--cameras LIST`` as 1-based numbers in the dataset's camera order (the order
``mvbench info`` lists them) or camera names, checked once for every command that takes it."""
from __future__ import annotations

from mvbench.errors import UsageError


def parse_camera_list(spec, names: list[str], option: str = "--cameras") -> tuple[int, ...]:
    """``spec`` ('2,4,5,6', 'C1,C3', or a sequence of numbers / names) -> 0-based camera indices
    in the order given. Refused, one line each: an empty list, a number out of 1..N, a name the
    dataset does not have, a camera given twice."""
    items = [s.strip() for s in spec.split(",")] if isinstance(spec, str) else [str(s).strip() for s in spec]
    if not items or any(not s for s in items):
        raise UsageError(f"{option} {spec!r}: an empty camera (or list)",
                         hint=f"numbers 1..{len(names)} or names ({', '.join(names)}), comma-separated")
    out = []
    for s in items:
        if s.isdigit():
            k = int(s)
            if not 1 <= k <= len(names):
                raise UsageError(f"{option}: camera {k} is out of range: the dataset has {len(names)} cameras (1..{len(names)})",
                                 hint="cameras are numbered from 1 in the order mvbench info lists them")
            i = k - 1
        elif s in names:
            i = names.index(s)
        else:
            raise UsageError(f"{option}: no camera named {s!r}", hint="cameras: " + ", ".join(names))
        if i in out:
            raise UsageError(f"{option}: camera {s} is given twice", hint="list each camera once")
        out.append(i)
    return tuple(out)
