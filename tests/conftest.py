"""Shared fixtures: the real MOTChallenge data beside the checkout, and small in-memory datasets."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mot_bench.data.sequence import ArrayFrames, Dataset, GroundTruth, Sequence, SequenceInfo

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


@pytest.fixture
def mot15_root() -> Path:
    """``../shared/data/mot15`` (real MOTChallenge sequences); tests using it skip when it is absent."""
    root = SHARED_DATA / "mot15"
    if not root.is_dir():
        pytest.skip("../shared/data/mot15 is not available")
    return root


def walking_dataset(n_people: int = 3, n_frames: int = 20, width: int = 160, height: int = 120,
                    with_frames: bool = True, name: str = "walk") -> Dataset:
    """People walking in straight lines, drawn as filled rectangles on a grey background (kind "test")."""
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
    return Dataset(spec=f"test:{name}", kind="test", sequences={name: seq})


@pytest.fixture
def walk() -> Dataset:
    return walking_dataset()
