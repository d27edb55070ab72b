"""Exact re-implementations of the field's reference evaluators (MVDet's pyeval and MATLAB devkit)."""
