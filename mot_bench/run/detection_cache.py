"""Detections computed once and replayed from MOTChallenge det files: how a tracking board on a learned detector stays
fast and exact to re-check (every tracker row of a fold reads the same boxes; the network runs once).

Layout: ``<cache>/detections/<source>/fold<K>/<sequence>.txt`` plus ``complete.json``, where ``<cache>`` is
``$MOT_BENCH_CACHE`` or ``~/.cache/mot-bench`` (:func:`mot_bench.data.cache.cache_root`) and ``<source>`` a hash of
the dataset, the detector, its parameters, the seed and the detection code (:func:`code_digest`). ``complete.json``
records what the fold's files were made from (the fold's sequences and, for a trained detector, the SHA-256 of its
weights): a retrained checkpoint or a changed dataset makes them again. A fold is written into a temporary folder
and renamed into place, so an interrupted run leaves no half-written fold. The files are ``mot-bench detect``'s own
(:mod:`.benchmark`), and ``--detector file --detector-param path=<cache>/detections/<source>`` replays them fold by
fold; the numbers equal tracking on the live detector (det files keep every float exactly).
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any, Callable

from mot_bench.data.sequence import Dataset
from mot_bench.parallel import Executor

CACHE_FORMAT = 1
COMPLETE = "complete.json"


def _digest(items: Any) -> str:
    return hashlib.sha256(json.dumps(items, sort_keys=True).encode()).hexdigest()[:16]


# Modules of the learned detector (mot_bench.centernet) that train it and never touch the boxes it makes: editing them
# must not make every fold's boxes again (a change to train.py once cost a board regeneration ten minutes of detection)
TRAINING_MODULES = frozenset({"train.py", "loss.py", "targets.py", "data.py", "onnx_export.py"})
#: the modules beside it that make boxes: the detection sources, and this engine
BOX_CODE = ("detectors", "run/detect.py", "run/detection_cache.py")


def code_digest() -> str:
    """A hash of the code that makes boxes (``mot_bench/centernet`` but :data:`TRAINING_MODULES`, and
    :data:`BOX_CODE`), so a change of decoding or of a detector makes the files again, while committing a checkpoint
    or changing the trainer does not (new weights make a fold's files again by their hash)."""
    import mot_bench

    root = Path(mot_bench.__file__).resolve().parent
    sources = [p for p in (root / "centernet").glob("*.py") if p.name not in TRAINING_MODULES]
    for part in BOX_CODE:
        sources += sorted((root / part).glob("*.py")) if (root / part).is_dir() else [root / part]
    h = hashlib.sha256()
    for path in sorted(sources):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:16]


def source_dir(dataset: Dataset, detector: str, params: list[str], seed: int) -> Path:
    from mot_bench.data.cache import cache_root

    meta = dict(dataset.meta.get("generator") or {})
    key = _digest({"format": CACHE_FORMAT, "dataset": dataset.spec, "meta": meta, "detector": detector,
                   "params": list(params), "seed": int(seed), "code": code_digest()})
    return cache_root(dataset) / "detections" / f"{detector}-{key}"


def fold_record(dataset: Dataset, det: Any, fold: int) -> dict[str, Any]:
    """What a fold's files depend on besides the source: its test sequences and the detector's weights."""
    from mot_bench.io import file_sha256
    from mot_bench.protocol import select_sequences

    weights = getattr(det, "checkpoint_file", None)
    return {"format": CACHE_FORMAT, "fold": int(fold),
            "sequences": {n: dataset[n].info.length for n in select_sequences(dataset, "test", fold)},
            "weights_sha256": file_sha256(weights) if weights is not None else None}


def _is_current(folder: Path, record: dict[str, Any]) -> bool:
    try:
        return json.loads((folder / COMPLETE).read_text(encoding="utf-8")) == record
    except (OSError, ValueError):
        return False


def detect_fold(benchmark: str, detector: str, params: list[str], fold: int, seed: int, folder: str) -> str:
    """Write fold ``fold``'s test-split detections into ``folder`` (atomically: a temporary folder renamed)."""
    from mot_bench.run.detect import build_detector, run_detector, write_detections
    from mot_bench.data.specs import worker_dataset
    from mot_bench.io import write_json_atomic

    dataset = worker_dataset(benchmark)
    det = build_detector(detector, params, fold)
    record = fold_record(dataset, det, fold)
    final = Path(folder)
    tmp = final.with_name(f".{final.name}.tmp-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    result = run_detector(dataset, det, detector, fold, "test", seed)
    result.fold = None  # the files straight into tmp/, not tmp/fold<K>/
    write_detections(tmp, result)
    write_json_atomic(tmp / COMPLETE, record)
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    return str(final)


def cached_detections(benchmark: str, detector: str, params: list[str], folds: list[int], seed: int = 0,
                      executor: Executor | None = None, log: Callable[[str], None] | None = None) -> Path:
    """The folder of ``fold<K>/`` det files of ``detector`` on ``folds``' test splits, made where missing or stale
    (one job per fold on ``executor``: a local pool or Ray, each writing its fold atomically)."""
    from mot_bench.data.specs import share_dataset, worker_dataset
    from mot_bench.run.detect import build_detector

    dataset = worker_dataset(benchmark)
    share_dataset(dataset, benchmark)
    root = source_dir(dataset, detector, params, seed)
    missing = []
    for fold in folds:
        folder = root / f"fold{fold}"
        if not _is_current(folder, fold_record(dataset, build_detector(detector, params, fold), fold)):
            missing.append((benchmark, detector, list(params), fold, seed, str(folder)))
    if missing and log is not None:
        log(f"detecting with {detector} on fold(s) {', '.join(str(j[3]) for j in missing)} (cached in {root})")
    for _ in (executor or Executor()).map(detect_fold, missing):
        pass
    return root
