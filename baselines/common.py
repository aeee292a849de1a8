"""Small helpers shared by the bundled trackers: input checking and revision rows."""
from __future__ import annotations

import numpy as np

EMPTY_DETECTIONS = np.zeros((0, 5), dtype=np.float64)
EMPTY_REVISIONS = np.zeros((0, 7), dtype=np.float64)


def as_detections(detections: np.ndarray | None) -> np.ndarray:
    """The ``(N, 5) x y w h score`` float64 view of one frame's detections, source order kept.

    Rows with a non-finite value or a non-positive width/height are dropped: a tracker may only output
    boxes with positive size, and such a box cannot be a person. Extra columns beyond the fifth are ignored.
    """
    if detections is None:
        return EMPTY_DETECTIONS
    dets = np.asarray(detections, dtype=np.float64)
    if dets.size == 0:
        return EMPTY_DETECTIONS
    if dets.ndim != 2 or dets.shape[1] < 5:
        raise ValueError(f"detections must be an (N, 5) array 'x y w h score', got shape {dets.shape}")
    if dets.shape[1] > 5:
        dets = dets[:, :5]
    total = float(dets.sum())
    if total - total == 0.0 and dets[:, 2:4].min() > 0:  # fast path: all finite, all sizes positive
        return dets
    return dets[np.isfinite(dets).all(axis=1) & (dets[:, 2] > 0) & (dets[:, 3] > 0)]


def revision_rows(frames: np.ndarray, track_id: int, boxes: np.ndarray, keep: int) -> np.ndarray:
    """``(K, 7) frame id x y w h keep`` rows for one track (keep 1 sets a box, 0 deletes it)."""
    frames = np.asarray(frames, dtype=np.float64).reshape(-1)
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    out = np.empty((frames.shape[0], 7), dtype=np.float64)
    out[:, 0] = frames
    out[:, 1] = track_id
    out[:, 2:6] = boxes
    out[:, 6] = keep
    return out
