"""Box geometry shared by metrics, environments and trackers: the project's one IoU implementation.

Boxes are ``x, y, w, h`` (top-left corner, size) in pixels, as everywhere in mot-bench. The arithmetic
follows TrackEval's ``_calculate_box_ious`` (so HOTA agrees with TrackEval to 1e-12): boxes are turned into
corners first, the intersection is clipped at zero, and a pair whose union (or either area) is not positive
has IoU 0. Results lie in [0, 1].
"""
from __future__ import annotations

import numpy as np

_EPS = np.finfo(float).eps


def _corners(boxes: np.ndarray) -> np.ndarray:
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.column_stack([b[:, 0], b[:, 1], b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]])


def _intersection(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    lo = np.maximum(a[:, None, :2], b[None, :, :2])
    hi = np.minimum(a[:, None, 2:], b[None, :, 2:])
    wh = np.maximum(hi - lo, 0.0)
    return wh[..., 0] * wh[..., 1]


def _iou(ax1: np.ndarray, ay1: np.ndarray, aw: np.ndarray, ah: np.ndarray,
         bx1: np.ndarray, by1: np.ndarray, bw: np.ndarray, bh: np.ndarray) -> np.ndarray:
    """IoU of boxes given as broadcastable coordinate arrays (the one place its arithmetic is written)."""
    ax2, ay2 = ax1 + aw, ay1 + ah
    bx2, by2 = bx1 + bw, by1 + bh
    return _iou_of_corners(ax1, ay1, ax2, ay2, (ax2 - ax1) * (ay2 - ay1), bx1, by1, bx2, by2, (bx2 - bx1) * (by2 - by1))


def _iou_of_corners(ax1: np.ndarray, ay1: np.ndarray, ax2: np.ndarray, ay2: np.ndarray, area_a: np.ndarray,
                    bx1: np.ndarray, by1: np.ndarray, bx2: np.ndarray, by2: np.ndarray, area_b: np.ndarray
                    ) -> np.ndarray:
    """The rest of :func:`_iou`, from corners and areas (computed per box, so they can be computed once per box)."""
    iw = np.minimum(ax2, bx2) - np.maximum(ax1, bx1)
    np.maximum(iw, 0.0, out=iw)
    ih = np.minimum(ay2, by2) - np.maximum(ay1, by1)
    np.maximum(ih, 0.0, out=ih)
    inter = iw * ih
    union = area_a + area_b - inter
    valid = (area_a > _EPS) & (area_b > _EPS) & (union > _EPS)
    out = np.zeros_like(inter)
    np.divide(inter, union, out=out, where=valid)
    return np.minimum(out, 1.0, out=out)


def iou_matrix(a_xywh: np.ndarray, b_xywh: np.ndarray) -> np.ndarray:
    """IoU of every box in ``a`` (N, 4) with every box in ``b`` (M, 4) as an (N, M) float64 array.

    Written for small inputs too (trackers call it every frame): few temporaries, no stacking.
    """
    a = np.asarray(a_xywh, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b_xywh, dtype=np.float64).reshape(-1, 4)
    if a.shape[0] == 0 or b.shape[0] == 0:
        return np.zeros((a.shape[0], b.shape[0]), dtype=np.float64)
    return _iou(a[:, 0:1], a[:, 1:2], a[:, 2:3], a[:, 3:4], b[:, 0], b[:, 1], b[:, 2], b[:, 3])


def iou_pairs(a_xywh: np.ndarray, b_xywh: np.ndarray, a_index: np.ndarray | None = None,
              b_index: np.ndarray | None = None) -> np.ndarray:
    """IoU of ``a[k]`` with ``b[k]`` for each row k of two (K, 4) arrays: the arithmetic of :func:`iou_matrix`,
    element by element, so ``iou_pairs(a[i], b[j]) == iou_matrix(a, b)[i, j]`` bit for bit. Scoring a whole
    sequence gathers every frame's (GT, track) pairs and calls this once instead of once per frame.

    With ``a_index`` and ``b_index`` (K,) the pairs are ``(a[a_index[k]], b[b_index[k]])``: corners and areas are
    then computed once per box and gathered per pair (the same values, so the same bits), instead of gathering
    boxes into two (K, 4) arrays first."""
    a = np.asarray(a_xywh, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b_xywh, dtype=np.float64).reshape(-1, 4)
    if a_index is None or b_index is None:
        return _iou(a[:, 0], a[:, 1], a[:, 2], a[:, 3], b[:, 0], b[:, 1], b[:, 2], b[:, 3])
    per_box = []
    for boxes, index in ((a, a_index), (b, b_index)):
        x1, y1 = boxes[:, 0].copy(), boxes[:, 1].copy()
        x2, y2 = x1 + boxes[:, 2], y1 + boxes[:, 3]
        per_box.extend(v[index] for v in (x1, y1, x2, y2, (x2 - x1) * (y2 - y1)))
    return _iou_of_corners(*per_box)


def ioa_matrix(a_xywh: np.ndarray, b_xywh: np.ndarray) -> np.ndarray:
    """Fraction of each box of ``a`` covered by each box of ``b`` (intersection over area of ``a``), (N, M).

    Used for ignore regions: a tracker box with ``ioa >= 0.5`` against a region lies half or more inside it.
    """
    a, b = _corners(a_xywh), _corners(b_xywh)
    if a.shape[0] == 0 or b.shape[0] == 0:
        return np.zeros((a.shape[0], b.shape[0]), dtype=np.float64)
    inter = _intersection(a, b)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    out = np.zeros_like(inter)
    np.divide(inter, area_a[:, None], out=out, where=area_a[:, None] > _EPS)
    return np.clip(out, 0.0, 1.0)


def centre_distances(a_xywh: np.ndarray, b_xywh: np.ndarray) -> np.ndarray:
    """(N, M) Euclidean distances between the box centres of a and b, in pixels."""
    a = np.asarray(a_xywh, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b_xywh, dtype=np.float64).reshape(-1, 4)
    ac = a[:, :2] + a[:, 2:4] / 2
    bc = b[:, :2] + b[:, 2:4] / 2
    return np.sqrt(((ac[:, None, :] - bc[None, :, :]) ** 2).sum(axis=2))


def box_corners(boxes: list[list[float]]) -> list[tuple[float, float, float, float, float]] | None:
    """``(x1, y1, x2, y2, area)`` of ``x y w h ...`` rows (Python lists), computed as :func:`iou_matrix` does;
    None unless every value is finite (then :func:`iou_lists` equals ``iou_matrix`` bit for bit). The check is
    one sum per box: it is not finite if a term is not (or if finite terms overflow: None then, to be safe)."""
    out = []
    for b in boxes:
        x, y = b[0], b[1]
        x2, y2 = x + b[2], y + b[3]
        area = (x2 - x) * (y2 - y)
        total = x + y + x2 + y2 + area
        if not total - total == 0.0:
            return None
        out.append((x, y, x2, y2, area))
    return out


def iou_lists(a: list[tuple], b: list[tuple]) -> list[list[float]]:
    """:func:`iou_matrix` on :func:`box_corners` output, as nested lists, in plain Python.

    For a few boxes (trackers at MOT15 density: ~5 per frame) numpy's per-call cost is most of the price of
    ``iou_matrix``; this does the same IEEE operations in the same order, so the values are identical.
    """
    eps = _EPS
    out = []
    for ax1, ay1, ax2, ay2, area_a in a:
        row = []
        for bx1, by1, bx2, by2, area_b in b:
            iw = (ax2 if ax2 < bx2 else bx2) - (ax1 if ax1 > bx1 else bx1)
            ih = (ay2 if ay2 < by2 else by2) - (ay1 if ay1 > by1 else by1)
            if iw <= 0.0 or ih <= 0.0:
                row.append(0.0)
                continue
            inter = iw * ih
            union = area_a + area_b - inter
            if area_a > eps and area_b > eps and union > eps:
                v = inter / union
                row.append(1.0 if v > 1.0 else v)
            else:
                row.append(0.0)
        out.append(row)
    return out
