"""The regression leaderboard: rows produced by the project's own runs, re-checked in CI.

:mod:`.board` holds the board itself (files, ``update``, ``check``, rendering), :mod:`.declarations` the typed
``methods.json`` declarations, :mod:`.tasks` the tasks behind one interface (one module each).
"""
from __future__ import annotations

from mot_bench.leaderboard.board import (
    BOARD_FORMAT, PACKAGED_BOARD, Methods, all_boards, board_file, check, in_checkout, json_rows, load_methods,
    load_rows, readme_for, render_markdown, render_terminal, resolve_board, stale_tables, table_rows, update,
    update_readme,
)
from mot_bench.leaderboard.tasks import TASKS, Task, TaskResult

__all__ = ["BOARD_FORMAT", "PACKAGED_BOARD", "TASKS", "Methods", "Task", "TaskResult", "all_boards", "board_file",
           "check", "in_checkout", "json_rows", "load_methods", "load_rows", "readme_for", "render_markdown",
           "render_terminal", "resolve_board", "stale_tables", "table_rows", "update", "update_readme"]
