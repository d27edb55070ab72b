"""`mvbench detections from-annotations | convert` as functions: write or convert 2D detection files.

Both return a summary dict (and never print): the command prints it.
"""
from __future__ import annotations

from mvbench.errors import UsageError
from mvbench.fileio import check_outputs, check_readable
from mvbench.views.detections2d import FORMATS, WRITE_FORMATS, read_detections2d, write_detections2d
from mvbench.views.frames import select_frames


def _summary(out, df) -> dict:
    return {"out": str(out), "boxes": int(len(df)), "frames": int(df["frame"].nunique()) if len(df) else 0}


def _check_out(out, force: bool, inputs: dict) -> None:
    """Refuse an output that cannot be written or is an input, before any work ('-' is standard output)."""
    check_outputs({"--out": out}, inputs, force)


def _check_out_format(fmt, what: str) -> None:
    if fmt is not None and str(fmt).lower() not in WRITE_FORMATS:
        raise UsageError(f"cannot write detections as {fmt!r}", hint=f"{what}: use csv or json")


def detections_from_annotations(root, out, outside: bool = False, jitter: float = 0.0, miss: float = 0.0,
                                false: float = 0.0, seed: int = 0, frames=None, fmt: str | None = None,
                                force: bool = False, kind: str | None = None) -> dict:
    """Write a dataset's annotated boxes (the oracle, optionally noisy) as a 2D detections file.

    Returns {out, boxes, frames, by_source (inside / outside / false counts), noise, warnings}."""
    from mvbench.datasets import load_dataset
    from mvbench.views.oracle import detections_from_annotations as oracle
    from mvbench.bounds import check_seed
    _check_out_format(fmt, "--format")
    seed = check_seed(seed)
    _check_out(out, force, {"ROOT": root})
    ds = load_dataset(root, kind=kind)
    fl = select_frames(frames, ds.frames)
    warnings = []
    if outside and not ds.has_outside:
        warnings.append(f"{root} has no annotations of the people outside the area: --outside adds nothing")
    elif outside:
        have = set(ds.outside_frames)
        bare = [f for f in (ds.frames if fl is None else fl) if f not in have]
        if bare:
            warnings.append(f"{len(bare)} of the frames have no outside-annotation file (e.g. frame {bare[0]}): "
                            "--outside adds no boxes there, though people outside the area may be in the images")
    df = oracle(ds, fl, outside=outside, jitter=jitter, miss=miss, false=false, seed=seed, with_source=True)
    write_detections2d(out, df, fmt=fmt, force=force)
    counts = {k: int(v) for k, v in df["source"].value_counts().sort_index().items()}
    return {**_summary(out, df), "by_source": counts,
            "noise": {"jitter_px": jitter, "miss": miss, "false": false, "seed": seed}, "warnings": warnings}


def _category(category):
    """'all' / None -> None (every category); an integer or its text -> that int."""
    if category is None or category == "all":
        return None
    if isinstance(category, bool):
        raise UsageError(f"--category must be an integer or 'all', got {category!r}")
    try:
        return int(category)
    except (TypeError, ValueError):
        raise UsageError(f"--category must be an integer or 'all', got {category!r}") from None


def detections_convert(src, out, fmt: str | None = None, out_fmt: str | None = None, mapping=None,
                       category="1", image_offset: int = 0, min_score: float | None = None,
                       force: bool = False) -> dict:
    """Read any 2D detections file (csv, json, coco + mapping) and write it as csv or mvbench json.
    ``category``: the COCO category_id to keep, as an int or its text ('all' or None: every one).
    Returns {out, boxes, frames}."""
    if fmt is not None and str(fmt).lower() not in FORMATS:
        raise UsageError(f"unknown detections format {fmt!r}", hint="--from: use " + ", ".join(FORMATS))
    _check_out_format(out_fmt, "--to")
    cat = _category(category)
    check_readable(src, "detections file")
    _check_out(out, force, {"SRC": src, "--mapping": mapping})
    df = read_detections2d(src, fmt=fmt, mapping=mapping, category=cat, image_offset=image_offset,
                           min_score=min_score)
    write_detections2d(out, df, fmt=out_fmt, force=force)
    return _summary(out, df)
