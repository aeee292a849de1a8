"""Helpers for testing trackers and detectors (ours and users' plug-ins): small known datasets, real data.

``shared_data_root()`` finds the real MOTChallenge sequences kept beside a development checkout
(``../shared/data``), or returns None in a user's clone, so tests can skip cleanly.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from mot_bench.data.sequence import ArrayFrames, Dataset, GroundTruth, Sequence, SequenceInfo


def shared_data_root() -> Path | None:
    """``$MOT_BENCH_SHARED_DATA`` or ``../shared/data`` beside the checkout, when it exists."""
    env = os.environ.get("MOT_BENCH_SHARED_DATA")
    candidates = [Path(env)] if env else []
    candidates.append(Path(__file__).resolve().parents[2] / "shared" / "data")
    for path in candidates:
        if path.is_dir():
            return path
    return None


def walking_dataset(n_people: int = 3, n_frames: int = 20, width: int = 160, height: int = 120,
                    with_frames: bool = True, name: str = "walk") -> Dataset:
    """People walking in straight lines, drawn as filled rectangles on a grey background (kind "test"; ids name
    people, ``identities_global``)."""
    frames, ids, boxes = [], [], []
    images = np.full((n_frames, height, width, 3), 90, dtype=np.uint8)
    for p in range(n_people):
        x0, y0 = 10.0 + 35 * p, 20.0 + 15 * p
        colour = np.array([(70 * p + 150) % 256, (40 * p + 60) % 256, (90 * p + 30) % 256], dtype=np.uint8)
        for t in range(1, n_frames + 1):
            x, y = x0 + 2.0 * t, y0 + 0.5 * t
            frames.append(t)
            ids.append(p + 1)
            boxes.append((x, y, 12.0, 30.0))
            images[t - 1, int(y):int(y) + 30, int(x):int(x) + 12] = colour
    gt = GroundTruth(np.array(frames), np.array(ids), np.array(boxes))
    info = SequenceInfo(name, 30.0, width, height, n_frames, "test")
    seq = Sequence(info, ArrayFrames(images) if with_frames else None, gt)
    return Dataset(spec=f"test:{name}", kind="test", sequences={name: seq}, meta={"identities_global": True})


def upscaled_pdestre(dataset: Dataset, names: list[str], root: str | Path, factor: int, frames: int) -> Path:
    """The first ``frames`` frames of ``names`` (sequences of ``dataset`` with frames and GT) upscaled ``factor``
    times, written as a P-DESTRE folder (``videos/<seq>.MP4``, mp4v, and ``annotation/<seq>.txt`` with the boxes
    scaled alike): footage of another size than a detector learned at, read back through the P-DESTRE loader (the
    working-resolution tests and benchmark: the embedded benchmark at P-DESTRE's 3840x2160 is ``factor`` 6)."""
    import cv2

    from mot_bench.data.pdestre import write_pdestre_annotation

    root = Path(root)
    (root / "videos").mkdir(parents=True, exist_ok=True)
    (root / "annotation").mkdir(exist_ok=True)
    for name in names:
        seq = dataset[name]
        assert seq.gt is not None
        n = min(frames, seq.info.length)
        gt = seq.gt.select(seq.gt.frames <= n)
        gt.boxes[:] = gt.boxes * factor
        write_pdestre_annotation(root / "annotation" / f"{name}.txt", gt)
        w, h = seq.info.width * factor, seq.info.height * factor
        writer = cv2.VideoWriter(str(root / "videos" / f"{name}.MP4"), cv2.VideoWriter_fourcc(*"mp4v"), 30, (w, h))
        for k in range(1, n + 1):
            frame = seq.frame(k) if factor == 1 else cv2.resize(seq.frame(k), (w, h), interpolation=cv2.INTER_LINEAR)
            writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        writer.release()
    return root
