"""The parallel layer on the heaviest command: ``leaderboard --update`` of the tracking task, at 1 and 2 local workers
and at 2 Ray workers (a local Ray started for the update, its start-up included), in one run.

The board is the committed board's tracking declarations of the trackers that need no trained model (IOU, V-IOU,
SORT, ByteTrack: the same code path as every row, without the minutes of the vMF encoder per fold) over all ten
folds of the embedded benchmark; the three updates must write the same rows. Ratios: ``speedup_2_over_1`` (the
issue's target >= 1.8) and ``ray_over_pool`` at 2 workers (target <= 1.10, i.e. Ray's overhead <= 10 %).
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from mot_bench.leaderboard import PACKAGED_BOARD, load_rows, update
from mot_bench.leaderboard.board import board_file
from mot_bench.parallel import Executor

PLAIN = ("IOU", "V-IOU", "SORT", "ByteTrack")


def _board(root: Path) -> Path:
    methods = json.loads((PACKAGED_BOARD / "methods.json").read_text())
    tracking = [m for m in methods["tasks"]["tracking"] if m["method"] in PLAIN]
    root.mkdir(parents=True)
    (root / "methods.json").write_text(json.dumps({"benchmark": methods["benchmark"], "tasks": {"tracking": tracking}}))
    return root


def _timed(board: Path, executor: Executor) -> tuple[float, list[dict]]:
    t0 = time.perf_counter()
    update(board, "tracking", executor, log=lambda line: None)
    seconds = time.perf_counter() - t0
    rows = load_rows(board_file(board, "synthetic", "pdestre-v1", "tracking"))["rows"]
    return seconds, [{k: r[k] for k in ("method", "metrics", "folds")} for r in rows]


def test_leaderboard_update_on_workers_and_ray(benchmark, tmp_path):
    pytest.importorskip("ray")
    timings, rows = {}, {}
    from mot_bench.parallel import release_ray

    for name, executor in (("one", Executor("local", 1)), ("two", Executor("local", 2)), ("ray", Executor("ray", 2))):
        timings[name], rows[name] = _timed(_board(tmp_path / name), executor)
    release_ray()  # as the command does when it ends (its Ray's start-up is in the "ray" timing)
    assert rows["two"] == rows["one"] and rows["ray"] == rows["one"]  # the same rows whatever ran them
    benchmark.extra_info.update(
        seconds_one_worker=timings["one"], seconds_two_workers=timings["two"], seconds_ray_two=timings["ray"],
        speedup_2_over_1=timings["one"] / timings["two"], ray_over_pool=timings["ray"] / timings["two"],
        methods=len(rows["one"]), load_average_1min=os.getloadavg()[0])
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)
