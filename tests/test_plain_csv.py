"""The fast path of CSV detection files (mvbench.evaluation.files.plain_csv) against the pandas
reader: on plain files it is taken and gives the same columns bit for bit; on every other
generated or hand-written file it gives the same columns or declines, and the pandas reader
then decides (its errors unchanged)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mvbench.errors import MvbenchError
from mvbench.evaluation.files import readers
from mvbench.evaluation.files.plain_csv import plain_csv_columns

KNOWN = (*readers._CSV_COLS, readers.SEQUENCE)


def _pandas(tmp_path, data: bytes):
    p = tmp_path / "pred.csv"
    p.write_bytes(data)
    try:
        return readers._read_csv_pandas(p, data)
    except MvbenchError as e:
        return e


def _same(fast, raw) -> None:
    assert not isinstance(raw, MvbenchError), f"the fast path took a file pandas refuses: {raw}"
    out, n = fast
    assert n == len(raw.frame) and (n == 1) == raw.single_line
    for name, mine in out.items():
        theirs = {"frame": raw.frame, "x": raw.a, "y": raw.b, "score": raw.score, "id": raw.id,
                  "sequence": raw.sequence}[name]
        assert theirs is not None and mine.dtype == theirs.dtype and mine.shape == theirs.shape, name
        if name == "sequence":
            assert mine.tolist() == theirs.tolist()
        else:
            assert np.array_equal(mine, theirs) and np.array_equal(np.signbit(mine), np.signbit(theirs)), name
    for name, theirs in (("score", raw.score), ("id", raw.id), ("sequence", raw.sequence)):
        assert (theirs is None) == (name not in out), name


@pytest.mark.parametrize("text", [
    "frame,x,y\n0,1.5,2.25\n5,-3,4e2\n",
    "frame,x,y,score\n0,1.5,2.25,0.9\n",                                    # one row
    "y,x,frame,id,score\n1,2,3,4,0.5\n1.0000000000000002,9007199254740993,5,6,1\n",
    "sequence,frame,x,y\nDATASETS/scene1/config1/seq1,0,1,2\nDATASETS/scene1/config1/seq1,0,3,4\n"
    "detect/gta_scene5,5,0.12345678901234567,-7",                             # no final newline
    "sequence,frame,x,y\na/b,0,1,2\nc/d,0,1,2\na/b,1,1,2\n",                  # runs that come back
    "frame,x,y\n" + "".join(f"{k},0.{k:04d}1,{k}.5\n" for k in range(20)) + "20,0.1000000000000000055511151231257827,1E-5\n",
])
def test_plain_files_take_the_fast_path(tmp_path, text):
    data = text.encode()
    fast = plain_csv_columns(data, KNOWN, readers.SEQUENCE)
    assert fast is not None
    _same(fast, _pandas(tmp_path, data))


@pytest.mark.parametrize("text", [
    "frame,x,y\n0,-0,1\n",                         # -0: 0.0 to pandas (an integer), -0.0 to a float parse
    "frame,x,y\n0,nan,1\n", "frame,x,y\n0,inf,1\n", "frame,x,y\n0,1e400,1\n",
    "frame,x,y\n0,,1\n", "frame,x,y\n0,1,2,3\n", "frame,x,y\n0,1\n", "frame,x,y\n\n0,1,2\n",
    "frame,x,y\n0, 1,2\n", 'frame,x,y\n0,"1",2\n', "frame,x,y\n0,1,2 # c\n", "frame,x,y\r\n0,1,2\r\n",
    "Frame,x,y\n0,1,2\n", "frame,x,y,x\n0,1,2,3\n", "frame,x\n0,1\n", "frame,x,y,z\n0,1,2,3\n", "frame,x,y\n",
    "frame,x,y\n0,1_0,2\n", "frame,x,y\n0,True,2\n", "frame,x,y\n0,0x10,2\n", "frame,x,y\n0,1.5.,2\n",
    "frame,sequence,x,y\n0,a/b,1,2\n",             # the sequence column not first
    "sequence,frame,x,y\nseq1,0,1,2\n", "sequence,frame,x,y\nN/A,0,1,2\n", "sequence,frame,x,y\n,0,1,2\n",
    "sequence,frame,x,y\n123,0,1,2\n", "sequence,frame,x,y\na/b\n", "sequence,frame,x,y\na/\u00e9,0,1,2\n",
])
def test_other_files_go_to_pandas(tmp_path, text):
    data = text.encode()
    assert plain_csv_columns(data, KNOWN, readers.SEQUENCE) is None
    p = tmp_path / "pred.csv"
    p.write_bytes(data)
    try:
        got = readers._read_csv(p)
    except MvbenchError as e:
        assert str(e) == str(_pandas(tmp_path, data))
    else:
        theirs = _pandas(tmp_path, data)
        assert np.array_equal(got.frame, theirs.frame) and np.array_equal(got.a, theirs.a)


_NUMBER = st.one_of(
    st.integers(-10 ** 6, 10 ** 6).map(str),
    st.floats(-1e6, 1e6, allow_nan=False).map(repr),
    st.sampled_from(["-0", "0", "-0.0", "1e5", "1E-3", "+2", ".5", "5.", "9007199254740993", "1" + "0" * 25,
                     "nan", "inf", "", " 1", "1e400", "0.1000000000000000055511151231257827", "abc"]))
_SEQ = st.sampled_from(["DATASETS/scene1/config1/seq1", "DATASETS/scene5/config1/seq1", "detect/gta_scene5",
                        "N/A", "seq", "", "1/2", "a/b"])


@st.composite
def _csv(draw):
    cols = draw(st.permutations(["frame", "x", "y", "score", "id"]))[:draw(st.integers(3, 5))]
    if draw(st.booleans()):
        cols = ["sequence", *cols]
    rows = []
    for _ in range(draw(st.integers(1, 6))):
        row = [draw(_SEQ) if c == "sequence" else
               (draw(st.integers(0, 2000).map(str)) if draw(st.integers(0, 4)) else draw(_NUMBER)) for c in cols]
        rows.append(",".join(row))
    text = ",".join(cols) + "\n" + "\n".join(rows) + ("\n" if draw(st.booleans()) else "")
    return text.encode()


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                   HealthCheck.function_scoped_fixture])
@given(data=_csv())
def test_generated_files_agree_or_decline(tmp_path, data):
    fast = plain_csv_columns(data, KNOWN, readers.SEQUENCE)
    if fast is not None:
        _same(fast, _pandas(tmp_path, data))
