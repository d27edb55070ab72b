#!/usr/bin/env python3
"""Regenerate the pictures of docs/synth.md (small PNGs, deterministic):

    python tools/make/make_doc_images.py            # writes docs/images/synth_view.png, demo_bev.png

synth_view.png: one rendered view (CVLab1, frame 45) of `mvbench synth --rig wildtrack --frames 10
--seed 0 --image-format png` at the default 480 x 270; demo_bev.png: the bird's-eye view that
`mvbench demo` draws, for the same set and frame.
"""
from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))


def main() -> int:
    from mvbench.datasets import load_dataset
    from mvbench.demo.pipeline import plot_bev, predict
    from mvbench.evaluation.run import evaluate_files
    from mvbench.evaluation.files.writers import write_detections
    from mvbench.synth.scene import synth

    out = REPO / "docs" / "images"
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="mvbench_docimg_"))
    try:
        root = tmp / "set"
        synth(root, rig="wildtrack", frames=10, people=20, outside=10, seed=0, image_format="png")
        frame = 45
        shutil.copyfile(root / "Image_subsets" / "C1" / f"{frame:08d}.png", out / "synth_view.png")
        ds = load_dataset(root)
        pred = predict(ds, ds.frames)
        write_detections(pred, tmp / "geometric-baseline.csv", "csv")
        rep = evaluate_files([str(tmp / "geometric-baseline.csv")], root=str(root), split="all", bootstrap=0)
        plot_bev(ds, rep, frame, out / "demo_bev.png")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    for p in ("synth_view.png", "demo_bev.png"):
        print(f"wrote {out / p} ({(out / p).stat().st_size // 1024} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
