"""Metric computation per 1,000 frames: CLEAR/identity only, HOTA only, both (``evaluate_sequence``), and
the environment's per-frame ``SequenceScorer.update`` path; and one real result scored in-process by mot-bench and
by TrackEval 1.3 (its own pipeline), in the same run.

The scene is synthetic and fixed (seed 0): 12 pedestrians per frame on random walks, a tracker echoing them
with jitter, 5 % misses, occasional identity switches and about one false positive per frame.
Run: ``python -m pytest benchmarks/bench_metrics.py --benchmark-only``.
"""
from __future__ import annotations

import numpy as np
import pytest

from mot_bench.data.sequence import GroundTruth, Tracks
from mot_bench.metrics import SequenceScorer, evaluate_sequence
from mot_bench.metrics.clear import ClearAccumulator
from mot_bench.metrics.hota import hota_counts
from mot_bench.metrics.preprocess import FramePreprocessor

N_FRAMES = 1000
N_PEOPLE = 12


def _scene(seed: int = 0) -> tuple[GroundTruth, Tracks]:
    rng = np.random.default_rng(seed)
    pos = rng.uniform([0, 0], [1800, 900], size=(N_PEOPLE, 2))
    size = rng.uniform([30, 80], [60, 160], size=(N_PEOPLE, 2))
    track_of = np.arange(N_PEOPLE) + 1
    next_id = N_PEOPLE + 1
    g_rows, t_rows = [], []
    for t in range(1, N_FRAMES + 1):
        pos += rng.normal(0, 3, size=pos.shape)
        for i in range(N_PEOPLE):
            g_rows.append((t, i + 1, *pos[i], *size[i]))
            if rng.uniform() < 0.05:
                continue
            if rng.uniform() < 0.002:
                track_of[i] = next_id
                next_id += 1
            jitter = rng.normal(0, 0.05, 2) * size[i]
            t_rows.append((t, track_of[i], *(pos[i] + jitter), *size[i]))
        if rng.uniform() < 0.9:
            t_rows.append((t, next_id, *rng.uniform([0, 0], [1800, 900]), 40.0, 100.0))
            next_id += 1
    g, r = np.array(g_rows), np.array(t_rows)
    return GroundTruth(g[:, 0], g[:, 1], g[:, 2:6]), Tracks(r[:, 0], r[:, 1], r[:, 2:6])


@pytest.fixture(scope="module")
def scene() -> tuple[GroundTruth, Tracks]:
    return _scene()


@pytest.fixture(scope="module")
def prepared(scene):
    gt, tracks = scene
    prep = FramePreprocessor(gt)
    return [prep(t, tracks.ids[tracks.rows(t)], tracks.boxes[tracks.rows(t)]) for t in range(1, N_FRAMES + 1)]


def test_clear_only_per_1000_frames(benchmark, prepared) -> None:
    def clear() -> dict:
        acc = ClearAccumulator()
        for p in prepared:
            acc.update(p.frame, p.gt_ids, p.track_ids, p.iou)
        return acc.counts()

    counts = benchmark(clear)
    assert counts["gt"] == N_FRAMES * N_PEOPLE


def test_hota_only_per_1000_frames(benchmark, prepared) -> None:
    frames = [(p.gt_ids, p.track_ids, p.iou) for p in prepared]
    counts = benchmark(hota_counts, frames)
    assert counts.tp[0] + counts.fn[0] == N_FRAMES * N_PEOPLE


def test_both_per_1000_frames(benchmark, scene) -> None:
    gt, tracks = scene
    result = benchmark(evaluate_sequence, gt, tracks)
    assert 0.8 < result["MOTA"] < 1.0 and 0.0 < result["HOTA"] < 1.0


def test_scorer_updates_per_1000_frames(benchmark, scene) -> None:
    """The environment's per-step cost: preprocessing + accumulator update, without the final compute()."""
    gt, tracks = scene

    def feed() -> int:
        scorer = SequenceScorer(gt)
        errors = 0
        for t in range(1, N_FRAMES + 1):
            rows = tracks.rows(t)
            errors += scorer.update(t, tracks.ids[rows], tracks.boxes[rows]).errors
        return errors

    assert benchmark(feed) > 0


def _trackeval_dataset(mot15_root, tmp_path):
    """TrackEval's ``MotChallenge2DBox`` over PETS09-S2L1's GT and the devkit's CEM result, laid out as it expects."""
    import contextlib
    import io
    import shutil

    with contextlib.redirect_stdout(io.StringIO()):  # TrackEval prints a note on import (BURST needs pycocotools)
        trackeval = pytest.importorskip("trackeval", reason="pip install --no-deps trackeval==1.3.0")
    seq = mot15_root / "PETS09-S2L1"
    (tmp_path / "gt" / "SEQ" / "gt").mkdir(parents=True)
    (tmp_path / "trk" / "T" / "data").mkdir(parents=True)
    shutil.copy(seq / "gt" / "gt.txt", tmp_path / "gt" / "SEQ" / "gt" / "gt.txt")
    shutil.copy(seq / "results" / "cem.txt", tmp_path / "trk" / "T" / "data" / "SEQ.txt")
    with contextlib.redirect_stdout(io.StringIO()):
        dataset = trackeval.datasets.MotChallenge2DBox({
            "GT_FOLDER": str(tmp_path / "gt"), "TRACKERS_FOLDER": str(tmp_path / "trk"), "BENCHMARK": "MOT15",
            "SKIP_SPLIT_FOL": True, "SEQ_INFO": {"SEQ": 795}, "TRACKERS_TO_EVAL": ["T"], "PRINT_CONFIG": False})
    metrics = [trackeval.metrics.CLEAR({"PRINT_CONFIG": False}), trackeval.metrics.Identity({"PRINT_CONFIG": False}),
               trackeval.metrics.HOTA()]
    return dataset, metrics, seq


def test_in_process_eval_against_trackeval(benchmark, mot15_root, tmp_path) -> None:
    """One PETS09-S2L1 result read, preprocessed and scored (CLEAR, identity, HOTA) in this process: TrackEval 1.3's
    pipeline (``MotChallenge2DBox`` reading and preprocessing, its three metric classes) against mot-bench's
    (``read_mot_gt`` / ``read_mot_results``, ``evaluate_sequence``). Best CPU time of 7, alternating; the values agree
    (tests/metrics/test_trackeval_reference.py)."""
    import time

    from mot_bench.data.mot import read_mot_gt, read_mot_results

    dataset, metrics, seq = _trackeval_dataset(mot15_root, tmp_path)

    def theirs() -> float:
        raw = dataset.get_raw_seq_data("T", "SEQ")
        data = dataset.get_preprocessed_seq_data(raw, "pedestrian")
        values = [metric.eval_sequence(data) for metric in metrics]
        return float(values[0]["MOTA"])

    def ours() -> float:
        return evaluate_sequence(read_mot_gt(seq / "gt" / "gt.txt"), read_mot_results(seq / "results" / "cem.txt"))["MOTA"]

    assert theirs() == pytest.approx(ours(), abs=1e-9)
    best = {"trackeval": float("inf"), "mot_bench": float("inf")}
    for _ in range(7):
        for name, fn in (("trackeval", theirs), ("mot_bench", ours)):
            start = time.process_time()  # CPU time: both sides are single-threaded, and other jobs' load stays out
            fn()
            best[name] = min(best[name], time.process_time() - start)
    benchmark.extra_info.update(trackeval_s=best["trackeval"], mot_bench_s=best["mot_bench"],
                                trackeval_over_mot_bench=best["trackeval"] / best["mot_bench"])
    benchmark.pedantic(ours, rounds=3, iterations=1)
