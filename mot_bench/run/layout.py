"""A run folder's layout, defined once: :mod:`.execute` writes it, :mod:`mot_bench.report` reads it through this.

    DIR/config.json                 what determines the numbers (``run``) and what made them (``provenance``),
                                    code and library versions, the command
    DIR/[foldK/]<seq>.txt           MOTChallenge result file per played cell (foldK/ only for protocol datasets)
    DIR/[foldK/]<seq>.overlay.mp4   the tracks drawn on the video, for a sequence without ground truth
    DIR/cells/[foldK__]<seq>.json   per-cell status, failure reason, metrics, speed and key (provenance)
    DIR/metrics.json                per-sequence, per-fold combined, and mean/std over folds; speed; provenance
"""
from __future__ import annotations

from pathlib import Path

from mot_bench.protocol import Cell

CONFIG = "config.json"
METRICS = "metrics.json"
CELLS = "cells"


def result_path(output: Path, cell: Cell) -> Path:
    return output / (f"fold{cell.fold}" if cell.fold is not None else "") / f"{cell.sequence}.txt"


def overlay_path(output: Path, cell: Cell) -> Path:
    """The overlay video of a cell played on a sequence without ground truth (what there is to look at)."""
    return result_path(output, cell).with_suffix(".overlay.mp4")


def cell_path(output: Path, cell: Cell) -> Path:
    stem = cell.sequence if cell.fold is None else f"fold{cell.fold}__{cell.sequence}"
    return output / CELLS / f"{stem}.json"


def cell_records(output: Path) -> list[Path]:
    """Every per-cell JSON of a run folder, in name order."""
    folder = output / CELLS
    return sorted(folder.glob("*.json")) if folder.is_dir() else []
