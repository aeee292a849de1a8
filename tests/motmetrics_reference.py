"""py-motmetrics 1.4, the tests' independent cross-check of mot-bench's CLEAR and identity counts.

mot-bench counts CLEAR as TrackEval does (``mot_bench/metrics/clear.py``); py-motmetrics' ``MOTAccumulator``
applies other rules in four places (docs/metrics-trackeval.md), which ``tests/metrics/test_trackeval_reference.py``
models and pins. This module feeds mot-bench's preprocessed frames to a real ``MOTAccumulator`` and reads its
counts with its own metric functions (``MetricsHost.compute``).

The one workaround for py-motmetrics on NumPy 2 lives here: its ``motmetrics.distances.iou_matrix`` calls
``np.asfarray``, which NumPy 2 removed, so :func:`distance_matrix` builds the distances that helper would give
(``1 - IoU``, NaN where IoU < 0.5, i.e. its ``max_iou=0.5``). Nothing else used here needs a shim.
"""
from __future__ import annotations

import math
from typing import Any, Iterable

import motmetrics as mm
import numpy as np

from mot_bench.metrics.preprocess import PreparedFrame

MAX_DISTANCE = 0.5  # IoU >= 0.5 <=> distance 1 - IoU <= 0.5
#: motmetrics metric -> mot-bench key
KEYS = {
    "num_detections": "TP", "num_false_positives": "FP", "num_misses": "FN", "num_switches": "IDSW",
    "mostly_tracked": "MT", "partially_tracked": "PT", "mostly_lost": "ML", "num_fragmentations": "Frag",
    "num_objects": "GT", "num_unique_objects": "IDs", "idtp": "IDTP", "idfp": "IDFP", "idfn": "IDFN",
    "mota": "MOTA", "motp": "MOTP", "idf1": "IDF1", "idp": "IDP", "idr": "IDR", "precision": "Precision",
    "recall": "Recall",
}


def distance_matrix(iou: np.ndarray) -> np.ndarray:
    """motmetrics distances from an IoU matrix: ``1 - IoU``, NaN (do not pair) beyond ``MAX_DISTANCE``."""
    dist = 1.0 - np.asarray(iou, dtype=np.float64)
    dist[dist > MAX_DISTANCE] = np.nan
    return dist


def accumulate(frames: Iterable[PreparedFrame]) -> Any:
    """A ``motmetrics.MOTAccumulator`` fed every frame."""
    acc = mm.MOTAccumulator(auto_id=False)
    for f in frames:
        acc.update(f.gt_ids, f.track_ids, distance_matrix(f.iou), frameid=int(f.frame))
    return acc


def motmetrics_values(frames: Iterable[PreparedFrame]) -> dict[str, float]:
    """py-motmetrics' values under mot-bench's key names (MOTP as mean IoU, not distance); without frames all 0,
    MOTA NaN (py-motmetrics' 1 - 0 / 0)."""
    frames = list(frames)
    if not frames:
        return {ours: math.nan if ours == "MOTA" else 0.0 for ours in KEYS.values()}
    raw = mm.metrics.create().compute(accumulate(frames), metrics=list(KEYS), return_dataframe=False)
    out = {ours: float(raw[theirs]) for theirs, ours in KEYS.items()}
    out["MOTP"] = 1.0 - out["MOTP"] if out["TP"] else 0.0
    return out
