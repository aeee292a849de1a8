"""Tracktor's speed at about 20 people per frame, 2 torch threads (and 1): the learned detector plus the tracker.

Run: ``python -m pytest benchmarks/bench_tracktor.py --benchmark-only`` (fps = frames / mean time). Input: the first
60 frames of the embedded benchmark's ``19-06-2024-2-3`` (fold 0's test split, 640x360, 20.2 evaluated people per
frame), decoded beforehand; per frame ``detect`` (the network's one pass) then the tracker's ``update`` (ECC camera
motion compensation, re-localising every track at the cached heatmap, NMS, new tracks; with ``encoder=vmf`` also
cropping and embedding the tracks and the new detections for Tracktor++'s re-ID), as ``mot-bench run --tracker
tracktor --detector centernet`` plays it. ``extra_info`` splits the time into the detector's and the tracker's.
Needs the committed fold-0 detector checkpoint (and the tracking fold-0 vMF encoder for the re-ID row).
"""
from __future__ import annotations

import time

import numpy as np
import pytest
import torch

SEQUENCE = "19-06-2024-2-3"
FRAMES = 60


@pytest.fixture(scope="module")
def clip():
    from mot_bench.data.specs import load_dataset

    seq = load_dataset("synthetic")[SEQUENCE]
    frames = [seq.frame(t) for t in range(1, FRAMES + 1)]
    people = float(np.mean([len(seq.gt.rows(t)) for t in range(1, FRAMES + 1)]))
    return seq, frames, people


@pytest.mark.parametrize("encoder, threads", [("none", 2), ("vmf", 2), ("none", 1)])
def test_tracktor_fps_20_people(benchmark, clip, encoder, threads):
    """The 2-thread rows are the issue's; the 1-thread row shows what a machine with one free core gets."""
    from baselines.tracktor import TracktorTracker
    from mot_bench.detectors.centernet import CenterNetDetector

    seq, frames, people = clip
    detector = CenterNetDetector(fold=0)
    tracker = TracktorTracker(encoder=encoder, fold=0)
    tracker.attach_detector(detector)
    split = {"detect": 0.0, "track": 0.0, "runs": 0}

    def play() -> int:
        detector.reset(seq, 0)
        tracker.reset(seq.info)
        tracks = 0
        for t, frame in enumerate(frames, start=1):
            t0 = time.perf_counter()
            dets = detector.detect(t, frame)
            t1 = time.perf_counter()
            tracks += len(tracker.update(dets, frame))
            split["detect"] += t1 - t0
            split["track"] += time.perf_counter() - t1
        split["runs"] += 1
        assert detector.network_passes == len(frames)  # regress reused every frame's one pass
        return tracks

    old = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        tracks = benchmark.pedantic(play, rounds=3, iterations=1, warmup_rounds=1)
    finally:
        torch.set_num_threads(old)
    assert tracks > 0
    mean = benchmark.stats.stats.mean
    benchmark.extra_info.update(
        fps=len(frames) / mean, threads=threads, encoder=encoder, people_per_frame=round(people, 1),
        tracks_per_frame=round(tracks / len(frames), 1),
        detector_ms_per_frame=1000 * split["detect"] / (split["runs"] * len(frames)),
        tracker_ms_per_frame=1000 * split["track"] / (split["runs"] * len(frames)))
