"""The vMF tracker's default thread count (``threads=0``: adapts to the free cores) against every fixed count.

Two conditions, each timed in this run: ``idle`` (nothing started by the benchmark; a shared machine may of
course be busy with other work, which the recorded load average shows) and ``loaded`` (one CPU-bound Python
process beside the tracker, started for the condition before the trackers are built and killed after it; a
load that starts later is picked up at the default's next 10-second measurement). Per condition the tracker runs
with 1 thread, with every core, and with the default; the ratio ``default_over_best`` is the default's time
over the best fixed count's, the issue's target (loaded <= 1.5, idle <= 1.2). Each timing is the best of a
few passes over 20 people for 40 frames (crops + embedding + association), alternating the counts so that
outside load hits all alike. Embeddings are bit-identical across counts (asserted on the first frame).
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_trackers import drive, vmf_input

PEOPLE, FRAMES, PASSES = 20, 40, 3


def _tracker(threads: int):
    from mot_bench.plugins import build
    from mot_bench.training.checkpoint import CheckpointError

    try:
        tracker = build("trackers", "vmf", [f"threads={threads}"])[0]
        tracker.reset(None)  # the fold's encoder is loaded at reset (fold 0 without a SequenceInfo)
    except CheckpointError:
        pytest.skip("no committed vMF tracking encoder")
    return tracker


def _hog() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def measure(condition: str) -> dict[str, float]:
    """Seconds per frame for each thread count (and the default) under ``condition``."""
    import torch

    cores = torch.get_num_threads()
    counts = sorted({1, cores})
    dets, frames = vmf_input(PEOPLE, FRAMES)
    hog = _hog() if condition == "loaded" else None
    try:
        if hog is not None:
            time.sleep(0.5)  # let it start and take its core before the default first measures the free cores
        trackers = {str(n): _tracker(n) for n in counts}
        trackers["default"] = _tracker(0)
        from mot_bench.data.patches import crop_patch

        patches = np.stack([crop_patch(frames[0], box) for box in dets[0][:, :4]])
        first = [tracker.encoder.embed(patches) for tracker in trackers.values()]
        assert all(np.array_equal(first[0], e) for e in first[1:]), "embeddings differ across thread counts"
        times: dict[str, list[float]] = {k: [] for k in trackers}
        for _ in range(PASSES):
            for key, tracker in trackers.items():
                t0 = time.perf_counter()
                drive(tracker, dets, frames)  # the default re-measures the free cores every 10 s (a 0.1 s pause)
                times[key].append((time.perf_counter() - t0) / FRAMES)
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
    out = {f"s_per_frame_threads_{k}": min(v) for k, v in times.items()}
    best = min(min(times[str(n)]) for n in counts)
    out.update(default_over_best=min(times["default"]) / best, cores=cores,
               chosen_threads=trackers["default"].encoder.threads.chosen, load_average_1min=os.getloadavg()[0])
    return out


@pytest.mark.parametrize("condition", ["idle", "loaded"])
def test_vmf_default_threads(benchmark, condition: str) -> None:
    result = measure(condition)
    benchmark.extra_info.update(condition=condition, **result)
    tracker = _tracker(0)
    dets, frames = vmf_input(PEOPLE, 10)
    benchmark.pedantic(drive, args=(tracker, dets, frames), rounds=1, iterations=1)


if __name__ == "__main__":
    for cond in ("idle", "loaded"):
        print(cond, measure(cond))
