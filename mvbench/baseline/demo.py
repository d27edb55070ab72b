"""The baseline as a `mvbench demo` predictor: train a small model once (cached), predict frames.

``predict_mvchm(ds, frames, seed=0)`` has the signature of :data:`mvbench.demo.pipeline.PREDICTORS`
entries: it trains the 'tiny' config on ``ds``'s train split (appearance when the set has
images, learned standing points, noisy oracle boxes) into ``<ds.root>/../mvchm-demo-run`` unless
a model trained there on the same dataset and config exists, then returns the detections of
``frames`` as DataFrame[frame, x, y, score] (metres).
"""
from __future__ import annotations

import json
from pathlib import Path

DEMO_TRAIN = {"config": "tiny", "epochs": 2, "threads": 1}


def _run_dir(ds) -> Path:
    return Path(ds.root).resolve().parent / "mvchm-demo-run"


def _dataset_id(ds) -> str:
    """What the cached model was trained on: a synthetic set's marker hash (the same set wherever its
    folder is, e.g. after `mvbench demo --force` moved it), else the folder's resolved path."""
    from mvbench.datasets.layout import SYNTH_MARKER
    from mvbench.fileio import sha256_file
    marker = Path(ds.root) / SYNTH_MARKER
    return "sha256:" + sha256_file(marker) if marker.is_file() else str(Path(ds.root).resolve())


def ensure_model(ds, seed: int = 0, echo=None, **train_args) -> Path:
    """The demo model of ``ds`` (trained now unless cached); returns RUN/model.pt."""
    from mvbench.baseline.train import baseline_train
    from mvbench.errors import MvbenchError
    from mvbench.fileio import read_text, write_json
    args = {**DEMO_TRAIN, **train_args, "no_appearance": not ds.has_images}
    run = _run_dir(ds)
    stamp = {"dataset": _dataset_id(ds), "seed": seed, **args}
    marker = run / "demo.json"
    if (run / "model.pt").is_file() and marker.is_file():
        try:
            if json.loads(read_text(marker, "demo model stamp")) == stamp:
                return run / "model.pt"
        except (ValueError, MvbenchError):  # unreadable or not a regular file: retrain (the write checks it)
            pass
    if echo:
        echo(f"training the MvCHM baseline ({args['config']} config, {args['epochs']} epochs) into {run}")
    path = baseline_train(ds.root, run, seed=seed, force=True, quiet=echo is None, **args)
    write_json(marker, stamp, force=True)
    return path


def predict_mvchm(ds, frames, seed: int = 0):
    """Detections of ``frames`` by the cached demo model (trained first if needed)."""
    from mvbench.baseline.decode import detections_table
    from mvbench.baseline.predict import Predictor
    pred = Predictor.from_checkpoint(ensure_model(ds, seed))
    frames = [int(f) for f in frames]
    outs = [pred.predict_frame(ds, f, seed) for f in frames]
    return detections_table(frames, [o[0] for o in outs], [o[1] for o in outs])
