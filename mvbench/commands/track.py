"""`mvbench track`: turn a detection file into tracks with the reference BEV tracker."""
from __future__ import annotations

import click

from mvbench.commands import calls


@calls("mvbench.tracking.run:track_file")
@click.command("track", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("detections", type=click.Path())
@click.option("--out", "out", required=True, default=None, type=click.Path(), help="Track file to write ('-' = stdout).")
@click.option("--dataset", default=None, metavar="NAME", help="wildtrack, multiviewx (+ variants): grid and frame rate.")
@click.option("--root", default=None, type=click.Path(), help="Dataset folder: its grid and frame rate (config.json's, else its kind's).")
@click.option("--format", "format", default="auto", show_default=True, help="Detection layout (as mvbench eval).")
@click.option("--out-format", type=click.Choice(["csv", "json", "earlybird", "tracktacular"]), default=None,
              help="Track file format (default: json for .json, else csv frame,id,x,y[,score] in metres).")
@click.option("--fps", type=float, default=None, help="Video frames per second of the frame numbers "
              "(default: the dataset's; Wildtrack 10, MultiviewX 2).")
@click.option("--gate", type=float, default=1.0, show_default=True, help="Association gate, metres.")
@click.option("--min-hits", type=int, default=2, show_default=True, help="Matches before a track is reported.")
@click.option("--max-missed", type=int, default=2, show_default=True, help="Frames a track survives unmatched.")
@click.option("--score-threshold", type=float, default=None, help="Drop detections scored below this.")
@click.option("--force", is_flag=True, default=False, help="Overwrite an existing output file.")
def track_cmd(detections, out, dataset, root, format, out_format, fps, gate, min_hits, max_missed,
              score_threshold, force):
    """Track DETECTIONS (frame, x, y[, score]) on the ground plane and write the tracks."""
    from mvbench.tracking.run import track_file
    s = track_file(detections, out, dataset=dataset, root=root, format=format, out_format=out_format, fps=fps,
                   gate=gate, min_hits=min_hits, max_missed=max_missed, score_threshold=score_threshold,
                   force=force)
    if out != "-":
        click.echo(f"wrote {s['rows']} rows of {s['tracks']} tracks over {s['frames']} frames "
                   f"({s['detections']} detections, {s['settings']['fps']:g} fps) to {s['out']}", err=True)
