"""OOD detection (thesis chapter 6): scorer plug-in API, metrics, evaluation data, ``mot-bench ood``.

    from mot_bench.ood import OODScorer, OODContext, auc_pr
    auc_pr(scores, is_id)          # the thesis metric: average precision, in-distribution positive

Modules: ``api`` (scorer base class and checks), ``metrics`` (AUC-PR, AUROC, AUPR-OUT, FPR95, PR curve,
confusion), ``data`` (ID / OOD patches per setting and fold), ``evaluate`` (per-fold runs, ood.json),
``plots`` (PR curves, confusion matrix), ``board`` (the leaderboard's ``ood`` task).
"""
from __future__ import annotations

from mot_bench.ood.api import OODContext, OODScorer, build_scorer, checked_scores, fit_scorer
from mot_bench.metrics.ranking import auc_pr, aupr_out, auroc, confusion_at, fpr_at_tpr, ood_metrics, pr_curve

__all__ = ["OODContext", "OODScorer", "auc_pr", "aupr_out", "auroc", "build_scorer", "checked_scores",
           "confusion_at", "fit_scorer", "fpr_at_tpr", "ood_metrics", "pr_curve"]
