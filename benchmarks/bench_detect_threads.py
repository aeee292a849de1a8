"""The learned detector's default (``threads=0``: frames on the free cores at once, each at one torch thread;
:mod:`mot_bench.threads`) against every fixed count, idle and beside a CPU-bound process, through ``mot-bench
detect``'s own engine.

Why frames at once and not one frame on several threads: the network's float results differ in the last bits
between intra-op thread counts (1e-6 on its heatmap), so a count that followed the machine's load would move boxes;
every pass runs at one intra-op thread and the cores share the frames instead. The baselines are each fixed count of
frames at once and, as the fastest way to run one frame at a time, one frame on every core's intra-op threads
(``one_frame_all_cores``; what ``threads=2`` meant before). Two conditions, each timed in this run: ``idle`` (nothing
started by the benchmark; the recorded load average shows what else ran) and ``loaded`` (one CPU-bound Python
process beside the detector, started before the detectors are built and killed after). ``default_over_best`` is the
default's time over the best baseline's (the issue's targets: loaded <= 1.5, idle <= 1.2). Each timing is the best of
a few passes of :func:`mot_bench.run.detect.run_detector` (the detector's own time, frames decoded outside it) over
the first frames of PETS09-S2L1's real video at 640x360 when ``../shared`` has it, else rendered frames of the
embedded benchmark, alternating the detectors so that outside load hits all alike.
"""
from __future__ import annotations

import os
import subprocess
import sys
from typing import Iterable

import numpy as np
import pytest

FRAMES, PASSES = 30, 4


def _frames() -> list[np.ndarray]:
    import cv2

    from mot_bench.testing import shared_data_root

    root = shared_data_root()
    video = None if root is None else root / "mot15" / "PETS09-S2L1" / "vtest.avi"
    if video is not None and video.is_file():
        from mot_bench.data.video import VideoFrames

        source = VideoFrames(video)
        return [cv2.resize(source[k], (640, 360), interpolation=cv2.INTER_AREA) for k in range(1, FRAMES + 1)]
    from mot_bench.data.specs import load_dataset

    seq = next(iter(load_dataset("synthetic:tiny")))
    return [seq.frame(k) for k in range(1, FRAMES + 1)]


class _Frames:
    """A sequence whose frames are held in memory (the detector's time only is measured)."""

    def __init__(self, frames: Iterable[np.ndarray]) -> None:
        from mot_bench.data.sequence import ArrayFrames, Dataset, Sequence, SequenceInfo

        frames = list(frames)
        h, w = frames[0].shape[:2]
        seq = Sequence(SequenceInfo("clip", 30.0, w, h, len(frames), "video"), ArrayFrames(np.stack(frames)))
        self.dataset = Dataset("video:clip", "video", {"clip": seq})


def _detector(threads: int):
    from mot_bench.plugins import build
    from mot_bench.training.checkpoint import CheckpointError

    try:
        return build("detectors", "centernet", [f"threads={threads}"])[0]
    except CheckpointError:
        pytest.skip("no committed centernet checkpoint")


def measure(condition: str) -> dict[str, float]:
    """Seconds per frame for each thread count (and the default) under ``condition``."""
    from mot_bench.run.detect import run_detector
    from mot_bench.threads import affinity_cores

    cores = affinity_cores()
    counts = sorted({1, cores})
    clip = _Frames(_frames())
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if condition == "loaded" else None
    try:
        detectors = {str(n): _detector(n) for n in counts}
        detectors["default"] = _default_detector()  # the plug-in's own default, whatever it is
        if cores > 1:
            detectors["one_frame_all_cores"] = _OneFrameAllCores(_detector(1), cores)
        times: dict[str, list[float]] = {k: [] for k in detectors}
        warm = _Frames(clip.dataset["clip"].frames[k] for k in range(1, 6))
        for det in detectors.values():  # first calls allocate and tune (oneDNN primitives): not timed
            run_detector(warm.dataset, det, "centernet", None, "all")
        for _ in range(PASSES):
            for key, det in detectors.items():
                result = run_detector(clip.dataset, det, "centernet", None, "all")
                times[key].append(result.seconds / result.frames)
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
    out = {f"s_per_frame_threads_{k}": min(v) for k, v in times.items()}
    best = min(min(v) for k, v in times.items() if k != "default")
    out.update(default_over_best=min(times["default"]) / best, cores=cores, load_average_1min=os.getloadavg()[0])
    return out


class _OneFrameAllCores:
    """The detector asked one frame at a time on ``cores`` intra-op threads (no detect_frames: the harness then asks
    frame by frame), the fastest single-frame use of the cores (boxes differ in the last bits from 1 thread)."""

    needs_frames = True

    def __init__(self, det, cores: int) -> None:
        self.det, self.cores = det, cores

    def reset(self, sequence, seed: int = 0) -> None:
        self.det.reset(sequence, seed)

    def detect(self, frame_number: int, frame):
        import torch

        previous = torch.get_num_threads()
        torch.set_num_threads(self.cores)
        try:
            return self.det.predictor(  # the network and decoding, as the detector's own detect()
                [frame])[0]
        finally:
            torch.set_num_threads(previous)


def _default_detector():
    from mot_bench.plugins import build

    return build("detectors", "centernet", [])[0]


@pytest.mark.parametrize("condition", ["idle", "loaded"])
def test_detector_default_threads(benchmark, condition: str) -> None:
    result = measure(condition)
    benchmark.extra_info.update(condition=condition, **result)
    det = _default_detector()
    clip = _Frames(_frames()[:5])
    from mot_bench.run.detect import run_detector

    benchmark.pedantic(run_detector, args=(clip.dataset, det, "centernet", None, "all"), rounds=1, iterations=1)


if __name__ == "__main__":
    for cond in ("idle", "loaded"):
        print(cond, measure(cond))
