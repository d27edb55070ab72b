"""GMVD-like folders built from copies of the test data, and mvbench run in process (shared by the
config.json and collection tests)."""
from __future__ import annotations

import contextlib
import io
import json
import shutil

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
