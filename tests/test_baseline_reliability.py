"""Reliability of `mvbench baseline train|predict`: bad input is one line on stderr and exit 2,
never a traceback or a hang; outputs go through mvbench.fileio (special files refused)."""
from __future__ import annotations

import json
import math
import os
import signal
from contextlib import contextmanager

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from clirun import run  # noqa: E402
from mvbench.errors import DataError, MvbenchError, UsageError  # noqa: E402

TINY = ["--config", "tiny", "--epochs", "1", "--no-appearance", "--standing-point", "bottom", "--max-frames", "4",
        "--quiet", "--threads", "1"]




def one_line_error(capsys, *names):
    """The command's stderr is one `mvbench: error:` line (no traceback) naming each of ``names``."""
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("mvbench: error:"), err
    assert "Traceback" not in err
    for n in names:
        assert str(n) in lines[0], (n, lines[0])
    return lines[0]


@contextmanager
def no_hang(seconds=60):
    """Fail (instead of blocking the suite) if the block takes longer than ``seconds``."""
    def boom(*_):
        raise AssertionError(f"blocked for {seconds} s")
    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture(scope="module")
def trained(tmp_path_factory, wildtrack_root):
    out = tmp_path_factory.mktemp("blr") / "run"
    assert run(["baseline", "train", str(wildtrack_root), "--out", str(out), *TINY]) == 0
    return out


@pytest.fixture
def one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def predict_argv(root, ckpt, out, *extra):
    return ["baseline", "predict", str(root), "--ckpt", str(ckpt), "--out", str(out), *extra]


# ---- checkpoints ---------------------------------------------------------------------------
def test_missing_checkpoint_is_one_line_naming_it(wildtrack_root, tmp_path, capsys):
    ck = tmp_path / "none.pt"
    assert run(predict_argv(wildtrack_root, ck, tmp_path / "p.csv")) == 2
    one_line_error(capsys, ck)
    assert not (tmp_path / "p.csv").exists()


def test_truncated_checkpoint_is_refused(trained, wildtrack_root, tmp_path, capsys):
    ck = tmp_path / "cut.pt"
    data = (trained / "model.pt").read_bytes()
    for cut in (0, 10, len(data) // 2, len(data) - 7):
        ck.write_bytes(data[:cut])
        assert run(predict_argv(wildtrack_root, ck, tmp_path / "p.csv")) == 2, cut
        one_line_error(capsys, ck)


def test_json_file_as_a_checkpoint_is_refused(wildtrack_root, tmp_path, capsys):
    ck = tmp_path / "model.pt"
    ck.write_text(json.dumps({"format": "mvbench-mvchm", "config": {}}))
    assert run(predict_argv(wildtrack_root, ck, tmp_path / "p.csv")) == 2
    one_line_error(capsys, ck)


def test_another_programs_checkpoint_is_refused(wildtrack_root, tmp_path, capsys):
    ck = tmp_path / "other.pt"
    torch.save({"state_dict": {"w": torch.zeros(3)}, "epoch": 4}, ck)
    assert run(predict_argv(wildtrack_root, ck, tmp_path / "p.csv")) == 2
    assert "not an mvbench baseline checkpoint" in one_line_error(capsys, ck)


def test_checkpoint_whose_weights_belong_to_another_config_is_refused(trained, wildtrack_root, tmp_path, capsys):
    ckpt = torch.load(trained / "model.pt", weights_only=False)
    ckpt["config"] = {**ckpt["config"], "pfn": 32, "blocks": [32, 64, 128], "name": "cpu"}
    ck = tmp_path / "mixed.pt"
    torch.save(ckpt, ck)
    assert run(predict_argv(wildtrack_root, ck, tmp_path / "p.csv")) == 2
    assert "do not fit" in one_line_error(capsys, ck)


def test_checkpoint_with_an_impossible_config_is_refused(trained, tmp_path):
    from mvbench.baseline.checkpoint import load_checkpoint
    ckpt = torch.load(trained / "model.pt", weights_only=False)
    for key, bad in (("lr", math.nan), ("epochs", 0), ("depth", "cube"), ("pillar", -0.2)):
        torch.save({**ckpt, "config": {**ckpt["config"], key: bad}}, tmp_path / "bad.pt")
        with pytest.raises(DataError, match="bad.pt"):
            load_checkpoint(tmp_path / "bad.pt")


def test_checkpoint_of_another_camera_rig_predicts_saying_what_differs(trained, wildtrack, tmp_path):
    from mvbench.baseline.predict import Predictor
    ckpt = torch.load(trained / "model.pt", weights_only=False)
    torch.save({**ckpt, "n_views": 3}, tmp_path / "three.pt")
    p = Predictor.from_checkpoint(tmp_path / "three.pt")
    p.pipeline(wildtrack)
    assert any("another rig" in n and "a rig of 3" in n for n in p.notes), p.notes
    torch.save({**ckpt, "n_views": 3, "config": {**ckpt["config"], "coverage": True}}, tmp_path / "cov.pt")
    with pytest.raises((UsageError, MvbenchError), match="coverage"):
        Predictor.from_checkpoint(tmp_path / "cov.pt").pipeline(wildtrack)


def test_fifo_as_checkpoint_does_not_hang(wildtrack_root, tmp_path, capsys):
    fifo = tmp_path / "model.pt"
    os.mkfifo(fifo)
    with no_hang():
        assert run(predict_argv(wildtrack_root, fifo, tmp_path / "p.csv")) == 2
    assert "FIFO" in one_line_error(capsys, fifo)


def test_fifo_as_boxes_file_does_not_hang(trained, wildtrack_root, tmp_path, capsys):
    fifo = tmp_path / "boxes.csv"
    os.mkfifo(fifo)
    with no_hang():
        assert run(predict_argv(wildtrack_root, trained / "model.pt", tmp_path / "p.csv", "--boxes", str(fifo))) == 2
    assert "FIFO" in one_line_error(capsys, fifo)


def test_resume_from_a_damaged_last_pt_is_refused(trained, wildtrack_root, tmp_path, capsys):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "last.pt").write_bytes((trained / "last.pt").read_bytes()[:1000])
    argv = ["baseline", "train", str(wildtrack_root), "--out", str(run_dir), "--resume", "--quiet"]
    assert run(argv) == 2
    one_line_error(capsys, run_dir / "last.pt")


def test_resume_with_another_config_is_refused_not_ignored(trained, wildtrack_root, capsys):
    for extra in (["--config", "cpu"], ["--depth", "plane"], ["--lr", "0.5"]):
        argv = ["baseline", "train", str(wildtrack_root), "--out", str(trained), "--resume", "--quiet", *extra]
        assert run(argv) == 2, extra
        assert "resumed run keeps its config" in one_line_error(capsys)


def test_resume_on_another_dataset_or_other_frames_is_refused(trained, wildtrack_root, data_root, capsys):
    other = data_root / "multiviewx_demo_v1"
    argv = ["baseline", "train", str(other), "--out", str(trained), "--resume", "--quiet"]
    assert run(argv) == 2
    assert "differs from the checkpoint" in one_line_error(capsys, other)
    argv = ["baseline", "train", str(wildtrack_root), "--out", str(trained), "--resume", "--quiet", "--max-frames", "9"]
    assert run(argv) == 2
    assert "--max-frames" in one_line_error(capsys)


# ---- nonsense numbers ----------------------------------------------------------------------
BAD_TRAIN = [["--epochs", "0"], ["--epochs", "-3"], ["--threads", "-1"], ["--threads", "0"], ["--lr", "nan"],
             ["--lr", "-0.1"], ["--lr", "inf"], ["--max-frames", "0"], ["--seed", "-1"], ["--sample-rate", "nan"],
             ["--sample-rate", "0"], ["--jitter", "-1"], ["--jitter", "nan"], ["--miss", "1.5"], ["--false", "nan"],
             ["--height", "tall"], ["--height", "fixed:nan"], ["--device", "bogus"]]


@pytest.mark.parametrize("bad", BAD_TRAIN, ids=[" ".join(b) for b in BAD_TRAIN])
def test_train_refuses_nonsense_numbers_before_touching_anything(bad, wildtrack_root, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["baseline", "train", str(wildtrack_root), "--out", str(out), "--config", "tiny", "--quiet", *bad]
    assert run(argv) == 2
    one_line_error(capsys)
    assert not out.exists()


def test_train_refuses_cuda_where_there_is_none(wildtrack_root, tmp_path, capsys):
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    assert run(["baseline", "train", str(wildtrack_root), "--out", str(tmp_path / "r"), "--device", "cuda"]) == 2
    assert "CUDA" in one_line_error(capsys)


def test_python_callers_get_the_same_errors(wildtrack_root, tmp_path):
    from mvbench.baseline.predict import baseline_predict
    from mvbench.baseline.train import baseline_train
    for kw in ({"epochs": 0}, {"threads": -2}, {"lr": math.nan}, {"seed": -1}, {"max_frames": 0}, {"miss": 2.0},
               {"config": "huge"}, {"epochs": 1.5}, {"lr": "fast"}):
        with pytest.raises(UsageError):
            baseline_train(wildtrack_root, tmp_path / "r", **kw)
    with pytest.raises(UsageError, match="--out"):
        baseline_train(wildtrack_root)
    assert not (tmp_path / "r").exists()
    with pytest.raises(UsageError, match="--ckpt"):
        baseline_predict(wildtrack_root)
    for frames in (["x"], [1800.5], 1800):
        with pytest.raises(UsageError, match="frame"):
            baseline_predict(wildtrack_root, tmp_path / "model.pt", frames=frames)
    for kw in ({"threshold": math.nan}, {"threshold": 1.5}, {"seed": -1}, {"threads": 0}, {"split": "val"}):
        with pytest.raises(UsageError):
            baseline_predict(wildtrack_root, tmp_path / "model.pt", **kw)


BAD_PREDICT = [["--threshold", "nan"], ["--threshold", "-0.5"], ["--seed", "-1"], ["--threads", "0"],
               ["--sample-rate", "2"], ["--miss", "-1"], ["--depth", "cube"], ["--standing-point", "feet"],
               ["--device", "bogus"]]


@pytest.mark.parametrize("bad", BAD_PREDICT, ids=[" ".join(b) for b in BAD_PREDICT])
def test_predict_refuses_nonsense_numbers(bad, trained, wildtrack_root, tmp_path, capsys):
    out = tmp_path / "p.csv"
    assert run(predict_argv(wildtrack_root, trained / "model.pt", out, *bad)) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len([ln for ln in err.splitlines() if ln.startswith(("mvbench: error", "Error"))]) == 1
    assert not out.exists()


# ---- outputs -------------------------------------------------------------------------------
def test_predict_with_force_does_not_replace_a_fifo_or_a_link(trained, wildtrack_root, tmp_path, capsys):
    fifo = tmp_path / "p.csv"
    os.mkfifo(fifo)
    with no_hang():
        assert run(predict_argv(wildtrack_root, trained / "model.pt", fifo, "--force")) == 2
    one_line_error(capsys, fifo)
    assert fifo.is_fifo()
    target = tmp_path / "target.csv"
    target.write_text("keep\n")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    assert run(predict_argv(wildtrack_root, trained / "model.pt", link, "--force")) == 2
    one_line_error(capsys, link)
    assert link.is_symlink() and target.read_text() == "keep\n"


def test_predict_into_a_missing_folder_is_an_error(trained, wildtrack_root, tmp_path, capsys):
    out = tmp_path / "no" / "such" / "p.csv"
    assert run(predict_argv(wildtrack_root, trained / "model.pt", out)) == 2
    one_line_error(capsys, out)
    assert not (tmp_path / "no").exists()


def test_predict_dash_writes_csv_to_stdout(trained, wildtrack_root, tmp_path, capsys, one_thread):
    from mvbench.baseline.predict import baseline_predict
    baseline_predict(wildtrack_root, trained / "model.pt", out=tmp_path / "p.csv", frames=[1800], threshold=0.0)
    capsys.readouterr()
    assert run(predict_argv(wildtrack_root, trained / "model.pt", "-", "--threshold", "0", "--split", "test")) == 0
    cap = capsys.readouterr()
    assert cap.out.startswith((tmp_path / "p.csv").read_text().splitlines()[0])  # the CSV header, on stdout
    assert "detections in" in cap.err and "detections in" not in cap.out
    assert not (tmp_path.parent / "-").exists() and not os.path.exists("-")


def test_train_into_a_missing_parent_folder_is_an_error(wildtrack_root, tmp_path, capsys):
    out = tmp_path / "no" / "run"
    assert run(["baseline", "train", str(wildtrack_root), "--out", str(out), *TINY]) == 2
    one_line_error(capsys, out)
    assert not (tmp_path / "no").exists()


def test_train_into_a_file_is_an_error(wildtrack_root, tmp_path, capsys):
    out = tmp_path / "run"
    out.write_text("not a folder\n")
    assert run(["baseline", "train", str(wildtrack_root), "--out", str(out), *TINY, "--force"]) == 2
    assert "Traceback" not in capsys.readouterr().err  # click's own usage error for a file given as a folder
    from mvbench.baseline.train import baseline_train
    with pytest.raises(UsageError, match="not a folder"):
        baseline_train(wildtrack_root, out, config="tiny", force=True, quiet=True)
    assert out.read_text() == "not a folder\n"


def test_forced_retrain_refuses_a_fifo_in_the_run_folder(wildtrack_root, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    os.mkfifo(out / "log.jsonl")
    with no_hang():
        assert run(["baseline", "train", str(wildtrack_root), "--out", str(out), *TINY, "--force"]) == 2
    one_line_error(capsys, out / "log.jsonl")
    assert (out / "log.jsonl").is_fifo()


def test_forced_retrain_refuses_a_linked_checkpoint_before_training(wildtrack_root, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (tmp_path / "elsewhere.pt").write_bytes(b"keep")
    (out / "model.pt").symlink_to(tmp_path / "elsewhere.pt")
    assert run(["baseline", "train", str(wildtrack_root), "--out", str(out), *TINY, "--force"]) == 2
    one_line_error(capsys, out / "model.pt")
    assert (tmp_path / "elsewhere.pt").read_bytes() == b"keep" and not (out / "config.json").exists()


def test_forced_retrain_starts_a_new_log(trained, wildtrack_root, tmp_path):
    out = tmp_path / "run"
    assert run(["baseline", "train", str(wildtrack_root), "--out", str(out), *TINY]) == 0
    assert run(["baseline", "train", str(wildtrack_root), "--out", str(out), *TINY, "--force"]) == 0
    log = (out / "log.jsonl").read_text().splitlines()
    assert [json.loads(line)["epoch"] for line in log] == [1]
    # checkpoints are loaded with torch's weights-only unpickler and still read back
    from mvbench.baseline.checkpoint import load_checkpoint
    assert load_checkpoint(out / "model.pt")["epoch"] == 0


def test_errors_are_mvbench_errors_for_python_callers(tmp_path):
    from mvbench.baseline.checkpoint import load_checkpoint
    (tmp_path / "x.pt").write_bytes(b"\x80\x04garbage")
    with pytest.raises(MvbenchError, match="x.pt"):
        load_checkpoint(tmp_path / "x.pt")


# ---- fuzz: the checkpoint reader -----------------------------------------------------------
FUZZ_SEED = 11
FUZZ_CASES = 40


def test_fuzzed_checkpoints_load_or_raise_mvbench_errors(trained, wildtrack, tmp_path, one_thread):
    """Seeded byte mutations of a real checkpoint (``fuzzing.mutants``): a prediction or an
    MvbenchError, never another exception. Insertions, deletions, repeats and truncations move the
    zip archive's records: nearly all are refused. Flipped bytes and bits mostly land in the weights,
    which is another model and predicts (torch does not check the archive's checksums on load), so
    only some of those may be refused: those that hit the archive's records or the pickled settings."""
    from fuzzing import assert_total
    from mvbench.baseline.predict import Predictor

    def predict(ck):
        Predictor.from_checkpoint(ck).predict_frame(wildtrack, 1800)

    data, ck = (trained / "model.pt").read_bytes(), tmp_path / "fuzz.pt"
    moved = assert_total(predict, ck, data, FUZZ_SEED, FUZZ_CASES, kinds=("insert", "delete", "splice", "truncate"))
    flipped = assert_total(predict, ck, data, FUZZ_SEED + 1, FUZZ_CASES // 2, kinds=("flip", "bitflip"))
    assert moved >= 0.9 * FUZZ_CASES and flipped < FUZZ_CASES // 2


def _predicts_or_raises_mvbench_error(Predictor, ck, wildtrack, label: str) -> bool:
    """Load checkpoint ``ck`` and predict a frame: an MvbenchError is fine (True: refused), anything
    else fails."""
    try:
        Predictor.from_checkpoint(ck).predict_frame(wildtrack, 1800)
    except MvbenchError:
        return True
    except Exception as e:  # pragma: no cover - the failure report
        pytest.fail(f"{label}: {type(e).__name__}: {e}")
    return False


STRANGE = [None, -1, 0, math.nan, math.inf, "x", [], {}, 10**12, True, 2.5, [1, "a"], {"a": 1}, [-1, 5], [3],
           [0, 0], [10**6, 10**6]]


def test_checkpoints_with_strange_values_load_or_raise_mvbench_errors(trained, wildtrack, tmp_path, one_thread):
    """Seeded edits of a real checkpoint's fields (config, pillar grid, grid, top level) to values
    of the wrong type, size or sign: a prediction or an MvbenchError, never another exception; most
    are refused."""
    import copy

    from mvbench.baseline.predict import Predictor
    base = torch.load(trained / "model.pt", weights_only=False)
    rng = np.random.default_rng(FUZZ_SEED)
    ck = tmp_path / "edited.pt"
    refused = 0
    for case in range(FUZZ_CASES):
        c = copy.deepcopy(base)
        r = rng.random()
        where = c["config"] if r < 0.4 else c["pillar_grid"] if r < 0.6 else c["grid"] if r < 0.7 else c
        key = sorted(where)[int(rng.integers(len(where)))]
        where[key] = STRANGE[int(rng.integers(len(STRANGE)))]
        torch.save(c, ck)
        refused += _predicts_or_raises_mvbench_error(Predictor, ck, wildtrack,
                                                     f"seed {FUZZ_SEED}, case {case} ({key} = {where[key]!r})")
    # fields prediction does not read (training's heatmap sigma, the validation record, the dataset
    # name) may hold anything; most edits are refused
    assert 0.6 * FUZZ_CASES < refused < FUZZ_CASES


def test_an_all_zero_heatmap_decodes_to_finite_positions_without_warnings():
    import warnings

    from mvbench.baseline.decode import decode
    from mvbench.baseline.pillars import PillarGrid
    pg = PillarGrid((0.0, 0.0), 0.1, (6, 8))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        xy, score = decode(np.zeros((6, 8), np.float32), pg, threshold=0.0, nms=3)
    assert len(xy) > 0 and np.isfinite(xy).all() and (score == 0).all()
