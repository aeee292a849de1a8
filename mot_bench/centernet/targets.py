"""Training targets of the centre-heatmap detector, after TTFNet (Liu et al. 2020, "Training-Time-Friendly
Network for Real-Time Object Detection", section 3), which keeps CenterNet's heads and peak decoding but trains
them several times faster: the reason to use it on 2 CPU cores.

- Heatmap: per person a peak of 1 at its centre cell on the stride-4 heatmap, splatted with an *elliptical*
  Gaussian of the box's own aspect (TTFNet eq. 2: radii ``alpha * w / 2`` and ``alpha * h / 2`` cells,
  sigma = (2 r + 1) / 6 per axis, ``alpha = 0.54``, TTFNet's default) instead of CenterNet's round one, whose
  CornerNet radius follows the box's short side and is too narrow along a standing person's height; overlapping
  Gaussians take the element-wise maximum.
- Box regression at every cell of a second Gaussian area (radii ``beta * w / 2``, ``beta * h / 2``,
  ``beta = 0.54``), not at the peak cell only (TTFNet eq. 4-6): each such cell learns the whole box, with weight
  ``G / sum(G) * log(area)`` (its Gaussian value, normalised per person, times the log of the box area in pixels),
  and where areas overlap the smaller person wins (boxes are written largest first). That gives each person tens of
  regression samples instead of one, and a box that is right even when the peak lands a cell away from the centre.

Here the peak is the centre of the box *clipped to the image* (the visible part of a person the frame cuts), and
the regressed box is the full annotated box, which may extend beyond the frame; for a box inside the image the
peak's offset is CenterNet's sub-cell offset in [0, 1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from mot_bench.centernet.model import STRIDE

ALPHA = 0.54  # heatmap Gaussian extent (TTFNet)
BETA = 0.54  # regression area extent (TTFNet)
MIN_LOG_AREA = np.log(2.0)  # a person's regression weight never drops to 0 (log 1 = 0 for a 1-pixel box)


def gaussian_radii(height: float, width: float, extent: float) -> tuple[int, int]:
    """TTFNet's integer radii (ry, rx) in cells of a box of ``height`` x ``width`` cells."""
    return max(0, int(extent * float(height) / 2)), max(0, int(extent * float(width) / 2))


@dataclass
class Targets:
    """Dense targets of one image at stride 4: ``heatmap`` (Ho, Wo); for its K people the peak cell ``index`` (K,),
    ``size`` (K, 2: w h) and ``offset`` (K, 2: peak cell to box centre), in cells; and the M regression cells
    ``reg_index`` (M,) with the box each learns, ``reg_box`` (M, 4: x0 y0 x1 y1 in cells), and ``reg_weight`` (M,)."""

    heatmap: np.ndarray
    index: np.ndarray
    size: np.ndarray
    offset: np.ndarray
    reg_index: np.ndarray
    reg_box: np.ndarray
    reg_weight: np.ndarray


def encode(boxes: np.ndarray, image_hw: tuple[int, int]) -> Targets:
    """Targets for ``boxes`` (N, 4: x y w h in input pixels, may extend beyond the image) of an image of
    ``image_hw``; a box with no visible part (clipped width or height < 1 px) is left out."""
    hi, wi = image_hw
    ho, wo = hi // STRIDE, wi // STRIDE
    heat = np.zeros((ho, wo), dtype=np.float32)
    owner = np.full((ho, wo), -1, dtype=np.int64)
    weight = np.zeros((ho, wo), dtype=np.float32)
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    x0 = np.clip(boxes[:, 0], 0, wi)
    y0 = np.clip(boxes[:, 1], 0, hi)
    x1 = np.clip(boxes[:, 0] + boxes[:, 2], 0, wi)
    y1 = np.clip(boxes[:, 1] + boxes[:, 3], 0, hi)
    kept = np.flatnonzero((x1 - x0 >= 1) & (y1 - y0 >= 1))
    peaks = []
    for k in kept:
        cx = min(int((x0[k] + x1[k]) / 2 / STRIDE), wo - 1)
        cy = min(int((y0[k] + y1[k]) / 2 / STRIDE), ho - 1)
        hc, wc = (y1[k] - y0[k]) / STRIDE, (x1[k] - x0[k]) / STRIDE
        _splat(heat, cx, cy, *gaussian_radii(hc, wc, ALPHA))
        peaks.append((cx, cy))
    by_area = sorted(range(len(kept)), key=lambda i: -boxes[kept[i], 2] * boxes[kept[i], 3])
    for i in by_area:  # largest first, so a smaller person overwrites the cells it shares
        k = kept[i]
        cx, cy = peaks[i]
        g, (top, left) = _window(heat.shape, cx, cy, *gaussian_radii((y1[k] - y0[k]) / STRIDE,
                                                                      (x1[k] - x0[k]) / STRIDE, BETA))
        log_area = max(float(np.log(max(boxes[k, 2] * boxes[k, 3], 1e-6))), float(MIN_LOG_AREA))
        rows, cols = slice(top, top + g.shape[0]), slice(left, left + g.shape[1])
        owner[rows, cols] = k
        weight[rows, cols] = g / g.sum() * log_area
    b = boxes[kept]
    index = np.array([cy * wo + cx for cx, cy in peaks], dtype=np.int64)
    offset = np.array([((bb[0] + bb[2] / 2) / STRIDE - cx, (bb[1] + bb[3] / 2) / STRIDE - cy)
                       for bb, (cx, cy) in zip(b, peaks)], dtype=np.float32).reshape(-1, 2)
    reg = np.flatnonzero(owner.reshape(-1) >= 0)
    r = boxes[owner.reshape(-1)[reg]] / STRIDE
    reg_box = np.column_stack([r[:, 0], r[:, 1], r[:, 0] + r[:, 2], r[:, 1] + r[:, 3]]).astype(np.float32)
    return Targets(heat, index, (b[:, 2:4] / STRIDE).astype(np.float32).reshape(-1, 2), offset,
                   reg.astype(np.int64), reg_box.reshape(-1, 4), weight.reshape(-1)[reg].astype(np.float32))


def _window(shape: tuple[int, int], cx: int, cy: int, ry: int, rx: int) -> tuple[np.ndarray, tuple[int, int]]:
    """The part inside a map of ``shape`` of an elliptical Gaussian (sigma = (2 r + 1) / 6 per axis, peak 1) centred
    on cell (cx, cy), and the map position (top, left) of its first cell."""
    sy, sx = (2 * ry + 1) / 6.0, (2 * rx + 1) / 6.0
    ys = np.arange(-ry, ry + 1)[:, None]
    xs = np.arange(-rx, rx + 1)[None, :]
    g = np.exp(-(ys ** 2) / (2 * sy * sy) - (xs ** 2) / (2 * sx * sx)).astype(np.float32)
    ho, wo = shape
    top, bottom = min(cy, ry), min(ho - cy, ry + 1)
    left, right = min(cx, rx), min(wo - cx, rx + 1)
    return g[ry - top:ry + bottom, rx - left:rx + right], (cy - top, cx - left)


def _splat(heat: np.ndarray, cx: int, cy: int, ry: int, rx: int) -> None:
    """Element-wise max of ``heat`` and the elliptical Gaussian of :func:`_window`."""
    g, (top, left) = _window(heat.shape, cx, cy, ry, rx)
    window = heat[top:top + g.shape[0], left:left + g.shape[1]]
    np.maximum(window, g, out=window)


@dataclass
class BatchTargets:
    """A batch's targets as tensors: heatmaps (B, 1, Ho, Wo) and the regression cells of all its images
    (``reg_batch`` the image of each)."""

    heatmap: torch.Tensor
    reg_batch: torch.Tensor
    reg_index: torch.Tensor
    reg_box: torch.Tensor
    reg_weight: torch.Tensor

    @classmethod
    def collate(cls, targets: list[Targets]) -> "BatchTargets":
        return cls(torch.from_numpy(np.stack([t.heatmap for t in targets]))[:, None],
                   torch.from_numpy(np.concatenate([np.full(len(t.reg_index), b, np.int64)
                                                    for b, t in enumerate(targets)])),
                   torch.from_numpy(np.concatenate([t.reg_index for t in targets])),
                   torch.from_numpy(np.concatenate([t.reg_box for t in targets])),
                   torch.from_numpy(np.concatenate([t.reg_weight for t in targets])))

    def to(self, device: torch.device | str) -> "BatchTargets":
        return BatchTargets(*(getattr(self, f).to(device) for f in
                              ("heatmap", "reg_batch", "reg_index", "reg_box", "reg_weight")))
