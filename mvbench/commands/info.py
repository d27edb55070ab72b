"""`mvbench info ROOT [--json]`."""
from __future__ import annotations

import json

import click

from mvbench.commands import calls
from mvbench.datasets.info import info  # noqa: F401  (the API; also importable from here)
from mvbench.datasets.kinds import kind_names


def _text(s: dict) -> str:
    g = s["grid"]
    o = s["outside"]
    plus = f" ({o['frames']} of {o['of_frames']} frames)" if o else ""
    lines = [f"dataset   {s['root']}", f"kind      {s['kind']}{plus}" + ("  (mvbench synthetic)" if s["synthetic"] else ""),
             f"grid      {g['shape'][0]} x {g['shape'][1]} cells of {g['cell'] * 100:g} cm from "
             f"({g['origin'][0]:g}, {g['origin'][1]:g}) m; area {g['area_m'][0]:g} x {g['area_m'][1]:g} m",
             f"frames    {s['frames']['count']} ({s['frames']['first']}..{s['frames']['last']}); "
             f"train {s['frames']['train']}, test {s['frames']['test']}"
             + (f" ({s['frames']['test_range'][0]}..{s['frames']['test_range'][1]})" if s['frames']['test_range'] else ""),
             f"people    {s['people']['total']} (per frame mean {s['people']['per_frame_mean']}, max {s['people']['per_frame_max']})"]
    c = s.get("config")
    if c:
        lines.append(f"config    {c['path']}: grid_shape {c['grid_shape']} read as {g['shape'][0]} x {g['shape'][1]} "
                     f"({c['position_id']})"
                     + "".join(f"; {k} {c[k]}" for k in ("num_cam", "num_frames") if c[k] is not None)
                     + (f"; images {c['image_size'][0]}x{c['image_size'][1]}" if c["image_size"] else "")
                     + (f"; frame_rate {c['frame_rate']:g} fps" if c.get("frame_rate") else "")
                     + (f"; Dataset {c['dataset']!r}" if c["dataset"] else ""))
        lines.append(f"          unit {c['unit']}: {c['unit_rule']}; cameras at "
                     f"{c['camera_distance_diagonals']:g} area diagonals from the area's centre")
    lines.append(f"outside   {o['person_frames']} people summed over the {o['frames']} frames with an outside file"
                 + ("" if o["complete"] else f"; the other {o['of_frames'] - o['frames']} frames are not annotated outside")
                 if o else "outside   none")
    b = s.get("boxes")
    if b and b["inside"] is not None:
        lines.append(f"boxes     {100 * b['inside']:.1f} % of {b['sampled']} annotated people's ground points project "
                     f"into their boxes (first {b['frames']} frames, boxes grown by {100 * b['margin']:g} %)")
    im = s["images"]
    lines.append("images    " + (f"present, per view {im['per_view']}" + (f", image = frame {im['frame_offset']:+d}" if im['frame_offset'] else "")
                                 if im["present"] else "none"))
    lines.append("cameras")
    for c in s["cameras"]:
        lines.append(f"  {c['name']:<8} {c['resolution'][0]}x{c['resolution'][1]}  centre "
                     f"({c['centre_m'][0]:.2f}, {c['centre_m'][1]:.2f}) m, height {c['height_m']:.2f} m"
                     + ("  distortion" if c["distortion"] else "") + ("  (released with negative depth sign)" if c["depth_sign"] < 0 else ""))
    if s.get("subset"):
        lines += _subset_text(s["subset"])
    return "\n".join(lines)


def _subset_text(u: dict) -> list[str]:
    a, p = u["area"], u["people"]
    counts = "  ".join(f"{k}: {n}" for k, n in enumerate(p["by_count"]))
    return [f"subset    cameras {', '.join(map(str, u['numbers']))} ({', '.join(u['cameras'])}) of {u['of']}",
            f"  area    seen by >= 1: {100 * a['seen_by_1']:.1f} %, >= 2: {100 * a['seen_by_2']:.1f} % "
            f"(ground points every {a['step_m'] * 100:g} cm)",
            f"  people  seen by >= 1: {100 * p['seen_by_1']:.1f} %, >= 2: {100 * p['seen_by_2']:.1f} % of {p['total']} "
            f"(all frames); cameras per person mean {p['mean_cameras']}",
            f"  people by cameras seeing them  {counts}"]


def _collection_text(s: dict) -> str:
    seqs = {q["name"]: q for q in s["sequences"]}
    n_cfg = sum(cf["name"] is not None for sc in s["scenes"] for cf in sc["configs"])
    lines = [f"collection  {s['root']}", "split files " + ", ".join(s["split_files"]),
             f"scenes      {len(s['scenes'])}; configs {n_cfg}; sequences {len(seqs)}",
             f"frames      train {s['frames']['train']}, test {s['frames']['test']}"]
    for sc in s["scenes"]:
        lines.append(f"scene {sc['name']}")
        for cf in sc["configs"]:
            indent = "  "
            if cf["name"] is not None:
                lines.append(f"  {cf['name']}")
                indent = "    "
            for name in cf["sequences"]:
                q = seqs[name]
                lines.append(f"{indent}{name:<32} cameras {q['cameras']}  num_frames {q['num_frames']}  "
                             f"train {q['frames']['train']}  test {q['frames']['test']}")
                if q.get("subset"):
                    u = q["subset"]
                    lines.append(f"{indent}  subset {', '.join(u['cameras'])}: area seen by >=1 "
                                 f"{100 * u['area']['seen_by_1']:.1f} %, people seen by >=1 "
                                 f"{100 * u['people']['seen_by_1']:.1f} %, >=2 {100 * u['people']['seen_by_2']:.1f} %")
    return "\n".join(lines)


@calls("mvbench.datasets.info:info", cli_only=("as_json",))
@click.command("info")
@click.argument("root", type=click.Path())
@click.option("--kind", type=click.Choice(kind_names()), default=None,
              help="Dataset kind (default: detected from the layout).")
@click.option("--split-file", "split_files", multiple=True, type=click.Path(),
              help="A GMVD split file (rows split, path, train_ratio, sample_require; paths relative to ROOT); "
                   "repeatable. Default for a collection: ROOT/train_datapath.csv and ROOT/test_datapath.csv.")
@click.option("--cameras", default=None, metavar="LIST",
              help="Describe what these cameras see (1-based numbers in the order listed, or names, e.g. 1,3,5,7): "
                   "the area and the annotated people seen by >= 1 and >= 2 of them.")
@click.option("--json", "as_json", is_flag=True, default=False, help="Print JSON instead of text.")
def info_cmd(root, kind, split_files, cameras, as_json):
    """Describe a dataset folder (kind, cameras, grid and area in metres, frames, splits, people) or a
    GMVD collection (scenes, configs, sequences, cameras, frames per split)."""
    s = info(root=root, kind=kind, split_files=list(split_files) or None, cameras=cameras)
    for w in s.get("warnings", ()):
        click.echo(f"mvbench: warning: {w}", err=True)
    click.echo(json.dumps(s, indent=2) if as_json else (_collection_text(s) if s.get("collection") else _text(s)))


info_cmd.name = "info"
