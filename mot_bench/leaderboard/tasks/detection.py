"""The leaderboard's ``detection`` task (thesis table 2): a declared detection source scored as ``mot-bench detect``
scores it, on the benchmark's tracking folds' test split.

A declaration in ``leaderboards/methods.json``::

    {"method": "CenterNet-small", "detector": "centernet", "detector_params": [], "folds": "all",
     "check_folds": [0], "tolerance": 0.005}

A fold-aware detector (``centernet``) gets each fold's committed checkpoint, as in ``mot-bench run``; its fold
entries record the SHA-256 of that checkpoint, so ``--check`` notices a retrained one whose AP stays inside the
tolerance. ``fps`` is left out of rows: it is a property of the machine, not of the method (BENCHMARKS.md has it).
The boxes come through :mod:`mot_bench.run.detection_cache` (detected once per fold, remade when the weights, the
sequences or the detection code change), which the ``tracking-learned`` rows replay too.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mot_bench.leaderboard.declarations import DetectionDeclaration
from mot_bench.leaderboard.tasks import TaskResult
from mot_bench.parallel import Executor

#: per-fold values a row keeps: the scores of ``mot-bench detect`` that do not depend on the machine
ROW_KEYS = ("AP", "AP_small", "AP_medium", "AP_large", "AP_occluded", "AP_visible", "Precision", "Recall",
            "num_gt", "frames")


def _score_fold(benchmark: str, detector: str, params: list[str], fold: int, seed: int, root: str
                ) -> dict[str, Any]:
    """Score fold ``fold`` from its cached det files (the boxes the detector gives, floats exact)."""
    from mot_bench.data.mot import read_mot_detections
    from mot_bench.run.detect import FoldDetections, score_fold
    from mot_bench.run.detection_cache import COMPLETE
    from mot_bench.data.specs import worker_dataset

    dataset = worker_dataset(benchmark)
    folder = Path(root) / f"fold{fold}"
    record = json.loads((folder / COMPLETE).read_text(encoding="utf-8"))
    detections = {name: read_mot_detections(folder / f"{name}.txt") for name in record["sequences"]}
    frames = sum(record["sequences"].values())
    scores = score_fold(dataset, FoldDetections(fold, detections, frames, 0.0))
    values = {k: scores[k] for k in ROW_KEYS if k in scores}
    if record.get("weights_sha256") is not None:
        values["checkpoint_sha256"] = record["weights_sha256"]
    return values


def run(decl: DetectionDeclaration, benchmark: str, folds: str, executor: Executor) -> TaskResult:
    """Score the declared detector on ``folds`` ("all", "0,2" or an int), one fold per job on ``executor``."""
    from mot_bench.data.specs import load_dataset, share_dataset
    from mot_bench.protocol import parse_folds
    from mot_bench.run.detection_cache import cached_detections

    dataset = load_dataset(benchmark)
    share_dataset(dataset, benchmark)
    chosen = parse_folds(folds, dataset)
    detector, params = decl.detector, list(decl.detector_params)
    root = cached_detections(benchmark, detector, params, [int(f) for f in chosen if f is not None], decl.seed, executor)
    jobs = [(benchmark, detector, params, f, decl.seed, str(root)) for f in chosen]
    per_fold = {str(f): values for f, values in zip(chosen, executor.map(_score_fold, jobs), strict=True)}
    config = {"detector": detector, "detector_params": params, "dataset": benchmark, "split": "test", "seed": decl.seed}
    return TaskResult(per_fold, config)
