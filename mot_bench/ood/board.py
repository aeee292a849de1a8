"""The leaderboard's ``ood`` task: a declared scorer + model scored by ``mot-bench ood`` on the benchmark's folds.

A declaration in ``leaderboards/methods.json``::

    {"method": "vMF+VOS (two-dataset)", "scorer": "vos", "model": "vmf_vos", "setting": "two-dataset",
     "folds": "0", "check_folds": [0], "tolerance": 0.005, "params": []}

``params`` are the scorer's ``NAME=VALUE`` strings (``--param``). Each fold keeps the four metrics, the sample
counts and the SHA-256 of the checkpoint it scored.
"""
from __future__ import annotations

from typing import Any

from mot_bench.io import file_sha256
from mot_bench.leaderboard import TaskResult, register_task

ROW_KEYS = ("AUC-PR", "AUROC", "AUPR-OUT", "FPR95", "n_id", "n_ood")


def run_ood(decl: dict[str, Any], benchmark: str, folds: Any, workers: int) -> TaskResult:
    """Score the declared scorer/model on ``folds``, ``workers`` folds at a time."""
    from mot_bench.ood.evaluate import DEFAULT_MODEL, evaluate
    from mot_bench.reid.checkpoint import resolve_checkpoint_dir

    out = evaluate(str(decl["scorer"]), benchmark, str(decl.get("model", DEFAULT_MODEL)),
                   str(decl.get("setting", "two-dataset")), str(folds), list(decl.get("params", [])),
                   decl.get("ood_data"), decl.get("threshold"), decl.get("per_identity"), workers=workers)
    per_fold = {}
    for key, row in out["folds"].items():
        values = {k: row[k] for k in ROW_KEYS}
        values["checkpoint_sha256"] = file_sha256(resolve_checkpoint_dir(row["checkpoint"]) / "model.pt")
        per_fold[key] = values
    config = {"scorer": out["scorer"], "params": out["params"], "model": out["model"], "setting": out["setting"],
              "dataset": benchmark, "ood_data": decl.get("ood_data"), "per_identity": decl.get("per_identity")}
    return TaskResult(per_fold, config)


register_task("ood", run_ood)
