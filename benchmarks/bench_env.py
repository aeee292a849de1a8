"""Environment overhead: an episode through TrackingEnv versus the same tracker looping directly.

Both sides do the same work a user needs: detections from the same source, the IOU tracker, revisions
applied, and the full metric set at the end. The ratio env / direct is the env's overhead (target < 1.05).
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from mot_bench import plugins
from mot_bench.data.sequence import Tracks
from mot_bench.metrics import evaluate_sequence
from mot_bench.protocol import Cell
from mot_bench.run import RunSpec, run_cell
from mot_bench.tracker import TrackUpdate


def _dataset(mot15_root=None):
    from mot_bench.data.mot import load_mot

    return load_mot(mot15_root), "PETS09-S2L1"


def direct_loop(dataset, name: str) -> dict:
    seq = dataset[name]
    tracker, _ = plugins.build("trackers", "iou")
    detector, _ = plugins.build("detectors", "file")
    detector.reset(seq, 0)
    tracker.reset(seq.info)
    result: dict[int, dict[int, np.ndarray]] = {}

    def apply(update: TrackUpdate, t: int) -> None:
        result[t] = {int(r[0]): r[1:5] for r in update.tracks}
        for f, i, x, y, w, h, keep in update.revisions:
            if keep:
                result.setdefault(int(f), {})[int(i)] = np.array([x, y, w, h])
            else:
                result.get(int(f), {}).pop(int(i), None)

    for t in range(1, seq.info.length + 1):
        update = TrackUpdate.coerce(tracker.update(detector.detect(t, None), None))
        if t == seq.info.length:
            update = update.merged(TrackUpdate.coerce(tracker.finish()))
        apply(update, t)
    rows = [(f, i, *b) for f in sorted(result) for i, b in sorted(result[f].items())]
    arr = np.array(rows, dtype=float).reshape(-1, 6)
    tracks = Tracks(arr[:, 0], arr[:, 1], arr[:, 2:6])
    return evaluate_sequence(seq.gt, tracks)


def test_env_overhead_iou(benchmark, mot15_root):
    dataset, name = _dataset(mot15_root)
    spec = RunSpec.of("iou", detector="file")

    def through_env():
        return run_cell(dataset, Cell(None, name), spec).metrics

    direct = direct_loop(dataset, name)
    via_env = through_env()
    assert via_env["MOTA"] == pytest.approx(direct["MOTA"], abs=1e-12)  # same work, same numbers

    timings = {"direct": [], "env": []}
    for _ in range(11):  # interleaved, so machine noise hits both sides alike; the best of each is compared
        for label, fn in (("direct", lambda: direct_loop(dataset, name)), ("env", through_env)):
            start = time.perf_counter()
            fn()
            timings[label].append(time.perf_counter() - start)
    ratio = float(np.min(timings["env"]) / np.min(timings["direct"]))
    benchmark.extra_info["direct_best_s"] = float(np.min(timings["direct"]))
    benchmark.extra_info["env_best_s"] = float(np.min(timings["env"]))
    benchmark.extra_info["env_over_direct"] = ratio
    benchmark.pedantic(through_env, rounds=3, iterations=1)
    print(f"\nenv/direct time ratio (IOU on PETS09-S2L1, 795 frames): {ratio:.3f}")
