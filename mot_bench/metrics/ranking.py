"""Ranking metrics of a binary score (numpy only), for OOD detection (:mod:`mot_bench.ood`) and open-world
tracking (:mod:`~mot_bench.metrics.openworld`). Scores: HIGHER = more in-distribution; ``is_id`` marks the ID
(positive) samples.

- ``auc_pr``: the thesis metric (tables 6, 7), in-distribution is the POSITIVE class. It is *average
  precision* exactly as scikit-learn's ``average_precision_score`` defines it: AP = sum_n (R_n - R_{n-1}) P_n
  over the distinct score thresholds in decreasing order (ties form one step), without interpolation and
  without the trapezoidal rule (which is optimistic between points).
- ``auroc``: area under the ROC curve = P(score_id > score_ood) + 0.5 P(tie), i.e. the trapezoidal ROC area
  (scikit-learn's ``roc_auc_score``).
- ``aupr_out``: average precision with OOD as the positive class, computed on the negated scores.
- ``fpr_at_tpr`` (FPR95): the fraction of OOD samples ACCEPTED as in-distribution at the threshold that
  accepts 95 % of the ID samples (the highest threshold T with #{id: s >= T} >= 0.95 #id; a sample is accepted
  when s >= T, so ties at T are accepted too). Lower is better.
- ``pr_curve`` / ``confusion_at``: the points the report draws and the confusion matrix at a threshold T
  (``[[tn, fp], [fn, tp]]``, rows the truth 0 = OOD / 1 = ID, columns the decision ``score >= T`` -> ID; the
  thesis' eq. 17 says ``S(x) > T``: the two differ only for a sample whose score equals T exactly).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from mot_bench.errors import ConfigError

DEFAULT_TPR = 0.95


def _inputs(scores: Any, is_id: Any) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    y = np.asarray(is_id).reshape(-1)
    if y.dtype != bool:
        if not np.all((y == 0) | (y == 1)):
            raise ConfigError("is_id must be boolean (or 0/1)")
        y = y.astype(bool)
    if s.shape != y.shape:
        raise ConfigError(f"{s.shape[0]} scores for {y.shape[0]} labels")
    if not np.all(np.isfinite(s)):
        raise ConfigError("OOD scores must be finite (got NaN or inf)")
    return s, y


def _require_both(y: np.ndarray, what: str) -> None:
    if not y.any() or y.all():
        raise ConfigError(f"{what} needs both in-distribution and OOD samples "
                          f"(got {int(y.sum())} ID and {int((~y).sum())} OOD)")


def _threshold_counts(s: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cumulative (true positives, false positives) when accepting ``s >= t`` for each distinct ``t``, descending."""
    order = np.argsort(-s, kind="mergesort")
    s_sorted, y_sorted = s[order], y[order]
    last = np.r_[np.flatnonzero(np.diff(s_sorted) != 0), s_sorted.size - 1]  # last index of each tie group
    tps = np.cumsum(y_sorted)[last].astype(np.float64)
    fps = (last + 1) - tps
    return tps, fps, s_sorted[last]


def pr_curve(scores: Any, is_id: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(precision, recall, thresholds), one point per distinct score, in increasing recall, ID positive.

    The first point is (recall 0, precision 1) with threshold +inf (nothing accepted), as scikit-learn adds it.
    """
    s, y = _inputs(scores, is_id)
    _require_both(y, "a PR curve")
    tps, fps, thr = _threshold_counts(s, y)
    precision = tps / (tps + fps)
    recall = tps / tps[-1]
    return np.r_[1.0, precision], np.r_[0.0, recall], np.r_[np.inf, thr]


def ranking_ap(scores: Any, positive: Any) -> float:
    """scikit-learn's average precision: sum over thresholds of (R_n - R_{n-1}) * P_n."""
    precision, recall, _ = pr_curve(scores, positive)
    return float(np.sum(np.diff(recall) * precision[1:]))


def auc_pr(scores: Any, is_id: Any) -> float:
    """The thesis' AUC-PR: average precision with in-distribution as the positive class."""
    return ranking_ap(scores, is_id)


def aupr_out(scores: Any, is_id: Any) -> float:
    """Average precision with OOD as the positive class (scores negated: higher = more OOD)."""
    s, y = _inputs(scores, is_id)
    return ranking_ap(-s, ~y)


def auroc(scores: Any, is_id: Any) -> float:
    """Area under the ROC curve (ID positive): P(s_id > s_ood) + 0.5 P(s_id = s_ood), from average ranks."""
    s, y = _inputs(scores, is_id)
    _require_both(y, "AUROC")
    order = np.argsort(s, kind="mergesort")
    s_sorted = s[order]
    ranks = np.empty(s.size, dtype=np.float64)
    start = np.r_[0, np.flatnonzero(np.diff(s_sorted) != 0) + 1]
    stop = np.r_[start[1:], s.size]
    avg = (start + stop + 1) / 2.0  # average 1-based rank of each tie group
    ranks[order] = np.repeat(avg, stop - start)
    n_pos, n_neg = float(y.sum()), float((~y).sum())
    u = ranks[y].sum() - n_pos * (n_pos + 1) / 2.0
    return float(u / (n_pos * n_neg))


def tpr_threshold(scores: Any, is_id: Any, tpr: float = DEFAULT_TPR) -> float:
    """The highest threshold T that accepts (score >= T) at least ``tpr`` of the in-distribution samples."""
    if not 0.0 < tpr <= 1.0:
        raise ConfigError(f"TPR level must be in (0, 1], got {tpr}")
    s, y = _inputs(scores, is_id)
    ids = np.sort(s[y])[::-1]
    if ids.size == 0:
        raise ConfigError("a TPR threshold needs in-distribution samples")
    need = max(1, math.ceil(tpr * ids.size - 1e-9))
    return float(ids[need - 1])


def fpr_at_tpr(scores: Any, is_id: Any, tpr: float = DEFAULT_TPR) -> float:
    """FPR95 for ``tpr`` 0.95: share of OOD samples accepted (score >= T) where T accepts ``tpr`` of ID."""
    s, y = _inputs(scores, is_id)
    _require_both(y, "FPR at a TPR")
    t = tpr_threshold(s, y, tpr)
    return float(np.mean(s[~y] >= t))


def confusion_at(scores: Any, is_id: Any, threshold: float) -> list[list[int]]:
    """``[[tn, fp], [fn, tp]]``: rows truth (OOD, ID), columns decision (score >= threshold -> ID)."""
    s, y = _inputs(scores, is_id)
    accept = s >= float(threshold)
    tn, fp = int(np.sum(~y & ~accept)), int(np.sum(~y & accept))
    fn, tp = int(np.sum(y & ~accept)), int(np.sum(y & accept))
    return [[tn, fp], [fn, tp]]


def thin_curve(precision: np.ndarray, recall: np.ndarray, max_points: int = 256) -> tuple[list[float], list[float]]:
    """At most ``max_points`` points of a PR curve for ood.json (evenly by index, both ends kept)."""
    n = len(precision)
    if n <= max_points:
        idx = np.arange(n)
    else:
        idx = np.unique(np.r_[np.linspace(0, n - 1, max_points).round().astype(np.int64), n - 1])
    return [float(v) for v in precision[idx]], [float(v) for v in recall[idx]]


def ood_metrics(scores: Any, is_id: Any, threshold: float | None = None, curve_points: int = 256) -> dict[str, Any]:
    """One fold's ood.json row: AUC-PR, AUROC, AUPR-OUT, FPR95, the PR curve and the confusion at ``threshold``.

    Without ``threshold`` the confusion matrix is taken at the FPR95 operating point (95 % of ID accepted).
    """
    s, y = _inputs(scores, is_id)
    _require_both(y, "OOD evaluation")
    precision, recall, _ = pr_curve(s, y)
    p_list, r_list = thin_curve(precision, recall, curve_points)
    t = tpr_threshold(s, y) if threshold is None else float(threshold)
    return {
        "AUC-PR": auc_pr(s, y), "AUROC": auroc(s, y), "AUPR-OUT": aupr_out(s, y), "FPR95": fpr_at_tpr(s, y),
        "precision": p_list, "recall": r_list, "confusion": confusion_at(s, y, t), "threshold": t,
        "threshold_rule": "fixed (--threshold)" if threshold is not None else "95% of ID accepted",
        "n_id": int(y.sum()), "n_ood": int((~y).sum()),
    }
