"""One module per CLI command; each is a thin wrapper around a Python API function."""
