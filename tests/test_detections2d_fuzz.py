"""Seeded mutations of small 2D detection files (CSV, mvbench JSON, COCO with each mapping kind):
every read returns a table or raises mvbench's own error -- never another exception, never a
numpy RuntimeWarning -- and each kind bounds how many mutants were refused, so a reader that
silently takes corrupt bytes fails. A fixed budget of cases keeps it fast; a failure names the
seed and the mutant (``fuzzing.replay`` gives it back).

Re-run with another seed: ``MVBENCH_FUZZ_SEED=<seed> python -m pytest -q tests/test_detections2d_fuzz.py``.
"""
from __future__ import annotations

import json
import os

import numpy as np
import pandas as pd
import pytest

from fuzzing import KINDS, assert_total
from mvbench.views.detections2d import COLUMNS, read_detections2d, write_detections2d

SEED = int(os.environ.get("MVBENCH_FUZZ_SEED", "20261215"))
CASES = 120  # per file kind; about 1 s in all on a shared core
TOKENS = [b"1e308", b"-1e308", b"1e300 1e300", b"nan", b"inf", b"-", b"1_800", b"true", b"null", b'"5"', b"[",
          b"]", b"{", b"}", b'"', b",", b"\n", b"\x00", b"\xff\xfe", b"\xef\xbb\xbf", b"99999999999999999999999",
          b"[" * 3000, b"0.5", b"C1/00000005.png", b'"image_id"', b'"bbox"', b'"frame"', b"1" * 5000]
#: the mutations of these files (``fuzzing.mutants``): the default kinds and bit flips, these tokens, 1-3 edits
OPTIONS = {"kinds": KINDS + ("bitflip",), "tokens": TOKENS, "edits": (1, 3)}

# real-ish boxes: Wildtrack-sized views (1920 x 1080), people 150-400 px tall
_rng = np.random.default_rng(7)
_h = _rng.uniform(150, 400, 24)
_x, _y = _rng.uniform(0, 1700, 24), _rng.uniform(100, 1080, 24)
ROWS = pd.DataFrame({"frame": np.repeat([0, 5, 10], 8), "view": np.tile(np.arange(8) % 7, 3),
                     "xmin": _x.round(2), "ymin": (_y - _h).round(2), "xmax": (_x + 0.4 * _h).round(2),
                     "ymax": _y.round(2), "score": _rng.uniform(0.3, 1, 24).round(4)})[list(COLUMNS)]


def _coco_results(df):
    return [{"image_id": int(i), "category_id": 1, "bbox": [r.xmin, r.ymin, r.xmax - r.xmin, r.ymax - r.ymin],
             "score": r.score} for i, r in zip(df["frame"] * 10 + df["view"], df.itertuples())]


def _files(tmp_path) -> dict:
    """kind -> (the file to mutate, read keyword arguments with the other files fixed)."""
    csv = write_detections2d(tmp_path / "d.csv", ROWS)
    js = write_detections2d(tmp_path / "d.json", ROWS)
    res = tmp_path / "r.json"
    res.write_text(json.dumps(_coco_results(ROWS)))
    keys = sorted(set((ROWS["frame"] * 10 + ROWS["view"]).tolist()))
    mcsv = tmp_path / "m.csv"
    mcsv.write_text("image_id,frame,view\n" + "".join(f"{k},{k // 10},{k % 10}\n" for k in keys))
    mjson = tmp_path / "mj.json"
    mjson.write_text(json.dumps({str(k): [k // 10, k % 10] for k in keys}))
    mimg = tmp_path / "mi.json"
    mimg.write_text(json.dumps({"images": [{"id": k, "file_name": f"C{k % 10 + 1}/{k // 10:08d}.png"} for k in keys]}))
    ds = tmp_path / "coco.json"
    ds.write_text(json.dumps({"images": json.loads(mimg.read_text())["images"], "annotations": _coco_results(ROWS)}))
    return {"csv": (csv, {}), "json": (js, {}), "coco_results": (res, {"fmt": "coco", "mapping": mcsv}),
            "coco_dataset": (ds, {"fmt": "coco"}), "mapping_csv": (mcsv, {"fmt": "coco", "mapping": mcsv}),
            "mapping_json": (mjson, {"fmt": "coco", "mapping": mjson}),
            "mapping_images": (mimg, {"fmt": "coco", "mapping": mimg})}


#: the least share of mutants that must be refused: the readers check every row (ordered, finite
#: boxes; frames and views in range; each mapped image known), so few get through -- an inserted
#: space, a digit that still leaves an ordered box -- and a reader that took corrupt bytes falls short
LEAST_REFUSED = 0.75


@pytest.mark.parametrize("kind", ["csv", "json", "coco_results", "coco_dataset", "mapping_csv", "mapping_json",
                                  "mapping_images"])
def test_2d_detection_readers_survive_seeded_mutations(tmp_path, kind):
    """Each mutant is read into a table or refused with mvbench's error, and at least the
    :data:`LEAST_REFUSED` share of them is refused."""
    path, kw = _files(tmp_path)[kind]
    target = tmp_path / "r.json" if kind.startswith("mapping") else path  # a mapping is read with the results
    assert len(read_detections2d(target, **kw)) == len(ROWS)

    def read(_):
        assert isinstance(read_detections2d(target, n_views=7, **kw), pd.DataFrame)

    refused = assert_total(read, path, path.read_bytes(), SEED + sum(map(ord, kind)), CASES, **OPTIONS)
    assert refused >= LEAST_REFUSED * CASES
