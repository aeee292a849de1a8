"""An example third-party tracker: frame-to-frame greedy IoU matching, no memory beyond one frame."""
from __future__ import annotations

import numpy as np

from mot_bench.geometry import iou_matrix
from mot_bench.tracker import Tracker


class GreedyIoUTracker(Tracker):
    """Example plug-in: link each detection to the best-overlapping box of the previous frame.

    Parameters: threshold (IoU to link, default 0.3), min_score (default 0.0).
    """

    def __init__(self, threshold: float = 0.3, min_score: float = 0.0) -> None:
        self.threshold = threshold
        self.min_score = min_score

    def reset(self, info):
        self._prev = np.zeros((0, 5))
        self._next_id = 1

    def update(self, detections, frame):
        dets = detections[detections[:, 4] >= self.min_score, :4]
        ids = np.zeros(len(dets), dtype=np.int64)
        iou = iou_matrix(dets, self._prev[:, 1:5])
        used = set()
        for i in range(len(dets)):
            j = int(np.argmax(iou[i])) if iou.shape[1] else -1
            if j >= 0 and iou[i, j] >= self.threshold and j not in used:
                ids[i] = int(self._prev[j, 0])
                used.add(j)
            else:
                ids[i] = self._next_id
                self._next_id += 1
        self._prev = np.column_stack([ids, dets]) if len(dets) else np.zeros((0, 5))
        return self._prev
