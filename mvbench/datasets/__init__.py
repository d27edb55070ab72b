"""Dataset loaders: Wildtrack, Wildtrack+, MultiviewX, MultiviewX+ and mvbench's synthetic sets.

``kinds`` is the one table of dataset kinds; ``dataset`` reads a folder; ``collection`` reads a GMVD
collection of sequences with its split files; ``info`` is `mvbench info`.
"""
from mvbench.datasets.collection import Collection, load_collection
from mvbench.datasets.dataset import Dataset, load_dataset
from mvbench.datasets.kinds import KINDS, DatasetKind, get_kind, kind_names
from mvbench.datasets.layout import find_dataset_root, standard_split, detect_kind
from mvbench.datasets.records import Box, OutsidePerson, Person

__all__ = ["Collection", "load_collection", "Dataset", "load_dataset", "KINDS", "DatasetKind", "get_kind", "kind_names", "find_dataset_root",
           "standard_split", "detect_kind", "Box", "OutsidePerson", "Person"]
