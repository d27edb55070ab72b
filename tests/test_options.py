"""Options as data: EvalOptions / TrackOptions / Outputs are built and checked once, round-trip
through the JSON settings, write the canonical command line and refuse what the command refuses."""
from __future__ import annotations

import dataclasses

import pytest

from mvbench.errors import UsageError
from mvbench.evaluation.options import EvalOptions, Options, Outputs
from mvbench.tracking.options import TrackOptions

#: option combinations in the form the settings record (strings as parsed, sequences as tuples)
EVAL_CASES = [
    {},
    {"dataset": "wildtrack", "split": "train", "compat": "pyeval"},
    {"root": "data/Wildtrack", "gt": "gt.txt", "gt_format": "mvchm", "format": "mvdet"},
    {"dataset": "wildtrack", "mask": "default", "mask_mode": "pred-only", "mask_grid": "mvchm-wildtrack"},
    {"gt": "gt.txt", "compat": "matlab", "mask": "m.npy", "mask_mode": "ignore"},
    {"ci": 90.0, "bootstrap": 200, "block": 3, "seed": 7, "radius": 0.7},
    {"axes": "yx", "unit": "cm", "frames": "split-index", "origin": (-3.0, -9.0), "sweep": (0.1, 0.2)},
    {"allow_extra_frames": True, "no_check": True, "sweep": (0.3,)},
    {"score_column": 4, "threshold": 0.5, "nuscenes_unit": "cm"},
    {"threshold_from": ("a=val.csv", "b=v2.csv"), "val_frames": (1400, 1405)},
    {"threshold_from": ("val.csv",), "val_frames": "1400:1795"},
    {"root": "data/Wildtrack", "cameras": "1,3,5,7", "gt_visible_in": 2, "by_views": True},
    {"root": "data/Wildtrack", "cameras": "CVLab1,IDIAP2", "by_views": True},
]
#: fields no document records: the frame drawn by --plot
EVAL_NOT_RECORDED = {"plot_frame"}

TRACK_CASES = [
    {},
    {"dataset": "wildtrack"},
    {"root": "data/Wildtrack", "split": "train", "radius": 0.5, "block": 3, "bootstrap": 50, "seed": 2, "ci": 80.0,
     "format": "csv"},
    {"gt": "gt.csv", "gt_format": "auto", "dataset": "wildtrack", "split": "test"},
    {"gt": "gt.csv", "gt_format": "earlybird"},
    {"dataset": "wildtrack", "compat": "motmetrics"},
    {"dataset": "wildtrack", "mask": "default", "mask_mode": "pred-only", "mask_grid": "mvchm-wildtrack"},
]
#: fields tracking documents do not record (they change which rows are read, not the scores)
TRACK_NOT_RECORDED = {"allow_extra_frames", "no_check"}


def _gt(o) -> dict | None:
    return {"path": o.gt} if o.gt else None


@pytest.mark.parametrize("kw", EVAL_CASES)
def test_eval_options_round_trip_through_their_settings(kw):
    o = EvalOptions(**kw)
    assert EvalOptions.from_settings(o.settings(), _gt(o)) == o


@pytest.mark.parametrize("kw", TRACK_CASES)
def test_track_options_round_trip_through_their_settings(kw):
    o = TrackOptions(**kw)
    assert TrackOptions.from_settings(o.settings(), _gt(o)) == o


def test_the_round_trip_cases_set_every_field_the_settings_record():
    fields = lambda cls: {f.name for f in dataclasses.fields(cls)}    # noqa: E731
    assert {k for kw in EVAL_CASES for k in kw} == fields(EvalOptions) - EVAL_NOT_RECORDED
    assert {k for kw in TRACK_CASES for k in kw} == fields(TrackOptions) - TRACK_NOT_RECORDED


@pytest.mark.parametrize("kw", [{"origin": "-3,-9", "sweep": "0.1:0.3:0.1"}, {"origin": [1, 2], "sweep": [0.5]},
                                {"radius": None, "block": None, "threshold_from": "val.csv"}])
def test_the_command_lines_strings_give_the_settings_of_their_parsed_values(kw):
    o = EvalOptions(**kw)
    again = EvalOptions.from_settings(o.settings())
    assert again.settings() == o.settings()
    assert again.origin_xy == o.origin_xy and again.radii == o.radii


def test_the_command_line_lists_the_options_given_in_help_order():
    o = EvalOptions(dataset="wildtrack", unit="cell=0.1", origin=(-3, -9), bootstrap=0, sweep=[0.2, 0.4])
    assert o.command_line(["p.txt"]) == ("mvbench eval p.txt --dataset wildtrack --unit cell=0.1 --origin -3.0,-9.0 "
                                         "--bootstrap 0 --sweep 0.2,0.4")
    o = EvalOptions(gt="g t.txt", radius=1, ci=90, sweep="0.3", mask="default", threshold_from=("a=v.csv", "b=w.csv"))
    assert o.command_line(["x=p.txt"]) == ("mvbench eval x=p.txt --gt 'g t.txt' --radius 1.0 --mask --ci 90.0 "
                                           "--sweep 0.3 --threshold-from a=v.csv --threshold-from b=w.csv")
    assert EvalOptions(radius=0.5, block=1).command_line(["p"]) == "mvbench eval p"


def test_the_track_line_writes_radius_and_block_last_and_track_at_the_end():
    assert TrackOptions(dataset="wildtrack", bootstrap=20, block=2).command_line(["t.csv"]) == \
        "mvbench eval t.csv --dataset wildtrack --bootstrap 20 --block 2 --track"
    assert TrackOptions(radius=0.5, seed=3).command_line(["t.csv"]) == "mvbench eval t.csv --seed 3 --radius 0.5 --track"
    assert TrackOptions(radius=None, block=None).command_line(["t"]) == "mvbench eval t --track"


def test_each_task_has_its_own_defaults():
    assert (EvalOptions().radius, EvalOptions().block) == (0.5, 1)
    assert (TrackOptions().radius, TrackOptions().block) == (1.0, None)
    assert TrackOptions().effective("gt_format") == "auto" and TrackOptions(gt="g.csv").effective("split") is None
    assert isinstance(EvalOptions(), Options) and isinstance(TrackOptions(), Options)


def test_options_are_frozen_and_compare_by_value():
    o = EvalOptions(sweep=[0.5, 1.0], threshold_from="v.csv")
    assert o == EvalOptions(sweep=(0.5, 1.0), threshold_from=("v.csv",)) and hash(o) == hash(dataclasses.replace(o))
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.radius = 1.0


@pytest.mark.parametrize("build,message", [
    (lambda: EvalOptions(foo=1), "^'foo' is not an option of mvbench eval"),
    (lambda: Outputs(json="r.json"), "^'json' is not an option of mvbench eval"),
    (lambda: TrackOptions(bar=2), "^'bar' is not an option of mvbench eval --track"),
    (lambda: TrackOptions(axes="yx"), r"^--axes: only for detection files, not with --track \(track files"),
    (lambda: TrackOptions(sweep="0.5", unit="cm", threshold_from=["v"]),
     "^--unit, --sweep, --threshold-from: only for detection files"),
    (lambda: EvalOptions(track=True), "^track files are scored by mvbench.tracking.eval_files.evaluate_tracks"),
    (lambda: EvalOptions(compat="motmetrics"), "evaluate_tracks"),
    (lambda: TrackOptions(compat="matlab"), "^--compat matlab is a detection mode"),
    (lambda: EvalOptions(threshold=0.5, threshold_from="v.csv"), "^--threshold and --threshold-from exclude each other"),
    (lambda: EvalOptions(val_frames="1:5"), "^--val-frames needs --threshold-from"),
    (lambda: EvalOptions(threshold=0.5, compat="matlab"), "^--threshold, --threshold-from and --plot-curves need"),
    (lambda: EvalOptions(ci=100), "^--ci must be between 0 and 100, got 100"),
    (lambda: EvalOptions(sweep="a:b"), "^bad --sweep 'a:b'"),
    (lambda: EvalOptions(origin="1;2"), "^bad --origin '1;2'"),
    (lambda: TrackOptions(compat="motmetrics", radius=0.5), "^--compat motmetrics uses mot_bev.py's own 1 m gate"),
    (lambda: TrackOptions(bootstrap=200_000), "^--bootstrap must be a finite number >= 0 and <= 100000"),
])
def test_unknown_or_contradictory_options_fail_when_built_with_the_commands_message(build, message):
    with pytest.raises(UsageError, match=message) as e:
        build()
    assert "\n" not in str(e.value)


def test_options_left_at_their_defaults_by_the_click_layer_are_accepted_by_tracking():
    assert TrackOptions(axes=None, sweep=None, threshold_from=(), nuscenes_unit="m", track=True) == TrackOptions()


def test_the_keyword_form_and_the_option_objects_give_the_same_report(tmp_path):
    from conftest import need_data

    from mvbench.evaluation.run import evaluate_files
    src = need_data("predictions", "mvdet_wildtrack")
    pred, gt = str(src / "test-demo.txt"), str(src / "gt-demo.txt")
    a = evaluate_files([pred], gt=gt, radius=0.7, sweep="0.2:0.6:0.2", bootstrap=20, json_out=str(tmp_path / "a.json"))
    b = evaluate_files([pred], EvalOptions(gt=gt, radius=0.7, sweep="0.2:0.6:0.2", bootstrap=20),
                       Outputs(json_out=str(tmp_path / "b.json")))
    c = evaluate_files([pred], EvalOptions(gt=gt, radius=0.7, sweep="0.2:0.6:0.2"), bootstrap=20)
    assert a.document() == b.document() == c.document()
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    with pytest.raises(UsageError, match="'bootstrp' is not an option"):
        evaluate_files([pred], gt=gt, bootstrp=0)
