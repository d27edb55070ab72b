"""`mvbench eval PRED...`: thin CLI over :func:`mvbench.evaluation.run.evaluate_files`.

The click function only parses, builds the options and outputs (:mod:`mvbench.evaluation.options`;
with ``--track`` :mod:`mvbench.tracking.options`), calls and prints; every check, the recorded
command line and the output files live in the API. Only click (and the light format table) is imported at module level
so that ``mvbench eval --help`` stays fast.
"""
from __future__ import annotations

import click

from mvbench.commands import calls
from mvbench.evaluation.files.layouts import presets_help


#: The options of ``mvbench eval``, in --help order: their names are the fields of EvalOptions,
#: TrackOptions and Outputs (mvbench.evaluation.options; tests/test_api_is_cli.py compares them).
OPTIONS = [
    click.argument("preds", nargs=-1, required=True, metavar="PRED..."),
    click.option("--dataset", default=None, metavar="NAME", help="wildtrack, multiviewx (+ variants): finds the data at --root, "
                  "$MVBENCH_DATA/<name> or ./data/<name>; with --gt only its grid and split are used."),
    click.option("--root", default=None, type=click.Path(), help="Dataset folder (its annotations are the GT unless --gt)."),
    click.option("--gt", default=None, type=click.Path(), help="Field-style gt.txt instead of the annotations (alone: 2.5 cm "
                  "cells, every frame of the file scored)."),
    click.option("--gt-format", default="mvdet", show_default=True, help="Layout of --gt (a --format name)."),
    click.option("--split", type=click.Choice(["train", "test", "all"]), default=None,
                  help="Frames scored in strict mode (default test)."),
    click.option("--format", "format", default="auto", show_default=True,
                  help="Prediction layout: " + presets_help(brief=True) + "."),
    click.option("--axes", type=click.Choice(["xy", "yx"]), default=None, help="Column order of the coordinates (yx = swapped)."),
    click.option("--unit", default=None, help="grid (dataset's 2.5 cm cells), cm, m, or cell=<metres>."),
    click.option("--frames", "frames", type=click.Choice(["as-is", "split-index", "split-offset"]), default=None,
                  help="Frame numbers as written, 0-based indices into the split, or offsets from its first frame."),
    click.option("--origin", default=None, metavar="X,Y", help="World metres of cell (0, 0) for cell units."),
    click.option("--compat", type=click.Choice(["strict", "pyeval", "matlab", "motmetrics"]), default="strict",
                  show_default=True, help="strict: mvbench's definition; pyeval / matlab: exact MVDet Python / MATLAB "
                  "evaluators; motmetrics (--track): EarlyBird's / TrackTacular's mot_bev.py."),
    click.option("--radius", type=float, default=None, help="Match distance in metres [default: 0.5; 1.0 with --track]."),
    click.option("--mask", is_flag=False, flag_value="default", default=None, metavar="[default|FILE]",
                  help="Score inside a mask: alone = annotations/<dataset>.mask.json; or a .mask.json / .npy file."),
    click.option("--mask-grid", default=None, help="Grid of a bare .npy mask: mvchm-wildtrack (MvCHM n_mask.npy), "
                  "'x0,y0,cell,nx,ny' or JSON."),
    click.option("--mask-mode", type=click.Choice(["both", "pred-only", "ignore"]), default="both", show_default=True,
                  help="both: drop GT and predictions outside; pred-only: predictions only (MvCHM code); "
                  "ignore: GT outside is don't-care."),
    click.option("--ci", type=float, default=95.0, show_default=True, help="Confidence level (percent)."),
    click.option("--bootstrap", type=int, default=1000, show_default=True, help="Frame-bootstrap resamples (0 = none; at most 1 000 000)."),
    click.option("--block", type=int, default=None, help="Moving-block length in frames for the bootstrap "
                  "[default: 1; with --track the tracking statistics' own]."),
    click.option("--seed", type=int, default=0, show_default=True, help="Bootstrap seed (0 .. 2^32 - 1)."),
    click.option("--per-frame", "per_frame", default=None, type=click.Path(), help="Write per-frame counts (CSV; - = stdout)."),
    click.option("--json", "json_out", default=None, type=click.Path(), help="Write the full result (JSON, see docs/eval.md; - = stdout)."),
    click.option("--csv", "csv_out", default=None, type=click.Path(), help="Write one row per method (CSV; - = stdout)."),
    click.option("--plot", default=None, type=click.Path(), help="Write a BEV plot of one frame (PNG; needs matplotlib)."),
    click.option("--plot-frame", type=int, default=None, help="Frame for --plot (default: first scored)."),
    click.option("--sweep", default=None, metavar="START:STOP:STEP", help="Also score at these radii (metres)."),
    click.option("--allow-extra-frames", is_flag=True, default=False, help="Strict: drop predictions outside the split with a "
                  "warning instead of failing. No effect with pyeval/matlab: they score frames without GT as "
                  "the reference does (with a warning)."),
    click.option("--no-check", "no_check", is_flag=True, default=False, help="Skip the swapped-axes / wrong-unit / outside-area checks."),
    click.option("--force", is_flag=True, default=False, help="Overwrite existing output files."),
    click.option("--quiet", "-q", is_flag=True, default=False, help="No table on stdout."),
    click.option("--per-sequence", "per_sequence", is_flag=True, default=False,
                  help="With --root COLLECTION: one table row per method and sequence (docs/eval.md \"Collections\"; "
                  "with --track docs/tracking.md)."),
    click.option("--track", is_flag=True, default=False, help="PRED are track files (frame,id,x,y; EarlyBird / "
                  "TrackTacular text): MOTA, IDF1, HOTA ... ranked by IDF1 (docs/tracking.md)."),
    click.option("--score-column", "score_column", type=int, default=None, metavar="N",
                  help="Column N (1 = first) of a whitespace text file is the score, e.g. 4 for 'frame gx gy score' "
                  "(CSV/JSON: their 'score'). Scored files also get AP, mAP and the threshold curve (docs/scored.md)."),
    click.option("--threshold", type=float, default=None, help="Score scored files at this fixed score threshold."),
    click.option("--threshold-from", "threshold_from", multiple=True, metavar="[NAME=]VAL_PRED",
                  help="Choose the threshold with the best MODA of this prediction file on the validation frames."),
    click.option("--val-frames", "val_frames", default=None, metavar="FRAMES",
                  help="Validation frames of --threshold-from: 'A,B,...' or 'START:STOP' (default: the last 10 % of "
                  "the train split)."),
    click.option("--plot-curves", "plot_curves", default=None, type=click.Path(),
                  help="Write MODA-vs-threshold and precision-recall of the scored methods (PNG)."),
    click.option("--cameras", default=None, metavar="LIST",
                  help="Cameras for --gt-visible-in / --by-views: 1-based numbers in the order mvbench info lists "
                  "them, or names, e.g. 1,3,5,7 (docs/eval.md, 'Which cameras see a person')."),
    click.option("--gt-visible-in", "gt_visible_in", type=int, default=None, metavar="K",
                  help="Ignore GT people with a box in fewer than K of the cameras: a prediction matched to one "
                  "counts neither way (default: no restriction, the field's convention)."),
    click.option("--by-views", "by_views", is_flag=True, default=False,
                  help="Recall by the number of cameras that see each person, precision by the cameras covering "
                  "each prediction (terminal, JSON by_views)."),
    click.option("--plot-views", "plot_views", default=None, type=click.Path(),
                  help="With --by-views: a bar chart of recall by cameras seeing the person (PNG)."),
    click.option("--nuscenes-unit", "nuscenes_unit", type=click.Choice(["m", "cm", "cells"]), default="m",
                  show_default=True, help="Unit of the nuScenes AP thresholds 0.5, 1, 2, 4 of scored files: cm "
                  "reproduces EarlyBird's Wildtrack mAP_3D (docs/scored.md)."),
]


def _options(f):
    for o in reversed(OPTIONS):
        f = o(f)
    return f


@calls("mvbench.evaluation.run:evaluate_files", cli_only=("quiet", "track", "per_sequence"),
       options=("mvbench.evaluation.options:EvalOptions", "mvbench.evaluation.options:Outputs",
                "mvbench.tracking.options:TrackOptions"))
@click.command("eval", context_settings={"help_option_names": ["-h", "--help"]})
@_options
def eval_cmd(preds, quiet, track, per_sequence, **parsed):
    """Score prediction files (or folders with one file per method) against ground truth.

    PRED is a file, a folder (one file per method) or NAME=PATH; PATH@FORMAT reads that file
    (or folder) with its own --format. Prints MODA, MODP, precision and recall (percent) with
    bootstrap CIs, one row per method sorted by MODA; with --track, track files and MOTA, IDF1,
    HOTA ... (radius 1.0 m), sorted by IDF1. Examples:

    \b
      mvbench eval preds/ --dataset wildtrack --mask
      mvbench eval det.txt --gt gt.txt --dataset wildtrack --compat matlab --json out.json
      mvbench eval MVDet=test-demo.txt MvCHM=all_res.txt@mvchm --root data/Wildtrack
      mvbench eval all_res.txt --format mvchm --dataset wildtrack --mask n_mask.npy --mask-grid mvchm-wildtrack
      mvbench eval mota_pred.txt --track --gt mota_gt.txt --dataset wildtrack --compat motmetrics
    """
    from mvbench.fileio import is_stdout

    if track:                                 # the tracking layer sits above evaluation: dispatch here
        from mvbench.tracking import eval_files as api, eval_report as rep
        from mvbench.tracking.options import track_arguments as arguments
        evaluate = api.evaluate_tracks
    else:
        from mvbench.evaluation import report as rep
        from mvbench.evaluation.options import eval_arguments as arguments
        from mvbench.evaluation.run import evaluate_files as evaluate
    options, outputs = arguments(None, None, parsed)
    result = evaluate(preds, options, outputs, warn=lambda msg: click.echo(f"mvbench: warning: {msg}", err=True))
    if not quiet and not any(is_stdout(p) for p in (outputs.json_out, outputs.csv_out, outputs.per_frame)):
        click.echo(rep.table(result, **({"per_sequence": True} if per_sequence else {})))
        # (an output on stdout is not mixed with the table)
