"""How hard a synthetic build is: crowding, occlusion, crossings, camera motion, look-alikes.

These numbers are what docs/synthetic.md reports and what decides whether tracker rankings on the
benchmark mean anything (IOU-style association must fail often enough for appearance to matter).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from mot_bench.data.sequence import Dataset, GroundTruth, Sequence


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU of xywh boxes (n, 4) x (m, 4)."""
    ax1, ay1, ax2, ay2 = a[:, 0, None], a[:, 1, None], (a[:, 0] + a[:, 2])[:, None], (a[:, 1] + a[:, 3])[:, None]
    bx1, by1, bx2, by2 = b[None, :, 0], b[None, :, 1], (b[:, 0] + b[:, 2])[None], (b[:, 1] + b[:, 3])[None]
    iw = np.clip(np.minimum(ax2, bx2) - np.maximum(ax1, bx1), 0, None)
    ih = np.clip(np.minimum(ay2, by2) - np.maximum(ay1, by1), 0, None)
    inter = iw * ih
    union = (a[:, 2] * a[:, 3])[:, None] + (b[:, 2] * b[:, 3])[None] - inter
    return np.where(union > 0, inter / np.maximum(union, 1e-12), 0.0)


def crossings(gt: GroundTruth, min_iou: float = 0.2) -> int:
    """Events where two people's boxes overlap (IoU >= ``min_iou``) and they come out of it on the other
    side of each other (the order of their box centres flips in x or y): the situations that make
    motion-only trackers swap identities."""
    frames = gt.frame_numbers()
    pos: dict[int, dict[int, np.ndarray]] = {}
    overlap: dict[tuple[int, int], list[int]] = {}
    for f in frames:
        rows = gt.rows(f)
        boxes = gt.boxes[rows]
        ids = gt.ids[rows]
        pos[int(f)] = {int(i): b[:2] + b[2:] / 2 for i, b in zip(ids, boxes)}
        if len(rows) < 2:
            continue
        iou = _iou(boxes, boxes)
        ii, jj = np.nonzero(np.triu(iou >= min_iou, 1))
        for i, j in zip(ii, jj):
            a, b = sorted((int(ids[i]), int(ids[j])))
            overlap.setdefault((a, b), []).append(int(f))
    events = 0
    for (a, b), fr in overlap.items():
        fr_arr = np.array(fr)
        runs = np.split(fr_arr, np.flatnonzero(np.diff(fr_arr) > 1) + 1)
        for run in runs:
            before, after = pos.get(int(run[0]) - 1, {}), pos.get(int(run[-1]) + 1, {})
            if a in before and b in before and a in after and b in after:
                d0, d1 = before[a] - before[b], after[a] - after[b]
                if np.any(np.sign(d0) * np.sign(d1) < 0):
                    events += 1
    return events


def greedy_iou_swaps(gt: GroundTruth, min_visibility: float = 0.5, min_iou: float = 0.3) -> tuple[int, int]:
    """Frame-to-frame greedy IoU matching of the visible GT boxes (an oracle detector plus the simplest
    tracker): (matches to the wrong identity, all matches). A lower bound on IOU trackers' trouble."""
    wrong = total = 0
    keep = gt.visibility >= min_visibility
    prev_ids: np.ndarray | None = None
    prev_boxes: np.ndarray | None = None
    for f in gt.frame_numbers():
        rows = gt.rows(f)
        rows = rows[keep[rows]]
        ids, boxes = gt.ids[rows], gt.boxes[rows]
        if prev_boxes is not None and len(rows) and len(prev_boxes):
            iou = _iou(prev_boxes, boxes)
            while True:
                k = int(np.argmax(iou))
                i, j = divmod(k, iou.shape[1])
                if iou[i, j] < min_iou:
                    break
                total += 1
                wrong += int(prev_ids[i] != ids[j])
                iou[i, :] = -1
                iou[:, j] = -1
        prev_ids, prev_boxes = ids, boxes
    return wrong, total


def camera_motion(seq: Sequence) -> float:
    """Mean image motion of the ground at the image centre, pixels per frame (drone drift and jitter)."""
    model = getattr(seq.frames, "model", None)
    if model is None or model.n_frames < 2:
        return 0.0
    cams = [model.camera(t) for t in range(model.n_frames)]
    centre = np.array([[model.width / 2, model.height / 2]])
    moves = []
    for a, b in zip(cams[:-1], cams[1:]):
        g = a.ground_point(centre)[0]
        uv, _ = b.project(np.array([g[0], g[1], 0.0]))
        moves.append(float(np.hypot(*(uv - centre[0]))))
    return float(np.mean(moves))


def dataset_statistics(ds: Dataset, motion: bool = True) -> dict[str, Any]:
    """Summary numbers of a synthetic (or any annotated) dataset."""
    rows = frames = cross = wrong = matched = 0
    per_frame: list[int] = []
    vis = []
    moves = []
    lookalike_rows = 0
    groups = {}
    for pid, meta in ds.identities().items():
        g = meta.attributes.get("lookalike_group")
        if g is not None:
            groups[pid] = g
    for seq in ds:
        gt = seq.gt
        if gt is None:
            continue
        rows += len(gt)
        frames += seq.info.length
        counts = np.bincount(gt.frames, minlength=seq.info.length + 1)[1:]
        per_frame.extend(counts.tolist())
        vis.append(gt.visibility)
        cross += crossings(gt)
        w, m = greedy_iou_swaps(gt)
        wrong, matched = wrong + w, matched + m
        if groups:
            for f in gt.frame_numbers():
                g = [groups.get(int(i)) for i in gt.ids[gt.rows(f)]]
                present = [x for x in g if x is not None]
                lookalike_rows += sum(1 for x in present if present.count(x) > 1)
        if motion:
            moves.append(camera_motion(seq))
    v = np.concatenate(vis) if vis else np.zeros(0)
    pf = np.array(per_frame) if per_frame else np.zeros(1)
    idents = ds.identities()
    days = np.array([len(m.days) for m in idents.values()]) if idents else np.zeros(1)
    return {
        "sequences": len(ds), "frames": int(frames), "rows": int(rows), "identities": len(idents),
        "people_per_frame_mean": float(pf.mean()), "people_per_frame_min": int(pf.min()),
        "people_per_frame_max": int(pf.max()),
        "visibility_below_0.5": float(np.mean(v < 0.5)) if len(v) else 0.0,
        "visibility_below_0.1": float(np.mean(v < 0.1)) if len(v) else 0.0,
        "crossings": int(cross), "crossings_per_sequence": cross / max(len(ds), 1),
        "greedy_iou_wrong_matches": int(wrong), "greedy_iou_matches": int(matched),
        "greedy_iou_wrong_rate": wrong / max(matched, 1),
        "rows_with_lookalike_in_frame": lookalike_rows / max(rows, 1),
        "camera_motion_px_per_frame": float(np.mean(moves)) if moves else 0.0,
        "identities_on_several_days": float(np.mean(days >= 2)),
        "days_per_identity_mean": float(days.mean()),
    }
