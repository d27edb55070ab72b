"""`mvbench info` as a Python function: the summary of a dataset folder or of a GMVD collection."""
from __future__ import annotations

from mvbench.errors import UsageError


def info(root, kind=None, split_files=None) -> dict:
    """Summary of a dataset folder (see Dataset.summary): kind, cameras, grid and area in metres,
    frames, splits, people; the same dict `mvbench info --json` prints. A collection (a folder with
    train_datapath.csv / test_datapath.csv, or ``split_files`` given) gives its scenes, configs,
    sequences, cameras and frames per split (mvbench.datasets.collection.collection_summary)."""
    from mvbench.datasets import collection as coll
    if split_files or coll.looks_like_collection(root):
        if kind:
            raise UsageError("--kind applies to one dataset folder, not to a collection", root)
        return coll.collection_summary(coll.load_collection(root, split_files=split_files or None))
    from mvbench.datasets.dataset import load_dataset
    return load_dataset(root, kind=kind).summary()
