"""Speed of the bundled trackers, and IOU, SORT and ByteTrack against their published reference code.

Run with ``python -m pytest benchmarks/bench_trackers.py`` (pytest-benchmark), or ``python
benchmarks/bench_trackers.py`` for a plain table. Detections: PETS09-S2L1's ``det.txt`` from shared/data
when present (MOT15 density, ~5.5 per frame), else seeded synthetic walks; plus seeded walks of 4 to 90
people (~3.6 to ~81 detections per frame). V-IOU runs on the first frames of the sequence's video (decoded
beforehand), or on a synthetic video. Times cover ``reset`` + every ``update`` + ``finish``; ours and the
reference alternate, best of several; the speed-ups are ratios of process CPU time (wall-time ratios are
recorded beside them); output identity with the reference is asserted, never a time.

The references follow the published code's data structures and loops (see BENCHMARKS.md):

- IOU: ``reference_track_iou`` in tests/baselines/test_tracker_iou.py, ``track_iou`` of bochinski/iou-tracker
  (``iou_tracker.py`` and ``util.iou`` at commit 01d2316) line by line on the lists of dicts its
  ``load_mot`` builds; measured beside the real function (progress bar stubbed) it takes the same time.
  Output: the same set of tracks, box for box.
- SORT: benchmarks/reference_sort.py, abewley/sort ``sort.py`` at 2236dff with filterpy's KalmanFilter;
  the same ids in every frame, boxes equal to 1e-6 px (the filters' rounding differs).
- ByteTrack: benchmarks/reference_bytetrack.py, ifzhang/ByteTrack ``yolox/tracker`` at d1bf019; same check.

The vMF tracker (committed tracking-fold-0 encoder) runs at 5, 20 and 80 people per frame on seeded walks over
one fixed noise frame (its time is cropping + embedding + association).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

TESTS = Path(__file__).resolve().parents[1] / "tests"
sys.path[:0] = [str(TESTS), str(TESTS / "baselines")]  # the harness, and the IOU reference in test_tracker_iou

from baselines.bytetrack import ByteTrackTracker  # noqa: E402
from baselines.iou import IOUTracker  # noqa: E402
from baselines.sort import SORTTracker  # noqa: E402
from baselines.viou import VIOUTracker  # noqa: E402
from test_tracker_iou import (ours_signature, reference_detections, reference_exact_boxes,  # noqa: E402
                              reference_signature, reference_track_iou)
from tracker_harness import MOT15, load_mot_sequence, video_frames  # noqa: E402

import reference_bytetrack  # noqa: E402
import reference_sort  # noqa: E402

VIOU_FRAMES = 100
VMF_PEOPLE = (5, 20, 80)
VMF_FRAMES = 30


def synthetic_walks(n_people: int = 8, n_frames: int = 800, seed: int = 0) -> list[np.ndarray]:
    """Seeded random walks with misses and jitter, shuffled per frame (stands in for det.txt)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform([0, 0], [1800, 1000], (n_people, 2))
    vel = rng.normal(0, 3, (n_people, 2))
    size = rng.uniform([30, 70], [60, 150], (n_people, 2))
    out = []
    for _ in range(n_frames):
        pos += vel
        keep = rng.random(n_people) > 0.1
        boxes = np.column_stack([pos + rng.normal(0, 1.5, pos.shape), size, rng.uniform(0.3, 1.0, n_people)])[keep]
        out.append(boxes[rng.permutation(len(boxes))])
    return out


def base_detections() -> tuple[str, list[np.ndarray]]:
    if (MOT15 / "PETS09-S2L1" / "det" / "det.txt").is_file():
        return "PETS09-S2L1", load_mot_sequence("PETS09-S2L1")[1]
    return "synthetic-8", synthetic_walks()


def viou_input() -> tuple[str, list[np.ndarray], list[np.ndarray]]:
    video = MOT15 / "PETS09-S2L1" / "vtest.avi"
    if video.is_file():
        dets = load_mot_sequence("PETS09-S2L1")[1][:VIOU_FRAMES]
        return "PETS09-S2L1", dets, list(video_frames(video, VIOU_FRAMES))
    from test_tracker_viou import detections_from, scene

    frames, truth = scene(VIOU_FRAMES, velocity=(2.0, 0.5))
    return "synthetic-video", detections_from(truth, [k % 7 != 3 for k in range(VIOU_FRAMES)]), frames


def drive(tracker, dets: list[np.ndarray], frames: list[np.ndarray] | None = None) -> None:
    tracker.reset(None)
    for k, d in enumerate(dets):
        tracker.update(d, None if frames is None else frames[k])
    tracker.finish()


def best_of(fn: Callable[[], object], repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _cpu_and_wall(fn: Callable[[], object]) -> tuple[float, float]:
    c0, w0 = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - c0, time.perf_counter() - w0


def _versus(ours_fn: Callable[[], object], ref_fn: Callable[[], object], dets: list[np.ndarray],
            repeat: int) -> dict[str, float]:
    """Best of ``repeat`` alternating runs of each. ``speedup`` is the ratio of process CPU times (both sides
    are single-threaded Python; on a shared machine wall time also counts other jobs' time slices, which
    fall unevenly on the two), ``speedup_wall`` that of wall times."""
    ours, ref = [], []
    for _ in range(repeat):  # interleaved, so that load from other processes hits both alike
        ours.append(_cpu_and_wall(ours_fn))
        ref.append(_cpu_and_wall(ref_fn))
    (o_cpu, o_wall), (r_cpu, r_wall) = (tuple(map(min, zip(*t))) for t in (ours, ref))
    return {"frames": len(dets), "detections_per_frame": sum(map(len, dets)) / max(1, len(dets)),
            "ours_s": o_wall, "reference_s": r_wall, "ours_cpu_s": o_cpu, "reference_cpu_s": r_cpu,
            "speedup": r_cpu / o_cpu, "speedup_wall": r_wall / o_wall}


def iou_versus_reference(dets: list[np.ndarray], repeat: int = 5) -> dict[str, float]:
    """Seconds of ours and of the reference on the same detections (identical output asserted)."""
    params = dict(sigma_l=0.0, sigma_h=0.5, sigma_iou=0.5, t_min=2)
    dets = reference_exact_boxes(dets)
    ref_input = reference_detections(dets)
    assert ours_signature(dets, **params) == reference_signature(reference_track_iou(ref_input, **params))
    return _versus(lambda: drive(IOUTracker(**params), dets), lambda: reference_track_iou(ref_input, **params),
                   dets, repeat)


def _same_tracks(ours: list[np.ndarray], ref: list[dict[int, np.ndarray]]) -> None:
    """Per frame: the same ids, each with the same box to 1e-6 px."""
    for k, (o, r) in enumerate(zip(ours, ref)):
        mine = {int(row[0]): row[1:] for row in o}
        assert mine.keys() == r.keys(), f"frame {k + 1}: ids {sorted(mine)} != reference {sorted(r)}"
        for tid, box in r.items():
            assert np.abs(mine[tid] - box).max() < 1e-6, f"frame {k + 1} id {tid}"


def _outputs(tracker, dets: list[np.ndarray]) -> list[np.ndarray]:
    tracker.reset(None)
    return [tracker.update(d) for d in dets]


def sort_versus_reference(dets: list[np.ndarray], repeat: int = 5) -> dict[str, float]:
    """SORTTracker against abewley/sort's ``Sort.update`` (benchmarks/reference_sort.py), same tracks asserted."""
    dets = reference_exact_boxes(dets)
    corners = reference_sort.corner_input(dets)
    ref = [{int(r[4]): np.array([r[0], r[1], r[2] - r[0], r[3] - r[1]]) for r in out}
           for out in reference_sort.run(corners)]
    _same_tracks(_outputs(SORTTracker(), dets), ref)
    return _versus(lambda: drive(SORTTracker(), dets), lambda: reference_sort.run(corners), dets, repeat)


def bytetrack_versus_reference(dets: list[np.ndarray], repeat: int = 5) -> dict[str, float]:
    """ByteTrackTracker against ``BYTETracker.update`` (benchmarks/reference_bytetrack.py), same tracks asserted."""
    dets = reference_exact_boxes(dets)
    corners = reference_bytetrack.corner_input(dets)
    ref = [{tid: np.array(box) for tid, *box in out} for out in reference_bytetrack.run(corners)]
    _same_tracks(_outputs(ByteTrackTracker(), dets), ref)
    return _versus(lambda: drive(ByteTrackTracker(), dets), lambda: reference_bytetrack.run(corners), dets, repeat)


#: Scenes of the versus-reference benchmarks: MOT15 density and seeded walks from ~3.6 to ~81 per frame.
DENSITIES = {"base": None, "walk4": 4, "walk10": 10, "dense40": 40, "walk90": 90}


def density_scene(scene: str) -> list[np.ndarray]:
    people = DENSITIES[scene]
    return base_detections()[1] if people is None else synthetic_walks(people, 300 if people < 90 else 150)


def vmf_input(n_people: int, n_frames: int = VMF_FRAMES) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Seeded walks of ``n_people`` (boxes inside a 1920x1080 frame) and one fixed noise frame per step."""
    rng = np.random.default_rng(n_people)
    frame = rng.integers(0, 256, (1080, 1920, 3), dtype=np.uint8)
    dets = []
    for d in synthetic_walks(n_people, n_frames, seed=n_people):
        d = d.copy()
        d[:, 0] = np.clip(d[:, 0], 0, 1920 - d[:, 2] - 2)
        d[:, 1] = np.clip(d[:, 1], 0, 1080 - d[:, 3] - 2)
        dets.append(d)
    return dets, [frame] * n_frames


def vmf_tracker():
    from baselines.vmf import VMFTracker

    return VMFTracker(encoder="vmf", fold=0)


TRACKERS = {"iou": IOUTracker, "sort": SORTTracker, "bytetrack": ByteTrackTracker}


@pytest.mark.parametrize("name", list(TRACKERS))
def test_fps(benchmark, name: str) -> None:
    source, dets = base_detections()
    benchmark.extra_info.update(source=source, frames=len(dets))
    benchmark.pedantic(drive, args=(TRACKERS[name](), dets), rounds=5, iterations=1)


def test_fps_viou(benchmark) -> None:
    source, dets, frames = viou_input()
    benchmark.extra_info.update(source=source, frames=len(dets))
    benchmark.pedantic(drive, args=(VIOUTracker(), dets, frames), rounds=2, iterations=1)


@pytest.mark.parametrize("people", VMF_PEOPLE)
def test_fps_vmf(benchmark, people: int) -> None:
    import torch

    dets, frames = vmf_input(people)
    benchmark.extra_info.update(people=people, frames=len(dets), torch_threads=torch.get_num_threads())
    benchmark.pedantic(drive, args=(vmf_tracker(), dets, frames), rounds=3, iterations=1)


@pytest.mark.parametrize("scene", list(DENSITIES))
def test_iou_versus_reference(benchmark, scene: str) -> None:
    dets = density_scene(scene)
    result = iou_versus_reference(dets, repeat=5)
    benchmark.extra_info.update(result)
    benchmark.pedantic(drive, args=(IOUTracker(), dets), rounds=3, iterations=1)


@pytest.mark.parametrize("scene", ["base", "dense40"])
def test_sort_versus_reference(benchmark, scene: str) -> None:
    dets = density_scene(scene)
    benchmark.extra_info.update(sort_versus_reference(dets, repeat=5))
    benchmark.pedantic(drive, args=(SORTTracker(), dets), rounds=3, iterations=1)


@pytest.mark.parametrize("scene", ["base", "dense40"])
def test_bytetrack_versus_reference(benchmark, scene: str) -> None:
    dets = density_scene(scene)
    benchmark.extra_info.update(bytetrack_versus_reference(dets, repeat=5))
    benchmark.pedantic(drive, args=(ByteTrackTracker(), dets), rounds=3, iterations=1)


def main() -> None:
    source, dets = base_detections()
    print(f"detections: {source}, {len(dets)} frames, {sum(len(d) for d in dets)} boxes")
    for name, cls in TRACKERS.items():
        seconds = best_of(lambda: drive(cls(), dets))
        print(f"  {name:10s} {len(dets) / seconds:10.0f} fps")
    vsource, vdets, vframes = viou_input()
    seconds = best_of(lambda: drive(VIOUTracker(), vdets, vframes), 2)
    print(f"  {'viou':10s} {len(vdets) / seconds:10.1f} fps  ({vsource}, first {len(vdets)} frames, decoded beforehand)")
    tracker = vmf_tracker()
    for people in VMF_PEOPLE:
        vmf_dets, vmf_frames = vmf_input(people)
        seconds = best_of(lambda: drive(tracker, vmf_dets, vmf_frames), 3)
        print(f"  {'vmf':10s} {len(vmf_dets) / seconds:10.1f} fps  ({people} people per frame)")
    for name, fn in (("IOU", iou_versus_reference), ("SORT", sort_versus_reference),
                     ("ByteTrack", bytetrack_versus_reference)):
        for scene in DENSITIES if name == "IOU" else ("base", "dense40"):
            r = fn(density_scene(scene))
            print(f"{name} vs reference on {scene} ({r['detections_per_frame']:.1f} per frame): ours "
                  f"{r['ours_s'] * 1e3:.1f} ms, reference {r['reference_s'] * 1e3:.1f} ms over {r['frames']} "
                  f"frames: {r['speedup']:.2f}x (same tracks)")


if __name__ == "__main__":
    main()
