"""The checks every `mot-bench train --model ...` shares (mot_bench/cli/train_common.py): one copy, one behaviour."""
from __future__ import annotations

import pytest

from mot_bench.cli import train_cmd, train_simclr
from mot_bench.cli.train_common import check_tracking_fold
from mot_bench.data.sequence import Dataset
from mot_bench.errors import ConfigError


def _dataset(official: dict | None) -> Dataset:
    return Dataset(spec="mot:/nowhere", kind="mot", sequences={},
                   meta={"official_splits": official} if official else {})


def test_the_tracking_fold_check_counts_a_datasets_official_splits() -> None:
    check_tracking_fold(9, _dataset(None))  # the protocol's 10 tracking folds
    with pytest.raises(ConfigError, match=r"--fold 10: out of range, tracking folds are 0..9"):
        check_tracking_fold(10, _dataset(None))
    official = _dataset({"0": {"learning": ["a"], "test": ["b"]}})
    check_tracking_fold(0, official)
    with pytest.raises(ConfigError, match=r"--fold 1: out of range, tracking folds are 0..0"):
        check_tracking_fold(1, official)  # the supervised trainer used to accept this fold (protocol count)


def test_every_trainer_uses_the_shared_checks() -> None:
    # no trainer keeps its own copy (they drifted apart before): both take them from train_common
    from mot_bench.cli import train_detector

    for module in (train_cmd, train_simclr):
        assert module.check_tracking_fold is check_tracking_fold
    assert train_cmd.OTHER_TRAINERS == {"simclr": train_simclr, "detector": train_detector}
    assert "check_tracking_fold" in train_detector.train_fold.__code__.co_names  # the detector trainer's fold check too
