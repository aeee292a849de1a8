"""Ground truth from the drawing itself: pixel-tight boxes and occlusion-aware visibility.

Per frame, items are taken near-to-far. Each person is drawn alone into a crop as a mask: the mask's
extent is the box (it may reach outside the image, as in MOTChallenge), and the person's visible pixels
are the mask pixels inside the image not already covered by a nearer person or object. Visibility is
visible pixels / all mask pixels, so being cut by the image border counts as hidden too.

A row is kept when at least one pixel of the person is inside the image. Rows below
``MIN_EVAL_VISIBILITY`` stay in the file as don't-care rows (``evaluated=False, distractor=True``): nobody
can see them, so missing them is no error, and a tracker that keeps a box on them is not charged a false
positive either.
"""
from __future__ import annotations

from typing import Mapping

import cv2
import numpy as np

from mot_bench.data.pdestre import ATTRIBUTE_NAMES
from mot_bench.data.sequence import GroundTruth
from mot_bench.data.synthetic.config import MIN_EVAL_VISIBILITY
from mot_bench.data.synthetic.figure import Item, draw_ops
from mot_bench.data.synthetic.model import SceneModel


Row = tuple[int, int, float, float, float, float, float]
_BATCH = 48  # frames per numpy pass


def annotate_frame(model: SceneModel, t: int) -> list[Row]:
    """Rows (agent index, pid, x, y, w, h, visibility) of frame index ``t``."""
    return annotate_items(model, model.items(t))


def annotate_items(model: SceneModel, items: list[Item]) -> list[Row]:
    """Rows (agent index, pid, x, y, w, h, visibility) of one frame's drawing items."""
    W, H = model.width, model.height
    covered = np.zeros((H, W), np.uint8)
    rows = []
    for item in sorted(items, key=lambda it: it.depth):
        if item.pid == 0:
            draw_ops(covered, item.ops, value=1)
            continue
        x0, y0, x1, y1 = item.bounds
        fx0, fy0, fx1, fy1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
        if fx1 <= fx0 or fy1 <= fy0:
            continue
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        draw_ops(mask, item.ops, (x0, y0), 1)
        sub = mask[fy0 - y0:fy1 - y0, fx0 - x0:fx1 - x0]
        if not cv2.countNonZero(sub):
            continue
        own = cv2.countNonZero(mask)
        cov = covered[fy0:fy1, fx0:fx1]
        visible = cv2.countNonZero(cv2.subtract(sub, cov))
        np.maximum(cov, sub, out=cov)
        bx, by, bw, bh = cv2.boundingRect(mask)
        rows.append((item.index, item.pid, float(x0 + bx), float(y0 + by), float(bw), float(bh), round(visible / own, 4)))
    return rows


def annotate(model: SceneModel, attributes: Mapping[int, Mapping[str, int]]) -> GroundTruth:
    """GroundTruth of a whole video; ``attributes[pid]`` gives the P-DESTRE attribute codes of each identity
    on this video's day (missing attributes are written as -1)."""
    frames, data = [], []
    for t0 in range(0, model.n_frames, _BATCH):
        t1 = min(t0 + _BATCH, model.n_frames)
        for k, items in enumerate(model.items_batch(t0, t1)):
            for row in annotate_items(model, items):
                frames.append(t0 + k + 1)
                data.append(row)
    arr = np.array(data, float).reshape(-1, 7)
    frames_a = np.array(frames, np.int64)
    pids = arr[:, 1].astype(np.int64)
    order = np.lexsort((pids, frames_a))
    frames_a, pids, arr = frames_a[order], pids[order], arr[order]
    vis = arr[:, 6]
    low = vis < MIN_EVAL_VISIBILITY
    uniq, inverse = np.unique(pids, return_inverse=True)
    table = np.array([[attributes.get(int(p), {}).get(name, -1) for name in ATTRIBUTE_NAMES] for p in uniq],
                     np.int64).reshape(len(uniq), len(ATTRIBUTE_NAMES))
    attrs = {name: table[inverse, k] for k, name in enumerate(ATTRIBUTE_NAMES)}
    return GroundTruth(frames=frames_a, ids=pids, boxes=arr[:, 2:6], visibility=vis, evaluated=~low, distractor=low,
                       attributes=attrs)
