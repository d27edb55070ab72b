"""`mvbench synth OUT [--rig wildtrack|multiviewx|ring:N] [--frames 40] [--people 20] [--outside 10]
[--scale 0.25] [--seed 0] [--image-format jpg|png] [--boxes full|visible] [--density uniform|wildtrack|multiviewx|FILE]
[--layout dataset|gmvd] [--scenes 3] [--force]`."""
from __future__ import annotations

import inspect

import click

from mvbench.commands import calls
from mvbench.synth.scene import synth

#: the defaults are synth's own (written once, in its signature)
D = {k: p.default for k, p in inspect.signature(synth).parameters.items()}
HELP_CAMERAS = ("Render only these cameras of the rig (1-based numbers or names, e.g. 1,3,5,7): the same scene, "
                "the views renumbered 1..k in the rig's order; the marker records which. Not with --layout gmvd.")
HELP = {
    "rig": "Camera layout: wildtrack (7 cameras, Wildtrack layout; the default), multiviewx (6 low wide cameras, "
           "MultiviewX layout) or ring:N (N cameras on a ring, MultiviewX layout). Not with --layout gmvd (every "
           "scene has its own seeded rigs).",
    "density": "Where people walk: uniform, wildtrack or multiviewx (occupancy of that dataset's train annotations, "
               "annotations/<name>.density.json) or a .density.json FILE. Default: the rig's dataset's (ring:N: "
               "uniform). Not with --layout gmvd.",
    "layout": "dataset: one dataset folder in the rig's layout. gmvd: a GMVD-like collection, "
              "DATASETS/scene<k>/config<c>/seq<s>/ (MultiviewX layout with config.json; per scene its own grid and "
              "1-2 camera configurations of 3-8 cameras, 1-2 sequences each) and train_datapath.csv / "
              "test_datapath.csv holding the last scene out for test.",
}


@calls("mvbench.synth.scene:synth", cli_only=("quiet",))
@click.command("synth")
@click.argument("out", type=click.Path(file_okay=False))
@click.option("--rig", default=D["rig"], help=HELP["rig"])
@click.option("--frames", default=D["frames"], show_default=True, type=int, help="Annotated frames (0.5 s apart).")
@click.option("--people", default=D["people"], show_default=True, type=int,
              help="People inside the detection area (at most what fits 0.75 m apart; the error says how many).")
@click.option("--outside", default=D["outside"], show_default=True, type=int, help="People standing or walking outside it.")
@click.option("--scale", default=D["scale"], show_default=True, type=float,
              help="Image size as a fraction of 1920 x 1080 (0.25 -> 480 x 270); the calibration matches.")
@click.option("--seed", default=D["seed"], show_default=True, type=int, help="Seed of every random choice (>= 0).")
@click.option("--image-format", type=click.Choice(["jpg", "png"]), default=D["image_format"],
              help="Image files (default: the real dataset's: png for wildtrack, jpg otherwise).")
@click.option("--boxes", type=click.Choice(["full", "visible"]), default=D["boxes"], show_default=True,
              help="Annotated box: the whole silhouette inside the image, or only its unoccluded pixels.")
@click.option("--density", default=D["density"], help=HELP["density"])
@click.option("--layout", type=click.Choice(["dataset", "gmvd"]), default=D["layout"], show_default=True,
              help=HELP["layout"])
@click.option("--scenes", default=D["scenes"], type=int, help="Scenes of a --layout gmvd collection (2..20; default 3).")
@click.option("--cameras", default=D["cameras"], metavar="LIST", help=HELP_CAMERAS)
@click.option("--force", is_flag=True, default=D["force"], help="Replace an earlier synthetic set in OUT.")
@click.option("--quiet", "-q", is_flag=True, help="Print only the summary line.")
def synth_cmd(out, quiet, **options):
    """Write a seeded synthetic multiview dataset to OUT in the real on-disk layout.

    Images, OpenCV XML calibrations, annotations_positions/ (positionIDs, boxes per view, -1 when
    not visible), annotations_positions_outside/ (Wildtrack+ _all.json in cm or MultiviewX+
    _outside.json in m, as MvCHM's loaders read them), truth/ (exact standing points, occlusion,
    heights, ids), mvbench_synth.json. Same arguments and seed give byte-identical files. The
    last 10 % of frames are the test split. OUT appears only when complete.

    With --layout gmvd, OUT is a GMVD-like collection of such folders (one per sequence, each
    with its config.json) and GMVD's split files; --frames, --people, --outside, --boxes apply
    to every sequence (see docs/synth.md).
    """
    def progress(done, total, name):
        if not quiet:
            click.echo(f"  rendered view {done}/{total} ({name})", err=True)

    click.echo(synth(out, progress=progress, **options).summary_line())


synth_cmd.name = "synth"
