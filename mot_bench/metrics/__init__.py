"""The fixed, versioned metrics of mot-bench (``METRICS_VERSION`` is recorded in every output).

Modules, one job each:
- :mod:`mot_bench.geometry` (outside this package, shared with trackers): ``iou_matrix`` / ``ioa_matrix``;
- :mod:`~mot_bench.metrics.preprocess`: per-frame distractor / ignore-region / not-evaluated rules;
- :mod:`~mot_bench.metrics.family`: the interface of a metric family (keys, accumulator ``update``, additive
  counts, ``combine``, ``summarize``); :mod:`~mot_bench.metrics.families`: the registry and every key / display
  list derived from it;
- :mod:`~mot_bench.metrics.clear`: CLEAR MOT counts (TrackEval 1.3's algorithm, frame by frame);
- :mod:`~mot_bench.metrics.identity`: IDF1 / IDP / IDR counts (TrackEval's global id assignment);
- :mod:`~mot_bench.metrics.hota`: HOTA / DetA / AssA (TrackEval's algorithm);
- :mod:`~mot_bench.metrics.openworld`: ReID-Acc, OOD-AUC-PR, UnknownAsKnown (trackers reporting identities);
- :mod:`~mot_bench.metrics.summary`: the published key set derived from additive counts;
- :mod:`~mot_bench.metrics.scorer`: ``SequenceScorer``, ``evaluate_sequence``, ``combine``;
- :mod:`~mot_bench.metrics.ap`: detection AP@0.5, PASCAL VOC 2012 style (``detection_ap``);
  :mod:`~mot_bench.metrics.detection`: a detector's scores (AP by height and visibility, precision, recall);
- :mod:`~mot_bench.metrics.ranking`: ranking metrics of a binary score, scikit-learn's definitions (``auc_pr``,
  ``ranking_ap``, ``auroc``, FPR95): OOD detection and the open-world family.

Names are imported lazily so that importing this package (e.g. for ``METRICS_VERSION``) loads no metric code.

Version history: 1, CLEAR counted by py-motmetrics 1.4's ``MOTAccumulator``; 2, every key equal to TrackEval 1.3
(CLEAR's continuation, assignment, MT and Frag rules changed; identity and HOTA values unchanged;
docs/metrics-trackeval.md).
"""
from __future__ import annotations

from importlib import import_module
from typing import Any

METRICS_VERSION = "2"

_EXPORTS = {
    "FramePreprocessor": "preprocess",
    "PreparedFrame": "preprocess",
    "HotaCounts": "hota",
    "hota_counts": "hota",
    "MetricFamily": "family",
    "MetricKey": "family",
    "FAMILIES": "families",
    "display_keys": "families",
    "METRIC_KEYS": "summary",
    "RATIO_KEYS": "summary",
    "COUNT_KEYS": "summary",
    "summarize": "summary",
    "SequenceScorer": "scorer",
    "FrameCounts": "scorer",
    "evaluate_sequence": "scorer",
    "combine": "scorer",
    "detection_ap": "ap",
}

__all__ = ["METRICS_VERSION", *_EXPORTS]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mot_bench.metrics' has no attribute {name!r}")
    return getattr(import_module(f"mot_bench.metrics.{module}"), name)
