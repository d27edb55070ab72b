"""fileio.read_many: the bytes of many files, those of one folder opened relative to it; each
file's bytes and each error are read_bytes's own (a FIFO refused without blocking, a missing
file named, a link followed)."""
from __future__ import annotations

import os

import pytest

from mvbench.errors import UsageError
from mvbench.fileio import read_bytes, read_many


def _files(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    paths = []
    for i, d in enumerate((a, a, b, a)):          # folders change and come back
        p = d / f"{i}.json"
        p.write_bytes(b"x" * (i * 70000) + bytes([i]))   # one read, and several
        paths.append(p)
    (a / "empty.json").write_bytes(b"")
    paths.append(a / "empty.json")
    (b / "link.json").symlink_to(paths[0])
    paths.append(b / "link.json")
    return paths


def test_the_bytes_are_read_bytes_own(tmp_path, monkeypatch):
    paths = _files(tmp_path)
    want = [read_bytes(p) for p in paths]
    assert read_many(paths) == want
    assert read_many([str(p) for p in paths]) == want
    monkeypatch.chdir(paths[0].parent)
    assert read_many([paths[0].name, paths[1].name]) == want[:2]      # names without a folder


@pytest.mark.parametrize("bad", ["missing", "fifo", "folder", "dangling link"])
def test_a_bad_entry_gets_read_bytes_error(tmp_path, bad):
    paths = _files(tmp_path)
    p = paths[0].parent / "bad.json"
    if bad == "fifo":
        os.mkfifo(p)                               # opening it for reading would block
    elif bad == "folder":
        p.mkdir()
    elif bad == "dangling link":
        p.symlink_to(tmp_path / "nowhere")
    with pytest.raises(UsageError) as want:
        read_bytes(p, "dataset file")
    with pytest.raises(UsageError) as got:
        read_many(paths[:2] + [p] + paths[2:], "dataset file")
    assert str(got.value) == str(want.value) and str(got.value.path) == str(p)
