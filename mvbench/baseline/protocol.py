"""`mvbench baseline protocol`: GMVD's varying-camera protocol on one dataset folder.

A trained model predicts the test split with the first k cameras (k = 1..N, in the order `mvbench
info` lists them) and with a few fixed subsets (GMVD's test cameras: 1,3,5,7 of 7, 2,5,6 of 6;
``subsets`` adds more). Each prediction file is scored twice by :func:`mvbench.evaluation.run.
evaluate_files`, the one scoring path: against every annotated person (the field's convention,
GMVD's: the ground truth does not shrink with the cameras) and with ``--cameras LIST
--gt-visible-in 1`` (people no test camera sees are ignored: neither missed nor, when found,
counted false). Writes DIR/protocol.csv, DIR/protocol.json, DIR/protocol.png and the prediction
files DIR/predictions/<subset>.csv.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

from mvbench.errors import UsageError
from mvbench.extras import require

#: GMVD's fixed test subsets ("changing camera configurations") by the rig's camera count
FIXED_SUBSETS = {7: ("1,3,5,7",), 6: ("2,5,6",)}
#: the two ground-truth conventions of every subset
CONVENTIONS = ("all", "seen")
FILES = ("protocol.csv", "protocol.json", "protocol.png")
COLUMNS = ("subset", "family", "n_cameras", "cameras", "gt", "MODA", "MODP", "precision", "recall",
           "TP", "FP", "FN", "N_gt", "n_ignored", "detections")


def protocol_subsets(names: list[str], extra=()) -> list[tuple[str, str, tuple[int, ...]]]:
    """[(label '1,3,5,7', family 'first k' | 'fixed', 0-based indices)]: the first k cameras for
    k = 1..N, GMVD's fixed subsets for this camera count and ``extra`` (list specs), each once."""
    from mvbench.datasets.cameras import parse_camera_list
    out, seen = [], set()
    specs = [(",".join(str(i + 1) for i in range(k)), "first k") for k in range(1, len(names) + 1)]
    specs += [(s, "fixed") for s in FIXED_SUBSETS.get(len(names), ())]
    specs += [(s, "given") for s in extra or ()]
    for spec, family in specs:
        idx = parse_camera_list(spec, names, "--subset")
        if idx not in seen:
            seen.add(idx)
            out.append((",".join(str(i + 1) for i in idx), family, idx))
    return out


def baseline_protocol(root, ckpt=None, out=None, subsets=(), split: str = "test", threshold: float | None = None,
                      seed: int = 0, force: bool = False, device: str | None = None, threads: int | None = None,
                      quiet: bool = False) -> dict:
    """Run the varying-camera protocol (module docstring) of the checkpoint ``ckpt`` on the dataset
    folder ``root``; write ``out``/protocol.csv, .json, .png and ``out``/predictions/; return the
    JSON document (``rows``: one per subset and convention)."""
    from mvbench.baseline.predict import SPLITS, Predictor, _check_predict_args
    if out is None:
        raise UsageError("no output folder given", hint="pass --out DIR")
    if split not in SPLITS or split == "train":
        raise UsageError(f"--split {split}: the protocol scores held-out frames", hint="use test (or all)")
    _check_predict_args(ckpt, split, None, threshold, seed, threads, force, root)
    require("mvbench baseline protocol", "torch")
    require("mvbench baseline protocol (protocol.png)", "matplotlib")
    from mvbench.datasets.collection import looks_like_collection
    if looks_like_collection(root):
        raise UsageError("the protocol runs on one dataset folder (one rig's cameras)", root,
                         hint="run it on one sequence folder")
    from mvbench.datasets import load_dataset
    ds = load_dataset(root)
    plan = protocol_subsets([c.name for c in ds.cameras], subsets)
    out = Path(out)
    pred_dir = out / "predictions"
    outputs = {f"--out ({n})": out / n for n in FILES}
    outputs.update({f"--out (predictions/{_stem(lab)}.csv)": pred_dir / f"{_stem(lab)}.csv" for lab, _, _ in plan})
    from mvbench.fileio import check_outputs, prepare_dir
    if os.path.lexists(out) and not out.is_dir():
        raise UsageError("--out exists and is not a folder", out)
    if out.resolve() == Path(root).resolve():
        raise UsageError(f"--out {str(out)!r} is the input ROOT; an output never replaces an input",
                         hint="write the protocol somewhere else")
    if not out.parent.is_dir():
        raise UsageError(f"the folder {str(out.parent)!r} does not exist", out, hint="create it first")
    check_outputs(outputs, {"ROOT": root, "--ckpt": ckpt}, force, parents=True)
    from mvbench.baseline.model import select_device
    pred = Predictor.from_checkpoint(ckpt, select_device(device or "cpu", threads))
    prepare_dir(out)
    prepare_dir(pred_dir)
    t0 = time.perf_counter()
    frames = ds.split(split)
    rows, files, skipped = [], {}, []
    for label, family, idx in plan:
        path = pred_dir / f"{_stem(label)}.csv"
        try:
            n_det = _predict_subset(pred, ds.with_cameras(idx), frames, seed, threshold, path, force)
        except UsageError as e:
            skipped.append({"subset": label, "reason": e.detail})
            continue
        files[label] = (family, idx, path, n_det)
        if not quiet:
            import sys
            print(f"protocol: cameras {label}: {n_det} detections", file=sys.stderr)
    if not files:
        raise UsageError("no camera subset could be predicted: " + skipped[0]["reason"], root)
    rows = _score(root, split, ds, files)
    doc = {"root": str(root), "checkpoint": str(ckpt), "split": split, "frames": len(frames), "seed": seed,
           "threshold": pred.threshold if threshold is None else threshold, "cameras": [c.name for c in ds.cameras],
           "trained_cameras": pred.ckpt.get("cameras"), "notes": list(pred.notes), "skipped": skipped,
           "conventions": {"all": "every annotated person (the field's, GMVD's)",
                           "seen": "--gt-visible-in 1 with the subset: people no test camera sees are ignored"},
           "seconds": round(time.perf_counter() - t0, 1), "rows": rows}
    _write(out, doc, force)
    return doc


def _stem(label: str) -> str:
    return "cameras-" + label.replace(",", "-")


def _predict_subset(pred, ds, frames, seed: int, threshold, path: Path, force: bool) -> int:
    """Predict ``frames`` of ``ds`` (a camera subset) into the CSV ``path``; the detections' count."""
    from mvbench.baseline.decode import detections_table, write_predictions
    pred.pipeline(ds)                  # the subset checked against the model before any frame
    xys, scores = [], []
    for f in frames:
        xy, s = pred.predict_frame(ds, f, seed, threshold)
        xys.append(xy)
        scores.append(s)
    df = detections_table(frames, xys, scores)
    write_predictions(df, path, force=True if force else False, grid=ds.grid)
    return len(df)


def _score(root, split: str, ds, files: dict) -> list[dict]:
    """Rows of every subset under both conventions, scored by mvbench eval's own function: all
    subsets' files at once against every person, then each with its cameras and the ignore rule."""
    from mvbench.evaluation.run import evaluate_files
    names = [c.name for c in ds.cameras]
    preds = [f"{_stem(lab)}={p}" for lab, (_, _, p, _) in files.items()]
    field_rep = evaluate_files(preds, root=str(root), split=split, bootstrap=0)
    by_name = {m.name: m.result for m in field_rep.methods}
    rows = []
    for lab, (family, idx, path, n_det) in files.items():
        seen_rep = evaluate_files([f"{_stem(lab)}={path}"], root=str(root), split=split, bootstrap=0,
                                  cameras=lab, gt_visible_in=1)
        for gt, res, ign in (("all", by_name[_stem(lab)], 0),
                             ("seen", seen_rep.methods[0].result, int(seen_rep.gt_info.get("n_ignored", 0)))):
            m, c = res.metrics, res.counts
            rows.append({"subset": lab, "family": family, "n_cameras": len(idx),
                         "cameras": " ".join(names[i] for i in idx), "gt": gt,
                         **{k: _num(m.get(k)) for k in ("MODA", "MODP", "precision", "recall")},
                         **{k: int(c[k]) for k in ("TP", "FP", "FN", "N_gt")}, "n_ignored": ign, "detections": n_det})
    return rows


def _num(v):
    import math
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else round(float(v), 3)


def _write(out: Path, doc: dict, force: bool) -> None:
    from mvbench.fileio import write_bytes, write_json, write_text
    lines = [",".join(COLUMNS)]
    for r in doc["rows"]:
        lines.append(",".join("" if r[k] is None else (f'"{r[k]}"' if k == "subset" else str(r[k])) for k in COLUMNS))
    write_text(out / "protocol.csv", "\n".join(lines) + "\n", force=force)
    write_json(out / "protocol.json", doc, force=force)
    write_bytes(out / "protocol.png", protocol_png(doc), force=force)


def protocol_png(doc: dict) -> bytes:
    """MODA against the number of test cameras: the first-k subsets as one line per ground-truth
    convention, the fixed subsets as markers."""
    from mvbench.extras import figure_png, pyplot
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    style = {"all": ("tab:blue", "every annotated person (field)"), "seen": ("tab:orange", "people a test camera sees")}
    for gt, (colour, label) in style.items():
        first = [r for r in doc["rows"] if r["gt"] == gt and r["family"] == "first k" and r["MODA"] is not None]
        ax.plot([r["n_cameras"] for r in first], [r["MODA"] for r in first], "-o", color=colour, label=label)
        for r in doc["rows"]:
            if r["gt"] == gt and r["family"] != "first k" and r["MODA"] is not None:
                ax.plot([r["n_cameras"]], [r["MODA"]], "s", color=colour, mfc="none", ms=9)
                ax.annotate(r["subset"], (r["n_cameras"], r["MODA"]), textcoords="offset points", xytext=(6, -4),
                            fontsize=7, color=colour)
    ax.set_xlabel("test cameras (first k; squares: fixed subsets)")
    ax.set_ylabel("MODA %")
    ax.set_xticks(range(1, len(doc["cameras"]) + 1))
    ax.set_title(f"varying cameras: {Path(doc['root']).name}, {doc['split']} ({doc['frames']} frames)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return figure_png(fig)
