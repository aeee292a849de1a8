"""Running a tracker over a dataset: the public face of ``mot-bench run`` for scripts.

    from mot_bench.run import RunRequest, execute_run, format_run_table

    outcome = execute_run(RunRequest(tracker="sort", dataset="synthetic:tiny", output="runs/sort"))
    print(format_run_table(outcome))

Modules, in the order a run goes through them: :mod:`.spec` resolves a request once into a plan (plug-ins with typed
parameters, cells, output folder; :class:`RunSpec` is what determines a cell's numbers), :mod:`.models` checks the
plan's models against the data, :mod:`.provenance` keys each cell by what made it, :mod:`.sequence` plays one cell
(:func:`run_cell`), :mod:`.execute` runs the plan's cells (resume, executor, files; :mod:`.layout` names them),
:mod:`.aggregate` combines them and :mod:`.table` prints them; :mod:`.keys` are the displayed metric keys.
Splits, folds and cells are chosen by :mod:`mot_bench.protocol`; where cells run by :mod:`mot_bench.parallel`.

Names are imported lazily, so ``import mot_bench.run`` loads nothing of a run until one is asked for.
"""
from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {
    "RunRequest": "spec",
    "RunPlan": "spec",
    "RunSpec": "spec",
    "plan_run": "spec",
    "is_fold_aware": "spec",
    "CellResult": "sequence",
    "TrackerAgent": "sequence",
    "TrackerTimeout": "sequence",
    "run_cell": "sequence",
    "time_budget": "sequence",
    "RunOutcome": "execute",
    "execute_plan": "execute",
    "execute_run": "execute",
    "run_cells": "execute",
    "aggregate": "aggregate",
    "format_run_table": "table",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mot_bench.run' has no attribute {name!r}")
    return getattr(import_module(f"mot_bench.run.{module}"), name)
