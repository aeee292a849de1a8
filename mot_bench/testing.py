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
