"""The one thread policy (mot_bench.threads): counts from the free cores, and numbers that never follow the count."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from mot_bench import threads as policy_module
from mot_bench.errors import ConfigError
from mot_bench.threads import FreeCores, ThreadPolicy, affinity_cores, threads_for
from paths import REPO

MODELS = REPO / "mot_bench" / "models"


@pytest.fixture
def two_torch_threads():
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(before)


@pytest.mark.parametrize("free, expected", [(0.0, 1), (0.7, 1), (1.0, 1), (1.8, 2), (8.0, 2), (None, 2)])
def test_the_adaptive_count_follows_the_free_cores(monkeypatch, two_torch_threads, free, expected):
    """threads=0: as many threads as free cores (at least 1, at most the process's torch count; nothing measured: that
    count), measured once and not again before REMEASURE_S."""
    measured = []
    monkeypatch.setattr(FreeCores, "measure_now", lambda self, seconds: (measured.append(seconds), free)[1])
    policy = ThreadPolicy(0)
    assert [policy.count() for _ in range(4)] == [expected] * 4
    assert len(measured) == (1 if FreeCores().available else 0)
    assert ThreadPolicy(3).count() == 3 and ThreadPolicy(1).count(cap=8) == 1


def test_a_negative_count_is_refused():
    with pytest.raises(ConfigError, match="threads must be >= 0"):
        ThreadPolicy(-1)


def test_map_keeps_the_order_and_restores_torchs_count(two_torch_threads):
    import torch

    seen = []

    def work(k: int) -> int:
        seen.append(torch.get_num_threads())
        return k * k

    for n in (1, 2):
        assert ThreadPolicy(n).map(work, list(range(7))) == [k * k for k in range(7)]
    assert set(seen) == {1} and torch.get_num_threads() == 2  # one intra-op thread per piece, the count restored
    assert ThreadPolicy(2).map(work, []) == []


def test_torch_block_sets_and_restores_the_count(two_torch_threads):
    import torch

    with ThreadPolicy(1).torch() as n:
        assert n == 1 and torch.get_num_threads() == 1
    assert torch.get_num_threads() == 2


@pytest.mark.parametrize("name", ["tracking/vmf/fold0", "tracking/simclr/fold0"])
def test_embeddings_are_the_same_bits_whatever_the_thread_count(name, two_torch_threads):
    """torch's kernels split a batch by thread count (a batch of 7 on 1 and 2 intra-op threads differed by 9e-8):
    the encoder embeds fixed chunks, one per thread, so 1, 2 or adaptive threads give identical embeddings."""
    from mot_bench.reid.embed import load_encoder

    enc = load_encoder(MODELS / name)
    rng = np.random.default_rng(1)
    for n in (1, 7, 8, 9, 20, 33):
        patches = rng.integers(0, 255, (n, 64, 48, 3), dtype=np.uint8)
        out = []
        for policy in (ThreadPolicy(1), ThreadPolicy(2), ThreadPolicy(0)):
            enc.threads = policy
            out.append(enc.embed(patches))
        assert all(np.array_equal(out[0], o) for o in out[1:]), n
        assert out[0].shape == (n, enc.embedding_dim)


def test_the_bundled_torch_users_take_the_policy(tmp_path):
    """vMF hands its threads to its encoder's policy; the detectors run frames on the free cores by default."""
    from baselines.vmf import VMFTracker
    from mot_bench.detectors.centernet import CenterNetDetector

    assert VMFTracker(threads=2, fold=0).encoder.threads.threads == 2
    lazy = VMFTracker()  # the fold's encoder is loaded at reset, with the same policy
    lazy.reset(None)
    assert lazy.encoder.threads.threads == 0
    assert CenterNetDetector().policy.threads == 0 and CenterNetDetector(threads=2).policy.threads == 2


def test_detector_boxes_are_the_same_bits_whatever_the_frames_at_once(two_torch_threads, tmp_path):
    """The committed detector and its ONNX export: frames asked one by one, or several at once on 1, 2 or the free
    cores' threads (and a regress() after a chunk) give identical boxes, since every network pass runs at one
    intra-op thread."""
    from mot_bench.centernet.onnx_export import export_onnx
    from mot_bench.detector import detect_frames
    from mot_bench.detectors.centernet import CenterNetDetector
    from mot_bench.detectors.onnx import OnnxDetector

    rng = np.random.default_rng(4)
    frames = [rng.integers(0, 255, (72, 120, 3), dtype=np.uint8) for _ in range(5)]
    numbers = list(range(1, 6))
    base = CenterNetDetector(threads=1)
    onnx = str(export_onnx(base.predictor.model, tmp_path / "det.onnx"))
    for make in (lambda n: CenterNetDetector(threads=n), lambda n: OnnxDetector(model=onnx, threads=n)):
        one_by_one = [make(1).detect(k, f) for k, f in zip(numbers, frames)]
        assert sum(len(b) for b in one_by_one) > 0
        for n in (1, 2, 0):
            det = make(n)
            at_once = detect_frames(det, numbers, frames)
            assert all(np.array_equal(a, b) for a, b in zip(one_by_one, at_once, strict=True)), n
    det = CenterNetDetector(threads=2)
    detect_frames(det, numbers, frames)
    assert det.network_passes == 5
    boxes = one_by_one[-1][:3, :4]
    assert np.array_equal(det.regress(5, frames[-1], boxes)[0], base.regress(5, frames[-1], boxes)[0])
    assert det.network_passes == 5  # the chunk's last frame was kept for regress()


def test_free_cores_meter_counts_other_processes():
    """A CPU-bound child process takes about one core out of what the meter reports free."""
    meter = FreeCores()
    if not meter.available:
        pytest.skip("no /proc/stat here")
    assert threads_for(0.0, 4) == 1 and threads_for(1.8, 4) == 2 and threads_for(1.7, 4) == 1
    assert threads_for(9.0, 2) == 2
    free = meter.measure_now(0.3)
    assert free is not None and 0.0 <= free <= affinity_cores()
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        meter.measure_now(0.2)  # let the child start
        loaded = meter.measure_now(0.5)
    finally:
        hog.kill()
        hog.wait()
    assert loaded is not None and loaded <= max(0.0, affinity_cores() - 0.5)


def test_the_policy_travels_to_worker_processes_without_its_pool():
    import pickle

    policy = ThreadPolicy(2)
    policy.map(abs, [-1, -2])
    copy = pickle.loads(pickle.dumps(policy))
    assert copy.threads == 2 and copy.map(abs, [-3, -4]) == [3, 4]
    assert policy_module.REMEASURE_S > policy_module.MEASURE_S


def test_frames_asked_at_once_are_bounded_in_bytes_whatever_the_frame_size():
    from mot_bench.detector import CHUNK_BYTES, FRAMES_AT_ONCE, frames_per_chunk

    assert frames_per_chunk(640, 360) == FRAMES_AT_ONCE and frames_per_chunk(0, 0) == FRAMES_AT_ONCE
    assert frames_per_chunk(3840, 2160) == 2 and 2 * 3 * 3840 * 2160 <= CHUNK_BYTES
    assert frames_per_chunk(100_000, 100_000) == 2  # never fewer than two, so two cores still share the frames
