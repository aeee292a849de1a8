"""A whole ``mot-bench run`` of each bundled tracker on the embedded benchmark, its metric share, and ``--workers``.

Run: ``python -m pytest benchmarks/bench_run.py``. Each case is the command a user types, in a fresh process
(start-up, dataset load, every cell, result files), on fold 0 of ``synthetic`` (six test videos; the cache is
built first, outside the timing). Ratios measured in the same run:

- ``metrics_share`` - seconds to score the run's result files (:func:`~mot_bench.metrics.evaluate_sequence`
  per video, what the environment does once at the end of an episode) over the run's wall time, the best of
  each over ``ROUNDS`` repetitions;
- ``workers_speedup`` - the same run with ``--workers 1`` over ``--workers 2`` (V-IOU: it decodes / renders
  frames, so cells dominate the run), numbers asserted equal.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mot_bench.data.mot import read_mot_results
from mot_bench.data.specs import load_dataset
from mot_bench.metrics import evaluate_sequence

TRACKERS = ("iou", "viou", "sort", "bytetrack", "vmf")
# runs of a few seconds are repeated and the best of each side kept (one timing of a 0.3 s scoring on a shared
# machine moved the share by half); V-IOU's and vMF's minute-long runs once
ROUNDS = {"iou": 3, "sort": 3, "bytetrack": 3}
WORKERS_TRACKER = "viou"


# cached bytecode, as a user has it (see benchmarks/bench_cli.py): where PYTHONDONTWRITEBYTECODE is set, every run
# would compile the project's sources again and the scoring's share of the run would look smaller than it is
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    data = load_dataset("synthetic")  # builds the cache once, outside every timing
    for tracker in ("iou", "sort", "bytetrack"):  # and the bytecode of the modules a run imports
        subprocess.run([sys.executable, "-m", "mot_bench", "run", "--tracker", tracker, "--dataset", "synthetic:tiny",
                        "--output", str(tmp_path_factory.mktemp("warm") / tracker), "--quiet"], check=True,
                       capture_output=True, env=ENV)
    return data


def run_command(tracker: str, out: Path, workers: int = 1) -> float:
    """Wall seconds of ``mot-bench run --tracker TRACKER --output OUT`` in a fresh interpreter."""
    cmd = [sys.executable, "-m", "mot_bench", "run", "--tracker", tracker, "--output", str(out), "--json",
           "--workers", str(workers)]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=ENV)
    seconds = time.perf_counter() - start
    assert proc.returncode == 0, proc.stderr[-2000:]
    return seconds


def scoring_seconds(dataset, out: Path) -> float:
    """Seconds to score every result file of a finished run against its GT."""
    work = [(dataset[p.stem].gt, read_mot_results(p)) for p in sorted((out / "fold0").glob("*.txt"))]
    assert work, f"no result files in {out / 'fold0'}"
    evaluate_sequence(*work[0])  # once untimed: the first call of a process also loads the scoring modules
    start = time.perf_counter()
    for gt, tracks in work:
        evaluate_sequence(gt, tracks)
    return time.perf_counter() - start


@pytest.mark.parametrize("tracker", TRACKERS)
def test_whole_run(benchmark, dataset, tmp_path, tracker: str) -> None:
    """The share is the best scoring time over the best run time, each side repeated ``ROUNDS`` times alike."""
    out = tmp_path / tracker
    rounds = ROUNDS.get(tracker, 1)
    seconds = min([benchmark.pedantic(run_command, args=(tracker, out), rounds=1, iterations=1)]
                  + [run_command(tracker, tmp_path / f"{tracker}-{k}") for k in range(1, rounds)])  # fresh folders
    metrics = min(scoring_seconds(dataset, out) for _ in range(rounds))
    benchmark.extra_info.update(run_s=seconds, metrics_s=metrics, metrics_share=metrics / seconds, rounds=rounds)


def test_workers_speedup(benchmark, dataset, tmp_path) -> None:
    sequential = run_command(WORKERS_TRACKER, tmp_path / "w1", workers=1)
    parallel = benchmark.pedantic(run_command, args=(WORKERS_TRACKER, tmp_path / "w2", 2), rounds=1, iterations=1)
    one = json.loads((tmp_path / "w1" / "metrics.json").read_text())
    two = json.loads((tmp_path / "w2" / "metrics.json").read_text())
    assert one["sequences"] == two["sequences"]  # same numbers, whatever the pool did
    benchmark.extra_info.update(tracker=WORKERS_TRACKER, sequential_s=sequential, parallel_s=parallel,
                                workers_speedup=sequential / parallel)
