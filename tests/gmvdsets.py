"""GMVD-like folders built from copies of the test data, and mvbench run in process (shared by the
config.json, collection and custom-rig tests): ``copy_set`` (a test set with a config.json),
``custom_rig`` (the same people on another grid, optionally fewer cameras), ``rig_collection``
(a collection whose sequences have different rigs)."""
from __future__ import annotations

import contextlib
import io
import json
import shutil

import numpy as np

from conftest import need_data
from mvbench.cli import main

#: the numbers of GMVD's configurations/{wildtrack,multiviewx}/config.json (cm and metres)
WILDTRACK_CONFIG = {"Dataset": "Wildtrack", "num_cam": 7, "num_frames": 2000, "img_shape": [1080, 1920],
                    "grid_shape": [480, 1440], "grid_cell": 2.5, "origin": [-300, -900], "region_size": [12, 36]}
MULTIVIEWX_CONFIG = {"Dataset": "MultiviewX", "num_cam": 6, "num_frames": 400, "img_shape": [1080, 1920],
                     "grid_shape": [640, 1000], "grid_cell": 0.025, "origin": [0, 0], "region_size": [16, 25]}


def copy_set(tmp_path, name, config=None, dst_name=None):
    """calibrations/ and annotations_positions/ of a test set, copied to tmp_path/(dst_name or name)
    (dst_name may hold folders); ``config`` written as config.json (a dict as JSON, a str as is)."""
    src = need_data(name)
    dst = tmp_path / (dst_name or name)
    for sub in ("calibrations", "annotations_positions"):
        shutil.copytree(src / sub, dst / sub)
    if config is not None:
        (dst / "config.json").write_text(config if isinstance(config, str) else json.dumps(config))
    return dst


def cli(*args):
    """(exit status, stdout, stderr) of ``mvbench ARGS`` in process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main([str(a) for a in args])
            code = 0
        except SystemExit as e:
            code = e.code
    return code, out.getvalue(), err.getvalue()


#: a custom rig on the MultiviewX test data: a 30 x 20 m grid of 2.5 cm from (-2, -3) m (GMVD's order:
#: grid_shape [R, C], x = pos % C), so every positionID changes and the world positions do not
CUSTOM_RIG = {"Dataset": "custom rig", "num_frames": 400, "img_shape": [1080, 1920],
              "grid_shape": [800, 1200], "grid_cell": 0.025, "origin": [-2, -3]}


def custom_rig(tmp_path, name="multiviewx", config=CUSTOM_RIG, cameras=None, dst_name="rig", images=False):
    """A copy of test set ``name`` whose config.json gives another grid (default :data:`CUSTOM_RIG`):
    each positionID re-encoded on that grid with its world position kept (the same people sit in
    a different grid), and with ``cameras`` (0-based view indices) only that many cameras: the
    others' calibration files removed, the views renumbered (and, with ``images``, the kept
    cameras' Image_subsets/C<n> copied as C1, C2, ...). ``num_cam`` is written to match."""
    from mvbench.datasets import load_dataset
    from mvbench.datasets.config import read_config
    src = load_dataset(need_data(name))
    keep = list(range(src.n_views)) if cameras is None else list(cameras)
    dst = copy_set(tmp_path, name, dict(config, num_cam=len(keep)), dst_name)
    grid = read_config(dst, src.kind).grid
    for v, cam in enumerate(src.cameras):
        if v not in keep:
            for p in (dst / "calibrations").glob(f"*/*_{cam.name}.xml"):
                p.unlink()
    for new, old in enumerate(keep if images else []):
        shutil.copytree(need_data(name) / "Image_subsets" / f"C{old + 1}", dst / "Image_subsets" / f"C{new + 1}")
    for p in sorted((dst / "annotations_positions").glob("*.json")):
        recs = json.loads(p.read_text())
        for r in recs:
            xy = src.grid.pid_to_xy(r["positionID"])
            cell = grid.xy_to_cell(xy)
            assert np.allclose(grid.cell_to_xy(cell), xy) and grid.contains(xy), (p, r["positionID"])
            r["positionID"] = int(grid.cell_to_pid(cell))
            views = {int(w["viewNum"]): w for w in r["views"]}
            r["views"] = [dict(views[old], viewNum=new) for new, old in enumerate(keep)]
        p.write_text(json.dumps(recs))
    return dst


#: the second rig of :func:`rig_collection`: 28 x 18 m from (-1, -1) m, cameras 1, 3 and 5 of MultiviewX
SMALL_RIG = dict(CUSTOM_RIG, grid_shape=[720, 1120], origin=[-1, -1])
RIG_TRAIN = ("DATASETS/scene1/config1/seq1", "DATASETS/scene1/config2/seq1")
RIG_TEST = "DATASETS/scene5/config1/seq1"


def rig_collection(tmp_path, images=False):
    """A collection of three rigs: train sequences RIG_TRAIN (MultiviewX's people on CUSTOM_RIG with
    its 6 cameras, on SMALL_RIG with 3) and the test sequence RIG_TEST (Wildtrack with GMVD's
    config, 7 cameras; frames 0, 200, .., 1800)."""
    root = tmp_path / "coll"
    name = "multiviewx_demo_v1" if images else "multiviewx"
    custom_rig(root, name, dst_name=RIG_TRAIN[0], images=images)
    custom_rig(root, name, SMALL_RIG, cameras=[0, 2, 4], dst_name=RIG_TRAIN[1], images=images)
    copy_set(root, "wildtrack", WILDTRACK_CONFIG, RIG_TEST)
    (root / "train_datapath.csv").write_text("".join(f"train,./GMVD_DATA/{n},1,0\n" for n in RIG_TRAIN))
    (root / "test_datapath.csv").write_text(f"test,{RIG_TEST},0,10\n")
    return root


def many_sequences(tmp_path, n=9):
    """(root, sequence names) of a collection of ``n`` MultiviewX copies (frames 1..10), enough to
    be read by forked processes (mvbench.datasets.collection.PARALLEL_FROM): two train, the rest test."""
    seqs = [f"DATASETS/scene{k % 3 + 1}/config1/seq{k // 3 + 1}" for k in range(n)]
    for s in seqs:
        copy_set(tmp_path / "many", "multiviewx", dict(MULTIVIEWX_CONFIG, num_frames=11), s)
    (tmp_path / "many" / "train_datapath.csv").write_text("".join(f"train,{s},1,0\n" for s in seqs[:2]))
    (tmp_path / "many" / "test_datapath.csv").write_text("".join(f"test,{s},0,0\n" for s in seqs[2:]))
    return tmp_path / "many", seqs
