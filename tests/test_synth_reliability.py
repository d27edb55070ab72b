"""mvbench synth under hostile use: interrupted runs, bad arguments, impossible crowds."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cv2")

from mvbench.datasets import load_dataset  # noqa: E402
from mvbench.errors import MvbenchError, UsageError  # noqa: E402
from mvbench.synth import output, scene  # noqa: E402
from mvbench.synth.people import MIN_SEP, Region, place, simulate_people  # noqa: E402
from mvbench.synth.rig import make_rig  # noqa: E402
from mvbench.synth.scene import MARKER, PARTIAL, synth  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SMALL = ["--rig", "multiviewx", "--people", "4", "--outside", "1", "--scale", "0.05", "--quiet"]


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _work_files(parent: Path, name: str, sub: str) -> int:
    return sum(len(list((w / sub).glob("*"))) for w in parent.glob(f".{name}.mvbench-synth-*.tmp") if (w / sub).is_dir())


def _state(out: Path):
    """None (absent) or (frames the loader reads, frames the marker promises)."""
    if not out.exists():
        return None
    ds = load_dataset(out)
    return ds.frames, json.loads((out / MARKER).read_text())["frames"]["count"]


def _run_and_kill(out: Path, frames: int, sub: str, n: int, extra=()):
    """Start `python -m mvbench synth OUT`, SIGKILL it once ``n`` files are in the work folder's
    ``sub`` (or when it ends first); returns True when it was killed."""
    proc = subprocess.Popen([sys.executable, "-m", "mvbench", "synth", str(out), "--frames", str(frames), *SMALL,
                             *extra], env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    try:
        while proc.poll() is None and time.monotonic() - t0 < 120:
            if _work_files(out.parent, out.name, sub) >= n:
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                return True
            time.sleep(0.002)
        proc.wait(timeout=60)
        return False
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


KILL_POINTS = [("Image_subsets/C1", 3), ("annotations_positions", 4), ("annotations_positions", 9),
               ("truth/frames", 10)]


@pytest.mark.parametrize("sub,n", KILL_POINTS, ids=[f"{s}-{n}" for s, n in KILL_POINTS])
def test_a_killed_synth_never_leaves_a_folder_that_loads_as_complete(tmp_path, sub, n):
    out = tmp_path / "set"
    _run_and_kill(out, 10, sub, n)
    st = _state(out)
    assert st is None or (len(st[0]) == st[1] == 10)   # absent, or whole (the run ended first)
    # the next run cleans up after the dead one and writes a whole set
    synth(out, rig="multiviewx", frames=2, people=2, outside=0, scale=0.05, force=True)
    assert _state(out) == ([0, 1], 2)
    assert not list(tmp_path.glob(".set.mvbench-synth-*"))


@pytest.mark.parametrize("sub,n", KILL_POINTS[1:3], ids=[f"{s}-{n}" for s, n in KILL_POINTS[1:3]])
def test_a_killed_synth_with_force_leaves_the_previous_set_or_nothing(tmp_path, sub, n):
    out = tmp_path / "set"
    synth(out, rig="multiviewx", frames=3, people=2, outside=0, scale=0.05)
    before = {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    killed = _run_and_kill(out, 10, sub, n, extra=["--force"])
    if not out.exists():
        return          # killed between the two renames: the old set waits beside it, hidden
    if killed and (out / MARKER).is_file() and json.loads((out / MARKER).read_text())["frames"]["count"] == 3:
        assert {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    else:
        assert _state(out) == (list(range(10)), 10)


def test_a_failed_synth_leaves_no_folder_and_no_work_folder(tmp_path, monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("disk full")
    monkeypatch.setattr(scene, "write_truth_tables", boom)
    with pytest.raises(RuntimeError):
        synth(tmp_path / "set", rig="multiviewx", frames=2, people=2, outside=0, scale=0.05)
    assert list(tmp_path.iterdir()) == []


def test_force_never_writes_into_a_folder_that_synth_did_not_make(tmp_path):
    out = tmp_path / "set"
    (out / "truth").mkdir(parents=True)
    (out / "truth" / "notes.txt").write_text("mine")
    with pytest.raises(MvbenchError, match="mvbench_synth.json"):
        synth(out, rig="multiviewx", frames=2, people=2, outside=0, scale=0.05, force=True)
    assert [p.name for p in out.rglob("*")] == ["truth", "notes.txt"] and not list(tmp_path.glob(".set.*"))


def test_force_refuses_a_set_beside_user_files_and_an_interrupted_swap_leaves_the_old_set(tmp_path, monkeypatch):
    out = tmp_path / "set"
    synth(out, rig="multiviewx", frames=2, people=2, outside=0, scale=0.05)
    (out / "notes.txt").write_text("mine")
    with pytest.raises(MvbenchError, match="notes.txt"):
        synth(out, rig="multiviewx", frames=3, people=2, outside=0, scale=0.05, force=True)
    (out / "notes.txt").unlink()
    before = {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def interrupted(src, dst):
        raise OSError("interrupted")
    monkeypatch.setattr(output, "_move", interrupted)
    with pytest.raises(MvbenchError, match="interrupted"):
        synth(out, rig="multiviewx", frames=3, people=2, outside=0, scale=0.05, force=True)
    assert {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    monkeypatch.undo()
    synth(out, rig="multiviewx", frames=3, people=2, outside=0, scale=0.05, force=True)
    assert _state(out) == ([0, 1, 2], 3) and not list(tmp_path.glob(".set.*"))


# ---- arguments: the same errors from Python and from the command line ----------------------------
BAD = [
    ("seed-negative", dict(seed=-1)), ("seed-too-big", dict(seed=2 ** 64)), ("seed-float", dict(seed=1.5)),
    ("frames-zero", dict(frames=0)), ("frames-bool", dict(frames=True)), ("frames-text", dict(frames="many")),
    ("frames-beyond-the-layout", dict(rig="multiviewx", frames=10001)),
    ("people-negative", dict(people=-1)), ("outside-negative", dict(outside=-2)),
    ("min-visible-zero", dict(min_visible=0)), ("scale-nan", dict(scale=float("nan"))), ("scale-zero", dict(scale=0)),
    ("scale-text", dict(scale="big")), ("boxes", dict(boxes="some")), ("image-format", dict(image_format="gif")),
    ("rig-number", dict(rig=3)), ("rig-ring-0", dict(rig="ring:0")), ("rig-unknown", dict(rig="dome")),
    ("too-many-person-views", dict(rig="ring:64", frames=10000, people=20, outside=0)),
    ("people-beyond-the-area", dict(people=100000)), ("outside-beyond-the-band", dict(outside=100000)),
]


@pytest.mark.parametrize("kw", [kw for _, kw in BAD], ids=[n for n, _ in BAD])
def test_synth_arguments_are_validated_in_the_api(tmp_path, kw):
    with pytest.raises(UsageError):
        synth(tmp_path / "x", **{"frames": 1, "people": 2, "outside": 0, "scale": 0.05, **kw})
    assert not (tmp_path / "x").exists() and list(tmp_path.iterdir()) == []


def test_a_full_disk_is_a_usage_error_and_leaves_no_folder(tmp_path, monkeypatch):
    import errno

    def full(root, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(root / "truth" / "tracks.csv"))
    monkeypatch.setattr(scene, "write_truth_tables", full)
    with pytest.raises(UsageError, match="No space left"):
        synth(tmp_path / "set", rig="multiviewx", frames=2, people=2, outside=0, scale=0.05)
    assert list(tmp_path.iterdir()) == []


def test_a_negative_seed_is_one_line_and_exit_2_on_the_command_line(tmp_path):
    p = subprocess.run([sys.executable, "-m", "mvbench", "synth", str(tmp_path / "x"), "--seed", "-1", *SMALL],
                       env=_env(), capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "--seed" in p.stderr and "Traceback" not in p.stderr


def test_more_people_than_fit_is_refused_at_once_with_the_maximum(tmp_path):
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "mvbench", "synth", str(tmp_path / "x"), "--people", "100000"],
                       env=_env(), capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "at most 220 people fit" in p.stderr and p.stderr.count("\n") == 1
    assert time.monotonic() - t0 < 60 and not (tmp_path / "x").exists()


def test_the_maximum_crowd_is_placed_without_overlap():
    rig = make_rig("wildtrack")
    tr = simulate_people(rig, 1, 220, 0, np.random.default_rng(1))
    d = np.linalg.norm(tr.xy[0][:, None] - tr.xy[0][None], axis=2) + np.eye(220) * 9
    assert d.min() > MIN_SEP - 0.02   # the 2.5 cm lattice snap moves each point by <= 1.8 cm


def _tiny_region(rng):
    """A 2 x 2 m region whose random draws always hit the same point: every later person needs the
    lattice search."""
    return Region("in a tiny square", "--people", lambda: (1.0, 1.0), lambda p: 0 <= p[0] <= 2 and 0 <= p[1] <= 2,
                  lambda P: np.ones(len(P), bool), (0.0, 2.0, 0.0, 2.0))


def test_placement_never_overlaps_when_random_draws_fail():
    rng = np.random.default_rng(0)
    pts = place(rng, 4, _tiny_region(rng), tries=5)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(4) * 9
    assert d.min() >= MIN_SEP


def test_placement_in_a_full_region_is_an_error_not_an_overlap():
    rng = np.random.default_rng(0)
    with pytest.raises(MvbenchError, match="at most"):
        place(rng, 40, _tiny_region(rng), tries=5)


def test_arguments_typed_as_strings_give_the_same_set_as_numbers(tmp_path):
    kw = dict(rig="multiviewx", frames=2, people=3, outside=1, scale=0.05, seed=4)
    synth(tmp_path / "a", **kw)
    synth(tmp_path / "b", **{k: str(v) for k, v in kw.items()})
    files = lambda r: {str(p.relative_to(r)): p.read_bytes() for p in r.rglob("*") if p.is_file()}  # noqa: E731
    assert files(tmp_path / "a") == files(tmp_path / "b")


def test_truth_readers_name_a_folder_that_is_not_a_synthetic_set(tmp_path):
    from mvbench.synth.scene import read_id_mask, read_truth_frame
    with pytest.raises(MvbenchError, match="mvbench_synth.json"):
        read_truth_frame(tmp_path, 0)
    (tmp_path / MARKER).write_text("[1, 2]")
    with pytest.raises(MvbenchError, match="not a marker"):
        read_id_mask(tmp_path, 0, 0)
