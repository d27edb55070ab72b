"""`mvbench check-calib` as a Python function: run the checks and write the requested outputs."""
from __future__ import annotations

from pathlib import Path

from mvbench.calib.check import FOOT_MODELS, PERSON_HEIGHT
from mvbench.extras import require

SPLITS = ("all", "train", "test")


def check_calib(root, kind=None, intrinsics=None, calib_from=None, ignore_distortion=False, split="all",
                json_out=None, plots=None, images=False, frame=None, bev_cell=1.0, force=False,
                foot_model="axis", person_height=PERSON_HEIGHT):
    """Run the calibration checks (mvbench.calib.check) and write the requested outputs.

    Returns the CalibReport. ``json_out``: a path ('-': the caller prints ``report.to_dict()``);
    ``plots``: a folder for residual_hist.png, bev_residuals.png and, with ``images``,
    overlay_<camera>_<frame>.jpg. (The CLI's ``--strict`` exits 1 when ``report.failed``.)
    Every option is checked here, so a Python caller gets the CLI's errors.
    """
    from mvbench.calib.check import check_calibration
    from mvbench.datasets import load_dataset
    from mvbench.fileio import is_stdout, write_json
    _check_options(kind, split, foot_model, person_height, bev_cell, images, plots)
    distortion = False if ignore_distortion else None
    ds = load_dataset(root, kind=kind, intrinsics=intrinsics, distortion=distortion)
    f = _overlay_frame(ds, split, frame) if images else None
    _check_outputs(ds, json_out, plots, f, force, {"ROOT": root, "--calib-from": calib_from})
    if plots:
        require("mvbench check-calib --plots", "matplotlib")
    if images:
        require("mvbench check-calib --images", "cv2")
    rep = check_calibration(root, calib_from=calib_from, intrinsics=intrinsics, distortion=distortion, split=split,
                            bev_cell=bev_cell, dataset=ds, model=foot_model, person_height=person_height)
    if json_out and not is_stdout(json_out):
        write_json(json_out, rep.to_dict(), force)
    if plots:
        _write_plots(rep, ds, Path(plots), f, calib_from, intrinsics, distortion, force)
    return rep


def _check_options(kind, split, foot_model, person_height, bev_cell, images, plots) -> None:
    import math

    from mvbench.datasets.kinds import get_kind
    from mvbench.errors import UsageError
    if kind is not None:
        get_kind(kind)
    if split not in SPLITS:
        raise UsageError(f"unknown split {split!r}", hint="use " + ", ".join(SPLITS))
    if foot_model not in FOOT_MODELS:
        raise UsageError(f"unknown foot model {foot_model!r}", hint="use " + " or ".join(FOOT_MODELS))
    for opt, v in (("--bev-cell", bev_cell), ("--person-height", person_height)):
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0:
            raise UsageError(f"{opt} must be a positive number, got {v!r}")
    if images and not plots:
        raise UsageError("--images draws into the --plots folder", hint="add --plots DIR")


def _overlay_frame(ds, split: str, frame) -> int:
    """The frame the --images overlays draw: ``frame`` (must have an image) or the first with one."""
    from mvbench.errors import UsageError
    if not ds.has_images:
        raise UsageError("--images: this dataset has no Image_subsets/ frames", ds.root)
    with_images = [fr for fr in ds.split(split) if any(ds.image_path(fr, v) for v in range(ds.n_views))]
    if frame is not None:
        if frame not in with_images:
            raise UsageError(f"--frame {frame} has no image among the checked frames", ds.root / "Image_subsets")
        return frame
    if not with_images:
        raise UsageError("no checked frame has an image", ds.root / "Image_subsets")
    return with_images[0]


def _names(ds) -> list[str]:
    return [c.name or str(v) for v, c in enumerate(ds.cameras)]


def _check_outputs(ds, json_out, plots, f, force, inputs) -> None:
    """Refuse before computing anything when an output would be overwritten or is an input."""
    from mvbench.fileio import check_outputs, check_writable, is_stdout
    outs = {"--json": json_out}
    if plots:
        outs.update({"--plots (histogram)": Path(plots) / "residual_hist.png",
                     "--plots (BEV map)": Path(plots) / "bev_residuals.png"})
    if f is not None:
        outs.update({f"--images ({n})": Path(plots) / f"overlay_{n}_{f}.jpg" for v, n in enumerate(_names(ds))
                     if ds.image_path(f, v)})
    check_outputs(outs, inputs, force, parents=True)     # the --plots folder is created when missing
    if json_out and not is_stdout(json_out):
        check_writable(json_out, force)                  # ... but --json's folder must exist


def _write_plots(rep, ds, plots: Path, f, calib_from, intrinsics, distortion, force) -> None:
    from mvbench.calib import plots as calibplots
    from mvbench.fileio import prepare_dir
    prepare_dir(plots, what="--plots folder")
    calibplots.residual_histograms(rep, plots / "residual_hist.png", force)
    calibplots.bev_residual_map(rep, ds.grid, plots / "bev_residuals.png", force)
    if f is None:
        return
    if calib_from is None:
        cams = ds.cameras
    else:
        from mvbench.datasets.layout import load_cameras_from
        cams = load_cameras_from(calib_from, ds, intrinsics, distortion)
    df = rep.residuals
    names = _names(ds)
    for v, cam in enumerate(cams):
        if ds.image_path(f, v) is None:
            continue
        d = df[(df["frame"] == f) & (df["view"] == v)]
        calibplots.grid_overlay(ds.load_image(f, v), cam, ds.grid, plots / f"overlay_{names[v]}_{f}.jpg",
                                force, foot=d[["u", "v"]].to_numpy(), boxes=d[["bu", "bv"]].to_numpy())
