"""Camera motion compensation by image alignment, as Tracktor does it (Bergmann et al. 2019, section 4).

The previous and the current frame, in grayscale, are aligned with OpenCV's ECC (enhanced correlation
coefficient maximisation, Evangelidis & Psarakis 2008: ``cv2.findTransformECC``); the warp found maps a point
of the previous frame to where it is in the current one, and moves every track box (both corners, as the
reference code's ``warp_pos``) before the detector re-localises it. OpenCV is imported on first use, so listing
trackers loads none of it.
"""
from __future__ import annotations

import numpy as np

#: the 2x3 motion models of cv2.findTransformECC (a homography needs a 3x3 warp and is not offered)
WARP_MODES = ("translation", "euclidean", "affine")


def to_gray(frame: np.ndarray) -> np.ndarray:
    """An RGB uint8 (H, W, 3) frame as one grayscale uint8 channel (what ECC aligns)."""
    import cv2

    return cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_RGB2GRAY)


def estimate_warp(previous: np.ndarray, current: np.ndarray, mode: str = "euclidean", iterations: int = 100,
                  eps: float = 1e-5) -> tuple[np.ndarray, bool]:
    """The (2, 3) warp taking previous-frame pixels to the current frame, and whether ECC converged.

    ``previous`` is ECC's template and ``current`` its input image, so ``current(W x) ~ previous(x)``. ECC stops
    after ``iterations`` or when the correlation improves by less than ``eps`` (Tracktor's
    ``number_of_iterations`` / ``termination_eps``). Where ECC fails (``cv2.error``: no correlation to maximise,
    e.g. a uniform frame, or a diverging estimate) the identity is returned with False: no compensation for that
    frame, never a wrong one.
    """
    import cv2

    if mode not in WARP_MODES:
        raise ValueError(f"warp_mode {mode!r}: expected one of {', '.join(WARP_MODES)}")
    motion = {"translation": cv2.MOTION_TRANSLATION, "euclidean": cv2.MOTION_EUCLIDEAN,
              "affine": cv2.MOTION_AFFINE}[mode]
    warp = np.eye(2, 3, dtype=np.float32)
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, int(iterations), float(eps))
    try:
        _, warp = cv2.findTransformECC(previous, current, warp, motion, criteria, None, 5)
    except cv2.error:
        return np.eye(2, 3, dtype=np.float64), False
    warp = np.asarray(warp, dtype=np.float64)
    if not np.isfinite(warp).all():
        return np.eye(2, 3, dtype=np.float64), False
    return warp, True


def warp_boxes(boxes: np.ndarray, warp: np.ndarray) -> np.ndarray:
    """``(M, 4) x y w h`` boxes with both corners moved by the (2, 3) ``warp`` (back to x y w h)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if not len(boxes):
        return boxes.copy()
    a, t = warp[:, :2], warp[:, 2]
    top_left = boxes[:, :2] @ a.T + t
    bottom_right = (boxes[:, :2] + boxes[:, 2:4]) @ a.T + t
    return np.column_stack([top_left, bottom_right - top_left])
