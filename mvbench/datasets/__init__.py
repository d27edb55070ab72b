"""Dataset loaders: Wildtrack, Wildtrack+, MultiviewX, MultiviewX+ and mvbench's synthetic sets.

``kinds`` is the one table of dataset kinds; ``dataset`` reads a folder; ``collection`` reads a GMVD
collection of sequences with its split files; ``info`` is `mvbench info`.
"""
import importlib

#: what the package offers, and the module each comes from: imported when first asked for, so
#: importing one submodule (``mvbench.datasets.forked``, say) does not load every loader
_FROM = {"Collection": "collection", "load_collection": "collection", "Dataset": "dataset", "load_dataset": "dataset",
         "KINDS": "kinds", "DatasetKind": "kinds", "get_kind": "kinds", "kind_names": "kinds",
         "find_dataset_root": "layout", "standard_split": "layout", "detect_kind": "layout",
         "Box": "records", "OutsidePerson": "records", "Person": "records"}

__all__ = list(_FROM)


def __getattr__(name: str):
    module = _FROM.get(name)
    if module is None:
        raise AttributeError(f"module 'mvbench.datasets' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"mvbench.datasets.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_FROM})
