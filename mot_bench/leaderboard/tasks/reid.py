"""The leaderboard's ``reid`` task: a declared encoder scored by ``mot-bench reid`` on the benchmark's re-ID folds.

A declaration in ``leaderboards/methods.json``::

    {"method": "vMF", "model": "vmf", "folds": "0", "check_folds": [0], "tolerance": 0.005}

``model`` is what ``mot-bench reid --model`` takes (a committed default name, a checkpoint folder, or a folder
of ``fold<K>/`` checkpoints). Each fold's entry records the SHA-256 of the checkpoint it scored, so
``--check`` also notices a retrained checkpoint whose numbers happen to stay inside the tolerance.
"""
from __future__ import annotations

from mot_bench.io import file_sha256
from mot_bench.leaderboard.declarations import ReidDeclaration
from mot_bench.leaderboard.tasks import TaskResult
from mot_bench.parallel import Executor

#: per-fold values a row keeps: the metrics of ``mot-bench reid`` plus the sizes that make them comparable
ROW_KEYS = ("mAP", "Rank-1", "Rank-20", "MeanDirection", "queries", "gallery")


def run(decl: ReidDeclaration, benchmark: str, folds: str, executor: Executor) -> TaskResult:
    """Score the declared encoder on ``folds`` ("all", "0,2" or an int), one fold per job on ``executor``."""
    from mot_bench.training.checkpoint import resolve_checkpoint_dir
    from mot_bench.reid.folds import evaluate_folds

    out = evaluate_folds(decl.model, benchmark, folds, decl.per_identity, executor=executor)
    out.pop("_results", None)
    per_fold = {}
    for r in out["folds"]:
        values = {k: r[k] for k in ROW_KEYS if k in r}
        values["checkpoint_sha256"] = file_sha256(resolve_checkpoint_dir(r["checkpoint"]) / "model.pt")
        per_fold[str(r["fold"])] = values
    config = {"model": decl.model, "dataset": benchmark, "per_identity": decl.per_identity}
    return TaskResult(per_fold, config)
