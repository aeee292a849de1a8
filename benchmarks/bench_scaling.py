"""How tracker cost grows with people per frame (5, 20, 80) and with frames, and the vMF tracker against real time.

Run: ``python -m pytest benchmarks/bench_scaling.py``. Every case records ratios against a baseline measured in
the same run (the 5-people case, the shortest sequence), never an absolute threshold:

- ``cost_per_frame_over_5`` - seconds per frame relative to 5 people; linear growth in people gives 4 at 20 and
  16 at 80, quadratic growth 16 and 256;
- ``growth_exponent`` - log(cost ratio) / log(people ratio) against 5 people (1 = linear, 2 = quadratic);
- ``cost_per_frame_over_shortest`` - seconds per frame relative to the 200-frame run (1 = linear in frames);
- ``realtime_ratio`` - the vMF tracker's frames per second over 30 fps (>= 1 is real time), detection excluded,
  with the encoder's torch thread count as a parameter (a loaded machine punishes more threads).
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_trackers import TRACKERS, drive, synthetic_walks  # noqa: E402

PEOPLE = (5, 20, 80)
FRAMES = 200
_per_frame: dict[tuple[str, int], float] = {}


def _seconds_per_frame(make, dets, frames=None, repeat: int = 3) -> float:
    best = math.inf
    for _ in range(repeat):
        tracker = make()
        start = time.perf_counter()
        drive(tracker, dets, frames)
        best = min(best, time.perf_counter() - start)
    return best / len(dets)


@pytest.mark.parametrize("people", PEOPLE)
@pytest.mark.parametrize("name", list(TRACKERS))
def test_people_scaling(benchmark, name: str, people: int) -> None:
    dets = synthetic_walks(people, FRAMES, seed=people)
    base = _per_frame.get((name, PEOPLE[0]))
    if base is None:  # the 5-people baseline, measured in this run even when this case is run alone
        base = _per_frame[(name, PEOPLE[0])] = _seconds_per_frame(TRACKERS[name], synthetic_walks(PEOPLE[0], FRAMES, PEOPLE[0]))
    cost = _seconds_per_frame(TRACKERS[name], dets)
    ratio = cost / base
    benchmark.extra_info.update(people=people, frames=FRAMES, cost_per_frame_over_5=ratio,
                                growth_exponent=math.log(ratio) / math.log(people / PEOPLE[0]) if people > PEOPLE[0] else 1.0)
    benchmark.pedantic(drive, args=(TRACKERS[name](), dets), rounds=3, iterations=1)


@pytest.mark.parametrize("frames", [200, 800])
def test_frames_scaling_iou(benchmark, frames: int) -> None:
    make = TRACKERS["iou"]
    base = _seconds_per_frame(make, synthetic_walks(20, 200, seed=1))
    dets = synthetic_walks(20, frames, seed=1)
    benchmark.extra_info.update(frames=frames, cost_per_frame_over_shortest=_seconds_per_frame(make, dets) / base)
    benchmark.pedantic(drive, args=(make(), dets), rounds=3, iterations=1)


def _vmf_scene(people: int, n_frames: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Boxes of ``people`` walkers on a 1920x1080 frame with texture, so every crop is a real resize."""
    rng = np.random.default_rng(people)
    frame = rng.integers(0, 255, (1080, 1920, 3), dtype=np.uint8)
    dets = []
    for d in synthetic_walks(people, n_frames, seed=people):
        d = d.copy()
        d[:, 0] = np.clip(d[:, 0], 0, 1800)
        d[:, 1] = np.clip(d[:, 1], 0, 900)
        d[:, 4] = 0.9
        dets.append(d)
    return dets, [frame] * n_frames


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("people", [5, 20, 80])
def test_vmf_realtime(benchmark, people: int, threads: int) -> None:
    from mot_bench.plugins import build
    from mot_bench.training.checkpoint import CheckpointError

    old = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        try:
            make = lambda: build("trackers", "vmf", [f"threads={threads}"])[0]  # noqa: E731  tracking-fold-0 encoder
            make()
        except CheckpointError:
            pytest.skip("no committed vMF tracking encoder")
        dets, frames = _vmf_scene(people, 30)
        per_frame = _seconds_per_frame(make, dets, frames, repeat=2)
        benchmark.extra_info.update(people=people, threads=threads, fps=1.0 / per_frame,
                                    realtime_ratio=(1.0 / per_frame) / 30.0)
        benchmark.pedantic(drive, args=(make(), dets, frames), rounds=2, iterations=1)
    finally:
        torch.set_num_threads(old)
