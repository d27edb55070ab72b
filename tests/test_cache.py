"""mvbench's cache of parsed annotation files (mvbench.datasets.cache, datasets.annotations.read_frames):
what comes back through it is exactly what parsing gives, and a damaged, foreign, stale or
unwritable cache only ever costs the speed-up."""
from __future__ import annotations

import json
import os
import shutil

from pathlib import Path

import numpy as np
import pytest

from conftest import need_data
from mvbench.datasets import cache
from mvbench.datasets import load_dataset
from mvbench.datasets.annotations import CACHE_KIND, read_frames
from mvbench.errors import DataError


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv(cache.ENV, str(d))
    return d


def _entries(d):
    return sorted((d / CACHE_KIND).glob("*" + cache.SUFFIX)) if (d / CACHE_KIND).is_dir() else []


def _same(a, b):
    assert a.frames == b.frames
    for f in a.frames:
        x, y = a.annotations(f), b.annotations(f)
        assert np.array_equal(x.ids, y.ids) and np.array_equal(x.pids, y.pids)
        assert np.array_equal(x.boxes, y.boxes, equal_nan=True) and x.sha256 == y.sha256
    assert a.annotations_sha256 == b.annotations_sha256
    assert a.ground_truth("all").equals(b.ground_truth("all"))


@pytest.mark.parametrize("name", ["wildtrack", "multiviewx"])
def test_a_cached_load_is_the_parse(name, cache_dir, monkeypatch):
    root = need_data(name)
    first = load_dataset(root)                     # parses and fills the cache
    (entry,) = _entries(cache_dir)
    os.utime(entry, (1, 1))
    again = load_dataset(root)                     # reads the entry back
    assert entry.stat().st_mtime > 1               # used: marked recently used
    monkeypatch.setenv(cache.ENV, "off")
    parsed = load_dataset(root)
    _same(first, parsed)
    _same(again, parsed)


def test_off_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV, "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    load_dataset(need_data("multiviewx"))
    assert cache.directory() is None and not (tmp_path / "xdg").exists()


def test_default_folder(tmp_path, monkeypatch):
    monkeypatch.delenv(cache.ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.directory() == tmp_path / "xdg" / "mvbench"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache.directory() == tmp_path / "home" / ".cache" / "mvbench"


def _copy(tmp_path, name="multiviewx"):
    dst = tmp_path / name
    shutil.copytree(need_data(name), dst, ignore=shutil.ignore_patterns("Image_subsets"))
    return dst


def test_a_changed_file_is_read_again(tmp_path, cache_dir):
    root = _copy(tmp_path)
    before = load_dataset(root)
    f = before.frames[0]
    path = before.annotation_files[f]
    recs = json.loads(path.read_text())
    recs[0]["positionID"] += 1
    path.write_text(json.dumps(recs))
    after = load_dataset(root)
    assert after.annotations(f).pids[0] == before.annotations(f).pids[0] + 1
    assert after.annotations_sha256 != before.annotations_sha256
    assert len(_entries(cache_dir)) == 2


@pytest.mark.parametrize("damage", ["truncate", "garbage", "other key", "wrong shapes", "one byte more", "objects",
                                    "fifo"])
def test_a_damaged_entry_is_a_miss(damage, tmp_path, cache_dir, monkeypatch):
    root = need_data("multiviewx")
    good = load_dataset(root)
    (entry,) = _entries(cache_dir)
    if damage == "truncate":
        entry.write_bytes(entry.read_bytes()[:200])
    elif damage == "garbage":
        entry.write_bytes(b"not a zip file\n" * 10)
    elif damage == "other key":
        arrays = cache.unpack(entry.read_bytes(), entry.stem)
        entry.write_bytes(cache.pack("0" * 64, arrays))
    elif damage == "wrong shapes":
        arrays = cache.unpack(entry.read_bytes(), entry.stem)
        arrays["ids"] = arrays["ids"][:-1]
        entry.write_bytes(cache.pack(entry.stem, arrays))
    elif damage == "one byte more":
        entry.write_bytes(entry.read_bytes() + b"\0")
    elif damage == "objects":
        arrays = cache.unpack(entry.read_bytes(), entry.stem)
        text = cache.pack(entry.stem, arrays)
        entry.write_bytes(text.replace(b'"<i8"', b'"|O"', 1))
    else:
        if not hasattr(os, "mkfifo"):
            pytest.skip("no FIFOs here")
        entry.unlink()
        os.mkfifo(entry)                           # opening it would block forever
    _same(load_dataset(root), good)
    if damage != "fifo":                           # replaced by a sound one
        assert cache.load(CACHE_KIND, entry.stem) is not None


def test_an_unwritable_cache_is_skipped(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(cache.ENV, str(blocker))
    ds = load_dataset(need_data("multiviewx"))
    assert len(ds.frames) > 0 and blocker.read_text() == "not a folder"


def test_an_entry_is_checked_against_the_grid(tmp_path, cache_dir):
    """An entry parsed without a grid bound is not taken where a positionID lies beyond the
    grid: the files are parsed, and the error names the file."""
    root = need_data("multiviewx")
    files = sorted((root / "annotations_positions").glob("*.json"))
    frames = read_frames(files, 6, None)
    top = int(max(a.pids.max() for a in frames))
    assert len(_entries(cache_dir)) == 1
    with pytest.raises(DataError, match=r"positionID \d+ is outside the grid") as e:
        read_frames(files, 6, top)
    assert Path(e.value.path) in files


def test_an_entry_is_the_parse_of_the_bytes_its_key_hashes(tmp_path, cache_dir, monkeypatch):
    """Each file is read once: what is hashed is what is parsed and stored, so a file that
    changes between two loads is parsed again from its new bytes."""
    from mvbench.datasets import annotations

    root = _copy(tmp_path)
    files = sorted((root / "annotations_positions").glob("*.json"))
    real, calls = annotations._all_bytes, []

    def first_empty(paths):                        # the first load sees the first file empty
        calls.extend(paths)
        got = real(paths)
        return [b"[]" if p == files[0] and calls.count(p) == 1 else b for p, b in zip(paths, got)]
    monkeypatch.setattr(annotations, "_all_bytes", first_empty)
    out = read_frames(files, 6, None)
    assert calls.count(files[0]) == 1 and len(out[0].ids) == 0 and len(out[1].ids) > 0
    assert len(_entries(cache_dir)) == 1
    again = read_frames(files, 6, None)            # the file's real bytes: another key, parsed
    assert len(again[0].ids) > 0 and len(_entries(cache_dir)) == 2
    for a, f in zip(again, files):
        b = annotations.parse_frame(f.read_bytes(), f, 6, None)
        assert np.array_equal(a.ids, b.ids) and np.array_equal(a.pids, b.pids) and a.sha256 == b.sha256
        assert np.array_equal(a.boxes, b.boxes, equal_nan=True)


def test_trim_drops_the_least_recently_used(tmp_path, cache_dir, monkeypatch):
    folder = cache_dir / "k"
    foreign = folder / "notes.txt"
    for i in range(4):
        cache.store("k", f"{i:064x}", {"a": np.zeros(1000)})
        os.utime(folder / f"{i:064x}.arrays", (100 + i, 100 + i))
    foreign.write_text("mine")
    size = (folder / f"{0:064x}.arrays").stat().st_size
    old = folder / f"{7:064x}.npz"                 # an entry of the earlier form: trimmed first
    old.write_bytes(b"x" * size)
    os.utime(old, (50, 50))
    monkeypatch.setattr(cache, "LIMIT_BYTES", 3 * size)
    cache.store("k", f"{9:064x}", {"a": np.zeros(1000)})
    left = sorted(p.name for p in folder.iterdir())
    assert left == [f"{i:064x}.arrays" for i in (2, 3, 9)] + ["notes.txt"]


def test_leaderboard_check_parses_afresh(cache_dir, monkeypatch):
    seen = []
    real = cache.load
    monkeypatch.setattr(cache, "load", lambda *a: seen.append(cache.directory()) or real(*a))
    with cache.disabled():
        load_dataset(need_data("multiviewx"))
        assert cache.directory() is None
    assert seen == [None] and _entries(cache_dir) == [] and cache.directory() == cache_dir


def test_two_files_of_one_frame_are_refused(tmp_path):
    root = _copy(tmp_path)
    first = sorted((root / "annotations_positions").glob("*.json"))[0]
    shutil.copy(first, first.with_name("0" + first.name))
    with pytest.raises(DataError, match="two annotation files for frame"):
        load_dataset(root)


@pytest.mark.parametrize("box,dtype", [(1919, np.float16), (3001, np.float32), (0.1, np.float64),
                                       (2 ** 40 + 0.5, np.float64)])
def test_boxes_are_kept_as_narrow_as_they_come_back_bit_for_bit(tmp_path, cache_dir, box, dtype):
    """An entry's boxes are float16 where that gives the file's boxes back bit for bit (pixel
    boxes up to 2048), else float32, else float64; read back, they are the parse's."""
    from mvbench.datasets import annotations

    files = []
    for f in range(3):
        views = [{"viewNum": v, "xmin": 10 * v, "ymin": 5, "xmax": 100 + v, "ymax": 300} for v in range(5)]
        views.append({"viewNum": 5, "xmin": -1, "ymin": -1, "xmax": -1, "ymax": -1})
        if f == 1:
            views[2].update(xmin=box, ymin=-0.0 if dtype is np.float64 else 0, xmax=box + 1, ymax=box + 2)
        files.append(tmp_path / f"{f:05d}.json")
        files[-1].write_text(json.dumps([{"personID": 1, "positionID": 7, "views": views}]))
    parsed = [annotations.parse_frame(f.read_bytes(), f, 6, None) for f in files]
    first = read_frames(files, 6, None)
    (entry,) = _entries(cache_dir)
    assert cache.unpack(entry.read_bytes(), entry.stem)["boxes"].dtype == dtype
    again = read_frames(files, 6, None)
    for a, b, c in zip(first, again, parsed):
        for x in (a.boxes, b.boxes):
            assert x.dtype == np.float64 and np.array_equal(x.view(np.uint64), c.boxes.view(np.uint64))


def test_an_entry_gives_back_its_arrays_bit_for_bit_and_nothing_else():
    rng = np.random.default_rng(0)
    arrays = {"counts": np.array([2, 0, 3]), "ids": rng.integers(-2 ** 62, 2 ** 62, 5),
              "boxes": rng.normal(size=(5, 3, 4)).astype(np.float16), "none": np.zeros((0, 6, 4)),
              "flags": rng.random(7) < 0.5, "strided": np.arange(20.0)[::3]}
    key = "ab" * 32
    back = cache.unpack(cache.pack(key, arrays), key)
    assert list(back) == list(arrays)
    for name, a in arrays.items():
        assert back[name].dtype == a.dtype and back[name].shape == a.shape and back[name].flags.writeable
        assert back[name].tobytes() == np.ascontiguousarray(a).tobytes()
    data = cache.pack(key, arrays)
    assert cache.unpack(data, "cd" * 32) is None                      # another key's
    for cut in (0, 10, len(data) // 2, len(data) - 1):
        assert cache.unpack(data[:cut], key) is None                  # truncated anywhere
    with pytest.raises(ValueError):
        cache.pack(key, {"o": np.array([object()])})                  # numbers only
