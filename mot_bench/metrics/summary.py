"""The fixed metric set (version :data:`METRICS_VERSION`) computed from additive counts.

Every result dict carries its raw counts under ``"counts"``; ratios are always re-derived from counts, so
a single sequence and a combination of sequences use one set of formulas:

- MOTA = (TP - FP - IDSW) / max(1, GT) = 1 - (FN + FP + IDSW) / GT (it can be negative; the only ratio not
  bounded below by 0; with no GT box at all it is -(FP + IDSW));
- MOTP = mean IoU of matched pairs (higher is better; py-motmetrics' distance MOTP is 1 - this);
- Precision = TP / (TP + FP), Recall = TP / GT, F1 = TP / (TP + FN / 2 + FP / 2) = 2 P R / (P + R)
  (TP = matches incl. ID switches);
- IDP = IDTP / (IDTP + IDFP), IDR = IDTP / (IDTP + IDFN), IDF1 = IDTP / (IDTP + IDFP / 2 + IDFN / 2);
- HOTA, DetA, AssA (+ DetRe, DetPr, AssRe, AssPr, LocA): TrackEval's, averaged over alpha.

Every formula is TrackEval 1.3's (``_compute_final_fields``). A zero denominator gives 0 (TrackEval's
``max(1, denominator)`` convention), so every value is finite. Combining sums the counts, which is TrackEval's
``combine_sequences`` (CLEAR/identity counts summed; HOTA's TP/FN/FP summed, association scores weighted by TP).

The formulas live in the metric families (:mod:`mot_bench.metrics.clear`, :mod:`~mot_bench.metrics.hota`,
:mod:`~mot_bench.metrics.openworld`); the key lists here are derived from them (:mod:`mot_bench.metrics.families`).
A result with open-world counts (``counts["openworld"]``) gets the open-world keys too.
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping

from mot_bench.metrics import METRICS_VERSION
from mot_bench.metrics.clear import COUNT_FIELDS as CLEAR_COUNT_FIELDS
from mot_bench.metrics.families import (
    EXTRA_COUNT_KEYS, EXTRA_RATIO_KEYS, METRIC_KEYS, PUBLISHED_COUNT_KEYS, RATIO_KEYS, add_all, summarize_all,
)

# The published key set (result order; derived from the families); ratios are floats, counts are ints.
COUNT_KEYS = PUBLISHED_COUNT_KEYS
__all__ = ["CLEAR_COUNT_FIELDS", "COUNT_KEYS", "EXTRA_COUNT_KEYS", "EXTRA_RATIO_KEYS", "METRIC_KEYS", "RATIO_KEYS",
           "add_counts", "public", "summarize"]


def summarize(counts: Mapping[str, Any]) -> dict[str, Any]:
    """The metric dict (keys :data:`METRIC_KEYS` + extras + ``metrics_version`` + ``counts``) from counts."""
    out = summarize_all(counts)
    out["metrics_version"] = METRICS_VERSION
    out["counts"] = dict(counts)
    return out


def add_counts(all_counts: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Sum several sequences' counts (CLEAR fields, ``sum_iou``, the per-alpha HOTA sums, open-world where present)."""
    return add_all(all_counts)


def public(result: Mapping[str, Any]) -> dict[str, Any]:
    """A result without its raw ``counts`` (what ``mot-bench eval --json`` prints)."""
    return {k: v for k, v in result.items() if k != "counts"}
