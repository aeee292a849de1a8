"""The 48-epoch detector checkpoints kept in experiments/ while the ten folds are trained (see its README) load
weights-only, are small, and record the schedule they were made with, so what a later session moves into
mot_bench/models is what was trained."""
from __future__ import annotations

from pathlib import Path

import pytest
from checkpoint_checks import assert_complete_detector_checkpoint

STAGED = Path(__file__).resolve().parents[1] / "experiments" / "detector-48-epochs"
FOLDS = sorted(int(p.name[4:]) for p in STAGED.glob("fold*") if (p / "config.json").is_file())
SCHEDULE = "--epochs 48 --batch-size 16 --lr 0.002 --lr-step 36 --lr-gamma 0.1 --seed 0"


@pytest.mark.skipif(not FOLDS, reason="no staged 48-epoch checkpoint")
@pytest.mark.parametrize("fold", FOLDS)
def test_staged_checkpoint_is_complete_and_on_the_48_epoch_schedule(fold):
    config, history = assert_complete_detector_checkpoint(STAGED / f"fold{fold}", fold)
    assert config["command"].startswith(f"mot-bench train --model detector --dataset synthetic --fold {fold} {SCHEDULE}")
    assert config["epochs"] == 48 and len(history) == 48

@pytest.mark.skipif(not FOLDS, reason="no staged 48-epoch checkpoint")
def test_staged_readme_table_is_the_generated_one():
    import runpy

    table = runpy.run_path(str(STAGED / "table.py"))
    readme = (STAGED / "README.md").read_text()
    assert table["render"](readme) == readme, "run python experiments/detector-48-epochs/table.py"
    for fold in FOLDS:
        assert f"| {fold} | " in readme
