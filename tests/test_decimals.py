"""The decimal reader (evaluation/files/decimals.py): bit for bit what Python's float() and
numpy.loadtxt give, on every kind of token it reads itself or hands to float()."""
import decimal
import io

import numpy as np
import pytest

from mvbench.evaluation.files import decimals


def _tokens(seed: int = 0) -> list[str]:
    """Random plain decimals of 1-21 digits (the point anywhere, signs), repr() of doubles of
    every magnitude (exponents among them), and exact midpoints of two doubles written out."""
    rng = np.random.default_rng(seed)
    toks = []
    for _ in range(30000):
        digits = "".join(rng.choice(list("0123456789"), int(rng.integers(1, 20)) if rng.random() < 0.97 else 21))
        k = int(rng.integers(-1, len(digits) + 1))
        toks.append(("-" if rng.random() < 0.3 else "") + (digits if k < 0 else digits[:k] + "." + digits[k:]))
    toks += [repr(x) for x in (rng.normal(0, 1, 20000) * 10.0 ** rng.integers(-3, 17, 20000)).tolist()]
    for x in rng.normal(0, 30, 500).tolist():
        mid = (decimal.Decimal(x) + decimal.Decimal(float(np.nextafter(x, np.inf)))) / 2
        toks.append(format(mid, "f"))
    rng.shuffle(toks)
    return toks


def _read(toks: list[str]) -> np.ndarray | None:
    data = ("\n".join(toks) + "\n").encode()
    buf = decimals.padded(data)
    ends = np.flatnonzero(buf[decimals.PAD:-decimals.PAD] == 10) + decimals.PAD
    starts = np.r_[decimals.PAD, ends[:-1] + 1]
    found = decimals.points(buf, starts, ends)
    return decimals.floats(decimals.parts(buf, starts, ends, *found), buf, starts, ends)


@pytest.mark.parametrize("wide", [True, False])
def test_floats_are_pythons_bit_for_bit(monkeypatch, wide):
    """With long doubles (x87 here) and without (every long token then read by float())."""
    if wide and not decimals._LONG:
        pytest.skip("long doubles are no wider than doubles here")
    monkeypatch.setattr(decimals, "_LONG", wide)
    toks = _tokens()
    got = _read(toks)
    want = np.array([float(t) for t in toks])
    assert got is not None and np.array_equal(got, want)
    assert np.array_equal(np.signbit(got), np.signbit(want))


def test_midpoints_are_flagged_and_read_by_float():
    """A quotient on the midpoint of two doubles is flagged (rounding twice could be off there):
    2^53 + 1 and + 3 lie halfway between doubles (ties to even), as do 1.5 and 2.5 ulps above
    other powers of two; their neighbours do not."""
    if not decimals._LONG:
        pytest.skip("long doubles are no wider than doubles here")
    toks = ["9007199254740993", "9007199254740995", "-9007199254740993", "18014398509481986",
            "900719925474099.3", "9007199254740993.0", "9007199254740994", "9007199254740992"]
    m = np.array([int(t.lstrip("-").replace(".", "")) for t in toks], np.uint64)
    f = np.array([len(t.partition(".")[2]) for t in toks])
    _, tie = decimals._nearest(m, f)
    assert tie.tolist() == [True, True, True, True, False, True, False, False]
    got = _read(toks)
    assert got.tolist() == [float(t) for t in toks]


def test_tokens_that_are_not_numbers_give_none():
    assert _read(["1.5", "2-3"]) is None
    assert _read(["1.5", "-"]) is None
    assert _read(["1.5", "1e"]) is None
    assert _read(["1.5", "1.2.3"]) is None


def test_too_many_odd_tokens_are_left_to_the_c_parser():
    assert _read(["1e3"] * 10 + ["2"] * 10) is None
    assert _read(["1e3"] + ["2"] * 40)[0] == 1000.0


def _table(rows: list[str]) -> bytes:
    return ("\n".join(rows) + "\n").encode()


def test_comma_table_is_loadtxt():
    rng = np.random.default_rng(1)
    frames = rng.integers(0, 10 ** 6, 5000)
    ids = rng.integers(-10 ** 18, 10 ** 18, 5000)
    xy = rng.normal(0, 20, (5000, 2)) * 10.0 ** rng.integers(-2, 4, (5000, 2))
    data = _table([f"{f},{i},{x!r},{y!r}" for f, i, (x, y) in zip(frames.tolist(), ids.tolist(), xy.tolist())])
    got = decimals.comma_table(data, 4, 2)
    assert got is not None
    ints = np.loadtxt(io.BytesIO(data), delimiter=",", dtype=np.int64, usecols=[0, 1])
    flt = np.loadtxt(io.BytesIO(data), delimiter=",", usecols=[2, 3])
    assert got[0].dtype == np.int64 and np.array_equal(got[0], ints) and np.array_equal(got[1], flt)
    assert np.array_equal(decimals.comma_table(data.rstrip(b"\n"), 4, 2)[1], flt)       # no final newline


@pytest.mark.parametrize("data", [b"1,2,3.5\n\n4,5,6\n", b"1,2,3.5\n4,5\n", b"1,2,3.5\n4,5,6,7\n", b"1,2,3.5,\n",
                                  b"1, 2,3.5\n", b"1,2,3.5\r\n", b"1.0,2,3.5\n", b"1,2.,3.5\n", b"+1,2,3\n",
                                  b"1,2,x\n", b"1,2,nan\n", b"9223372036854775808,2,3\n", b"1,2,3-4\n", b""])
def test_comma_table_leaves_the_rest_to_the_careful_reader(data):
    assert decimals.comma_table(data, 3, 2) is None


def test_integers_are_exact_to_19_digits():
    toks = ["9223372036854775807", "-9223372036854775807", "0", "-0", "0001234567890123456789"[:19]]
    data = ("\n".join(toks) + "\n").encode()
    buf = decimals.padded(data)
    ends = np.flatnonzero(buf[decimals.PAD:-decimals.PAD] == 10) + decimals.PAD
    starts = np.r_[decimals.PAD, ends[:-1] + 1]
    got = decimals.integers(decimals.parts(buf, starts, ends, *decimals.points(buf, starts, ends)))
    assert got.tolist() == [int(t) for t in toks]
