"""The leaderboard's ``ood`` task: a declared scorer + model scored by ``mot-bench ood`` on the benchmark's folds.

A declaration in ``leaderboards/methods.json``::

    {"method": "vMF+VOS (two-dataset)", "scorer": "vos", "model": "vmf_vos", "setting": "two-dataset",
     "folds": "0", "check_folds": [0], "tolerance": 0.005, "params": []}

``params`` are the scorer's ``NAME=VALUE`` strings (``--param``). Each fold keeps the four metrics, the sample
counts and the SHA-256 of the checkpoint it scored.
"""
from __future__ import annotations

from mot_bench.io import file_sha256
from mot_bench.leaderboard.declarations import OodDeclaration
from mot_bench.leaderboard.tasks import TaskResult
from mot_bench.parallel import Executor

ROW_KEYS = ("AUC-PR", "AUROC", "AUPR-OUT", "FPR95", "n_id", "n_ood")


def run(decl: OodDeclaration, benchmark: str, folds: str, executor: Executor) -> TaskResult:
    """Score the declared scorer/model on ``folds``, one fold per job on ``executor``."""
    from mot_bench.ood.evaluate import evaluate
    from mot_bench.training.checkpoint import resolve_checkpoint_dir

    out = evaluate(decl.scorer, benchmark, decl.model, decl.setting, folds, list(decl.params), decl.ood_data,
                   decl.threshold, decl.per_identity, executor=executor)
    per_fold = {}
    for key, row in out["folds"].items():
        values = {k: row[k] for k in ROW_KEYS}
        values["checkpoint_sha256"] = file_sha256(resolve_checkpoint_dir(row["checkpoint"]) / "model.pt")
        per_fold[key] = values
    config = {"scorer": out["scorer"], "params": out["params"], "model": out["model"], "setting": out["setting"],
              "dataset": benchmark, "ood_data": decl.ood_data, "per_identity": decl.per_identity}
    return TaskResult(per_fold, config)
