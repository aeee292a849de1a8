"""Embedding throughput of the ``small`` encoder: one frame's detections (20 patches) per call.

Run: ``python -m pytest benchmarks/bench_reid.py --benchmark-only`` (patches/s = 20 / mean time).
Uses the committed vMF checkpoint when present (same architecture either way), else an untrained one.
"""
from __future__ import annotations

import numpy as np
import pytest
import torch

from mot_bench.training.checkpoint import CheckpointError
from mot_bench.reid.embed import ReidEncoder, load_encoder
from mot_bench.reid.models import ReidModel
from mot_bench.reid.toy import toy_patches

FRAME_DETECTIONS = 20


@pytest.fixture(scope="module")
def encoder() -> ReidEncoder:
    torch.set_num_threads(2)
    try:
        return load_encoder("vmf")
    except CheckpointError:
        model = ReidModel("vmf", "small", 128, 10).eval()
        return ReidEncoder(model, {"model": "vmf", "identities": list(range(10)), "embedding_dim": 128})


@pytest.mark.parametrize("batch", [1, FRAME_DETECTIONS, 256])
def test_embed_throughput(benchmark, encoder, batch):
    patches = toy_patches(n_ids=1, per_id=batch, seed=0).patches
    out = benchmark(encoder.embed, patches)
    assert out.shape == (batch, 128) and np.isfinite(out).all()
    benchmark.extra_info["patches_per_second"] = batch / benchmark.stats.stats.mean
