"""A short tracking-overlay GIF: one panel per method on the same frames, with boxes, ids and trails.

Frames are downscaled before drawing (so boxes and ids stay crisp at GIF size) and the whole GIF is
re-encoded smaller until it fits ``max_bytes``: a report stays cheap to open and to mail around.
"""
from __future__ import annotations

import io
import math
from collections import deque
from dataclasses import dataclass
from typing import Sequence as Seq

import numpy as np

from mot_bench.data.sequence import Sequence, Tracks
from mot_bench.errors import ConfigError
from mot_bench.overlay import draw_frame, track_colour

DEFAULT_FRAMES = 80
TRAIL_FRAMES = 30
MAX_BYTES = 3_000_000
GAP = 4  # pixels between panels
CHANGE_THRESHOLD = 18
TRANSPARENT = 255  # palette index of "unchanged" pixels
MAX_OVERLAY_COLOURS = 40


@dataclass
class Panel:
    """One method's tracks over one sequence."""

    label: str
    seq: Sequence
    tracks: Tracks


@dataclass
class OverlayGif:
    data: bytes  # the GIF file
    frames: int
    first_frame: int
    size: tuple[int, int]  # width, height
    still: np.ndarray  # the middle frame, RGB, as drawn in the GIF (for a README picture)


def _base_frames(seq: Sequence, first: int, count: int, scale: float) -> list[np.ndarray]:
    """The sequence's frames downscaled once (a 4K video is decoded once, however many panels show it)."""
    import cv2  # here, not at the top: report --help reads DEFAULT_FRAMES without loading OpenCV

    out = []
    for t in range(first, first + count):
        image = seq.frame(t)
        h, w = image.shape[:2]
        size = (max(1, round(w * scale)), max(1, round(h * scale)))
        out.append(cv2.resize(image, size, interpolation=cv2.INTER_AREA) if scale != 1 else image)
    return out


def _panel_frames(panel: Panel, bases: list[np.ndarray], first: int, native_w: int, scale: float,
                  trail: int) -> list[np.ndarray]:
    """Draw one panel's frames at ``scale`` (of the sequence's native size): GT (thin white), tracks, ids, trails.

    A trail follows a track's feet point (bottom centre), which is where the person walked.
    """
    import cv2

    seq, tracks = panel.seq, panel.tracks
    history: dict[int, deque[tuple[int, float, float]]] = {}
    out = []
    for k, base in enumerate(bases):
        t = first + k
        size = (max(1, round(native_w * scale)), max(1, round(base.shape[0] * native_w * scale / base.shape[1])))
        small = cv2.resize(base, size, interpolation=cv2.INTER_AREA) if size != base.shape[1::-1] else base.copy()
        sx = small.shape[1] / native_w
        small[:22] = (small[:22].astype(np.float32) * 0.4).astype(np.uint8)  # dark band under the caption
        rows = tracks.rows(t)
        boxes = {int(i): b * sx for i, b in zip(tracks.ids[rows], tracks.boxes[rows])}
        for tid, (x, y, bw, bh) in boxes.items():
            history.setdefault(tid, deque()).append((t, x + bw / 2, y + bh))
        trails = {}
        for tid in boxes:
            points = history[tid]
            while points and points[0][0] <= t - trail:
                points.popleft()
            trails[tid] = np.array([(px, py) for _, px, py in points])
        gt_boxes = None
        if seq.gt is not None:
            g = seq.gt.rows(t)
            gt_boxes = seq.gt.boxes[g][seq.gt.evaluated[g]] * sx
        out.append(draw_frame(small, boxes, gt_boxes, caption=f"{panel.label}   frame {t}", trails=trails))
    return out


def _overlay_colours(panels: Seq[Panel], first: int, count: int) -> list[tuple[int, int, int]]:
    """Caption, GT and band colours, then the colours of the most-drawn tracks in the GIF's frames."""
    counts: dict[int, int] = {}
    for p in panels:
        keep = (p.tracks.frames >= first) & (p.tracks.frames < first + count)
        ids, n = np.unique(p.tracks.ids[keep], return_counts=True)
        for i, c in zip(ids.tolist(), n.tolist()):
            counts[i] = counts.get(i, 0) + c
    ranked = sorted(counts, key=lambda i: -counts[i])
    return [(255, 255, 0), (255, 255, 255), (40, 40, 40)] + [track_colour(i) for i in ranked]


def _legend(width: int, height: int, lines: Seq[str]) -> np.ndarray:
    """A dark panel of text lines for the empty grid cell (an odd number of methods)."""
    import cv2

    canvas = np.full((height, width, 3), 40, dtype=np.uint8)
    scale = min(0.5, max(0.3, width / 1000))
    step = max(14, round(40 * scale))
    for k, line in enumerate(lines):
        y = 12 + step * (k + 1)
        if y > height - 4:
            break
        cv2.putText(canvas, line, (10, y), cv2.FONT_HERSHEY_SIMPLEX, scale, (235, 235, 235), 1, cv2.LINE_AA)
    return canvas


def _tile(images: Seq[np.ndarray], cols: int, notes: Seq[str] = ()) -> np.ndarray:
    h = max(i.shape[0] for i in images)
    w = max(i.shape[1] for i in images)
    rows = math.ceil(len(images) / cols)
    canvas = np.full((rows * h + (rows - 1) * GAP, cols * w + (cols - 1) * GAP, 3), 40, dtype=np.uint8)
    if notes and len(images) % cols:
        images = [*images, _legend(w, h, notes)]
    for k, img in enumerate(images):
        r, c = divmod(k, cols)
        canvas[r * (h + GAP):r * (h + GAP) + img.shape[0], c * (w + GAP):c * (w + GAP) + img.shape[1]] = img
    return canvas


def _encode(frames: Seq[np.ndarray], fps: float, overlay_colours: Seq[tuple[int, int, int]] = (),
            threshold: int = CHANGE_THRESHOLD) -> bytes:
    """GIF bytes: one palette for all frames, and after the first frame only the pixels that changed.

    The palette holds ``overlay_colours`` exactly (track colours, so boxes keep their colour) and the
    scene's colours, median-cut from five frames.

    A pixel is redrawn when it differs from what is on screen by more than ``threshold`` (0-255, any
    channel); the rest are transparent, so sensor noise and a hovering camera's static background cost
    almost nothing while boxes, ids and moving people are redrawn exactly.
    """
    from PIL import Image

    fixed = np.array(list(dict.fromkeys(tuple(int(v) for v in c) for c in overlay_colours)), dtype=np.uint8)
    fixed = fixed.reshape(-1, 3)[:MAX_OVERLAY_COLOURS]
    picks = sorted({round(q * (len(frames) - 1)) for q in (0, 0.25, 0.5, 0.75, 1)})
    sample = np.concatenate([frames[k] for k in picks], axis=0)
    scene = np.array(Image.fromarray(sample).quantize(colors=255 - len(fixed), method=Image.Quantize.MEDIANCUT,
                                                      dither=Image.Dither.NONE).getpalette(), dtype=np.uint8)
    colours = np.concatenate([fixed, scene[:3 * (255 - len(fixed))].reshape(-1, 3)])
    colours = np.concatenate([colours, np.zeros((255 - len(colours), 3), dtype=np.uint8)])  # pad to 255
    flat = colours.reshape(-1).tolist() + colours[-1].tolist()  # 255 duplicates 254: never the only nearest
    palette = Image.new("P", (1, 1))
    palette.putpalette(flat)
    pictures = []
    shown: np.ndarray | None = None
    for frame in frames:
        index = np.array(Image.fromarray(frame).quantize(palette=palette, dither=Image.Dither.NONE))
        index[index == TRANSPARENT] = TRANSPARENT - 1
        if shown is None:
            shown = colours[index]
        else:
            changed = np.abs(frame.astype(np.int16) - shown.astype(np.int16)).max(axis=2) > threshold
            shown[changed] = colours[index[changed]]
            index = np.where(changed, index, TRANSPARENT)
        picture = Image.fromarray(index.astype(np.uint8), mode="P")
        picture.putpalette(flat)
        pictures.append(picture)
    buf = io.BytesIO()
    pictures[0].save(buf, format="GIF", save_all=True, append_images=pictures[1:], loop=0, optimize=False,
                     duration=max(20, round(1000 / (fps or 30))), disposal=1, transparency=TRANSPARENT)
    return buf.getvalue()


def render_overlay_gif(panels: Seq[Panel], frames: int = DEFAULT_FRAMES, first_frame: int = 1,
                       max_bytes: int = MAX_BYTES, panel_width: int | None = None,
                       trail: int = TRAIL_FRAMES, notes: Seq[str] = ()) -> OverlayGif:
    """The panels side by side (two columns when several), ``frames`` frames from ``first_frame``.

    ``panel_width`` defaults to 640 px for one panel and 480 px each for several (never upscaled).
    ``notes`` (text lines) fill the grid cell left empty by an odd number of panels.
    """
    if not panels:
        raise ConfigError("no tracks to draw an overlay GIF from")
    if frames < 1:
        raise ConfigError(f"--gif-frames {frames}: must be >= 1")
    length = min(p.seq.info.length for p in panels)
    if not 1 <= first_frame <= length:
        raise ConfigError(f"first GIF frame {first_frame} is outside the sequence (frames 1..{length})")
    count = min(frames, length - first_frame + 1)
    target = panel_width or (640 if len(panels) == 1 else 480)
    cols = 1 if len(panels) == 1 else 2
    fps = float(panels[0].seq.info.fps or 30)
    bases: dict[int, tuple[int, float, list[np.ndarray]]] = {}  # per sequence: width, scale, downscaled frames
    for p in panels:
        if id(p.seq) not in bases:
            width = p.seq.info.width or p.seq.frame(first_frame).shape[1]
            scale = min(1.0, target / width)
            bases[id(p.seq)] = (width, scale, _base_frames(p.seq, first_frame, count, scale))
    overlay = _overlay_colours(panels, first_frame, count)
    shrink = 1.0
    data, tiles = b"", []
    for _ in range(5):  # shrink until it fits
        drawn = []
        for p in panels:
            width, scale, frames_ = bases[id(p.seq)]
            drawn.append(_panel_frames(p, frames_, first_frame, width, scale * shrink, trail))
        tiles = [_tile([d[k] for d in drawn], cols, notes) for k in range(count)]
        data = _encode(tiles, fps, overlay)
        if len(data) <= max_bytes:
            break
        shrink *= max(0.5, math.sqrt(max_bytes / len(data)) * 0.96)
    h, w = tiles[0].shape[:2]
    return OverlayGif(data, count, first_frame, (w, h), tiles[count // 2])
