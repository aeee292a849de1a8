"""A run's metrics as a text table: per-sequence rows, each fold's combined row, mean and std over folds."""
from __future__ import annotations

import math
from typing import Any

from mot_bench.run.keys import OPTIONAL_TABLE_KEYS, PRINTED_AS_COUNT, TABLE_KEYS

FPS_WIDTH = 8


def format_value(key: str, value: Any) -> str:
    """A count as an integer, a ratio in percent with one decimal, an undefined or unscored value as ``-``."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if key in PRINTED_AS_COUNT:
        return f"{int(round(value))}"
    return f"{100 * value:.1f}"


def format_run_table(metrics: Any) -> str:
    """Per-sequence rows, per-fold combined rows, then mean ± std over folds; ratios in percent.

    Takes a run's metrics dict (metrics.json) or anything with a ``metrics`` attribute (a RunOutcome).
    """
    m = metrics.metrics if hasattr(metrics, "metrics") else metrics
    keys: tuple[str, ...] = TABLE_KEYS
    if any(k in row for row in m.get("sequences", {}).values() for k in OPTIONAL_TABLE_KEYS):
        keys = TABLE_KEYS + OPTIONAL_TABLE_KEYS  # open-world columns only for trackers that report identities
    widths = {k: max(8, len(k) + 1) for k in keys}

    speed = m.get("speed") or {}

    def cells(row: dict[str, Any], pace: dict[str, Any] | None = None) -> str:
        fps = (pace or {}).get("tracker_fps")
        return ("".join(f"{format_value(k, row.get(k)):>{widths[k]}}" for k in keys)
                + f"{'-' if fps is None else f'{fps:.1f}':>{FPS_WIDTH}}")

    head = f"{'sequence':<28}" + "".join(f"{k:>{widths[k]}}" for k in keys) + f"{'fps':>{FPS_WIDTH}}"
    lines = [head, "-" * len(head)]
    for key, row in m.get("sequences", {}).items():
        lines.append(f"{key:<28}" + cells(row, speed.get("sequences", {}).get(key)))
    for key, reason in m.get("failed", {}).items():
        lines.append(f"{key:<28}  FAILED: {reason}")
    if m.get("folds"):
        lines.append("-" * len(head))
        for fold, row in m["folds"].items():
            label = "combined" if fold == "all" else f"fold {fold} combined"
            lines.append(f"{label:<28}" + cells(row, speed.get("folds", {}).get(fold)))
    if m.get("combined") and m.get("fold_count", 0) > 1:
        mean, std = m["combined"], m["combined_std"]
        lines.append("-" * len(head))
        lines.append(f"{'mean over folds':<28}" + cells(mean, speed.get("combined")))
        lines.append(f"{'std over folds':<28}" + cells(std))
    pace = speed.get("combined") or {}
    if pace.get("frames"):
        detector = pace.get("detector_fps")
        lines.append(f"fps: the tracker's own update() frames per second (decoding, detection and scoring "
                     f"excluded); the detector: {'-' if detector is None else f'{detector:.1f}'} fps, "
                     f"{pace['boxes_per_frame']:.1f} boxes per frame")
    if m.get("failed"):
        lines.append(f"partial: {len(m['failed'])} sequence(s) failed; the combined rows are over the others only")
    lines += undefined_footer(keys, [*m.get("sequences", {}).values(), *m.get("folds", {}).values()])
    return "\n".join(lines)


def undefined_footer(keys: tuple[str, ...], rows: list[dict[str, Any]]) -> list[str]:
    """One line per column that shows ``-`` somewhere: why the value is undefined there (the metric's own
    declaration, :attr:`~mot_bench.metrics.family.MetricKey.undefined`)."""
    from mot_bench.metrics.families import undefined_reason

    out = []
    for key in keys:
        if any(format_value(key, row.get(key)) == "-" for row in rows):
            reason = undefined_reason(key)
            out.append(f"- in {key}: {reason or 'undefined for that row'}")
    return out
