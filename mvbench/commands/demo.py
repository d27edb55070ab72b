"""`mvbench demo [--out DIR]`: synthetic set -> predictions -> mvbench eval -> BEV plot and overlay."""
from __future__ import annotations

import click

from mvbench.commands import calls


@calls("mvbench.demo.pipeline:demo")
@click.command("demo")
@click.option("--out", default="mvbench-demo", show_default=True, type=click.Path(file_okay=False),
              help="Folder for the cached synthetic set (data/), predictions, scores and pictures.")
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the box noise and the bootstrap.")
@click.option("--bootstrap", default=1000, show_default=True, type=int, help="Bootstrap resamples for the CIs.")
@click.option("--method", "methods", multiple=True, metavar="NAME",
              help="Predictor(s) to run: mvchm-baseline, geometric-baseline, box-clusters (repeatable; "
                   "default: mvchm-baseline and geometric-baseline, the latter alone without torch).")
@click.option("--force", is_flag=True, default=False,
              help="Replace OUT if an earlier mvbench demo made it (its synthetic set and model are reused).")
def demo_cmd(out, seed, bootstrap, methods, force):
    """Run the whole pipeline on a built-in synthetic demo, no download needed.

    Generates (once; cached in OUT/data) a 100-frame Wildtrack-like synthetic set, trains the
    reference MvCHM baseline on its train split (small CPU config, cached in OUT/mvchm-demo-run),
    predicts the test split with it and with the geometric baseline (noisy annotated boxes ->
    ground-plane votes of every view -> peaks), scores both as `mvbench eval` does (MODA, MODP,
    precision, recall with bootstrap confidence intervals, paired comparison), and writes a
    bird's-eye-view plot and a per-view overlay of one test frame. Prints where everything went.
    """
    from mvbench.demo.pipeline import demo
    demo(out, methods=methods, seed=seed, bootstrap=bootstrap, echo=click.echo, force=force)


demo_cmd.name = "demo"
