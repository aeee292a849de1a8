"""Fold patches: reid_split membership, the npz cache, and the re-ID CLI commands end to end."""
from __future__ import annotations


from mot_bench.reid import data as reid_data
from builders import multi_day_dataset


def test_fold_patches_follow_the_split_and_are_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("MOT_BENCH_CACHE", str(tmp_path))
    ds = multi_day_dataset()
    fp = reid_data.fold_patches(ds, 0, per_identity=3)
    counts = fp.counts()
    assert counts["learning"] > 0 and counts["query"] > 0
    assert sum(counts.values()) == 6 * 3 * 3  # 6 ids x 3 days x 3 patches (of 5 frames)
    for name in ("learning", "gallery", "query"):
        part = getattr(fp, name)
        units = set(zip(part.pids.tolist(), part.day.tolist()))
        assert units <= set(fp.split.part(name))
    # every query identity was learned on another day (mean-direction accuracy is defined)
    learned = set(zip(fp.learning.pids.tolist(), fp.learning.day.tolist()))
    for pid, day in zip(fp.query.pids.tolist(), fp.query.day.tolist()):
        assert any(p == pid for p, _ in learned) and (pid, day) not in learned
    assert fp.cache_path is not None and fp.cache_path.is_file() and fp.cache_path.parent.parent == tmp_path

    # a second call reads the cache instead of cropping again
    def no_crop(*a, **k):
        raise AssertionError("extract_patches called despite a cache hit")

    monkeypatch.setattr(reid_data, "extract_patches", no_crop)
    again = reid_data.fold_patches(ds, 0, per_identity=3)
    assert again.learning.equals(fp.learning) and again.query.equals(fp.query)
    # other settings or other annotations are another cache entry
    assert reid_data.patch_cache_key(ds, 1, 4) != reid_data.patch_cache_key(ds, 1, 3)
    ds2 = multi_day_dataset()
    ds2["day0-video"].gt.boxes[0, 0] += 1
    assert reid_data.patch_cache_key(ds2, 1, 3) != reid_data.patch_cache_key(ds, 1, 3)


def test_damaged_cache_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("MOT_BENCH_CACHE", str(tmp_path))
    ds = multi_day_dataset(n_ids=4, days=2, frames=2)
    first, path = reid_data.dataset_patches(ds, per_identity=2)
    path.write_bytes(b"garbage")
    second, path2 = reid_data.dataset_patches(ds, per_identity=2)
    assert path2 == path and second.equals(first)
