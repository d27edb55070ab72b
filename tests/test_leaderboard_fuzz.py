"""Leaderboard readers under seeded random mutations of real files: a result or an MvbenchError.

Byte flips, insertions, deletions, repeated chunks and truncations (``fuzzing.mutants``) of a
committed run file (and of the eval result inside it) go through every reader of the leaderboard:
``read_json`` + ``validate_result`` (what ``add`` reads first), ``load_run`` and ``collect`` of a
folder holding the mutated run (hashes re-computed, so the mutation reaches the fields behind the
hash check). Never another exception; and each test bounds how many mutants were refused, so a
reader that silently takes a corrupt file fails it.
"""
from __future__ import annotations

import copy
import json
import random
import shutil
from pathlib import Path

import pytest

from fuzzing import assert_total, mutants
from mvbench.errors import MvbenchError
from mvbench.leaderboard import collect
from mvbench.leaderboard.records import load_run, read_json, record_sha256, sha256_json, validate_result

REPO = Path(__file__).resolve().parents[1]
LB = REPO / "leaderboard"
SEED = 20261215
BUDGET = 300          # mutations per reader (the whole file stays well under 10 s)
RUN = LB / "runs" / "mvdet-demo-wildtrack-nomask-strict.json"
#: the byte mutations of these files: JSON-ish tokens inserted, and bytes flipped half the time to
#: JSON characters (digits, signs, quotes, brackets), which keep a mutant parseable more often
OPTIONS = {"tokens": [b"-", b"0", b"1e400", b"NaN", b"null", b"true", b'"x"', b"[", b"{", b"}", b"]", b",",
                      b"\\u0000"],
           "alphabet": b'0123456789-.eE"{}[],:ntfNI '}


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


def test_result_reader_survives_mutations(tmp_path):
    """Most byte mutants of an eval result are refused; an edited digit of a number, or of free
    text, can leave a valid result."""
    result = json.dumps(json.loads(RUN.read_text())["result"], indent=1).encode()

    def read(p):
        validate_result(read_json(p), p)

    refused = assert_total(read, tmp_path / "result.json", result, SEED + 1, BUDGET, **OPTIONS)
    assert BUDGET * 3 // 4 < refused < BUDGET


def test_run_file_reader_survives_mutations(tmp_path):
    """Every byte mutant of a run file is refused but the few that change nothing the two hashes
    cover (whitespace between the fields)."""
    refused = assert_total(load_run, tmp_path / RUN.name, RUN.read_bytes(), SEED + 2, BUDGET, **OPTIONS)
    assert refused >= 0.95 * BUDGET


def test_board_folder_survives_mutated_runs_behind_valid_hashes(tmp_path):
    """The mutation is re-hashed, so it reaches the board-fit and rendering code behind load_run:
    mostly field-level mutations (they get past the parser), else byte mutants, re-hashed where
    they still parse and written as they are where not. Some are refused, some rendered."""
    from mvbench.leaderboard.publish import texts
    d = tmp_path / "lb"
    (d / "runs").mkdir(parents=True)
    shutil.copy(LB / "boards.json", d)
    target = d / "runs" / RUN.name

    original = json.loads(RUN.read_text())
    rng = random.Random(SEED + 4)
    refused = 0
    for label, blob in mutants(RUN.read_bytes(), SEED + 3, BUDGET, **OPTIONS):
        if rng.random() < 0.7:
            rec = mutate_tree(copy.deepcopy(original), rng)
            label += f" replaced by the field mutation {_diff(original, rec)}"
        else:
            try:
                rec = json.loads(blob)
            except (ValueError, RecursionError):
                rec = blob
        if isinstance(rec, dict) and isinstance(rec.get("result"), dict):
            try:
                rec["result_sha256"] = sha256_json(rec["result"])
                rec["sha256"] = record_sha256(rec)
            except MvbenchError:                 # NaN / inf cannot be hashed: the stale hashes stay
                pass
        target.write_bytes(rec if isinstance(rec, bytes) else json.dumps(rec).encode())
        try:
            boards, entries = collect(d)
            texts(boards, entries, "MODA", boards.ids(), "", False)
        except MvbenchError:
            refused += 1
        except Exception as e:  # noqa: BLE001 - the point of the test
            import traceback
            where = traceback.extract_tb(e.__traceback__)[-1]
            pytest.fail(f"{label}: {type(e).__name__}: {e} at {where.filename}:{where.lineno}")
    assert BUDGET // 2 < refused < BUDGET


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
    unmutated result (its re-evaluation reproduced them); never another exception, and at least nine
    in ten are refused."""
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

    n = 60
    refused = assert_fields_total(add_mutant, doc, SEED, n)
    # add re-evaluates the result and checks every field, so nearly every mutation is refused; a
    # changed free-text field could be taken, hence a share rather than all
    assert refused >= 0.9 * n and refused + len(accepted) == n
