"""The leaderboard's tasks behind one interface, registered here and nowhere else.

A :class:`Task` is its name, the columns of its table (``keys``), the parser of its ``methods.json`` declarations
(:mod:`mot_bench.leaderboard.declarations`) and its runner, ``run(declaration, benchmark, folds, executor) ->
TaskResult``: one module per task (:mod:`.tracking` serves both tracking tasks, :mod:`.detection`, :mod:`.reid`,
:mod:`.ood`), imported only when a board is updated or checked, so showing a board loads none of them. A new task is
its module plus one entry in :data:`TASKS`; :mod:`mot_bench.leaderboard.board` holds no task's logic.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from importlib import import_module
from typing import Any, Callable

from mot_bench.leaderboard import declarations as D
from mot_bench.metrics.families import display_keys


@dataclass
class TaskResult:
    """What a task's runner returns for one method: per-fold metric dicts and the effective configuration, plus what
    made the numbers besides the configuration (``provenance``: code and model digests, :mod:`mot_bench.provenance`;
    ``--check`` names the parts that moved when a number does) and its speed where it has one (machine-dependent,
    never checked)."""

    folds: dict[str, dict[str, Any]]
    config: dict[str, Any]
    provenance: dict[str, Any] = field(default_factory=dict)
    speed: dict[str, Any] | None = None


@dataclass(frozen=True)
class Task:
    name: str
    keys: tuple[str, ...]
    parse: D.Parser
    runner: str  # "module:function", imported on first run
    heading: Callable[[dict[str, Any]], list[str]] = lambda data: []  # lines above the table (from its rows)

    def run(self, declaration: D.Declaration, benchmark: str, folds: str, executor: Any) -> TaskResult:
        module, _, name = self.runner.partition(":")
        return getattr(import_module(module), name)(declaration, benchmark, folds, executor)


def _detectors_line(data: dict[str, Any]) -> list[str]:
    """Which detector made the boxes: the tracking-learned rows are read against each other by it."""
    names = sorted({str(r.get("config", {}).get("detector")) for r in data["rows"]})
    return [f"Tracked on the boxes of: {', '.join(f'`{n}`' for n in names)} (each row's `config.detector`).", ""]


TRACKING_KEYS = display_keys("leaderboard")

TASKS: dict[str, Task] = {t.name: t for t in (
    Task("tracking", TRACKING_KEYS, D.parse_tracking, "mot_bench.leaderboard.tasks.tracking:run"),
    Task("tracking-learned", TRACKING_KEYS, D.parse_tracking, "mot_bench.leaderboard.tasks.tracking:run",
         heading=_detectors_line),  # the same trackers on a learned detector's boxes
    Task("detection", ("AP", "AP_small", "AP_medium", "AP_large", "AP_occluded", "AP_visible"), D.parse_detection,
         "mot_bench.leaderboard.tasks.detection:run"),
    Task("reid", ("mAP", "Rank-1", "Rank-20", "MeanDirection"), D.parse_reid, "mot_bench.leaderboard.tasks.reid:run"),
    Task("ood", ("AUC-PR", "AUROC", "AUPR-OUT", "FPR95"), D.parse_ood, "mot_bench.leaderboard.tasks.ood:run"),
)}
