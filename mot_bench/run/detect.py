"""``mot-bench detect``'s engine: run any detection source over a protocol split and score it.

Per fold: the detector is built once (a fold-aware detector such as ``centernet`` gets the fold, as in
``mot-bench run``), reset per sequence with the seed ``mot-bench run --seed`` gives it
(:func:`mot_bench.protocol.episode_seed`), asked for every frame (a few frames at a time,
:func:`mot_bench.detector.frames_per_chunk`, which a network detector runs concurrently); its boxes are scored over
all the fold's sequences together (:func:`mot_bench.metrics.detection.detection_scores`) and the fold's scores
are averaged (mean and sample std over folds). ``fps`` counts the ``detect()`` calls only (decoding or
rendering the frames is not the detector's time). Detections are written as MOTChallenge ``det.txt`` files,
``DIR/[fold<K>/]<sequence>.txt``, which ``--detector file --detector-param path=DIR/fold<K>`` replays.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from mot_bench import plugins
from mot_bench.data.sequence import Dataset, Detections
from mot_bench.detector import detect_frames, frames_per_chunk
from mot_bench.metrics.detection import concat_sequences, detection_scores
from mot_bench.errors import ConfigError
from mot_bench.parallel import Executor
from mot_bench.progress import Progress
from mot_bench.protocol import check_file_name, episode_seed, select_sequences

SUMMARY_KEYS = ("AP", "AP_small", "AP_medium", "AP_large", "AP_occluded", "AP_visible", "Precision", "Recall", "fps",
                "boxes_per_frame")


@dataclass
class FoldDetections:
    fold: int | None
    detections: dict[str, Detections]
    frames: int
    seconds: float
    scores: dict[str, Any] = field(default_factory=dict)


def build_detector(detector: str, params: list[str], fold: int | None) -> Any:
    """The detector of ``fold``: a fold-aware one (a ``fold`` parameter, e.g. ``centernet``) gets the fold unless
    the parameters set it, as in ``mot-bench run``."""
    plugin = plugins.resolve_plugin("detectors", detector, params)
    takes_fold = fold is not None and plugin.fold_aware and not plugin.fold_given
    return plugin.build(**({"fold": fold} if takes_fold else {}))


def detect_sequence(dataset: Dataset, det: Any, name: str, seq_name: str, seed: int = 0,
                    on_frame: Callable[[], None] | None = None) -> tuple[Detections, int, float]:
    """``det``'s boxes of every frame of one sequence (``det`` called ``name`` in errors): (detections, frames,
    the detector's own seconds)."""
    check_file_name(seq_name, f"sequence name in {dataset.spec}")  # it becomes a det file name
    pixels = bool(getattr(det, "needs_frames", False))
    seq = dataset[seq_name]
    if pixels and not seq.has_frames:
        raise ConfigError(f"detector {name!r} needs frames and sequence {seq_name!r} has none")
    det.reset(seq, episode_seed(seed))  # as mot-bench run seeds it, so the files replay to run's numbers
    rows, boxes, scores = [], [], []
    seconds = 0.0
    chunk = frames_per_chunk(seq.info.width, seq.info.height)
    for start in range(1, seq.info.length + 1, chunk):
        numbers = list(range(start, min(start + chunk, seq.info.length + 1)))
        images = [seq.frame(k) if pixels else None for k in numbers]
        t0 = time.perf_counter()
        found_chunk = detect_frames(det, numbers, images)
        seconds += time.perf_counter() - t0
        for k, d in zip(numbers, found_chunk):
            rows.append(np.full(len(d), k))
            boxes.append(d[:, :4])
            scores.append(d[:, 4])
            if on_frame is not None:
                on_frame()
    found = Detections(np.concatenate(rows) if rows else np.zeros(0), np.concatenate(boxes) if boxes else np.zeros((0, 4)),
                       np.concatenate(scores) if scores else np.zeros(0))
    return found, seq.info.length, seconds


def run_detector(dataset: Dataset, det: Any, name: str, fold: int | None, split: str, seed: int = 0,
                 on_frame: Callable[[], None] | None = None,
                 on_sequence: Callable[[int], None] | None = None) -> FoldDetections:
    """Detections of every frame of the ``split`` sequences of ``fold`` by ``det`` (called ``name`` in errors),
    and the detector's own time; ``on_frame()`` after each frame, ``on_sequence(length)`` after each sequence."""
    out: dict[str, Detections] = {}
    frames, seconds = 0, 0.0
    for seq_name in select_sequences(dataset, split, fold):
        out[seq_name], n, t = detect_sequence(dataset, det, name, seq_name, seed, on_frame)
        frames, seconds = frames + n, seconds + t
        if on_sequence is not None:
            on_sequence(n)
    return FoldDetections(fold, out, frames, seconds)


def detect_job(dataset_spec: str, detector: str, params: list[str], fold: int | None, seq_name: str,
               seed: int) -> tuple[Detections, int, float]:
    """One sequence as a job of :mod:`mot_bench.parallel`: the dataset and the fold's detector rebuilt from names."""
    from mot_bench.data.specs import worker_dataset

    return detect_sequence(worker_dataset(dataset_spec), build_detector(detector, params, fold), detector, seq_name, seed)


def detect_folds(dataset: Dataset, detector: str, params: list[str], folds: list[int | None], split: str,
                 seed: int = 0, executor: Executor | None = None, progress: Progress | None = None,
                 built: dict[int | None, Any] | None = None) -> list[FoldDetections]:
    """Every fold's detections: in this process (``built`` detectors, frame by frame progress), or one job per
    (fold, sequence) on a parallel ``executor``; the same boxes either way, assembled in fold and sequence order."""
    if executor is None or not executor.parallel:
        built = built or {f: build_detector(detector, params, f) for f in folds}
        return [run_detector(dataset, built[f], detector, f, split, seed,
                             on_frame=progress.frame if progress else None,
                             on_sequence=progress.cell_done if progress else None) for f in folds]
    from mot_bench.data.specs import share_dataset

    share_dataset(dataset)  # forked workers inherit it
    order = [(f, name) for f in folds for name in select_sequences(dataset, split, f)]
    jobs = [(dataset.spec, detector, list(params), f, name, seed) for f, name in order]
    per_fold: dict[int | None, FoldDetections] = {f: FoldDetections(f, {}, 0, 0.0) for f in folds}
    for (f, name), (found, n, t) in zip(order, executor.map(detect_job, jobs), strict=True):
        result = per_fold[f]
        result.detections[name] = found
        result.frames, result.seconds = result.frames + n, result.seconds + t
        if progress is not None:
            progress.cell_done(n)
    return [per_fold[f] for f in folds]


def score_fold(dataset: Dataset, result: FoldDetections) -> dict[str, Any]:
    """Detection scores of one fold over all its sequences together, plus ``fps``."""
    parts = []
    for name, det in result.detections.items():
        gt = dataset[name].gt
        if gt is None:
            raise ConfigError(f"sequence {name!r} has no ground truth to score detections against")
        parts.append((gt, det))
    gt, det = concat_sequences(parts)
    scores = detection_scores(gt, det)
    scores["fps"] = result.frames / result.seconds if result.seconds > 0 else None
    scores["frames"] = result.frames
    scores["boxes_per_frame"] = sum(len(d) for d in result.detections.values()) / result.frames if result.frames else None
    return scores


def summarise(folds: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Mean (and sample std with two or more folds) of every summary key over folds; None where a fold lacks it."""
    out: dict[str, Any] = {}
    for key in SUMMARY_KEYS:
        found = [f.get(key) for f in folds.values()]
        if any(v is None for v in found) or not found:
            out[key] = None
            continue
        values = [float(v) for v in found if v is not None]
        out[key] = float(np.mean(values))
        if len(values) > 1:
            out[f"{key}_std"] = float(np.std(values, ddof=1))
    return out


def write_detections(folder: Path, result: FoldDetections) -> list[Path]:
    from mot_bench.data.mot import write_mot_detections

    base = folder if result.fold is None else folder / f"fold{result.fold}"
    base.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, det in result.detections.items():
        path = base / f"{name}.txt"
        write_mot_detections(path, det)
        paths.append(path)
    return paths
