"""Dataset loaders: Wildtrack, Wildtrack+, MultiviewX, MultiviewX+ and mvbench's synthetic sets."""
from .dataset import Dataset, load_dataset
from .layout import KINDS, find_dataset_root, standard_split, detect_kind
from .records import Box, OutsidePerson, Person

__all__ = ["Dataset", "load_dataset", "KINDS", "find_dataset_root", "standard_split", "detect_kind",
           "Box", "OutsidePerson", "Person"]
