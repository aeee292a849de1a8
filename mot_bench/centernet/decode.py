"""From network outputs to boxes: CenterNet's peak extraction (Zhou et al. 2019, section 4: a peak is a heatmap
value >= its 8 neighbours, found by a 3x3 max-pool; the top 100 are kept) and OpenCV's ``cv2.dnn.NMSBoxes`` over
the survivors (CenterNet needs no NMS for well-separated objects; people in groups from above do produce two
peaks on one person now and then, and NMS at IoU 0.6 only removes near-identical boxes).
"""
from __future__ import annotations

import cv2
import numpy as np
import torch
from torch.nn import functional as F

from mot_bench.centernet.model import STRIDE

TOP_K = 100  # CenterNet's maximum number of objects per image
MIN_SCORE = 0.05  # low, so the AP curve covers high recall; trackers apply their own thresholds
NMS_IOU = 0.6


def peaks(heat_logits: torch.Tensor, size: torch.Tensor, offset: torch.Tensor, top_k: int = TOP_K,
          min_score: float = MIN_SCORE) -> list[np.ndarray]:
    """Per image of the batch, an (N, 5) array ``x y w h score`` in input pixels, by descending score
    (``size`` holds log sizes in cells, ``offset`` cells)."""
    heat = torch.sigmoid(heat_logits)
    local_max = F.max_pool2d(heat, 3, stride=1, padding=1)
    heat = torch.where(local_max == heat, heat, torch.zeros_like(heat))
    b, _, h, w = heat.shape
    scores, index = heat.reshape(b, -1).topk(min(top_k, h * w), dim=1)
    out = []
    for i in range(b):
        keep = scores[i] >= min_score
        s, idx = scores[i][keep], index[i][keep]
        ys = torch.div(idx, w, rounding_mode="floor").to(torch.float64)
        xs = (idx % w).to(torch.float64)
        wh = size[i].reshape(2, -1)[:, idx].to(torch.float64).T.exp() * STRIDE
        off = offset[i].reshape(2, -1)[:, idx].to(torch.float64).T
        cx = (xs + off[:, 0]) * STRIDE
        cy = (ys + off[:, 1]) * STRIDE
        wh = wh.clamp(min=1.0)
        boxes = torch.stack([cx - wh[:, 0] / 2, cy - wh[:, 1] / 2, wh[:, 0], wh[:, 1], s.to(torch.float64)], dim=1)
        out.append(boxes.numpy())
    return out


def nms(dets: np.ndarray, iou: float = NMS_IOU) -> np.ndarray:
    """Greedy NMS of ``x y w h score`` rows through ``cv2.dnn.NMSBoxes``; kept rows by descending score."""
    if len(dets) == 0 or iou >= 1.0:
        return dets
    keep = cv2.dnn.NMSBoxes(dets[:, :4].tolist(), dets[:, 4].tolist(), 0.0, float(iou))
    keep = np.asarray(keep, dtype=np.int64).reshape(-1)
    return dets[np.sort(keep)]  # peaks() rows are already by descending score


def dense_boxes(size: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
    """The box every cell would decode to, (B, 4, H, W) ``x y w h`` in input pixels (for comparing runtimes)."""
    b, _, h, w = size.shape
    ys = torch.arange(h, dtype=torch.float64).view(1, h, 1)
    xs = torch.arange(w, dtype=torch.float64).view(1, 1, w)
    wh = (size.to(torch.float64).exp() * STRIDE).clamp(min=1.0)
    cx = (xs + offset[:, 0].to(torch.float64)) * STRIDE
    cy = (ys + offset[:, 1].to(torch.float64)) * STRIDE
    return torch.stack([cx - wh[:, 0] / 2, cy - wh[:, 1] / 2, wh[:, 0], wh[:, 1]], dim=1)


def relocalise(heat_logits: torch.Tensor, size: torch.Tensor, offset: torch.Tensor, boxes: np.ndarray,
               window: float, image_size: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Tracktor's box regression for a centre-heatmap detector, on one image's dense outputs.

    For each previous box ``x y w h`` (input pixels): the heatmap's highest cell within +- ``window`` x (w, h) (the
    centernet detector's ``regress_window``, 0.3; at least one cell each way) of the centre of the box's part inside
    the image (``image_size`` = (width, height), default the map's extent), and the box decoded at that cell exactly
    as :func:`peaks` decodes a detection (size and offset heads); its score is the heatmap value there (sigmoid).
    The visible part's centre, because that is where the network puts the peak of a person cut by the frame (the
    full box's centre may lie outside the image). Why that window: a walking person's centre moves well under 0.3
    of their width per frame at video rates (after camera-motion compensation), while a neighbour in a group stands
    about one width away, whose peak it therefore does not reach. A box wholly outside the image keeps its place
    with score 0. Returns ``(M, 4)`` boxes and ``(M,)`` scores in the order given.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    out_boxes, out_scores = boxes.copy(), np.zeros(len(boxes), dtype=np.float64)
    if not len(boxes):
        return out_boxes, out_scores
    heat = heat_logits[0, 0] if heat_logits.ndim == 4 else heat_logits[0]
    size = size[0] if size.ndim == 4 else size
    offset = offset[0] if offset.ndim == 4 else offset
    h, w = heat.shape
    img_w, img_h = image_size if image_size is not None else (w * STRIDE, h * STRIDE)
    vx0, vy0 = np.maximum(boxes[:, 0], 0.0), np.maximum(boxes[:, 1], 0.0)
    vx1 = np.minimum(boxes[:, 0] + boxes[:, 2], float(img_w))
    vy1 = np.minimum(boxes[:, 1] + boxes[:, 3], float(img_h))
    visible = (vx1 > vx0) & (vy1 > vy0)
    cx, cy = (vx0 + vx1) / 2 / STRIDE, (vy0 + vy1) / 2 / STRIDE
    rx = np.maximum(window * boxes[:, 2] / STRIDE, 1.0)
    ry = np.maximum(window * boxes[:, 3] / STRIDE, 1.0)
    # a centre at pixel p is encoded at cell floor(p / STRIDE) (peaks() decodes cell j as j x STRIDE + offset):
    # the window is every cell that holds a centre within +- r of the visible part's centre
    x0 = np.maximum(np.floor(cx - rx), 0).astype(np.int64)
    x1 = np.minimum(np.floor(cx + rx), w - 1).astype(np.int64)
    y0 = np.maximum(np.floor(cy - ry), 0).astype(np.int64)
    y1 = np.minimum(np.floor(cy + ry), h - 1).astype(np.int64)
    for k in range(len(boxes)):
        if not visible[k] or x0[k] > x1[k] or y0[k] > y1[k]:
            continue  # nothing of the box in the image: nothing to regress to
        patch = heat[y0[k]:y1[k] + 1, x0[k]:x1[k] + 1]
        flat = int(torch.argmax(patch))
        i, j = y0[k] + flat // patch.shape[1], x0[k] + flat % patch.shape[1]
        wh = (size[:, i, j].to(torch.float64).exp() * STRIDE).clamp(min=1.0).numpy()
        off = offset[:, i, j].to(torch.float64).numpy()
        bx, by = (j + off[0]) * STRIDE, (i + off[1]) * STRIDE
        out_boxes[k] = (bx - wh[0] / 2, by - wh[1] / 2, wh[0], wh[1])
        out_scores[k] = float(torch.sigmoid(patch.reshape(-1)[flat]))
    return out_boxes, out_scores
