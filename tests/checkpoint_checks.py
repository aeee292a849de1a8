"""The checks every detector checkpoint folder must pass, committed (mot_bench/models) or staged (experiments/)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mot_bench.detection.checkpoint import load_detector


def assert_complete_detector_checkpoint(path: Path, fold: int) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Small, weights-only, made by `mot-bench train` for ``fold``, best epoch as its history says, no run state."""
    assert (path / "model.pt").stat().st_size <= 5 * 1024 * 1024
    _, config = load_detector(path)
    assert config["fold"] == fold and config["dataset"] == "synthetic"
    assert config["command"].startswith(f"mot-bench train --model detector --dataset synthetic --fold {fold} ")
    history = json.loads((path / "history.json").read_text())
    best = max(history, key=lambda h: (h["AP"], h["epoch"]))
    assert config["best_epoch"] == best["epoch"] and config["validation"]["AP"] == best["AP"]
    assert not (path / "resume.pt").exists() and not (path / "best.pt").exists()
    return config, history
