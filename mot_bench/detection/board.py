"""The leaderboard's ``detection`` task (thesis table 2): a declared detection source scored as ``mot-bench detect``
scores it, on the benchmark's tracking folds' test split.

A declaration in ``leaderboards/methods.json``::

    {"method": "CenterNet-small", "detector": "centernet", "detector_params": [], "folds": "all",
     "check_folds": [0], "tolerance": 0.005}

A fold-aware detector (``centernet``) gets each fold's committed checkpoint, as in ``mot-bench run``; its fold
entries record the SHA-256 of that checkpoint, so ``--check`` notices a retrained one whose AP stays inside the
tolerance. ``fps`` is left out of rows: it is a property of the machine, not of the method (BENCHMARKS.md has it).
"""
from __future__ import annotations

from typing import Any

from mot_bench.leaderboard import TaskResult, register_task

#: per-fold values a row keeps: the scores of ``mot-bench detect`` that do not depend on the machine
ROW_KEYS = ("AP", "AP_small", "AP_medium", "AP_large", "AP_occluded", "AP_visible", "Precision", "Recall",
            "num_gt", "frames")


def _score_fold(benchmark: str, detector: str, params: list[str], fold: int, seed: int) -> dict[str, Any]:
    from mot_bench.detection.benchmark import build_detector, run_detector, score_fold
    from mot_bench.executors import worker_dataset

    dataset = worker_dataset(benchmark)
    det = build_detector(detector, params, fold)
    scores = score_fold(dataset, run_detector(dataset, det, detector, fold, "test", seed))
    values = {k: scores[k] for k in ROW_KEYS if k in scores}
    path = getattr(det, "checkpoint_file", None)  # a trained detector's weights
    if path is not None:
        from mot_bench.io import file_sha256

        values["checkpoint_sha256"] = file_sha256(path)
    return values


def run_detection(decl: dict[str, Any], benchmark: str, folds: Any, workers: int) -> TaskResult:
    """Score the declared detector on ``folds`` ("all", "0,2" or an int), ``workers`` folds at a time."""
    from mot_bench.data.specs import load_dataset
    from mot_bench.executors import map_jobs, share_dataset
    from mot_bench.protocol import parse_folds

    dataset = load_dataset(benchmark)
    share_dataset(dataset, benchmark)
    chosen = parse_folds(str(folds), dataset)
    detector, params = str(decl["detector"]), [str(p) for p in decl.get("detector_params", [])]
    seed = int(decl.get("seed", 0))
    jobs = [(benchmark, detector, params, f, seed) for f in chosen]
    per_fold = {str(f): values for f, values in zip(chosen, map_jobs(_score_fold, jobs, workers))}
    config = {"detector": detector, "detector_params": params, "dataset": benchmark, "split": "test", "seed": seed}
    return TaskResult(per_fold, config)


register_task("detection", run_detection)
