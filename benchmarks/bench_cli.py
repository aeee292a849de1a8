"""Whole processes, from spawn to exit, each against its baseline timed in the same run (issue #20, goal 2).

- ``test_cli_startup``: ``mot-bench --version`` and ``--help`` against ``python -c "import numpy"`` (target: the
  version at most 1.5x the bare numpy import);
- ``test_eval_whole_process``: ``mot-bench eval`` of one PETS09-S2L1 result file (the devkit's CEM result)
  against the two reference evaluators' own pipelines on the same file, as ``benchmarks/reference_eval.py`` runs
  them: TrackEval 1.3.0 as its ``run_mot_challenge.py`` does, py-motmetrics 1.4 as its ``eval_motchallenge`` app
  does (target: mot-bench faster than both, i.e. each ``reference / mot-bench`` ratio above 1);
- ``test_run_whole_process``: ``mot-bench run --tracker iou`` on PETS09-S2L1 (environment, result file, scoring,
  config and metrics files) against ``benchmarks/reference_iou_loop.py`` (det.txt loaded, the IOU tracker's loop,
  the result file written; the two result files are checked identical first) (target: the run at most 2x).

Which modules each command imports is tested deterministically in tests/test_lazy_imports.py; here only time.
The commands of a comparison alternate within one loop and each side's minimum over the rounds is kept, so that
load from other jobs on the machine (a shared machine is the normal case) hits both sides alike and the ratio
compares the least-disturbed run of each. Two times per process: its CPU time (user + system of the child, as
the trackers' speed-ups in bench_trackers.py), which the ratios ``*_over_*`` use because it stays put when other
jobs take the cores, and its wall time from spawn to exit (ratios ``*_over_*_wall``), which is what a user waits
on an idle machine. Both are in each benchmark's ``extra_info``.

Every process runs with Python's bytecode cache on (``PYTHONDONTWRITEBYTECODE`` removed from its environment, as on
a user's machine, where an installed package is imported from cached bytecode): where the variable is set, every
process would compile the project's sources again, which costs the side that imports more of them (mot-bench's
commands, not numpy or the reference scripts) ~0.1 s per process, a cost no user pays twice.
"""
from __future__ import annotations

import importlib.util
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import pytest

RUNS = 7
HERE = Path(__file__).resolve().parent
SEQ = "PETS09-S2L1"
CLI = shutil.which("mot-bench")
MOT_BENCH = [CLI] if CLI else [sys.executable, "-m", "mot_bench"]


def _seconds(cmd: list[str]) -> float:
    return _cpu_and_wall(cmd)[1]


ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}  # cached bytecode, as a user has it


def _cpu_and_wall(cmd: list[str]) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of one process run to its end (its own children included)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def best_of(commands: dict[str, Callable[[int], list[str]]], runs: int = RUNS) -> dict[str, tuple[float, float]]:
    """Each command's least CPU time and least wall time over ``runs`` rounds, the commands alternating within
    every round (``commands`` maps a name to a function of the round number giving the command line)."""
    best = {k: (float("inf"), float("inf")) for k in commands}
    for k in range(runs):
        for key, cmd in commands.items():
            cpu, wall = _cpu_and_wall(cmd(k))
            best[key] = (min(best[key][0], cpu), min(best[key][1], wall))
    return best


def ratios(best: dict[str, tuple[float, float]], pairs: dict[str, tuple[str, str]]) -> dict[str, float]:
    """Every time (``NAME_cpu_s``, ``NAME_s``) and each named ratio ``a / b`` of CPU times and of wall times."""
    out: dict[str, float] = {}
    for key, (cpu, wall) in best.items():
        out[f"{key}_cpu_s"], out[f"{key}_s"] = cpu, wall
    for name, (a, b) in pairs.items():
        if a in best and b in best:
            out[name] = best[a][0] / best[b][0]
            out[f"{name}_wall"] = best[a][1] / best[b][1]
    return out


def startup_times() -> dict[str, float]:
    best = best_of({"import_numpy": lambda _: [sys.executable, "-c", "import numpy"],
                    "version": lambda _: [*MOT_BENCH, "--version"],
                    "help": lambda _: [*MOT_BENCH, "--help"]})
    return ratios(best, {"version_over_import_numpy": ("version", "import_numpy"),
                         "help_over_import_numpy": ("help", "import_numpy")})


def test_cli_startup(benchmark) -> None:
    result = startup_times()
    benchmark.extra_info.update(result)
    if CLI is None:
        pytest.skip("mot-bench is not on PATH")
    benchmark.pedantic(_seconds, args=([CLI, "--version"],), rounds=3, iterations=1)


def eval_layout(mot15_root: Path, tmp: Path) -> dict[str, Path]:
    """The one result file in each evaluator's folder layout (GT read in place through a symlinked folder)."""
    seq_dir = mot15_root / SEQ
    result = seq_dir / "results" / "cem.txt"
    if not result.is_file():
        pytest.skip(f"{result} is not available")
    gt_root = tmp / "gt"
    gt_root.mkdir()
    (gt_root / SEQ).symlink_to(seq_dir, target_is_directory=True)
    trackers = tmp / "trackers"
    (trackers / "cem" / "data").mkdir(parents=True)
    shutil.copyfile(result, trackers / "cem" / "data" / f"{SEQ}.txt")
    results = tmp / "results"
    results.mkdir()
    shutil.copyfile(result, results / f"{SEQ}.txt")
    return {"gt_root": gt_root, "gt": seq_dir / "gt" / "gt.txt", "result": result, "trackers": trackers,
            "results": results}


def eval_times(paths: dict[str, Path]) -> dict[str, float]:
    reference = [sys.executable, str(HERE / "reference_eval.py")]
    commands = {"mot_bench": lambda _: [*MOT_BENCH, "eval", "--gt", str(paths["gt"]), "--results", str(paths["result"])],
                "motmetrics": lambda _: [*reference, "motmetrics", str(paths["gt_root"]), str(paths["results"])]}
    if importlib.util.find_spec("trackeval") is not None:
        commands["trackeval"] = lambda _: [*reference, "trackeval", str(paths["gt_root"]), str(paths["trackers"]),
                                           "cem", SEQ]
    return ratios(best_of(commands), {f"{ref}_over_mot_bench_eval": (ref, "mot_bench")
                                      for ref in ("motmetrics", "trackeval")})


def test_eval_whole_process(benchmark, mot15_root, tmp_path) -> None:
    paths = eval_layout(mot15_root, tmp_path)
    result = eval_times(paths)
    benchmark.extra_info.update(result)
    if "trackeval_s" not in result:
        benchmark.extra_info["note"] = "TrackEval is not installed: pip install --no-deps trackeval==1.3.0"
    benchmark.pedantic(_seconds, args=([*MOT_BENCH, "eval", "--gt", str(paths["gt"]), "--results",
                                        str(paths["result"])],), rounds=3, iterations=1)


def _rows(path: Path) -> list[tuple[float, ...]]:
    return [tuple(float(v) for v in line.split(",")[:6]) for line in path.read_text().splitlines()]


def run_times(mot15_root: Path, tmp: Path) -> dict[str, float]:
    seq_dir = mot15_root / SEQ
    if not (seq_dir / "det" / "det.txt").is_file():
        pytest.skip(f"{seq_dir / 'det' / 'det.txt'} is not available")
    bare = [sys.executable, str(HERE / "reference_iou_loop.py"), str(seq_dir)]

    def run(k: int) -> list[str]:  # a fresh output folder every time: a finished run's cells would be reused
        return [*MOT_BENCH, "run", "--tracker", "iou", "--dataset", f"mot:{seq_dir}", "--quiet",
                "--output", str(tmp / f"run{k}")]

    _seconds(run(-1))  # the same tracks from both sides, or the comparison means nothing
    _seconds([*bare, str(tmp / "bare.txt")])
    ours, theirs = (_rows(path) for path in (tmp / "run-1" / f"{SEQ}.txt", tmp / "bare.txt"))
    assert ours == theirs, "the bare loop's tracks differ from mot-bench run's"
    best = best_of({"run": run, "bare_loop": lambda k: [*bare, str(tmp / f"bare{k}.txt")]})
    return ratios(best, {"run_over_bare_loop": ("run", "bare_loop")})


def test_run_whole_process(benchmark, mot15_root, tmp_path) -> None:
    benchmark.extra_info.update(run_times(mot15_root, tmp_path))
    out = tmp_path / "timed"
    benchmark.pedantic(_seconds, args=([*MOT_BENCH, "run", "--tracker", "iou", "--dataset", f"mot:{mot15_root / SEQ}",
                                        "--quiet", "--output", str(out)],), rounds=1, iterations=1)


if __name__ == "__main__":
    print(startup_times())
