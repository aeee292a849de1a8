"""The committed detector checkpoints load weights-only, are small, record how they were made, and are what
``--detector centernet`` picks for a cell's fold."""
from __future__ import annotations


import pytest

from checkpoint_checks import assert_complete_detector_checkpoint

from mot_bench.detection.checkpoint import MODELS_DIR, committed_path
from mot_bench.detectors.centernet import CenterNetDetector

FOLDS = sorted(int(p.name[4:]) for p in (MODELS_DIR / "centernet").glob("fold*") if (p / "config.json").is_file())


@pytest.mark.skipif(not FOLDS, reason="no committed centernet checkpoint")
@pytest.mark.parametrize("fold", FOLDS)
def test_committed_checkpoint_is_complete_and_small(fold):
    path = committed_path("centernet", fold)
    assert_complete_detector_checkpoint(path, fold)
    det = CenterNetDetector(fold=fold)
    assert det.path == path
