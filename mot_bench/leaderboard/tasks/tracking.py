"""The leaderboard's ``tracking`` and ``tracking-learned`` tasks: ``mot-bench run`` of a declared tracker.

A declaration in ``leaderboards/methods.json``::

    {"method": "vMF, T from validation", "tracker": "vmf", "params": ["threshold=0.9"], "detector": "oracle",
     "folds": "all", "check_folds": [0], "tolerance": 0.005}

With ``"detections": {"detector": NAME, "params": [...], "min_score": T}`` (the ``tracking-learned`` rows) the
tracker replays that detector's boxes, detected once per fold and cached as det files
(:mod:`mot_bench.run.detection_cache`), keeping those scoring at least T (an operating point chosen once for every
tracker, while the cache keeps the detector's whole output); the row's config names that detector and T, and its
provenance the SHA-256 of the weights that made each fold's boxes.
"""
from __future__ import annotations

import hashlib
import json
import re
import shutil
from pathlib import Path
from typing import Any

from mot_bench.errors import ConfigError
from mot_bench.leaderboard.declarations import TrackingDeclaration
from mot_bench.leaderboard.tasks import TaskResult
from mot_bench.parallel import Executor


def run(decl: TrackingDeclaration, benchmark: str, folds: str, executor: Executor) -> TaskResult:
    from mot_bench.run import RunRequest, execute_run

    detector, detector_params = decl.detector, dict(decl.detector_params)
    replay = decl.detections
    if replay is not None:
        from mot_bench.data.specs import worker_dataset
        from mot_bench.protocol import parse_folds
        from mot_bench.run.detection_cache import cached_detections

        fold_numbers = [f for f in parse_folds(folds, worker_dataset(benchmark)) if f is not None]
        root = cached_detections(benchmark, replay.detector, list(replay.params), fold_numbers, decl.seed, executor)
        detector = "file"
        detector_params = {"path": str(root), **({"min_score": replay.min_score} if replay.min_score is not None else {})}
    work = work_folder(decl, benchmark, folds)
    if (work / "cells").is_dir():
        from mot_bench.progress import note

        note(f"{decl.method}: resuming the interrupted update in {work} (its finished cells are reused while their "
             "code, models, data and configuration are unchanged)")
    outcome = execute_run(
        RunRequest(tracker=decl.tracker, tracker_params=dict(decl.tracker_params), detector=detector,
                   detector_params=detector_params, dataset=benchmark, split="test", fold=folds, seed=decl.seed,
                   workers=executor.workers, executor=executor.kind, address=executor.address, output=str(work)),
        progress=False,
    )
    failed = outcome.failed_cells()
    if not failed:
        shutil.rmtree(work, ignore_errors=True)  # done: the next --update plays every cell again
    if failed:
        raise ConfigError(f"method {decl.method!r}: {len(failed)} sequence(s) failed, e.g. "
                          f"{failed[0].cell.key}: {failed[0].error}")
    per_fold = {fold: {k: v for k, v in m.items() if k != "counts"} for fold, m in outcome.metrics["folds"].items()}
    config = dict(outcome.config)
    provenance = {k: v for k, v in outcome.provenance.items() if k != "model_files"}
    provenance["model_files"] = {k: v for k, v in outcome.provenance.get("model_files", {}).items()
                                 if replay is None or not k.startswith("detectors@")}
    if replay is not None:  # the cache's path is this machine's; the row names what made the boxes
        config.update(detector=replay.detector, detector_params=list(replay.params),
                      detections="replayed from det files cached by mot_bench.run.detection_cache",
                      detections_min_score=replay.min_score)
        provenance["replayed_detector_weights"] = replayed_weights(root, fold_numbers)
        provenance["detector_code"] = {"files": {"replayed": replay.detector}, "distribution": None}
    speed = (outcome.metrics.get("speed") or {}).get("combined")
    return TaskResult(per_fold, config, provenance,
                      {k: speed[k] for k in ("tracker_fps", "detector_fps")} if speed else None)


def work_folder(decl: TrackingDeclaration, benchmark: str, folds: str) -> Path:
    """Where a method's run is played: one folder per (benchmark, declaration, folds) under the cache
    (``$MOT_BENCH_CACHE/leaderboard-runs``), kept when the update is interrupted or a cell fails, so that the next
    ``--update`` of the method resumes its finished cells (reused only while their keys hold: the same code, models,
    data and configuration, :mod:`mot_bench.run.provenance`) instead of playing hours of cells again; removed once
    the row is written."""
    from mot_bench.data.cache import default_cache_dir

    what = json.dumps({"benchmark": benchmark, "folds": folds, "declaration": dict(decl.raw)}, sort_keys=True,
                      default=str)
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", decl.method)[:40]
    return default_cache_dir() / "leaderboard-runs" / f"{name}-{hashlib.sha256(what.encode()).hexdigest()[:16]}"


def replayed_weights(root: Path, folds: list[int]) -> dict[str, Any]:
    """The SHA-256 of the weights that made each fold's cached boxes (their ``complete.json``)."""
    from mot_bench.run.detection_cache import COMPLETE

    out = {}
    for fold in folds:
        try:
            record = json.loads((root / f"fold{fold}" / COMPLETE).read_text(encoding="utf-8"))
            out[str(fold)] = record.get("weights_sha256")
        except (OSError, ValueError):
            out[str(fold)] = None
    return out
