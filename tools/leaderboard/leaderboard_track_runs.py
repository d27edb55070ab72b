"""Re-create the computed tracking runs in leaderboard/tracking-runs/: the reference tracker
(`mvbench track`) on each detection file, tracks written to leaderboard/predictions/*.tracks.csv,
scored with the tracking evaluation (1 000 bootstrap resamples, seed 0) and added with
`mvbench leaderboard add` with what the detections were made from (`--inputs`: "images" for
the released detectors, "GT boxes + noise" for the baseline fed the annotated boxes, which the
board ranks apart). Paths are recorded as $MVBENCH_DATA/... (set MVBENCH_DATA to the data
folder; default here: $MVBENCH_TEST_DATA or tests/data).

    python tools/leaderboard/leaderboard_track_runs.py [--force]
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

BL_CITE = "mvbench reference re-implementation of MvCHM (Ma et al., ACCV 2024), docs/baseline.md"
BL_NOTE = ("geometry only: boxes = the annotated boxes with the oracle noise model, not a detector; "
           "tracked by the reference tracker")
BL_INPUTS = "GT boxes + noise"
RUNS = [  # name, label, citation, note, detections (recorded form), format, inputs
    ("mvdet-demo", "MVDet test-demo.txt + mvbench reference tracker",
     "Y. Hou, L. Zheng, S. Gould. Multiview Detection with Feature Perspective Transformation. ECCV 2020. arXiv:2007.07247.",
     "detections: hou-yz/MVDet multiview_detector/evaluation/test-demo.txt (18638e3); tracks: mvbench track defaults",
     "$MVBENCH_DATA/predictions/mvdet_wildtrack/test-demo.txt", "mvdet", "images"),
    ("mvchm-all-res", "MvCHM all_res.txt + mvbench reference tracker",
     "J. Ma, Z. Duan, L. Zheng, C. Nguyen. Multiview Detection with Cardboard Human Modeling. ACCV 2024. arXiv:2207.02013.",
     "detections: Jiahao-Ma/MvCHM lib/evaluation/pyeval/all_res.txt (adfc74d); tracks: mvbench track defaults",
     "$MVBENCH_DATA/predictions/mvchm_wildtrack/all_res.txt", "mvchm", "images"),
    ("mvbench-mvchm-baseline-learned", "mvbench MvCHM baseline (learned standing points) + reference tracker",
     BL_CITE, BL_NOTE, "leaderboard/predictions/mvbench-mvchm-baseline-learned-wildtrack.txt", "mvdet", BL_INPUTS),
    ("mvbench-mvchm-baseline-bottom", "mvbench MvCHM baseline (box-bottom standing points) + reference tracker",
     BL_CITE, BL_NOTE, "leaderboard/predictions/mvbench-mvchm-baseline-bottom-wildtrack.txt", "mvdet", BL_INPUTS),
]
ROOT = "$MVBENCH_DATA/wildtrack"


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    force = "--force" in argv
    os.chdir(Path(__file__).resolve().parents[2])
    os.environ.setdefault("MVBENCH_DATA", os.environ.get("MVBENCH_TEST_DATA", str(Path(__file__).resolve().parents[2] / "tests" / "data")))
    from mvbench.leaderboard.add import leaderboard_add
    from mvbench.datasets.datapaths import expand_data_path
    from mvbench.tracking.eval_files import evaluate_tracks
    from mvbench.tracking.run import track_file

    with tempfile.TemporaryDirectory() as tmp:
        for name, label, cite, note, det, fmt, inputs in RUNS:
            out = f"leaderboard/predictions/{name}-wildtrack.tracks.csv"
            track_file(expand_data_path(det), out, root=expand_data_path(ROOT), format=fmt, force=True)
            # what `mvbench eval --track NAME=OUT --root ROOT --json` writes; `add` makes its paths portable
            doc = evaluate_tracks([f"{name}={out}"], root=expand_data_path(ROOT)).document()
            p = Path(tmp) / f"{name}.json"
            p.write_text(json.dumps(doc, indent=1))
            added, _ = leaderboard_add(p, board="wildtrack-tracking", name=f"{name}-wildtrack-tracking", label=label,
                                       citation=cite, note=note, no_render=True, force=force, inputs=inputs)
            print("added", *added)
    from mvbench.leaderboard.publish import leaderboard_render
    leaderboard_render()


if __name__ == "__main__":
    main()
