"""Drawing tracks on frames: the environment's rgb_array render and overlay videos share this code."""
from __future__ import annotations

import os
import tempfile
import zlib
from pathlib import Path
from typing import Mapping, Sequence as SequenceOf

import numpy as np

from mot_bench.data.sequence import Sequence, Tracks
from mot_bench.errors import MotBenchError


def track_colour(track_id: int) -> tuple[int, int, int]:
    """A stable, well-saturated RGB colour per track id."""
    h = zlib.crc32(str(track_id).encode())
    return (64 + h % 192, 64 + (h >> 8) % 192, 64 + (h >> 16) % 192)


def draw_frame(
    image: np.ndarray,
    tracks: Mapping[int, np.ndarray | SequenceOf[float]],  # id -> box x y w h
    gt_boxes: np.ndarray | None = None,
    caption: str = "",
    trails: Mapping[int, np.ndarray] | None = None,
) -> np.ndarray:
    """A copy of ``image`` (RGB) with GT boxes (thin white), tracker boxes and ids (per-id colours).

    ``trails`` maps a track id to its recent (K, 2) image points (e.g. box centres or feet), oldest first,
    drawn as a line in the track's colour under the boxes, so a viewer sees where each track has been.
    """
    import cv2  # on use: a report's --help imports this module and needs no OpenCV

    canvas = np.ascontiguousarray(image.copy())
    if gt_boxes is not None:
        for x, y, w, h in np.asarray(gt_boxes).reshape(-1, 4):
            cv2.rectangle(canvas, (int(x), int(y)), (int(x + w), int(y + h)), (255, 255, 255), 1)
    for tid, points in (trails or {}).items():
        pts = np.round(np.asarray(points, dtype=np.float64).reshape(-1, 2)).astype(np.int32)
        if len(pts) >= 2:
            cv2.polylines(canvas, [pts.reshape(-1, 1, 2)], False, track_colour(int(tid)), 1, cv2.LINE_AA)
    for tid, (x, y, w, h) in tracks.items():
        colour = track_colour(int(tid))
        cv2.rectangle(canvas, (int(x), int(y)), (int(x + w), int(y + h)), colour, 2)
        cv2.putText(canvas, str(tid), (int(x), max(int(y) - 3, 10)), cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1,
                    cv2.LINE_AA)
    if caption:
        cv2.putText(canvas, caption, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 0), 1, cv2.LINE_AA)
    return canvas


def write_overlay_video(seq: Sequence, tracks: Tracks, path: str | Path, max_frames: int | None = None) -> Path:
    """Render ``tracks`` over the sequence's frames into an MP4 (mp4v), written atomically."""
    import cv2

    if not seq.has_frames:
        raise MotBenchError(f"{seq.name}: no frames to draw an overlay video on")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".mp4", dir=path.parent)
    os.close(fd)
    length = seq.info.length if max_frames is None else min(seq.info.length, max_frames)
    writer = None
    try:
        for t in range(1, length + 1):
            image = seq.frame(t)
            if writer is None:
                h, w = image.shape[:2]
                writer = cv2.VideoWriter(tmp, cv2.VideoWriter_fourcc(*"mp4v"), float(seq.info.fps or 30), (w, h))
                if not writer.isOpened():
                    raise MotBenchError(f"{path}: OpenCV cannot open an mp4v video writer")
            rows = tracks.rows(t)
            boxes = {int(i): b for i, b in zip(tracks.ids[rows], tracks.boxes[rows])}
            writer.write(cv2.cvtColor(draw_frame(image, boxes, caption=f"{seq.name}  frame {t}"), cv2.COLOR_RGB2BGR))
        if writer is not None:
            writer.release()
            writer = None
        os.replace(tmp, path)
    finally:
        if writer is not None:
            writer.release()
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
