"""`mvbench baseline train|predict`: the reference MvCHM baseline (torch is imported on use).

The click layer only parses and prints: every option is a parameter of
``mvbench.baseline.train:baseline_train`` / ``mvbench.baseline.predict:baseline_predict`` with
the same default, and all checks live there. Defaults shown in the help come from the config
table (:data:`mvbench.baseline.config.CONFIGS`).
"""
from __future__ import annotations

import click

from mvbench.baseline.cardboard import DEPTH_MODES
from mvbench.baseline.config import CONFIGS, DEFAULT_CONFIG, REFERENCE_ROWS
from mvbench.baseline.predict import SPLITS
from mvbench.commands import calls
from mvbench.views.standing import METHODS

_D = CONFIGS[DEFAULT_CONFIG]


def ablation_options(f):
    """The ablation flags shared by train and predict (None: the config's / checkpoint's)."""
    noise = _D["noise"]
    for decl, kw in (
        (("--depth",), dict(type=click.Choice(DEPTH_MODES), help="Cardboard depth: rows (the reference: linear "
                                                                  "per row) or plane (exact vertical plane).")),
        (("--sample-rate",), dict(type=float, help=f"Fraction of box pixels made into points (default {_D['sample_rate']}).")),
        (("--height",), dict(help="Head height: box (from the box top, default) or fixed:<metres>, e.g. fixed:1.8.")),
        (("--standing-point", "standing"), dict(type=click.Choice(METHODS), help=(
            f"Standing point: box bottom centre, projected truth, or the learned regressor (default {_D['standing']})."))),
        (("--jitter",), dict(type=float, help=f"Oracle boxes: edge noise sigma in pixels of a {REFERENCE_ROWS}-row image "
                                              f"(default {noise['jitter']:g}; scaled to the images).")),
        (("--miss",), dict(type=float, help=f"Oracle boxes: miss probability (default {noise['miss']:g}).")),
        (("--false",), dict(type=float, help=f"Oracle boxes: false-box probability per true box (default {noise['false']:g}).")),
        (("--boxes",), dict(help="Box source: oracle (annotations + noise, default), classical (background model; needs "
                                 "images) or a 2D detections file (CSV/JSON/COCO).")),
    ):
        f = click.option(*decl, default=None, **kw)(f)
    return f


@click.group(name="baseline")
def baseline_cmd():
    """Train or run the reference MvCHM baseline (cardboard humans + pillar aggregation)."""


@calls("mvbench.baseline.train:baseline_train")
@baseline_cmd.command("train")
@click.argument("root", type=click.Path(file_okay=False))
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Run folder (model.pt, last.pt, log.jsonl).")
@click.option("--config", default=None, type=click.Choice(list(CONFIGS)),
              help=f"Named config (default {DEFAULT_CONFIG}; with --resume the run's own).")
@click.option("--epochs", type=int, default=None, help="Epochs (default: the config's).")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--no-appearance", is_flag=True, default=False, help="Geometry only: no RGB point features (datasets without images).")
@ablation_options
@click.option("--coverage", is_flag=True, default=None,
              help="mvbench extension: give the network the per-cell fraction of cameras that see it.")
@click.option("--cameras", default=None, metavar="LIST",
              help="Train with these cameras only (1-based numbers in the order mvbench info lists them, or names, "
                   "e.g. 2,4,5,6; recorded in the run). Default: every camera.")
@click.option("--lr", type=float, default=None, help="Adam learning rate (default: the config's).")
@click.option("--max-frames", type=int, default=None, help="Train on this many evenly spaced frames (quick runs).")
@click.option("--resume", is_flag=True, default=False, help="Continue from RUN/last.pt.")
@click.option("--force", is_flag=True, default=False, help="Replace an existing run folder's files.")
@click.option("--device", default=None, help="torch device (default: cuda when available, else cpu).")
@click.option("--threads", type=int, default=None, help="torch CPU threads (1 is fastest on a busy machine).")
@click.option("--quiet", is_flag=True, default=False, help="No progress or per-epoch lines on stderr.")
def train_cmd(**options):
    """Train on ROOT's train split (validating on its last 10 %), writing RUN/model.pt. ROOT may be
    a GMVD collection: one model for every rig, trained on its train sequences (by its split files),
    each on its own grid and cameras."""
    import os

    from mvbench.baseline.train import baseline_train
    path = baseline_train(**options)
    if os.environ.get("RANK", "0") == "0":  # under torchrun only rank 0 reports
        click.echo(f"model: {path}")


@calls("mvbench.baseline.predict:baseline_predict")
@baseline_cmd.command("predict")
@click.argument("root", type=click.Path(file_okay=False))
@click.option("--ckpt", required=True, type=click.Path(dir_okay=False), help="RUN/model.pt from `baseline train`.")
@click.option("--split", default="test", show_default=True, type=click.Choice(SPLITS))
@click.option("--out", required=True, type=click.Path(dir_okay=False, allow_dash=True),
              help="Detections: .txt = the field's grid text, .json = mvbench JSON, - = CSV on stdout, "
                   "else CSV in metres.")
@click.option("--threshold", type=float, default=None, help="Heatmap threshold (default: chosen on validation).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the oracle's box noise and sampling.")
@click.option("--cameras", default=None, metavar="LIST",
              help="Predict with these cameras only (numbers or names; default: the run's training cameras). Other "
                   "cameras than training's work unless the model knows its cameras by identity (a warning says what differs).")
@ablation_options
@click.option("--force", is_flag=True, default=False, help="Overwrite OUT.")
@click.option("--device", default=None, help="torch device (default: cpu).")
@click.option("--threads", type=int, default=None, help="torch CPU threads (1 is fastest on a busy machine).")
@click.option("--all-scores", "all_scores", is_flag=True, default=False,
              help="Write every heatmap peak above a low floor with its score (.txt: 'frame gx gy score'), "
                   "for AP and `mvbench eval --threshold-from`.")
def predict_cmd(**options):
    """Detect people in ROOT's SPLIT with a trained baseline; writes an `mvbench eval` file. ROOT may
    be a GMVD collection: each sequence's SPLIT frames (by its split files) in one CSV
    sequence,frame,x,y,score."""
    from mvbench.baseline.predict import baseline_predict
    from mvbench.fileio import is_stdout
    df = baseline_predict(**options)
    a, out = df.attrs, options["out"]
    for note in a.get("notes") or ():
        click.echo(f"warning: {note}", err=True)
    if a.get("trained_on_these_frames"):
        click.echo(f"warning: {a['trained_on_these_frames']} of these frames were used for training", err=True)
    click.echo(f"{len(df)} detections in {a['frames']} frames ({a['frames'] / max(a['seconds'], 1e-9):.1f} frames/s, "
               f"{'score floor' if a.get('all_scores') else 'threshold'} {a['threshold']:.2f}) -> {out}", err=is_stdout(out))


@calls("mvbench.baseline.protocol:baseline_protocol")
@baseline_cmd.command("protocol")
@click.argument("root", type=click.Path(file_okay=False))
@click.option("--ckpt", required=True, type=click.Path(dir_okay=False), help="RUN/model.pt from `baseline train`.")
@click.option("--out", required=True, type=click.Path(file_okay=False),
              help="Folder for protocol.csv, protocol.json, protocol.png and predictions/.")
@click.option("--subset", "subsets", multiple=True, metavar="LIST",
              help="Another camera subset to test (numbers or names, e.g. 2,4,6); repeatable.")
@click.option("--split", default="test", show_default=True, type=click.Choice(["test", "all"]))
@click.option("--threshold", type=float, default=None, help="Heatmap threshold (default: the checkpoint's).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the oracle's box noise and sampling.")
@click.option("--force", is_flag=True, default=False, help="Overwrite the protocol's files in OUT.")
@click.option("--device", default=None, help="torch device (default: cpu).")
@click.option("--threads", type=int, default=None, help="torch CPU threads (1 is fastest on a busy machine).")
@click.option("--quiet", is_flag=True, default=False, help="No per-subset lines on stderr.")
def protocol_cmd(**options):
    """GMVD's varying-camera protocol: predict ROOT's test split with the first k cameras (k = 1..N)
    and GMVD's fixed subsets, each scored against every annotated person (the field's convention)
    and with --gt-visible-in 1 (people no test camera sees ignored). docs/protocols.md."""
    from mvbench.baseline.protocol import baseline_protocol
    doc = baseline_protocol(**options)
    if doc["notes"]:   # one line: every subset but the training cameras' differs from training the same way
        more = f" (and {len(doc['notes']) - 1} more subsets)" if len(doc["notes"]) > 1 else ""
        click.echo(f"note: {doc['notes'][0]}{more}", err=True)
    for s in doc["skipped"]:
        click.echo(f"skipped cameras {s['subset']}: {s['reason']}", err=True)
    click.echo(f"{'cameras':<16} {'MODA all':>9} {'MODA seen':>10} {'ignored':>8}")
    rows = {(r["subset"], r["gt"]): r for r in doc["rows"]}
    for sub in dict.fromkeys(r["subset"] for r in doc["rows"]):
        a, s = rows[(sub, "all")], rows[(sub, "seen")]
        fmt = lambda v: "n/a" if v is None else f"{v:.1f}"  # noqa: E731
        click.echo(f"{sub:<16} {fmt(a['MODA']):>9} {fmt(s['MODA']):>10} {s['n_ignored']:>8}")
    click.echo(f"wrote {options['out']}/protocol.csv, protocol.json, protocol.png")
