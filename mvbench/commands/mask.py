"""`mvbench mask ROOT --method coverage|margin|density|import [...] [--out FILE] [--force]`."""
from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

import click

from mvbench.commands import calls, options
from mvbench.datasets.kinds import kind_names
from mvbench.masks.generate import DEFAULTS as D
from mvbench.masks.run import mask  # noqa: F401  (the API; also importable from here)


def _command_line(ctx) -> str:
    """The command as typed (from sys.argv) when run as `mvbench`, else rebuilt from the options
    that differ from their defaults (e.g. under click's test runner)."""
    if sys.argv and Path(sys.argv[0]).name in ("mvbench", "__main__.py") and "mask" in sys.argv[1:]:
        return "mvbench " + shlex.join(sys.argv[1:])
    words = ["mvbench", "mask", str(ctx.params["root"])]
    for p in ctx.command.params:
        if not isinstance(p, click.Option):
            continue
        v = ctx.params.get(p.name)
        if p.name == "methods":
            words += [f"--method={m}" for m in v]
        elif p.is_flag and not p.secondary_opts:
            if v:
                words.append(p.opts[0])
        elif p.secondary_opts:
            if v != p.default:
                words.append(p.opts[0] if v else p.secondary_opts[0])
        elif v is not None and v != p.default:
            words.append(f"{p.opts[0]}={v}")
    return shlex.join(words)


_OPTIONS = (
    click.argument("root", type=click.Path()),
    click.option("--method", "methods", multiple=True, required=True, default=(),
                 metavar="coverage|margin|density|import",
                 help="Mask method; repeat (or comma-separate) to intersect several."),
    click.option("--kind", type=click.Choice(kind_names()), default=None,
                 help="Dataset kind (default: detected from the layout)."),
    click.option("--intrinsics", default=None, metavar="FOLDER", help="Intrinsics folder under calibrations/."),
    click.option("--calib-from", type=click.Path(), default=None, metavar="DIR",
                 help="coverage: use the calibrations of DIR (a dataset folder or its calibrations/)."),
    click.option("--cell", type=float, default=D.cell, show_default=True, help="Mask cell size in metres."),
    click.option("--min-views", type=int, default=D.min_views, show_default=True, help="coverage: cameras that must see a cell."),
    click.option("--cameras", default=None, metavar="LIST",
                 help="coverage: only these cameras (1-based numbers in the order mvbench info lists them, or names; "
                      "recorded in the file)."),
    click.option("--roi", type=click.Path(), default=None, metavar="FILE",
                 help="coverage: per-view image ROI polygons (MVAug/MVFlow SceneSetConfig JSON)."),
    click.option("--roi-key", default=D.roi_key, show_default=True,
                 help="coverage: which polygon list of the ROI file to use."),
    click.option("--margin", type=float, default=D.margin, show_default=True, help="margin: erode the area by this many metres."),
    click.option("--radius", type=float, default=D.radius, show_default=True,
                 help="density: metres around annotated positions."),
    click.option("--min-count", type=int, default=D.min_count, show_default=True,
                 help="density: positions needed within --radius of a cell."),
    click.option("--fill-holes/--no-fill-holes", default=D.fill_holes, show_default=True, help="density: fill enclosed holes."),
    click.option("--import", "import_path", type=click.Path(), default=None, metavar="FILE",
                 help="import: a .npy array (with --import-grid) or a .mask.json."),
    click.option("--import-grid", default=None, metavar="SPEC",
                 help="import: the array's grid: mvchm-wildtrack, wildtrack, wildtrack-10cm, 'x0,y0,cell,nx,ny' or JSON."),
    click.option("--import-transpose", is_flag=True, default=False, help="import: the array is indexed [gy, gx]."),
    click.option("--import-threshold", type=float, default=D.import_threshold, show_default=True, help="import: values >= this are kept."),
    click.option("--use-test-labels", is_flag=True, default=False, help="density: also use TEST labels (recorded in the file)."),
    click.option("--compare", type=click.Path(), default=None, metavar="FILE",
                 help="Report IoU and GT statistics against another mask (.mask.json or .npy with --compare-grid)."),
    click.option("--compare-grid", default=None, metavar="SPEC", help="Grid of a bare .npy --compare mask."),
    click.option("--name", default=None, help="Output annotations/<dataset>-<name>.mask.json."),
    click.option("--out", type=click.Path(), default=None, metavar="FILE", help="Output <name>.mask.json (the .npy and .png go beside it)."),
    click.option("--dry-run", is_flag=True, default=False, help="Report only; write no mask."),
    click.option("--preview/--no-preview", default=True, show_default=True, help="Write the preview PNG."),
    click.option("--json", "json_out", default=None, metavar="OUT", help="Write the report as JSON to OUT ('-': stdout)."),
    click.option("--force", is_flag=True, default=False, help="Overwrite existing files."),
)


@calls("mvbench.masks.run:mask", cli_only=())
@click.command("mask")
@options(*_OPTIONS)
def mask_cmd(root, methods, kind, intrinsics, calib_from, cell, min_views, cameras, roi, roi_key, margin, radius, min_count,
             fill_holes, import_path, import_grid, import_transpose, import_threshold, use_test_labels, compare,
             compare_grid, name, out, dry_run, preview, json_out, force):
    """Generate, import or compare a ground-plane evaluation mask; several methods intersect.

    Test labels are never used to make a mask unless --use-test-labels; the report's test
    statistics only describe it. The file records the method, parameters, the exact command
    and the inputs' SHA-256."""
    res = mask(root=root, methods=methods, kind=kind, intrinsics=intrinsics, calib_from=calib_from, cell=cell,
               min_views=min_views, cameras=cameras, roi=roi, roi_key=roi_key, margin=margin, radius=radius, min_count=min_count,
               fill_holes=fill_holes, import_path=import_path, import_grid=import_grid,
               import_transpose=import_transpose, import_threshold=import_threshold, use_test_labels=use_test_labels,
               compare=compare, compare_grid=compare_grid, name=name, out=out, dry_run=dry_run, preview=preview,
               json_out=json_out, force=force, command=_command_line(click.get_current_context()))
    if json_out == "-":
        click.echo(json.dumps(res.report, indent=2, sort_keys=True))
        return
    click.echo(res.text())
    if res.report.get("files"):
        click.echo("wrote     " + ", ".join(res.report["files"].values()))


mask_cmd.name = "mask"
