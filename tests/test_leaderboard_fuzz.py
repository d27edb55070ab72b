"""Leaderboard readers under seeded random mutations of real files: a result or an MvbenchError.

Byte flips, insertions and truncations of a committed run file (and of the eval result inside
it) go through every reader of the leaderboard: ``read_json`` + ``validate_result`` (what
``add`` reads first), ``load_run`` and ``collect`` of a folder holding the mutated run (hashes
re-computed, so the mutation reaches the fields behind the hash check). Never another exception.
"""
from __future__ import annotations

import copy
import json
import random
import shutil
from pathlib import Path

import pytest

from mvbench.errors import MvbenchError
from mvbench.leaderboard import collect
from mvbench.leaderboard.records import load_run, read_json, record_sha256, sha256_json, validate_result

REPO = Path(__file__).resolve().parents[1]
LB = REPO / "leaderboard"
SEED = 20261215
BUDGET = 300          # mutations per reader (the whole file stays well under 5 s)
RUN = LB / "runs" / "mvdet-demo-wildtrack-nomask-strict.json"


def mutate(data: bytes, rng: random.Random) -> bytes:
    """One to four byte flips, insertions (of JSON-ish bytes) or a truncation."""
    b = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.random()
        i = rng.randrange(len(b)) if b else 0
        if op < 0.45 and b:
            b[i] = rng.randrange(256) if rng.random() < 0.5 else rng.choice(b'0123456789-.eE"{}[],:ntfNI ')
        elif op < 0.9:
            b[i:i] = bytes(rng.choice([b"-", b"0", b"1e400", b"NaN", b"null", b"true", b'"x"', b"[", b"{",
                                       b"}", b"]", b",", b"\\u0000", bytes([rng.randrange(256)])]))
        else:
            del b[rng.randrange(len(b) + 1):]
    return bytes(b)


ODD_VALUES = (None, -1, 0, 1, 2.5, 1e308, -1e308, 10 ** 30, "", "x", "\u0000", True, False, [], {}, [None, None],
              [5.0, 1.0], [1, 2, 3], {"a": 1}, "../../etc/passwd", "NaN")


def mutate_tree(obj, rng: random.Random):
    """Replace, delete or retype one to three random fields of a parsed JSON document (in place)."""
    for _ in range(rng.randint(1, 3)):
        parent, key, cur = None, None, obj
        while isinstance(cur, (dict, list)) and cur and (parent is None or rng.random() < 0.8):
            parent = cur
            key = rng.choice(list(cur)) if isinstance(cur, dict) else rng.randrange(len(cur))
            cur = cur[key]
        if parent is None:
            return obj
        if isinstance(parent, dict) and rng.random() < 0.2:
            del parent[key]
        else:
            parent[key] = copy.deepcopy(rng.choice(ODD_VALUES))
    return obj


def _cases(source: bytes, salt: int):
    rng = random.Random(SEED + salt)
    for k in range(BUDGET):
        yield k, mutate(source, rng)


def _expect_result_or_mvbench_error(fn, data: bytes, k: int, salt: int, shown=None):
    try:
        fn(data)
    except MvbenchError:
        pass
    except Exception as e:  # noqa: BLE001 - the point of the test
        import traceback
        where = traceback.extract_tb(e.__traceback__)[-1]
        what = shown() if shown else f"mutated bytes: {data[:300]!r}..."
        pytest.fail(f"seed {SEED + salt}, case {k}: {type(e).__name__}: {e} at {where.filename}:{where.lineno} ({what})")


def test_result_reader_survives_mutations(tmp_path):
    result = json.dumps(json.loads(RUN.read_text())["result"], indent=1).encode()
    p = tmp_path / "result.json"

    def read(data):
        p.write_bytes(data)
        validate_result(read_json(p), p)

    for k, data in _cases(result, 1):
        _expect_result_or_mvbench_error(read, data, k, 1)


def test_run_file_reader_survives_mutations(tmp_path):
    p = tmp_path / RUN.name

    def read(data):
        p.write_bytes(data)
        load_run(p)

    for k, data in _cases(RUN.read_bytes(), 2):
        _expect_result_or_mvbench_error(read, data, k, 2)


def test_board_folder_survives_mutated_runs_behind_valid_hashes(tmp_path):
    """The mutation is re-hashed, so it reaches the board-fit and rendering code behind load_run."""
    d = tmp_path / "lb"
    (d / "runs").mkdir(parents=True)
    shutil.copy(LB / "boards.json", d)
    target = d / "runs" / RUN.name

    original = json.loads(RUN.read_text())
    rng = random.Random(SEED + 4)
    last = {"diff": ""}

    def read(data):
        if rng.random() < 0.7:            # mostly field-level mutations: they get past the parser
            rec = mutate_tree(copy.deepcopy(original), rng)
            last["diff"] = _diff(original, rec)
        else:
            last["diff"] = "byte mutation"
            try:
                rec = json.loads(data)
            except (ValueError, RecursionError):
                return
        if isinstance(rec, dict) and isinstance(rec.get("result"), dict):
            rec["result_sha256"] = sha256_json(rec["result"])
            rec["sha256"] = record_sha256(rec)
        target.write_text(json.dumps(rec))
        from mvbench.leaderboard.publish import texts
        boards, entries = collect(d)
        texts(boards, entries, "MODA", boards.ids(), "", False)

    def guarded(data):
        try:
            read(data)
        except ValueError as e:      # NaN / inf that json.dumps cannot hash: not a reader's case
            if "JSON compliant" in str(e):
                return
            raise

    for k, data in _cases(RUN.read_bytes(), 3):
        _expect_result_or_mvbench_error(guarded, data, k, 3, shown=lambda: last["diff"])


def _diff(a, b, where="") -> str:
    """The fields where two parsed documents differ (for the failure message)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return "; ".join(filter(None, (_diff(a.get(k), b.get(k), f"{where}.{k}") for k in sorted(set(a) | set(b)))))
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return "; ".join(filter(None, (_diff(x, y, f"{where}.{i}") for i, (x, y) in enumerate(zip(a, b)))))
    return "" if a == b and type(a) is type(b) else f"{where}: {a!r:.60} -> {b!r:.60}"


def test_add_takes_or_refuses_every_field_mutation_of_a_result(board, tmp_path):
    """Seeded field mutations of a real eval result (types, values, free text, deletions) through
    ``add``: each is refused with a one-line MvbenchError, or added with the very numbers of the
    unmutated result (its re-evaluation reproduced them); never another exception."""
    from conftest import need_data
    from mvbench.evaluation.run import evaluate_files
    from mvbench.leaderboard import add

    from fuzzing import assert_fields_total

    pred = need_data("predictions", "mvdet_wildtrack", "test-demo.txt")
    doc = evaluate_files([str(pred)], dataset="wildtrack", bootstrap=20).document()
    numbers = lambda m: (m["counts"], m["metrics"], m["ci"], m["frames"])    # noqa: E731
    want = numbers(doc["methods"][0])
    src = tmp_path / "mutant.json"
    accepted = []

    def add_mutant(mutant):
        src.write_text(json.dumps(mutant))
        [run] = add(src, board, name="fuzz", force=True)
        assert numbers(load_run(run).method) == want
        accepted.append(run)

    refused = assert_fields_total(add_mutant, doc, SEED, 60)
    assert refused > 0 and refused + len(accepted) == 60
