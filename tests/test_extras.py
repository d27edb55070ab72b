"""A core install (no OpenCV, matplotlib or torch): every command or option that needs an extra says
so in one line with the pip command and exit 2, before writing anything; the rest works.

The commands run in one subprocess in which the three libraries cannot be imported (a meta-path
blocker), so the test means the same in the main job and in the minimum-versions job, which has
none of them installed."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from conftest import REPO, need_data

IMAGES = 'pip install "mvbench[images]"'
BASELINE = 'pip install "mvbench[baseline]"'

RUNNER = textwrap.dedent('''
    import contextlib, importlib.abc, io, json, sys
    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("cv2", "matplotlib", "torch"):
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
    sys.meta_path.insert(0, Block())
    from mvbench.cli import main
    out = []
    for argv in json.loads(sys.argv[1]):
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                if argv[0] == "python:torch_dataset":
                    from mvbench.datasets import load_dataset
                    from mvbench.datasets.torch_adapter import torch_dataset
                    from mvbench.errors import MvbenchError
                    try:
                        torch_dataset(load_dataset(argv[1]))
                    except MvbenchError as e:
                        print(f"mvbench: error: {e}", file=sys.stderr)
                        sys.exit(2)
                else:
                    main(argv)
            code = 0
        except SystemExit as e:
            code = e.code
        except BaseException:
            import traceback
            code, _ = "traceback", err.write(traceback.format_exc())
        out.append([code, err.getvalue()])
    print(json.dumps(out))
''')


def _run_blocked(cases: list[list[str]], cwd: Path) -> list[tuple[object, str]]:
    res = subprocess.run([sys.executable, "-c", RUNNER, json.dumps(cases)], capture_output=True, text=True,
                         cwd=cwd, timeout=300, env={**__import__("os").environ, "PYTHONPATH": str(REPO)})
    assert res.returncode == 0, res.stderr[-2000:]
    return [tuple(r) for r in json.loads(res.stdout.strip().splitlines()[-1])]


@pytest.fixture(scope="module")
def blocked_runs(tmp_path_factory):
    """(case name -> (exit code, stderr)) for every command and option that needs an extra, plus
    core commands that must still work, all in one blocked interpreter."""
    wt = need_data("wildtrack")
    pred = need_data("predictions", "mvdet_wildtrack", "test-demo.txt")
    tmp = tmp_path_factory.mktemp("core")
    tracks = tmp / "tracks.csv"
    tracks.write_text("frame,id,x,y\n0,1,1.0,1.0\n5,1,1.1,1.0\n", encoding="utf-8")
    scored = tmp / "scored.csv"
    scored.write_text("frame,x,y,score\n1800,1.0,1.0,0.9\n", encoding="utf-8")
    dets2d = tmp / "dets.csv"
    dets2d.write_text("frame,view,xmin,ymin,xmax,ymax,score\n0,0,10,10,50,200,0.9\n", encoding="utf-8")
    cases = {
        "synth": (["synth", str(tmp / "syn")], f'mvbench synth needs OpenCV: {IMAGES}', tmp / "syn"),
        "demo": (["demo", "--out", str(tmp / "demo")], f"mvbench demo needs OpenCV: {IMAGES}", tmp / "demo"),
        "baseline train": (["baseline", "train", str(wt), "--out", str(tmp / "run")],
                           f"mvbench baseline train needs PyTorch: {BASELINE}", tmp / "run"),
        "baseline predict": (["baseline", "predict", str(wt), "--ckpt", str(tmp / "model.pt"), "--out",
                              str(tmp / "p.txt")], f"mvbench baseline predict needs PyTorch: {BASELINE}",
                             tmp / "p.txt"),
        "eval --plot": (["eval", str(pred), "--root", str(wt), "--plot", str(tmp / "bev.png"), "--json",
                         str(tmp / "e.json")], f"mvbench eval --plot needs matplotlib: {IMAGES}", tmp / "e.json"),
        "eval --plot-curves": (["eval", str(scored), "--root", str(wt), "--plot-curves", str(tmp / "c.png")],
                               f"mvbench eval --plot-curves needs matplotlib: {IMAGES}", tmp / "c.png"),
        "eval --track --plot": (["eval", str(tracks), "--track", "--gt", str(tracks), "--plot",
                                 str(tmp / "t.png"), "--json", str(tmp / "t.json")],
                                f"mvbench eval --plot needs matplotlib: {IMAGES}", tmp / "t.json"),
        "mask": (["mask", str(wt), "--method", "coverage", "--out", str(tmp / "m.mask.json")],
                 f"mvbench mask (its preview PNG) needs matplotlib: {IMAGES}, or --no-preview",
                 tmp / "m.mask.json"),
        "check-calib --plots": (["check-calib", str(wt), "--plots", str(tmp / "plots")],
                                f"mvbench check-calib --plots needs matplotlib: {IMAGES}", tmp / "plots"),
        "annotate-outside --review": (["annotate-outside", str(wt), "--detections", str(dets2d), "--out",
                                       str(tmp / "outside"), "--review", str(tmp / "review")],
                                      f"mvbench annotate-outside --review needs matplotlib: {IMAGES}",
                                      tmp / "outside"),
        "leaderboard": (["leaderboard", "--out", str(tmp / "lb")],
                        f"mvbench leaderboard (its chart, leaderboard.png) needs matplotlib: {IMAGES}, "
                        "or --no-chart", tmp / "lb"),
        "torch adapter": (["python:torch_dataset", str(wt)],
                          f"the torch adapter (torch_dataset) needs PyTorch: {BASELINE}", None),
        # the core still works
        "core eval": (["eval", str(pred), "--root", str(wt), "--json", str(tmp / "core.json")], None,
                      tmp / "core.json"),
        "core mask": (["mask", str(wt), "--method", "coverage", "--no-preview", "--out",
                       str(tmp / "core.mask.json")], None, tmp / "core.mask.json"),
        "core leaderboard": (["leaderboard", "--no-chart", "--out", str(tmp / "corelb")], None,
                             tmp / "corelb" / "README.md"),
        "core info": (["info", str(wt)], None, None),
        "core check-calib": (["check-calib", str(wt), "--json", str(tmp / "calib.json")], None, tmp / "calib.json"),
        "core track": (["track", str(pred), "--root", str(wt), "--out", str(tmp / "tracks-out.csv")], None,
                       tmp / "tracks-out.csv"),
    }
    results = _run_blocked([c[0] for c in cases.values()], tmp)
    return {name: (res, cases[name][1], cases[name][2]) for name, res in zip(cases, results)}


NEEDS_EXTRA = ["synth", "demo", "baseline train", "baseline predict", "eval --plot", "eval --plot-curves",
               "eval --track --plot", "mask", "check-calib --plots", "annotate-outside --review",
               "leaderboard", "torch adapter"]


@pytest.mark.parametrize("case", NEEDS_EXTRA)
def test_a_missing_extra_is_one_line_naming_the_pip_command(blocked_runs, case):
    (code, err), expected, target = blocked_runs[case]
    assert code == 2, (code, err)
    assert err == f"mvbench: error: {expected}\n", err
    assert target is None or not target.exists(), f"{target} was written before the refusal"


@pytest.mark.parametrize("case", ["core eval", "core mask", "core leaderboard", "core info", "core check-calib",
                                  "core track"])
def test_the_core_commands_run_without_any_extra(blocked_runs, case):
    (code, err), _, target = blocked_runs[case]
    assert code == 0, err
    assert "Traceback" not in err
    assert target is None or target.stat().st_size > 0


def test_an_uncaught_import_of_an_extra_still_becomes_one_line(monkeypatch, capsys):
    """The last resort in mvbench.cli.main: an import of cv2/matplotlib/torch that no check made
    first names the command and the extra instead of printing a traceback."""
    import mvbench.cli as cli_mod

    def boom(*a, **k):
        raise ModuleNotFoundError("No module named 'torch'", name="torch")
    monkeypatch.setattr(cli_mod.cli, "main", boom)
    with pytest.raises(SystemExit) as e:
        cli_mod.main(["baseline", "train", "x"])
    assert e.value.code == 2
    assert capsys.readouterr().err == f'mvbench: error: mvbench baseline train needs PyTorch: {BASELINE}\n'


def test_an_import_error_of_anything_else_is_not_disguised(monkeypatch):
    import mvbench.cli as cli_mod

    def boom(*a, **k):
        raise ModuleNotFoundError("No module named 'numpy_nope'", name="numpy_nope")
    monkeypatch.setattr(cli_mod.cli, "main", boom)
    with pytest.raises(ModuleNotFoundError):
        cli_mod.main(["eval"])
