"""Plain decimal tokens (``[-]digits[.digits]``) read straight from a file's bytes, all at once,
to exactly the values a correctly rounded parser (Python's ``float``, numpy) gives.

A token's digits are read eight at a time from unaligned 64-bit words (SWAR: each word's ASCII
digits become one integer in three multiply-and-add steps), so the work is a few dozen numpy
operations on one array per token, not per byte. Its digits (at most 19) form an integer
m < 10^19 (exact in uint64) over 10^f, f the digits after the point. Then:

- m < 2^53: one IEEE division m / 10^f is correctly rounded (both operands exact doubles);
- else, where numpy's long double has at least 64 bits of mantissa (x87 extended, IEEE quad):
  m and 10^f (f <= 19) are exact there, the one long-double division is correctly rounded, and
  rounding it on to a double is the correct double unless the quotient lies exactly on the
  midpoint of two doubles (a rounding between has nothing closer to land on), which is flagged
  and read by ``float`` itself, as is every such token where long doubles are not wider.

Any other token (an exponent, '+', more than 19 digits, a second point, a '-' inside) is read
by ``float`` on its own; one that is no number makes the reader answer None: the callers then
take their careful path, which names the line.
"""
from __future__ import annotations

import numpy as np

#: bytes of padding around the data (every word read around a token lies inside the buffer)
PAD = 24
_ONES = 0x0101010101010101
_ZEROS = np.uint64(0x30 * _ONES)
_HIGH = np.uint64(0x80 * _ONES)
_OVER9 = np.uint64(0x76 * _ONES)        # a byte of 0..9 plus this keeps its high bit clear
#: the top k bytes of a word (the last k of the 8 it starts at), k = 0..8, and those as '0's
_KEEP = np.array([((1 << 64) - 1) ^ ((1 << (8 * (8 - k))) - 1) for k in range(9)], np.uint64)
_KEEP_ZEROS = _KEEP & _ZEROS
_POW10_INT = np.array([10 ** k for k in range(20)], np.uint64)
#: 10^0 .. 10^19 as doubles (exact up to 10^22)
_POW10 = 10.0 ** np.arange(20)
_STEPS = [(np.uint64(10), np.uint64(8), np.uint64(0x00FF00FF00FF00FF)),
          (np.uint64(100), np.uint64(16), np.uint64(0x0000FFFF0000FFFF)),
          (np.uint64(10000), np.uint64(32), np.uint64(0x00000000FFFFFFFF))]


def _wide_long_double() -> bool:
    """True where long doubles are IEEE-rounded with at least 64 bits of mantissa: x87 extended
    (63 stored fraction bits) or IEEE quad (112); not PowerPC's double-double (105, not
    correctly rounded), not a plain double, not an x87 left in 53-bit precision (checked, not
    assumed: 1 + 2^-60 would stay 1)."""
    ld = np.longdouble
    return np.finfo(ld).nmant in (63, 112) and ld(1) + ld(2.0 ** -60) != ld(1)


_LONG = _wide_long_double()
_POW10_LONG = np.cumprod(np.r_[np.longdouble(1), np.full(19, np.longdouble(10))]) if _LONG else None


def padded(data: bytes) -> np.ndarray:
    """``data`` as uint8 with :data:`PAD` newlines either side (token positions shift by PAD)."""
    return np.frombuffer(b"\n" * PAD + data + b"\n" * PAD, np.uint8)


def _words(buf: np.ndarray) -> np.ndarray:
    """Every little-endian 64-bit word of ``buf``: word i is bytes i .. i+7."""
    return np.ndarray((buf.size - 7,), dtype="<u8", buffer=buf, strides=(1,))


def _span(words: np.ndarray, a: np.ndarray, c: np.ndarray):
    """(value, bad) of the digit spans [a, c) (at most 19 bytes): bad where a byte of a span is
    not a digit. One word per eight bytes of the longest span, its digits the top bytes."""
    n = c - a
    value, bad = None, np.zeros(n.size, np.uint64)
    for k in range(-(-int(n.max(initial=0)) // 8)):
        keep = np.minimum(n - 8 * k if k else n, 8)
        if k:
            np.maximum(keep, 0, out=keep)
        v = words[c - 8 * (k + 1)]
        v &= _KEEP[keep]
        v -= _KEEP_ZEROS[keep]            # each kept byte its digit; a byte above 9 is no digit
        bad |= v + _OVER9
        bad |= v
        for mul, shift, mask in _STEPS:   # pairs, then fours, then the eight digits
            t = v >> shift
            v *= mul
            v += t
            v &= mask
        if value is None:
            value = v
        else:
            v *= _POW10_INT[8 * k]
            value += v
    if value is None:
        return np.zeros(n.size, np.uint64), np.zeros(n.size, bool)
    return value, (bad & _HIGH).astype(bool)


def points(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """(each token's point position, ``ends`` where it has none; True where it has two) of the
    tokens [starts, ends) of :func:`padded` ``buf``, which hold every '.' of it; None if a
    point lies outside them."""
    point, two = ends.copy(), np.zeros(ends.size, bool)
    at = np.flatnonzero(buf == 46)
    if at.size:
        tok = np.searchsorted(ends, at, side="right")
        if tok[-1] >= ends.size or (starts[tok] > at).any():
            return None
        point[tok] = at
        two[tok[1:][tok[1:] == tok[:-1]]] = True
    return point, two


def parts(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray, point: np.ndarray, two: np.ndarray):
    """(m, f, neg, dot, odd) of the tokens [starts, ends) of :func:`padded` ``buf`` with their
    :func:`points`: a plain token's value is ``(-1 if neg else 1) * m / 10**f`` (``dot``: it
    has a point; '1.' and '.5' are plain); ``odd`` marks the others (an exponent, '+', two
    points, no digit or more than 19: m, f and neg say nothing there). The caller has checked
    which bytes the tokens may hold. Read in blocks of :data:`BLOCK` tokens, whose arrays stay
    in the processor's cache (twice as fast as whole columns)."""
    words = _words(buf)
    out = (np.empty(starts.size, np.uint64), np.empty(starts.size, np.int64), *np.empty((3, starts.size), bool))
    for i in range(0, starts.size, BLOCK):
        block = slice(i, i + BLOCK)
        for o, v in zip(out, _block(buf, words, starts[block], ends[block], point[block], two[block])):
            o[block] = v
    return out


#: tokens read at once by :func:`parts`
BLOCK = 1 << 15


def _block(buf, words, starts, ends, point, two):
    neg = buf[starts] == 45
    a = starts + neg
    f = np.maximum(ends - point - 1, 0)
    n = point - a + f
    odd = two | (n < 1) | (n > 19)
    if odd.any():
        a, point, f = (np.where(odd, c, v) for v, c in ((a, ends), (point, ends), (f, 0)))
    m, bad = _span(words, a, point)
    odd |= bad
    has = np.flatnonzero(f) if f.size - np.count_nonzero(f) > f.size // 4 else slice(None)
    frac, bad = _span(words, point[has] + 1, np.maximum(ends[has], point[has] + 1))
    odd[has] |= bad
    m[has] = m[has] * _POW10_INT[f[has]] + frac
    return m, f, neg, point < ends, odd


def integers(p) -> np.ndarray | None:
    """The int64 values of :func:`parts` ``p``; None if a token is odd, has a point, or is
    2^63 or more."""
    m, _, neg, dot, odd = p
    if odd.any() or dot.any() or (m >= np.uint64(1 << 63)).any():
        return None
    v = m.astype(np.int64)
    np.negative(v, out=v, where=neg)
    return v


def floats(p, buf: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray | None:
    """The correctly rounded float64 values of :func:`parts` ``p`` (of those tokens of
    ``buf``); an odd token is read by ``float``. None if one is not a number or too many are
    odd for that to be quick (the callers' C parsers then read the whole table)."""
    m, f, neg, _, odd = p
    vals = m.astype(np.float64) / _POW10[f]
    big = np.flatnonzero((m >= np.uint64(1 << 53)) & ~odd)
    slow = np.flatnonzero(odd)
    if slow.size * 16 > odd.size + 16:
        return None
    np.negative(vals, out=vals, where=neg)
    if big.size:
        if _LONG:
            tie = np.zeros(big.size, bool)
            for i in range(0, big.size, BLOCK):
                at = big[i:i + BLOCK]
                d, tie[i:i + BLOCK] = _nearest(m[at], f[at])
                vals[at] = np.where(neg[at], -d, d)
            big = big[tie]
        slow = np.concatenate([slow, big])
    try:
        for i in slow.tolist():
            vals[i] = float(buf[starts[i]:ends[i]].tobytes())
    except ValueError:
        return None
    return vals


#: the bytes a comma-separated table read here may hold (the rest goes the careful way)
_CSV_BYTES = b"0123456789-.eE+,\n"


def _nearest(m: np.ndarray, f: np.ndarray):
    """(the double nearest to the long-double quotient m / 10^f, True where that quotient lies
    on the midpoint of two doubles: there the rounding twice may be off, and ``float`` reads it)."""
    x = m.astype(np.longdouble) / _POW10_LONG[f]
    d = x.astype(np.float64)
    r = 2 * (x - d)
    return d, (r == np.nextafter(d, np.inf) - d) | (-r == d - np.nextafter(d, 0.0))


def comma_table(data: bytes, ncols: int, n_int: int):
    """(int64 (rows, n_int), float64 (rows, ncols - n_int)) of ``data``, rows of ``ncols``
    comma-separated numbers each ending in a newline (the last one may not), the first
    ``n_int`` columns integers; None for anything else (a blank line, a space, a token that is
    no number, an integer that is not plain), which the caller reads the careful way."""
    if not data or data.translate(None, _CSV_BYTES):
        return None
    buf = padded(data)
    seps = np.flatnonzero(np.logical_or(buf[PAD:-PAD] == 44, buf[PAD:-PAD] == 10)) + PAD
    if not data.endswith(b"\n"):
        seps = np.r_[seps, PAD + len(data)]          # a padding newline ends the last row
    starts, ends = np.r_[PAD, seps[:-1] + 1], seps
    if ends.size % ncols:
        return None
    rows = (buf[ends] == 10).reshape(-1, ncols)
    if rows[:, :-1].any() or not rows[:, -1].all():
        return None
    found = points(buf, starts, ends)
    if found is None:
        return None
    cols = [a.reshape(-1, ncols) for a in (starts, ends, *found)]
    ints = integers(parts(buf, *(np.ascontiguousarray(a[:, :n_int]).ravel() for a in cols)))
    if ints is None:
        return None
    s, e, point, two = (np.ascontiguousarray(a[:, n_int:]).ravel() for a in cols)
    vals = floats(parts(buf, s, e, point, two), buf, s, e)
    if vals is None:
        return None
    n = ends.size // ncols
    return ints.reshape(n, n_int), vals.reshape(n, ncols - n_int)
