"""OOD metrics: hand-computed values, brute-force references, hypothesis properties, scikit-learn if installed."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mot_bench.errors import ConfigError
from mot_bench.metrics.ranking import (auc_pr, aupr_out, auroc, confusion_at, ranking_ap, fpr_at_tpr,
                                   ood_metrics, pr_curve, thin_curve, tpr_threshold)


# -- brute-force references: count at every distinct threshold, O(n^2) -----------------------------------------
def ap_reference(s: np.ndarray, y: np.ndarray) -> float:
    total, prev_recall = 0.0, 0.0
    for t in sorted(set(s.tolist()), reverse=True):
        accept = s >= t
        tp, fp = np.sum(accept & y), np.sum(accept & ~y)
        recall = tp / y.sum()
        total += (recall - prev_recall) * tp / (tp + fp)
        prev_recall = recall
    return float(total)


def auroc_reference(s: np.ndarray, y: np.ndarray) -> float:
    pos, neg = s[y], s[~y]
    wins = sum(float(p > n) + 0.5 * float(p == n) for p in pos for n in neg)
    return wins / (len(pos) * len(neg))


def fpr95_reference(s: np.ndarray, y: np.ndarray, tpr: float = 0.95) -> float:
    best = max(t for t in set(s.tolist()) if np.mean(s[y] >= t) >= tpr - 1e-12)
    return float(np.mean(s[~y] >= best))


labelled = st.integers(2, 40).flatmap(lambda n: st.tuples(
    st.lists(st.integers(-6, 6), min_size=n, max_size=n),  # small integer range: plenty of ties
    st.lists(st.booleans(), min_size=n, max_size=n),
)).filter(lambda t: any(t[1]) and not all(t[1]))


def arrays(t):
    return np.asarray(t[0], dtype=np.float64), np.asarray(t[1], dtype=bool)


def test_hand_computed_example():
    # scikit-learn's documented example: AP 0.8333, ROC AUC 0.75
    y = np.array([0, 0, 1, 1])
    s = np.array([0.1, 0.4, 0.35, 0.8])
    assert auc_pr(s, y) == pytest.approx(5 / 6)
    assert auroc(s, y) == pytest.approx(0.75)
    precision, recall, thresholds = pr_curve(s, y)
    assert precision.tolist() == pytest.approx([1.0, 1.0, 0.5, 2 / 3, 0.5])
    assert recall.tolist() == pytest.approx([0.0, 0.5, 0.5, 1.0, 1.0])
    assert thresholds[0] == np.inf and thresholds[1:].tolist() == [0.8, 0.4, 0.35, 0.1]
    # 95% of the two ID samples = both: threshold 0.35 accepts OOD 0.4 -> FPR 1/2
    assert tpr_threshold(s, y) == 0.35 and fpr_at_tpr(s, y) == 0.5
    assert confusion_at(s, y, 0.35) == [[1, 1], [0, 2]]
    # OOD positive on negated scores: ranking -s = [-0.1, -0.4, -0.35, -0.8], OOD = [1, 1, 0, 0]
    assert aupr_out(s, y) == pytest.approx(ap_reference(-s, ~y.astype(bool)))


def test_ties_form_one_step():
    s = np.array([1.0, 1.0, 1.0, 1.0])
    y = np.array([True, False, True, False])
    assert auc_pr(s, y) == pytest.approx(0.5)  # one threshold: precision 1/2 at recall 1
    assert auroc(s, y) == pytest.approx(0.5)
    assert fpr_at_tpr(s, y) == 1.0


@settings(max_examples=150, deadline=None)
@given(labelled)
def test_against_brute_force(t):
    s, y = arrays(t)
    assert auc_pr(s, y) == pytest.approx(ap_reference(s, y), abs=1e-12)
    assert aupr_out(s, y) == pytest.approx(ap_reference(-s, ~y), abs=1e-12)
    assert auroc(s, y) == pytest.approx(auroc_reference(s, y), abs=1e-12)
    assert fpr_at_tpr(s, y) == pytest.approx(fpr95_reference(s, y), abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(labelled, st.floats(0.1, 10.0), st.floats(-5.0, 5.0))
def test_properties(t, scale, shift):
    s, y = arrays(t)
    values = [auc_pr(s, y), aupr_out(s, y), auroc(s, y), fpr_at_tpr(s, y)]
    assert all(0.0 <= v <= 1.0 for v in values)
    # only the ranking matters: a strictly increasing transform changes nothing
    moved = [auc_pr(s * scale + shift, y), aupr_out(s * scale + shift, y), auroc(s * scale + shift, y),
             fpr_at_tpr(s * scale + shift, y)]
    assert moved == pytest.approx(values, abs=1e-12)
    # reversing the scores mirrors the ROC area; AUPR-OUT is AP of the mirrored problem
    assert auroc(-s, y) == pytest.approx(1.0 - values[2], abs=1e-12)
    assert aupr_out(s, y) == pytest.approx(auc_pr(-s, ~y), abs=1e-12)
    # the PR curve runs from (0, 1) to recall 1, and AP is the step sum under it
    precision, recall, _ = pr_curve(s, y)
    assert recall[0] == 0.0 and precision[0] == 1.0 and recall[-1] == pytest.approx(1.0)
    assert np.all(np.diff(recall) >= 0)
    assert ranking_ap(s, y) == pytest.approx(float(np.sum(np.diff(recall) * precision[1:])))
    # the TPR threshold accepts at least 95% of ID; confusion counts add up
    tn_fp, fn_tp = confusion_at(s, y, tpr_threshold(s, y))
    assert fn_tp[1] >= 0.95 * y.sum() - 1e-9 and sum(tn_fp) == (~y).sum() and sum(fn_tp) == y.sum()
    assert tn_fp[1] / (~y).sum() == pytest.approx(values[3])


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 30), st.integers(1, 30), st.floats(0.0, 5.0))
def test_perfect_separation(n_id, n_ood, gap):
    s = np.r_[np.linspace(gap + 1, gap + 2, n_id), np.linspace(-1, 0, n_ood)]
    y = np.r_[np.ones(n_id, bool), np.zeros(n_ood, bool)]
    assert [auc_pr(s, y), aupr_out(s, y), auroc(s, y)] == pytest.approx([1.0, 1.0, 1.0], abs=1e-12)
    assert fpr_at_tpr(s, y) == 0.0


def test_ood_metrics_row_and_curve_thinning():
    rng = np.random.default_rng(0)
    s = np.r_[rng.normal(1, 1, 900), rng.normal(0, 1, 300)]
    y = np.r_[np.ones(900, bool), np.zeros(300, bool)]
    row = ood_metrics(s, y, curve_points=64)
    assert set(row) >= {"AUC-PR", "AUROC", "AUPR-OUT", "FPR95", "precision", "recall", "confusion", "threshold"}
    assert len(row["precision"]) == len(row["recall"]) <= 65 and row["recall"][0] == 0.0 and row["recall"][-1] == 1.0
    assert row["n_id"] == 900 and row["n_ood"] == 300 and row["threshold"] == tpr_threshold(s, y)
    fixed = ood_metrics(s, y, threshold=0.5)
    assert fixed["threshold"] == 0.5 and fixed["confusion"] == confusion_at(s, y, 0.5)
    p, r = thin_curve(np.arange(5.0), np.arange(5.0), 10)
    assert p == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_bad_inputs_are_config_errors():
    with pytest.raises(ConfigError, match="both in-distribution and OOD"):
        auc_pr([0.1, 0.2], [True, True])
    with pytest.raises(ConfigError, match="finite"):
        auroc([0.1, np.nan], [True, False])
    with pytest.raises(ConfigError, match="3 scores for 2 labels"):
        auc_pr([0.1, 0.2, 0.3], [True, False])
    with pytest.raises(ConfigError, match="boolean"):
        auc_pr([0.1, 0.2], [2, 0])
    with pytest.raises(ConfigError, match=r"TPR level"):
        fpr_at_tpr([0.1, 0.2], [True, False], tpr=1.5)


def test_matches_scikit_learn_when_installed():
    metrics = pytest.importorskip("sklearn.metrics")
    rng = np.random.default_rng(3)
    for _ in range(20):
        s = rng.integers(0, 8, 60).astype(float)
        y = rng.random(60) < 0.6
        assert auc_pr(s, y) == pytest.approx(metrics.average_precision_score(y, s))
        assert auroc(s, y) == pytest.approx(metrics.roc_auc_score(y, s))
