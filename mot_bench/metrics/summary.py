"""The fixed metric set (version :data:`METRICS_VERSION`) computed from additive counts.

Every result dict carries its raw counts under ``"counts"``; ratios are always re-derived from counts, so
a single sequence and a combination of sequences use one set of formulas:

- MOTA = 1 - (FN + FP + IDSW) / GT (it can be negative; the only ratio not bounded below by 0; with no GT
  box at all it is -(FP + IDSW), TrackEval's value of (TP - FP - IDSW) / max(1, GT));
- MOTP = mean IoU of matched pairs (higher is better; py-motmetrics' distance MOTP is 1 - this);
- Precision = TP / (TP + FP), Recall = TP / GT, F1 = 2 P R / (P + R) (TP = matches incl. ID switches);
- IDP = IDTP / (IDTP + IDFP), IDR = IDTP / (IDTP + IDFN), IDF1 = 2 IDTP / (GT + predictions);
- HOTA, DetA, AssA (+ DetRe, DetPr, AssRe, AssPr, LocA): TrackEval's, averaged over alpha.

A zero denominator gives 0 (TrackEval's ``max(1, denominator)`` convention), so every value is finite.
Combining sums the counts, which equals py-motmetrics' "OVERALL" row for CLEAR/identity metrics and
TrackEval's ``combine_sequences`` for HOTA (TP/FN/FP summed, association scores weighted by TP).
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping

from mot_bench.metrics import METRICS_VERSION
from mot_bench.metrics.hota import HotaCounts

# The published key set, in display order; ratios are floats, counts are ints.
RATIO_KEYS = ("MOTA", "MOTP", "IDF1", "IDP", "IDR", "Precision", "Recall", "F1", "HOTA", "DetA", "AssA")
COUNT_KEYS = ("GT", "IDSW", "FP", "FN", "MT", "PT", "ML", "Frag")
METRIC_KEYS = (
    "MOTA", "MOTP", "IDF1", "IDP", "IDR", "Precision", "Recall", "F1",
    "IDSW", "FP", "FN", "MT", "PT", "ML", "Frag", "HOTA", "DetA", "AssA", "GT",
)
EXTRA_RATIO_KEYS = ("DetRe", "DetPr", "AssRe", "AssPr", "LocA")
EXTRA_COUNT_KEYS = ("TP", "IDTP", "IDFP", "IDFN", "IDs", "frames")

CLEAR_COUNT_FIELDS = (
    "frames", "matches", "fp", "fn", "idsw", "gt", "predictions", "gt_ids",
    "mt", "pt", "ml", "frag", "idtp", "idfp", "idfn",
)


def _ratio(num: float, den: float) -> float:
    return float(num) / max(1.0, float(den))


def summarize(counts: Mapping[str, Any]) -> dict[str, Any]:
    """The metric dict (keys :data:`METRIC_KEYS` + extras + ``metrics_version`` + ``counts``) from counts."""
    gt, tp, fp = counts["gt"], counts["matches"], counts["fp"]
    precision = _ratio(tp, tp + fp)
    recall = _ratio(tp, gt)
    f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    hota = HotaCounts.from_dict(counts["hota"]).summary()
    out: dict[str, Any] = {
        # Without GT, TrackEval's (TP - FP - IDSW) / max(1, GT) = -(FP + IDSW), not 1 - (FP + IDSW).
        "MOTA": 1.0 - (counts["fn"] + fp + counts["idsw"]) / gt if gt else float(-(fp + counts["idsw"])),
        "MOTP": _ratio(counts["sum_iou"], tp),
        "IDF1": _ratio(2 * counts["idtp"], gt + counts["predictions"]),
        "IDP": _ratio(counts["idtp"], counts["idtp"] + counts["idfp"]),
        "IDR": _ratio(counts["idtp"], counts["idtp"] + counts["idfn"]),
        "Precision": precision,
        "Recall": recall,
        "F1": f1,
        "IDSW": int(counts["idsw"]),
        "FP": int(fp),
        "FN": int(counts["fn"]),
        "MT": int(counts["mt"]),
        "PT": int(counts["pt"]),
        "ML": int(counts["ml"]),
        "Frag": int(counts["frag"]),
        "HOTA": hota["HOTA"],
        "DetA": hota["DetA"],
        "AssA": hota["AssA"],
        "GT": int(gt),
    }
    out.update({k: hota[k] for k in EXTRA_RATIO_KEYS})
    out.update(
        TP=int(tp), IDTP=int(counts["idtp"]), IDFP=int(counts["idfp"]), IDFN=int(counts["idfn"]),
        IDs=int(counts["gt_ids"]), frames=int(counts["frames"]),
    )
    out["metrics_version"] = METRICS_VERSION
    out["counts"] = dict(counts)
    return out


def add_counts(all_counts: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Sum several sequences' counts (CLEAR fields, ``sum_iou`` and the per-alpha HOTA sums)."""
    total: dict[str, Any] = {f: 0 for f in CLEAR_COUNT_FIELDS}
    total["sum_iou"] = 0.0
    hota = HotaCounts()
    for counts in all_counts:
        for f in CLEAR_COUNT_FIELDS:
            total[f] += int(counts[f])
        total["sum_iou"] += float(counts["sum_iou"])
        hota = hota + HotaCounts.from_dict(counts["hota"])
    total["hota"] = hota.to_dict()
    return total


def public(result: Mapping[str, Any]) -> dict[str, Any]:
    """A result without its raw ``counts`` (what ``mot-bench eval --json`` prints)."""
    return {k: v for k, v in result.items() if k != "counts"}
