"""The fast path of annotation files (mvbench.datasets.annotation_decoder) against the general
parse (json + annotations._records): on every real file it is taken and gives the same arrays,
bit for bit; on hand-written and generated irregular files it gives the same arrays or declines,
so the general parse decides (and raises its error naming the record)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import need_data
from mvbench.datasets import annotations
from mvbench.datasets.annotation_decoder import decode_frame
from mvbench.errors import DataError

P = Path("frame.json")


def general(text: bytes, n_views: int, n_positions: int | None):
    """The general parse's arrays, or the DataError it raises."""
    from mvbench.fileio import parse_json
    try:
        data = parse_json(text, P, DataError)
        if not isinstance(data, list):
            raise DataError("expected a JSON list of person records", P)
        return annotations._records(data, P, n_views, n_positions)
    except DataError as e:
        return e


def same(fast, slow) -> None:
    assert not isinstance(slow, DataError), f"the fast path took a file the parse refuses: {slow}"
    for a, b in zip(fast, slow):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert np.array_equal(a, b, equal_nan=True)
        assert np.array_equal(np.signbit(a), np.signbit(b))         # -0.0 is not 0.0 here


@pytest.mark.parametrize("name,n_views,n_positions", [("wildtrack", 7, 480 * 1440), ("multiviewx", 6, 640 * 1000)])
def test_every_real_file_takes_the_fast_path(name, n_views, n_positions):
    files = sorted(need_data(name, "annotations_positions").glob("*.json"))
    assert files
    for f in files:
        text = f.read_bytes()
        fast = decode_frame(text, n_views, n_positions)
        assert fast is not None, f"{f.name} missed the fast path"
        same(fast, general(text, n_views, n_positions))
        got = annotations.parse_frame(text, f, n_views, n_positions)
        same((got.ids, got.pids, got.boxes), fast)


def view(j, box=(1, 2, 3, 4)):
    return {"viewNum": j, "xmin": box[0], "ymin": box[1], "xmax": box[2], "ymax": box[3]}


GOOD = [{"personID": 3, "positionID": 17, "views": [view(0), view(1, (-1, -1, -1, -1))]}]


@pytest.mark.parametrize("text", [
    json.dumps(GOOD),
    json.dumps([]),
    json.dumps([{"personID": 3, "positionID": 17, "views": [{k: v for k, v in view(j).items() if k != "viewNum"}
                                                           for j in range(2)]}]),
    json.dumps([{"personID": 3, "positionID": 17, "views": [view(0, (0.5, 1e-300, 2.25, 1e300)), view(1)]}]),
    '[{"personID": 1, "positionID": 2, "views": [{"viewNum": 0, "xmin": 9007199254740993, "ymin": 1, '
    '"xmax": 1, "ymax": 1}, {"viewNum": 1, "xmin": 0.1000000000000000055511151231257827, "ymin": 1E2, '
    '"xmax": -1, "ymax": 1}]}]',
    json.dumps(GOOD).replace('"xmin": 1,', '"xmin": -0,', 1),                         # an integer -0: 0.0
])
def test_regular_files_take_the_fast_path(text):
    fast = decode_frame(text.encode(), 2, 100)
    assert fast is not None
    same(fast, general(text.encode(), 2, 100))


@pytest.mark.parametrize("text", [
    '[{"personID": 1, "positionID": 2, "views": [{"viewNum": 1, "xmin": 1, "ymin": 1, "xmax": 1, "ymax": 1}, '
    '{"viewNum": 0, "xmin": 1, "ymin": 1, "xmax": 1, "ymax": 1}]}]',                  # views out of order
    json.dumps([{**GOOD[0], "extra": 1}]),                                            # another key
    json.dumps([{**GOOD[0], "positionID": 100}]),                                     # outside the grid
    json.dumps([{**GOOD[0], "positionID": -1}]),
    json.dumps([{**GOOD[0], "personID": 2 ** 63}]),                                   # beyond int64
    json.dumps([{**GOOD[0], "personID": True}]),
    json.dumps([{**GOOD[0], "personID": 3.0}]),
    json.dumps([{**GOOD[0], "views": [view(0, ("1", 2, 3, 4)), view(1)]}]),          # a string number
    json.dumps([{**GOOD[0], "views": [view(0, (True, 2, 3, 4)), view(1)]}]),
    json.dumps([{**GOOD[0], "views": [view(0, (float("nan"), 2, 3, 4)), view(1)]}]),
    json.dumps([{**GOOD[0], "views": [view(0, (float("inf"), 2, 3, 4)), view(1)]}]),
    '[{"personID": 1, "positionID": 2, "views": [{"viewNum": 0, "xmin": -0, "ymin": 1, "xmax": 1, "ymax": 1}, '
    '{"viewNum": 1, "xmin": -0.0, "ymin": 1, "xmax": 1, "ymax": 1}]}]',               # -0 is 0.0, -0.0 is -0.0
    '[{"personID": 1, "positionID": 2, "views": [{"viewNum": 0, "xmin": 1' + "0" * 400 + ', "ymin": 1, '
    '"xmax": 1, "ymax": 1}, {"viewNum": 1, "xmin": 1, "ymin": 1, "xmax": 1, "ymax": 1}]}]',
    json.dumps([{**GOOD[0], "views": [view(0), {**view(1), "viewNum": None}]}]),
    json.dumps([{**GOOD[0], "views": [view(0)]}]),                                    # too few views
    json.dumps([{**GOOD[0], "views": [view(0), view(0)]}]),                           # a view twice
    json.dumps({"people": GOOD}),
    json.dumps(GOOD) + " x",
    json.dumps(GOOD).replace("17", "0x11"),
    json.dumps(GOOD).replace("17", "017"),
    json.dumps(GOOD).replace('"views"', '"v\\u00e9ws"'),
    json.dumps(GOOD).replace(", ", ",\f"),
    "\ufeff" + json.dumps(GOOD),
    json.dumps([{**GOOD[0], "n\u00e9": 1}], ensure_ascii=False),
    '[{"personID": 1, "personID": 2, "positionID": 2, "views": []}]',                 # a key twice: the last
])
def test_irregular_files_agree_or_decline(text):
    raw = text.encode()
    fast = decode_frame(raw, 2, 100)
    slow = general(raw, 2, 100)
    if fast is not None:
        same(fast, slow)
    got = None
    try:
        got = annotations.parse_frame(raw, P, 2, 100)
    except DataError as e:
        assert isinstance(slow, DataError) and str(e) == str(slow)
    if got is not None:
        same((got.ids, got.pids, got.boxes), slow)


#: JSON tokens of every kind a field might hold (drawn now and then: most fields are regular)
_ODD = st.one_of(
    st.sampled_from(["-0", "-0.0", "1e2", "1E-2", "-1.0", "true", "null", '"3"', "[]", "{}", "NaN", "Infinity",
                     "1e400", str(2 ** 63), str(-2 ** 63), str(2 ** 64), "9007199254740993", "3.0"]),
    st.floats(allow_nan=False, allow_infinity=False).map(repr))


def _token(draw, regular):
    return draw(_ODD) if draw(st.integers(0, 15)) == 0 else draw(regular)


_COORD = st.one_of(st.integers(-1, 2000).map(str), st.just("-1"),
                   st.floats(-10, 3000, allow_nan=False).map(repr))


@st.composite
def _view(draw, j):
    keys = ["viewNum", "xmin", "ymin", "xmax", "ymax"]
    if draw(st.integers(0, 10)) == 0:
        keys = draw(st.permutations(keys))
    if draw(st.integers(0, 15)) == 0:
        keys = draw(st.lists(st.sampled_from(keys + ["other"]), max_size=7))
    if draw(st.integers(0, 3)) == 0:
        return "{" + ", ".join(f'"{k}": {"-1" if k != "viewNum" else j}' for k in keys) + "}"
    parts = []
    for k in keys:
        value = _token(draw, st.sampled_from([str(j)] * 8 + ["0", "1", "2"])) if k == "viewNum" \
            else _token(draw, _COORD)
        parts.append(f'"{k}": {value}')
    return "{" + ", ".join(parts) + "}"


@st.composite
def _file(draw):
    records = []
    for _ in range(draw(st.integers(0, 4))):
        n = 2 if draw(st.integers(0, 8)) else draw(st.sampled_from([1, 3]))
        views = [draw(_view(j)) for j in range(n)]
        fields = {"personID": _token(draw, st.integers(-5, 10 ** 6).map(str)),
                  "positionID": _token(draw, st.integers(-1, 100).map(str)),
                  "views": "[" + ", ".join(views) + "]"}
        order = list(fields)
        if draw(st.integers(0, 5)) == 0:
            order = draw(st.permutations(order))
        if draw(st.integers(0, 15)) == 0:
            order = order[:-1]
        records.append("{" + ", ".join(f'"{k}": {fields[k]}' for k in order) + "}")
    return "[" + ",\n ".join(records) + "]"


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_file())
def test_generated_files_agree_or_decline(text):
    raw = text.encode()
    fast = decode_frame(raw, 2, 100)
    if fast is not None:
        same(fast, general(raw, 2, 100))


def test_a_batch_is_its_files_one_after_the_other(tmp_path):
    """decode_frames of a sequence's files is each file's decode, concatenated; one irregular
    file sends the batch to the file-by-file parse, and read_frames still gives each file's
    parse (the regular ones through the fast path, the irregular one through the general)."""
    from mvbench.datasets.annotation_decoder import decode_frames

    files = sorted(need_data("multiviewx", "annotations_positions").glob("*.json"))[:6]
    texts = [f.read_bytes() for f in files]
    counts, ids, pids, boxes = decode_frames(texts, 6, 640 * 1000)
    ends = np.cumsum(counts)
    for t, a, b in zip(texts, np.r_[0, ends[:-1]], ends):
        same((ids[a:b], pids[a:b], boxes[a:b]), decode_frame(t, 6, 640 * 1000))
    odd = json.loads(texts[2])
    odd[0]["views"] = odd[0]["views"][::-1]                      # views out of order: the general parse
    texts[2] = json.dumps(odd).encode()
    assert decode_frame(texts[2], 6, 640 * 1000) is None and decode_frames(texts, 6, 640 * 1000) is None
    for f, t in zip(files, texts):
        (tmp_path / f.name).write_bytes(t)
    got = annotations.read_frames(sorted(tmp_path.glob("*.json")), 6, 640 * 1000)
    for a, t in zip(got, texts):
        same((a.ids, a.pids, a.boxes), general(t, 6, 640 * 1000))


def test_integer_and_float_files_in_one_batch():
    """Files of integer coordinates (decoded as integers) and of floats (decoded as floats) in one
    batch give each file's own decode, one after the other."""
    from mvbench.datasets.annotation_decoder import decode_frames

    ints = json.dumps(GOOD).encode()
    floats = json.dumps([{**GOOD[0], "views": [view(0, (0.5, 1.25, 2.0, 3.75)), view(1)]}]).encode()
    big = ('[{"personID": 1, "positionID": 2, "views": [{"viewNum": 0, "xmin": 9007199254740993, "ymin": 1, '
           '"xmax": 1, "ymax": 1}, {"viewNum": 1, "xmin": 1, "ymin": 1, "xmax": 1, "ymax": 1}]}]').encode()
    texts = [ints, floats, big, ints]
    counts, ids, pids, boxes = decode_frames(texts, 2, 100)
    assert counts.tolist() == [1, 1, 1, 1] and boxes.dtype == np.float64
    for i, t in enumerate(texts):
        same((ids[i:i + 1], pids[i:i + 1], boxes[i:i + 1]), general(t, 2, 100))
    assert boxes[2, 0, 0] == float(9007199254740993)              # rounded as float() rounds it


@pytest.mark.parametrize("top,dtype", [(2048, np.float16), (-2048, np.float16), (2049, np.float64),
                                       (9007199254740993, np.float64), (2.5, np.float64)])
def test_narrow_boxes_are_float16_only_where_that_is_exact(top, dtype):
    """decode_frames(narrow=True): boxes of whole pixels within 2048 come as float16, which widen
    back to the float64 boxes bit for bit; anything else comes as float64, the same as without."""
    from mvbench.datasets.annotation_decoder import decode_frames

    texts = [json.dumps(GOOD).encode(),
             json.dumps([{**GOOD[0], "views": [view(0, (top, 1, 2, 3)), view(1, (-1, -1, -1, -1))]}]).encode()]
    plain = decode_frames(texts, 2, 100)
    narrow = decode_frames(texts, 2, 100, narrow=True)
    assert plain[3].dtype == np.float64 and narrow[3].dtype == dtype
    for a, b in zip(plain, narrow):
        assert np.array_equal(a.astype(np.float64).view(np.uint64), b.astype(np.float64).view(np.uint64))
    for i, t in enumerate(texts):
        same((plain[1][i:i + 1], plain[2][i:i + 1], plain[3][i:i + 1]), general(t, 2, 100))


def test_real_files_read_through_the_cache_are_the_general_parse(tmp_path, monkeypatch):
    """read_frames on real files (boxes beyond 2048 px: float64 from the fast path, narrowed to
    float32 for the cache), parsed and then from the cache: the general parse's boxes."""
    from mvbench.datasets import cache

    monkeypatch.setenv(cache.ENV, str(tmp_path / "cache"))
    for name, n_views, n_pos in (("wildtrack", 7, 480 * 1440), ("multiviewx", 6, 640 * 1000)):
        files = sorted(need_data(name, "annotations_positions").glob("*.json"))[:20]
        for got in (annotations.read_frames(files, n_views, n_pos), annotations.read_frames(files, n_views, n_pos)):
            for a, f in zip(got, files):
                same((a.ids, a.pids, a.boxes), general(f.read_bytes(), n_views, n_pos))
