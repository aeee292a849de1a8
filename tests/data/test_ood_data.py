"""OOD evaluation data: CUHK03-NP / flat patch folders as the two-dataset OOD set."""
from __future__ import annotations

import numpy as np
import pytest

from mot_bench.data.patches import CUHK03_PARTS, save_patch_folder
from mot_bench.errors import ConfigError, DatasetFormatError
from mot_bench.ood.data import fold_data, load_ood_folder
from mot_bench.reid.toy import toy_patches
from builders import multi_day_dataset


def test_cuhk03_layouts_and_flat_folders(tmp_path):
    parts = {name: toy_patches(n_ids=2, per_id=k + 2, seed=k) for k, name in enumerate(CUHK03_PARTS)}
    for variant in ("labeled",):  # only the labeled variant present: it is used
        for name, ps in parts.items():
            save_patch_folder(tmp_path / "cuhk" / variant / name, ps)
    loaded = load_ood_folder(tmp_path / "cuhk")
    assert len(loaded) == sum(len(p) for p in parts.values())  # all three splits, as in the thesis
    assert len(load_ood_folder(tmp_path / "cuhk" / "labeled")) == len(loaded)  # the variant folder itself
    flat = toy_patches(n_ids=3, per_id=2)
    save_patch_folder(tmp_path / "flat", flat)
    got = load_ood_folder(tmp_path / "flat")
    assert len(got) == 6 and np.array_equal(np.sort(got.pids), np.sort(flat.pids))
    with pytest.raises(DatasetFormatError, match="OOD data folder does not exist"):
        load_ood_folder(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetFormatError, match="no images"):
        load_ood_folder(tmp_path / "empty")


def test_fold_data_settings(tmp_path, monkeypatch):
    monkeypatch.setenv("MOT_BENCH_CACHE", str(tmp_path / "cache"))
    ds = multi_day_dataset(n_ids=10, days=4, frames=4)
    with pytest.raises(ConfigError, match="no second acquisition"):
        fold_data(ds, 0, "two-dataset", per_identity=2)
    save_patch_folder(tmp_path / "street", toy_patches(n_ids=3, per_id=4))
    two = fold_data(ds, 0, "two-dataset", tmp_path / "street", per_identity=2)
    assert two.counts()["ood"] == 12 and two.counts()["fit"] > 0 and two.counts()["id"] > 0
    one = fold_data(ds, 0, "one-dataset", per_identity=2)
    learned, held_out = set(one.fit.pids.tolist()), set(one.ood_eval.pids.tolist())
    assert held_out and not learned & held_out and not set(one.id_eval.pids.tolist()) & held_out
    assert len(held_out) == 3  # 30% of 10 identities
    with pytest.raises(ConfigError, match="--setting 'both'"):
        fold_data(ds, 0, "both")
