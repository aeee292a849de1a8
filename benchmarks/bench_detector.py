"""Speed of the learned detector: whole-frame inference at 640x360 with 1 and 2 torch threads, ONNX Runtime against
PyTorch on the same network, and the time of one training step (a batch of 16 crops of 256x384).

Run: ``python -m pytest benchmarks/bench_detector.py --benchmark-only`` (fps = 1 / mean time). An epoch of the
default schedule on fold 0 is 58 such steps (bfloat16 autocast) plus rendering and augmenting the crops and the validation pass;
the measured epoch times are in the checkpoint's ``history.json`` (``seconds``).
Uses the committed fold-0 checkpoint when present (the same architecture either way), else an untrained network.
"""
from __future__ import annotations

import numpy as np
import pytest
import torch

from mot_bench.centernet.checkpoint import committed_path, load_detector
from mot_bench.centernet.loss import detection_loss
from mot_bench.centernet.model import CenterNetSmall
from mot_bench.centernet.predict import Predictor
from mot_bench.centernet.targets import BatchTargets, encode
from mot_bench.training.checkpoint import CheckpointError

FRAME_HW = (360, 640)


@pytest.fixture(scope="module")
def network() -> CenterNetSmall:
    try:
        return load_detector(committed_path("centernet", 0))[0]
    except CheckpointError:
        torch.manual_seed(0)
        return CenterNetSmall().eval()


@pytest.fixture(scope="module")
def frame() -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.integers(0, 256, size=FRAME_HW + (3,), dtype=np.uint8)


@pytest.mark.parametrize("threads", [1, 2])
def test_detector_fps_640x360(benchmark, network, frame, threads):
    old = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        predictor = Predictor(network)
        out = benchmark(predictor, [frame])
    finally:
        torch.set_num_threads(old)
    assert out[0].shape[1] == 5
    benchmark.extra_info["fps"] = 1.0 / benchmark.stats.stats.mean
    benchmark.extra_info["threads"] = threads


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_training_step_batch16_256x384(benchmark, precision):
    """One optimiser step as the trainer takes it (channels-last, the loss in float32), float32 against bfloat16
    autocast: compare the two rows' means (fp32 is the trainer's default)."""
    torch.manual_seed(0)
    torch.set_num_threads(1)
    model = CenterNetSmall().to(memory_format=torch.channels_last)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    x = torch.rand(16, 3, 256, 384).contiguous(memory_format=torch.channels_last)
    t = encode(np.array([[50.0, 40.0, 25.0, 60.0], [200.0, 100.0, 30.0, 70.0]]), (256, 384))
    targets = BatchTargets.collate([t] * 16)

    def step() -> float:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16"):
            out = model(x)
        loss, _ = detection_loss(*out, targets)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        return loss.item()

    assert np.isfinite(benchmark.pedantic(step, rounds=3, iterations=1, warmup_rounds=1))
    benchmark.extra_info["precision"] = precision


@pytest.fixture(scope="module")
def onnx_session(network, tmp_path_factory):
    ort = pytest.importorskip("onnxruntime")
    from mot_bench.centernet.onnx_export import export_onnx

    path = export_onnx(network, tmp_path_factory.mktemp("onnx") / "det.onnx")
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    return ort.InferenceSession(str(path), sess_options=options, providers=["CPUExecutionProvider"])


@pytest.mark.parametrize("runtime", ["pytorch", "onnxruntime"])
def test_network_only_pytorch_against_onnxruntime_1_thread(benchmark, network, onnx_session, frame, runtime):
    """The network alone (no decoding) on one padded 640x360 frame, 1 thread: compare the two rows' means."""
    from mot_bench.centernet.predict import frames_to_tensor

    x = frames_to_tensor([frame])
    if runtime == "pytorch":
        old = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            with torch.inference_mode():
                benchmark(network, x)
        finally:
            torch.set_num_threads(old)
    else:
        feed = {"images": x.numpy()}
        benchmark(onnx_session.run, None, feed)
    benchmark.extra_info["runtime"] = runtime
