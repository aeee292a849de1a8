"""A run's cells combined: per-sequence metrics, each fold's combined row, mean and std over folds.

A failed cell is listed under ``failed`` with its reason; means over the remaining cells are then *partial*
(``partial: true``), and a caller must say so (``mot-bench run`` exits non-zero unless ``--allow-partial``).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from mot_bench.run.keys import INTEGRAL_KEYS
from mot_bench.run.sequence import CellResult


def mean_std(rows: list[dict[str, Any]]) -> tuple[dict[str, float], dict[str, float]]:
    """Mean and sample std (ddof 1; 0 for one row) of every key numeric in all rows."""
    mean, std = {}, {}
    keys = [k for k in rows[0] if all(isinstance(r.get(k), (int, float)) and r.get(k) is not None for r in rows)]
    for key in keys:
        values = np.array([float(r[key]) for r in rows])
        mean[key] = float(values.mean())
        std[key] = float(values.std(ddof=1)) if len(values) > 1 else 0.0
    return mean, std


def aggregate(results: list[CellResult]) -> dict[str, Any]:
    """Per-sequence metrics, each fold's combined metrics, and mean / std over folds."""
    from mot_bench.metrics import combine

    out: dict[str, Any] = {"sequences": {}, "folds": {}, "failed": {}}
    by_fold: dict[int | None, list[CellResult]] = {}
    for res in results:
        if res.status != "ok":
            out["failed"][res.cell.key] = res.error
            continue
        if res.metrics is not None:
            out["sequences"][res.cell.key] = res.metrics
        by_fold.setdefault(res.cell.fold, []).append(res)
    fold_rows = []
    for fold, fold_results in by_fold.items():
        scored = [r.metrics for r in fold_results if r.metrics is not None]
        if not scored:
            continue
        combined = combine(scored)  # the open-world family too, when the tracker reported identities
        out["folds"]["all" if fold is None else str(fold)] = combined
        fold_rows.append(combined)
    if fold_rows:
        mean, std = mean_std(fold_rows)
        out["combined"] = mean
        out["combined_std"] = std
        out["fold_count"] = len(fold_rows)
    out["partial"] = bool(out["failed"])
    out["speed"] = speed(results)
    return out


def _speed_row(cells: list[CellResult]) -> dict[str, Any]:
    frames = sum(r.frames for r in cells)
    tracker, detector = sum(r.tracker_seconds for r in cells), sum(r.detector_seconds for r in cells)
    return {"frames": frames, "tracker_seconds": tracker, "detector_seconds": detector,
            "tracker_fps": frames / tracker if tracker > 0 else None,
            "detector_fps": frames / detector if detector > 0 else None,
            "boxes_per_frame": sum(r.boxes for r in cells) / frames if frames else None}


def speed(results: list[CellResult]) -> dict[str, Any]:
    """Frames per second of the tracker's own ``update`` and of the detector's own ``detect`` (each timed apart
    from decoding, scoring and each other), and detector boxes per frame: per sequence, per fold and over the run.
    Machine-dependent, so never part of the metrics (nor of ``leaderboard --check``)."""
    ok = [r for r in results if r.status == "ok"]
    by_fold: dict[str, list[CellResult]] = {}
    for r in ok:
        by_fold.setdefault("all" if r.cell.fold is None else str(r.cell.fold), []).append(r)
    return {"sequences": {r.cell.key: _speed_row([r]) for r in ok},
            "folds": {fold: _speed_row(cells) for fold, cells in by_fold.items()},
            "combined": _speed_row(ok)}


def combined_row(metrics: dict[str, Any]) -> dict[str, Any]:
    """The combined metrics as one flat object (keys as ``mot-bench eval --json``); {} when nothing was scored.

    Over several folds each value is the mean over folds (counts then are means too).
    """
    combined = dict(metrics.get("combined") or {})
    if metrics.get("fold_count", 0) == 1:
        combined = {k: int(round(v)) if k in INTEGRAL_KEYS else v for k, v in combined.items()}
    return finite(combined)


def finite(obj: Any) -> Any:
    """JSON has no NaN: store undefined ratios (e.g. MOTA of a sequence without GT) as null."""
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return finite(obj.item())
    return obj
