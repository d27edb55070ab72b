"""Seeded mutations of real files, for the fuzz tests: every reader returns or raises MvbenchError.

``mutants(data, seed, n)`` is the one byte mutator of the suite: it yields (label, mutated bytes)
-- byte flips, bit flips, inserted tokens (digits, signs, separators, brackets, huge exponents, or
a test's own list) and bytes, deleted spans, truncations and repeated chunks, the kinds and tokens
chosen by keyword. Each label names the seed, the mutant's index, its kind and the positions it
edited; ``replay(data, seed, i, **options)`` gives mutant ``i`` again.
``assert_total(reader, path, data, seed, n)`` writes each mutant to ``path`` and calls
``reader(path)``; anything but a result or an MvbenchError (a RuntimeWarning included) fails with
the label, so a failure can be replayed; it returns how many were refused, which each test bounds.
``field_mutants`` replaces whole fields of a text table (integers around 2^53 and 2^63,
exponents, junk) and ``assert_same_or_refused`` checks that what a reader accepts equals an
independent exact reading.
"""
from __future__ import annotations

import random
import traceback
import warnings

from mvbench.errors import MvbenchError

#: bytes that make parsers take unusual paths
SPICY = [b"\x00", b"\xff", b"-", b"1e308", b"nan", b"inf", b"_", b"[", b"]", b"{", b"}", b'"', b",",
         b" ", b"\n", b"\t", b"9" * 30, b"true", b"null", b"0x1F", b"<", b">", b"&#", b"=="]


#: the kinds of edit :func:`mutants` draws from by default (``"bitflip"`` is there to be asked for)
KINDS = ("flip", "insert", "delete", "truncate", "splice")


def mutants(data: bytes, seed: int, n: int, *, kinds=KINDS, tokens=SPICY, alphabet: bytes = b"",
            edits: tuple[int, int] = (1, 4)):
    """``n`` (label, bytes) mutants of ``data``, the same for the same arguments. Each mutant draws
    one kind of ``kinds`` and makes ``edits`` (a randint range) edits of it at random positions:
    ``flip`` sets a byte to a random value (half the time one of ``alphabet``'s bytes, where it is
    given: digits and separators keep a text file parseable), ``bitflip`` xors one bit, ``insert``
    inserts one of ``tokens`` (70 %) or a random byte, ``delete`` drops 1-16 bytes, ``truncate``
    cuts the rest, ``splice`` repeats a 1-8 byte chunk 2-400 times (deep nesting, long lines)."""
    rng = random.Random(seed)
    for i in range(n):
        b = bytearray(data)
        kind = rng.choice(kinds)
        where = []
        for _ in range(rng.randint(*edits)):
            if not b:
                break
            pos = rng.randrange(len(b))
            where.append(str(pos))
            if kind == "flip":
                b[pos] = rng.choice(alphabet) if alphabet and rng.random() < 0.5 else rng.randrange(256)
            elif kind == "bitflip":
                b[pos] ^= 1 << rng.randrange(8)
            elif kind == "insert":
                b[pos:pos] = rng.choice(tokens) if rng.random() < 0.7 else bytes([rng.randrange(256)])
            elif kind == "delete":
                del b[pos:pos + rng.randint(1, 16)]
            elif kind == "truncate":
                del b[pos:]
            elif kind == "splice":
                chunk = b[pos:pos + rng.randint(1, 8)]
                b[pos:pos] = chunk * rng.randint(2, 400)
            else:
                raise ValueError(f"mutants: unknown kind {kind!r}")
        yield f"seed={seed} mutant={i} kind={kind} at={','.join(where) or '-'}", bytes(b)


def replay(data: bytes, seed: int, i: int, **options) -> bytes:
    """Mutant ``i`` of ``mutants(data, seed, ..., **options)`` (the label's seed and index)."""
    for k, (_, blob) in enumerate(mutants(data, seed, i + 1, **options)):
        if k == i:
            return blob
    raise IndexError(i)


def assert_total(reader, path, data: bytes, seed: int, n: int, *, fail_on=RuntimeWarning, **options) -> int:
    """Run ``reader(path)`` on ``n`` mutants of ``data`` (``options``: those of :func:`mutants`);
    return how many raised MvbenchError. Another exception, or a warning of the ``fail_on``
    category, fails with the mutant's label."""
    refused = 0
    for label, blob in mutants(data, seed, n, **options):
        path.write_bytes(blob)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", fail_on)
                reader(path)
        except MvbenchError:
            refused += 1
        except Exception as e:                       # noqa: BLE001 - the point of the test
            opts = "".join(f", {k}=..." for k in options)
            raise AssertionError(f"{getattr(reader, '__name__', 'reader')} raised {type(e).__name__} on {label} "
                                 f"(replay: tests/fuzzing.py replay(data, {seed}, i{opts}))\n"
                                 + "".join(traceback.format_exception(e)[-3:])) from None
    return refused


#: values a mutated field may take: integers around 2^53 and 2^63, exponents, signs, junk
FIELDS = [b"9007199254740993", b"9007199254740992", b"9223372036854775807", b"9223372036854775808",
          b"18446744073709551617", b"1" + b"0" * 30, b"9.007199254740993e15", b"9.3e18", b"1e19", b"1e400",
          b"-1", b"-0", b"+7", b"0.5", b"7.000000", b"1e2", b"", b" ", b"nan", b"-inf", b"1_0", b"0x10",
          b"true", b"null", b'"3"', b"[]", b"{}", b"1.5e-400"]


def field_mutants(data: bytes, seed: int, n: int, sep: bytes = b","):
    """(label, bytes) with 1-3 fields of the data lines replaced by :data:`FIELDS` values (a field
    is a ``sep``-separated token of a line; JSON values are tokens between ':' and ',' or '}')."""
    rng = random.Random(seed)
    lines = data.split(b"\n")
    for i in range(n):
        out = list(lines)
        for _ in range(rng.randint(1, 3)):
            k = rng.randrange(len(out))
            toks = out[k].split(sep)
            if len(toks) < 2:
                continue
            j = rng.randrange(len(toks))
            toks[j] = rng.choice(FIELDS)
            out[k] = sep.join(toks)
        yield f"seed={seed} field-mutant={i}", b"\n".join(out)


def assert_same_or_refused(reader, reference, same, path, blobs) -> int:
    """For each (label, bytes) of ``blobs``: ``reader(path)`` either raises a one-line MvbenchError
    or returns what ``reference(bytes)`` (an independent, exact reading) returns, compared with
    ``same(got, want)``; return how many were refused. ``reference`` returns None where it cannot
    read the file, and a reader that accepts such a file fails the test."""
    refused = 0
    for label, blob in blobs:
        path.write_bytes(blob)
        try:
            got = reader(path)
        except MvbenchError as e:
            refused += 1
            assert "\n" not in str(e), f"{label}: a multi-line error: {e}"
            continue
        except Exception as e:                       # noqa: BLE001 - the point of the test
            raise AssertionError(f"{reader.__name__} raised {type(e).__name__} on {label}\n"
                                 + "".join(traceback.format_exception(e)[-3:])) from None
        want = reference(blob)
        assert want is not None, f"{label}: read, but the reference cannot read it: {blob[:200]!r}"
        assert same(got, want), f"{label}: read differently from the exact reference"
    return refused


# ---------------------------------------------------------------------------------------------
# field-level mutations of a parsed document (a leaderboard result): types, values, free text
# ---------------------------------------------------------------------------------------------
#: values a field is replaced by: other types, out-of-range numbers, multi-line and marked-up text,
#: paths that climb out or name nothing
FIELD_VALUES = (None, -1, 0, 1, 2.5, -0.5, 1e308, 10 ** 30, "", "x", "0", "a\nb", "<b>x</b> | y", "\u2028",
                True, False, [], {}, [1, 2], [None], {"a": 1}, "../x.txt", "$MVBENCH_DATA/none.txt")


def _leaf_paths(obj, prefix=()):
    """Paths (tuples of keys / indices) to every value of a parsed JSON document, containers included;
    long lists contribute their first three items only."""
    out = [prefix] if prefix else []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _leaf_paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):
            out += _leaf_paths(v, prefix + (i,))
    return out


def document_mutants(doc, seed: int, n: int):
    """(label, mutated copy) of ``doc``: one field replaced by a :data:`FIELD_VALUES` value, or deleted."""
    import copy

    rng = random.Random(seed)
    paths = _leaf_paths(doc)
    for i in range(n):
        d = copy.deepcopy(doc)
        path = rng.choice(paths)
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        if isinstance(parent, dict) and rng.random() < 0.15:
            del parent[path[-1]]
            what = "deleted"
        else:
            value = copy.deepcopy(rng.choice(FIELD_VALUES))
            parent[path[-1]] = value
            what = f"= {value!r:.40}"
        yield f"seed={seed} mutant={i} {'.'.join(map(str, path))} {what}", d


def assert_fields_total(accept, doc, seed: int, n: int) -> int:
    """Call ``accept(mutant)`` on ``n`` field mutants of ``doc`` (it checks what an accepted mutant
    gives); return how many were refused with a one-line MvbenchError. Any other exception, or an
    error message of several lines, fails with the mutation's label (replay: document_mutants(doc, seed, n))."""
    refused = 0
    for label, d in document_mutants(doc, seed, n):
        try:
            accept(d)
        except MvbenchError as e:
            if "\n" in str(e):
                raise AssertionError(f"{label}: the error is not one line: {str(e)!r:.300}") from None
            refused += 1
        except Exception as e:                       # noqa: BLE001 - the point of the test
            raise AssertionError(f"{accept.__name__} raised {type(e).__name__} on {label}\n"
                                 + "".join(traceback.format_exception(e)[-3:])) from None
    return refused
