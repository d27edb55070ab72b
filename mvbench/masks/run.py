"""`mvbench mask` as a Python function: generate (or import) a mask and write its files."""
from __future__ import annotations

from pathlib import Path

from mvbench.extras import require
from mvbench.masks.generate import DEFAULTS

D = DEFAULTS


def mask(root, methods=(), kind=None, intrinsics=None, calib_from=None, cell=D.cell, min_views=D.min_views, roi=None,
         roi_key=D.roi_key, margin=D.margin, radius=D.radius, min_count=D.min_count, fill_holes=D.fill_holes,
         import_path=None, import_grid=None, import_transpose=False, import_threshold=D.import_threshold,
         use_test_labels=False, compare=None, compare_grid=None, name=None, out=None, dry_run=False,
         preview=True, json_out=None, force=False, command=None, cameras=None):
    """Generate (or import) a mask, write ``<out>.mask.json`` + ``.npy`` + preview ``.png`` and
    return the MaskResult. ``out`` defaults to ``annotations/<dataset>[-<name>].mask.json``
    under the current folder; ``dry_run`` only reports. ``json_out``: the report as JSON ('-':
    the caller prints it). ``command`` is recorded in the file (the CLI passes the exact command
    line). ``cameras`` (coverage): only those cameras' coverage ('1,3,5,7' or names), recorded in
    the file. Every option is checked here, so a Python caller gets the CLI's errors."""
    from mvbench.datasets import load_dataset
    from mvbench.datasets.kinds import get_kind
    from mvbench.fileio import check_outputs, is_stdout, write_json
    from mvbench.masks.maskfile import mask_files
    from mvbench.masks.generate import check_methods, generate_mask, output_grid
    methods = check_methods((methods,) if isinstance(methods, str) else methods)
    ds = load_dataset(root, kind=kind, intrinsics=intrinsics)
    if calib_from is not None:
        from mvbench.datasets.layout import load_cameras_from
        ds.cameras = load_cameras_from(calib_from, ds, intrinsics)
    dataset = get_kind(ds.kind).base
    if methods != ["import"]:
        output_grid(ds.grid, cell)             # a bad --cell is refused before any file is looked at
    stem = _default_stem(ds, dataset)
    if cameras is not None:                      # a subset's mask never takes the rig's default name
        from mvbench.datasets.cameras import parse_camera_list
        stem += "-cameras" + "-".join(str(i + 1) for i in parse_camera_list(cameras, [c.name for c in ds.cameras]))
    out, npy, png = _output_paths(out, name, stem)
    outputs = {} if dry_run else {"--out": out, "--out (its array)": npy, "--out (its preview)": png if preview else None}
    check_outputs({**outputs, "--json": json_out},
                  {"ROOT": root, "--calib-from": calib_from, "--roi": roi, "--import": mask_files(import_path),
                   "--compare": mask_files(compare)}, force)
    if preview and not dry_run:
        require("mvbench mask (its preview PNG)", "matplotlib", instead="--no-preview")
    from mvbench.datasets.datapaths import portable_command, portable_path
    if command is None:
        command = f"python: mvbench.masks.run.mask(root={portable_path(root)!r}, methods={list(methods)!r}, ...)"
    else:
        command = portable_command(command)      # paths under $MVBENCH_DATA as $MVBENCH_DATA/...
    res = generate_mask(ds, methods, cell=cell, min_views=min_views, roi=roi, roi_key=roi_key, margin=margin,
                        radius=radius, min_count=min_count, fill_holes=fill_holes, import_path=import_path,
                        import_grid=import_grid, import_transpose=import_transpose,
                        import_threshold=import_threshold, use_test_labels=use_test_labels, compare=compare,
                        compare_grid=compare_grid, command=command, dataset_name=dataset, cameras=cameras)
    if calib_from is not None:
        res.mask.meta["parameters"]["calib_from"] = str(calib_from)
    res.report["files"] = None
    if not dry_run:
        res.report["files"] = _write_files(res, out, npy, png, dataset, preview, use_test_labels, force)
    if json_out and not is_stdout(json_out):
        write_json(json_out, res.report, force)
    return res


def _default_stem(ds, dataset: str) -> str:
    """The default file stem: the kind ('multiviewx') on the kind's own grid; on a grid of its own
    (config.json, synth marker) the kind and the folder ('multiviewx-seq1'), so that a rig's mask
    never takes the name of the released set's default mask (``--mask default``)."""
    from mvbench.datasets.kinds import get_kind
    std = get_kind(ds.kind).grid.to_dict() | {"name": ""}
    if ds.grid.to_dict() | {"name": ""} == std:
        return dataset
    return f"{dataset}-{Path(ds.root).resolve().name}"


def _output_paths(out, name, dataset: str) -> tuple[Path, Path, Path]:
    """(<stem>.mask.json, <stem>.npy, <stem>.png); by default annotations/<dataset>[-<name>]."""
    from mvbench.errors import UsageError
    if out is not None and name is not None:
        raise UsageError("--name and --out exclude each other",
                         hint=f"--name N writes annotations/{dataset}-N.mask.json; --out names the file itself")
    if out is None:
        out = Path("annotations") / f"{dataset}{'-' + name if name else ''}.mask.json"
    out = Path(out)
    if not out.name.endswith(".mask.json"):
        raise UsageError("mask files are named <name>.mask.json", out)
    stem = out.name[: -len(".mask.json")]
    return out, out.with_name(stem + ".npy"), out.with_name(stem + ".png")


def _write_files(res, out: Path, npy: Path, png: Path, dataset: str, preview: bool, use_test_labels: bool,
                 force: bool) -> dict:
    from mvbench.masks.maskfile import save_mask
    save_mask(out, res.mask, force)
    files = {"mask": str(out), "array": str(npy)}
    if preview:
        from mvbench.masks.preview import mask_preview
        r = res.report
        title = (f"{dataset}: {' & '.join(r['methods'])}\n{100 * r['mask']['area_fraction']:.1f} % of the area kept, "
                 f"train GT inside {100 * r['mask']['train']['fraction_inside']:.1f} %")
        mask_preview(res.mask.array, res.mask.grid, png, res.train_xy,
                     res.test_xy if use_test_labels else None, res.compare, title, force)
        files["preview"] = str(png)
    return files
