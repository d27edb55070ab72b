"""Outputs never replace inputs or each other, every output is checked before any is written,
folders are replaced only when mvbench made them, and numeric options have bounds.

Each class of defect is one parametrized test: every command's output options against every
input it reads, with and without --force; the bytes of the inputs are compared afterwards.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import need_data
from test_datasets_corrupt import cli_run, one_line_error

pytest.importorskip("cv2")


def _tree(folder: Path) -> dict:
    """Every file under ``folder`` (links not followed) -> its bytes."""
    return {str(p.relative_to(folder)): (p.read_bytes() if not p.is_symlink() else os.readlink(p))
            for p in sorted(folder.rglob("*")) if p.is_file() or p.is_symlink()}


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A folder of inputs of every kind: Wildtrack predictions and GT text, a mask (.mask.json and
    its .npy), a track file, a tiny synthetic dataset and its 2D boxes."""
    from mvbench.synth.scene import synth
    src = need_data("predictions", "mvdet_wildtrack")
    d = tmp_path_factory.mktemp("inputs")
    shutil.copy(src / "test-demo.txt", d / "pred.txt")
    shutil.copy(src / "gt-demo.txt", d / "gt.txt")
    synth(d / "set", rig="multiviewx", frames=4, people=3, outside=0, scale=0.05)
    assert cli_run("mask", need_data("wildtrack"), "--method", "margin", "--out", d / "m.mask.json")[0] == 0
    assert cli_run("track", d / "pred.txt", "--dataset", "wildtrack", "--out", d / "tracks.csv")[0] == 0
    assert cli_run("detections", "from-annotations", d / "set", "--out", d / "boxes.csv")[0] == 0
    np.save(d / "imported.npy", np.ones((1000, 640)))
    return d


WT = ["--dataset", "wildtrack"]
#: case id -> the command; @NAME is the file NAME of the inputs folder
COMMANDS = {
    "eval": ["eval", "@pred.txt", "--gt", "@gt.txt", *WT, "--mask", "@m.mask.json", "-q"],
    "eval-track": ["eval", "@tracks.csv", "--track", "--gt", "@tracks.csv", *WT, "-q"],
    "track": ["track", "@pred.txt", *WT],
    "mask": ["mask", "@set", "--dry-run", "--method", "margin", "--method", "import", "--import", "@imported.npy",
             "--import-grid", "0,0,0.025,1000,640"],
    "detections": ["detections", "convert", "@boxes.csv"],
}
OUTPUTS = {"eval": ["--json", "--csv", "--per-frame", "--plot", "--plot-curves"], "eval-track": ["--json", "--csv", "--per-frame"],
           "track": ["--out"], "mask": ["--json"], "detections": ["--out"]}
#: the input files each command reads (a dataset folder: one of its files)
READS = {"eval": ["pred.txt", "gt.txt", "m.mask.json", "m.npy"], "eval-track": ["tracks.csv"],
         "track": ["pred.txt"], "mask": ["imported.npy", "set/mvbench_synth.json", "set/calibrations"],
         "detections": ["boxes.csv"]}
CASES = [(c, o, i) for c in COMMANDS for o in OUTPUTS[c] for i in READS[c]]


def _argv(cmd: str, d: Path, extra=(), write: bool = False) -> list[str]:
    """The command of ``cmd`` on the inputs ``d`` and ``extra``; ``write``: mask writes its files too."""
    return [str(d / a[1:]) if a.startswith("@") else a for a in COMMANDS[cmd] if not (write and a == "--dry-run")] \
        + list(extra)


def _a_file(d: Path, name: str) -> Path:
    p = d / name
    return next(q for q in sorted(p.rglob("*")) if q.is_file()) if p.is_dir() else p


@pytest.mark.parametrize("force", [False, True], ids=["no-force", "force"])
@pytest.mark.parametrize("how", ["same-name", "symlink", "hard-link"])
@pytest.mark.parametrize("cmd,opt,inp", CASES, ids=[f"{c}-{o}-{i}" for c, o, i in CASES])
def test_an_output_naming_an_input_is_refused_and_the_input_is_unchanged(inputs, tmp_path, cmd, opt, inp, how,
                                                                         force):
    target = _a_file(inputs, inp)
    out = target
    if how != "same-name":
        out = tmp_path / ("alias" + target.suffix)
        (os.symlink if how == "symlink" else os.link)(target, out)
    before = _tree(inputs)
    extra = [opt, out] + (["--force"] if force else []) + (["--bootstrap", "0"] if cmd.startswith("eval") else [])
    one_line_error(cli_run(*_argv(cmd, inputs, extra)), "an output never replaces an input")
    assert _tree(inputs) == before


@pytest.mark.parametrize("cmd", ["mask", "eval"])
def test_the_outputs_of_one_run_are_never_one_file_even_through_a_link(inputs, tmp_path, cmd):
    first, second = (tmp_path / "X.mask.json", tmp_path / "X.npy") if cmd == "mask" else \
        (tmp_path / "a.json", tmp_path / "b.csv")
    opts = ["--out", first, "--json", second] if cmd == "mask" else ["--json", first, "--csv", second]
    if cmd == "eval":
        os.symlink(first, second)                   # --csv names --json's file through a dangling link
    for force in ([], ["--force"]):
        one_line_error(cli_run(*_argv(cmd, inputs, opts + force + (["--bootstrap", "0"] if cmd == "eval" else []),
                                      write=True)), "both write to")
        assert sorted(p.name for p in tmp_path.iterdir()) == ([] if cmd == "mask" else ["b.csv"])


@pytest.mark.parametrize("cmd", ["mask", "eval"])
def test_every_output_is_checked_before_any_is_written(inputs, tmp_path, cmd):
    taken = tmp_path / "taken.json"
    taken.write_text("mine")
    opts = ["--out", tmp_path / "new.mask.json", "--json", taken] if cmd == "mask" else \
        ["--csv", tmp_path / "new.csv", "--json", taken]
    one_line_error(cli_run(*_argv(cmd, inputs, opts, write=True)), "already exists")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.json"] and taken.read_text() == "mine"


# ---- folders: --force replaces only what mvbench made, whole -------------------------------------
SYNTH = ["--rig", "multiviewx", "--frames", "2", "--people", "2", "--outside", "0", "--scale", "0.05", "-q"]


def _demo(out, force=False):
    from mvbench.demo.pipeline import demo
    small = {"rig": "wildtrack", "frames": 20, "people": 6, "outside": 2, "scale": 0.25, "seed": 0,
             "image_format": "jpg", "density": "wildtrack"}
    return demo(out, methods=["geometric-baseline"], bootstrap=20, echo=lambda s: None, synth_args=small, force=force)


def _run_folder(cmd, out, force):
    if cmd == "synth":
        return cli_run("synth", out, *SYNTH, *(["--force"] if force else []))
    try:
        _demo(out, force)
        return 0, "", []
    except Exception as e:                                         # noqa: BLE001 (the error is the result)
        return 2, f"mvbench: error: {e}\n", []


@pytest.mark.parametrize("force", [False, True], ids=["no-force", "force"])
@pytest.mark.parametrize("cmd", ["synth", "demo"])
def test_a_folder_mvbench_did_not_make_is_never_written_into(tmp_path, cmd, force):
    out = tmp_path / "mine"
    (out / "truth").mkdir(parents=True)
    (out / "truth" / "notes.txt").write_text("keep me")
    (out / "eval.json").write_text("my scores")
    one_line_error(_run_folder(cmd, out, force), "mine")
    assert _tree(out) == {"truth/notes.txt": b"keep me", "eval.json": b"my scores"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]          # no work folder left behind


@pytest.mark.parametrize("cmd", ["synth", "demo"])
def test_force_refuses_a_folder_mvbench_made_once_it_holds_the_users_files(tmp_path, cmd):
    out = tmp_path / "made"
    assert _run_folder(cmd, out, False)[0] == 0
    (out / "notes.txt").write_text("keep me")
    before = _tree(out)
    one_line_error(_run_folder(cmd, out, True), "notes.txt")
    assert _tree(out) == before


@pytest.mark.parametrize("where", ["root", "home", "cwd", "parent-of-cwd"])
def test_synth_force_refuses_the_root_the_home_folder_and_the_current_folders_ancestors(tmp_path, monkeypatch,
                                                                                         where):
    inner = tmp_path / "a" / "b"
    inner.mkdir(parents=True)
    (inner / "mvbench_synth.json").write_text("{}")       # even a folder that claims to be a set
    monkeypatch.chdir(inner)
    monkeypatch.setenv("HOME", str(inner))
    out = {"root": "/", "home": str(inner), "cwd": ".", "parent-of-cwd": ".."}[where]
    one_line_error(cli_run("synth", out, *SYNTH, "--force"), "refusing")
    assert sorted(p.name for p in inner.iterdir()) == ["mvbench_synth.json"]


def test_an_interrupted_demo_rerun_leaves_the_previous_folder_whole(tmp_path, monkeypatch):
    from mvbench.demo import pipeline
    out = tmp_path / "demo"
    _demo(out)
    before = _tree(out)

    def killed(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(pipeline, "track_and_score", killed)    # after eval.json, before eval_tracks.json
    with pytest.raises(KeyboardInterrupt):
        _demo(out, force=True)
    assert _tree(out) == before and sorted(p.name for p in tmp_path.iterdir()) == ["demo"]
    monkeypatch.undo()
    _demo(out, force=True)
    assert _tree(out) == before            # the same run again: the same bytes, caches reused


# ---- numbers: bounds with one-line errors ---------------------------------------------------------
BIG = str(10 ** 12)
NUMBERS = [
    ("eval", ["--seed", "-1"], "--seed"), ("eval", ["--seed", str(2 ** 64)], "--seed"),
    ("eval", ["--bootstrap", BIG], "--bootstrap"), ("eval", ["--bootstrap", "200000000"], "--bootstrap"),
    ("eval", ["--block", "0"], "--block"), ("eval", ["--block", "-3"], "--block"),
    ("eval", ["--bootstrap", "10", "--block", "40"], "zero width"),
    ("eval-track", ["--seed", "-1"], "seed"), ("eval-track", ["--bootstrap", BIG], "bootstrap"),
    ("eval-track", ["--bootstrap", "100001"], "<= 100000"),
    ("eval-track", ["--block", "0"], "block"),
    ("synth", ["--seed", "-1"], "--seed"), ("detections", ["--seed", "-1"], "--seed"),
    ("mask-density", ["--radius", "nan"], "--radius"), ("mask-density", ["--radius", "1e9"], "--radius"),
    ("mask-density", ["--cell", "1e300"], "--cell"), ("mask-margin", ["--margin", "nan"], "--margin"),
    ("mask-margin", ["--margin", "1e9"], "--margin"), ("mask-margin", ["--import-threshold", "nan"], "--import-threshold"),
    ("mask-import-nan", [], "NaN"),
]


def _number_argv(kind: str, d: Path, tmp_path: Path, extra) -> list:
    if kind.startswith("mask"):
        base = ["mask", d / "set", "--out", tmp_path / "x.mask.json", "--json", tmp_path / "r.json", "--force"]
        if kind == "mask-import-nan":
            np.save(tmp_path / "nan.npy", np.full((1000, 640), np.nan))
            return base + ["--method", "import", "--import", tmp_path / "nan.npy", "--import-grid", "0,0,0.025,1000,640"]
        return base + ["--method", kind[5:], *extra]
    if kind == "synth":
        return ["synth", tmp_path / "set", *SYNTH, *extra]
    if kind == "detections":
        return ["detections", "from-annotations", d / "set", "--out", tmp_path / "b.csv", *extra]
    return _argv(kind, d, ["--json", tmp_path / "r.json", *extra])


@pytest.mark.parametrize("kind,extra,needle", NUMBERS, ids=[f"{k}{''.join(e)}" for k, e, _ in NUMBERS])
def test_numeric_options_out_of_bounds_are_one_line_errors_and_write_nothing(inputs, tmp_path, kind, extra, needle):
    one_line_error(cli_run(*_number_argv(kind, inputs, tmp_path, extra)), needle)
    assert [p.name for p in tmp_path.iterdir() if p.suffix != ".npy"] == []


@pytest.mark.parametrize("kw", [dict(seed=-1), dict(bootstrap=100_001), dict(bootstrap=1.5)])
def test_demo_checks_its_numbers_before_it_makes_a_folder(tmp_path, kw):
    from mvbench.demo.pipeline import demo
    from mvbench.errors import UsageError
    with pytest.raises(UsageError):
        demo(tmp_path / "d", echo=lambda s: None, **kw)
    assert list(tmp_path.iterdir()) == []


def test_the_bounds_are_the_documented_ones():
    from mvbench.bounds import MAX_BOOTSTRAP, MAX_SEED, MAX_TRACK_BOOTSTRAP, check_resamples, check_seed
    assert check_resamples(MAX_BOOTSTRAP) == MAX_BOOTSTRAP and check_seed(MAX_SEED) == MAX_SEED
    text = (Path(__file__).resolve().parents[1] / "docs" / "eval.md").read_text()
    for n in (MAX_BOOTSTRAP, MAX_TRACK_BOOTSTRAP):
        assert f"0 … {n:,}".replace(",", " ") in text
    assert "2^32 - 1" in text
