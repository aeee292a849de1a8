"""The detector's training loss, TTFNet's (Liu et al. 2020, section 3): CenterNet's penalty-reduced pixel-wise
focal loss on the heatmap (Zhou et al. 2019 eq. 1: alpha = 2, beta = 4, normalised by the number of people,
weight 1) plus a GIoU loss (Rezatofighi et al. 2019) on the box decoded at every regression cell, weighted per
cell as :mod:`mot_bench.centernet.targets` says and normalised by the sum of the weights (weight 5, TTFNet's).
GIoU scores the box as AP@0.5 does, by overlap, where L1 on sizes and offsets weighs a pixel of a 20 px person
like a pixel of a 75 px one (the committed fold-0 pilot with L1 terms: AP@0.3 85 % but AP@0.5 70 %, its boxes
loose). The head's outputs are decoded exactly as :func:`mot_bench.centernet.decode.peaks` decodes a peak:
centre = cell + offset, size = exp(log size), all in cells.
"""
from __future__ import annotations

import torch
from torch.nn import functional as F

from mot_bench.centernet.targets import BatchTargets

FOCAL_ALPHA = 2.0
FOCAL_BETA = 4.0
HEATMAP_WEIGHT = 1.0
BOX_WEIGHT = 5.0
MAX_LOG_SIZE = 8.0  # exp(8) cells: far beyond any frame; keeps an early wild log size from overflowing


def focal_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Eq. 1 summed over pixels and divided by the number of peaks (target == 1; at least 1)."""
    pos = target.eq(1).float()
    log_p = F.logsigmoid(logits)
    log_not_p = F.logsigmoid(-logits)
    p = torch.sigmoid(logits)
    pos_term = pos * (1 - p) ** FOCAL_ALPHA * log_p
    neg_term = (1 - pos) * (1 - target) ** FOCAL_BETA * p ** FOCAL_ALPHA * log_not_p
    return -(pos_term.sum() + neg_term.sum()) / pos.sum().clamp(min=1.0)


def gather_cells(maps: torch.Tensor, batch: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """(B, C, H, W) maps read at (image ``batch[k]``, flat cell ``index[k]``) -> (K, C)."""
    b, c, h, w = maps.shape
    return maps.permute(0, 2, 3, 1).reshape(b * h * w, c)[batch * h * w + index]


def cell_boxes(size: torch.Tensor, offset: torch.Tensor, batch: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """The boxes ``x0 y0 x1 y1`` (K, 4), in cells, that cells (``batch``, ``index``) of the heads decode to."""
    w = size.shape[-1]
    log_wh = gather_cells(size, batch, index).float().clamp(max=MAX_LOG_SIZE)
    off = gather_cells(offset, batch, index).float()
    cx = (index % w).to(off.dtype) + off[:, 0]
    cy = torch.div(index, w, rounding_mode="floor").to(off.dtype) + off[:, 1]
    half = log_wh.exp() / 2
    return torch.stack([cx - half[:, 0], cy - half[:, 1], cx + half[:, 0], cy + half[:, 1]], dim=1)


def giou_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """1 - GIoU of row-paired ``x0 y0 x1 y1`` boxes (K, 4) -> (K,), in [0, 2)."""
    area_p = (pred[:, 2] - pred[:, 0]) * (pred[:, 3] - pred[:, 1])
    area_t = (target[:, 2] - target[:, 0]) * (target[:, 3] - target[:, 1])
    lt = torch.maximum(pred[:, :2], target[:, :2])
    rb = torch.minimum(pred[:, 2:], target[:, 2:])
    inter = (rb - lt).clamp(min=0).prod(dim=1)
    union = area_p + area_t - inter
    hull = (torch.maximum(pred[:, 2:], target[:, 2:]) - torch.minimum(pred[:, :2], target[:, :2])).prod(dim=1)
    giou = inter / union.clamp(min=1e-6) - (hull - union) / hull.clamp(min=1e-6)
    return 1.0 - giou


def detection_loss(heat_logits: torch.Tensor, size: torch.Tensor, offset: torch.Tensor, targets: BatchTargets
                   ) -> tuple[torch.Tensor, dict[str, float]]:
    """Heatmap focal loss + 5 x weighted GIoU loss; returns the total and its two parts (for the logs)."""
    l_heat = focal_loss(heat_logits.float(), targets.heatmap)
    if targets.reg_index.numel():
        boxes = cell_boxes(size, offset, targets.reg_batch, targets.reg_index)
        per_cell = giou_loss(boxes, targets.reg_box)
        l_box = (per_cell * targets.reg_weight).sum() / (targets.reg_weight.sum() + 1e-4)
    else:
        l_box = size.sum() * 0.0
    total = HEATMAP_WEIGHT * l_heat + BOX_WEIGHT * l_box
    return total, {"heatmap": float(l_heat.detach()), "box": float(l_box.detach())}
