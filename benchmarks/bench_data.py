"""Frame decoding and patch cropping throughput on the real PETS09-S2L1 video (768x576, 795 frames).

Run: ``python -m pytest benchmarks/bench_data.py --benchmark-only``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mot_bench.data.patches import crop_patch, extract_patches
from mot_bench.data.specs import load_dataset
from mot_bench.data.video import VideoFrames


@pytest.fixture
def pets_video(mot15_root: Path) -> Path:
    path = mot15_root / "PETS09-S2L1" / "vtest.avi"
    if not path.is_file():
        pytest.skip("vtest.avi is not available")
    return path


def test_sequential_100_frames(benchmark, pets_video: Path) -> None:
    def read() -> None:
        frames = VideoFrames(pets_video)
        for k in range(1, 101):
            frames[k]

    benchmark(read)


def test_crop_20_patches(benchmark, pets_video: Path) -> None:
    frame = VideoFrames(pets_video)[1]
    boxes = np.column_stack([np.linspace(0, 700, 20), np.linspace(0, 480, 20), np.full(20, 50.0), np.full(20, 110.0)])
    benchmark(lambda: [crop_patch(frame, b) for b in boxes])


def test_extract_pets_every_10th_frame(benchmark, mot15_root: Path) -> None:
    dataset = load_dataset(f"mot:{mot15_root}")
    patches = benchmark.pedantic(lambda: extract_patches(dataset, every=10), rounds=1, iterations=1)
    assert len(patches) > 300
