"""``benchmarks/summarize.py``: BENCHMARKS.md's target verdicts come from the run's own ratios."""
from __future__ import annotations

import importlib.util
from pathlib import Path

SUMMARIZE = Path(__file__).resolve().parents[1] / "benchmarks" / "summarize.py"


def _module():
    spec = importlib.util.spec_from_file_location("bench_summarize", SUMMARIZE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _bench(fullname: str, **extra) -> dict:
    return {"fullname": fullname, "extra_info": extra, "stats": {"mean": 0.01, "median": 0.01, "rounds": 3}}


def test_targets_read_the_ratios_and_say_why_when_missed():
    summarize = _module()
    data = {"benchmarks": [
        _bench("benchmarks/bench_env.py::test_env_overhead_iou", env_over_direct=1.02),
        _bench("benchmarks/bench_trackers.py::test_iou_versus_reference[base]", speedup=1.0),
        _bench("benchmarks/bench_trackers.py::test_iou_versus_reference[dense40]", speedup=9.0),
        _bench("benchmarks/bench_run.py::test_workers_speedup", workers_speedup=1.8),
        _bench("benchmarks/bench_scaling.py::test_vmf_realtime[5-2]", fps=100.0),
        _bench("benchmarks/bench_scaling.py::test_vmf_realtime[80-2]", fps=100.0 / 256),
    ]}
    rows = {line.split(" | ")[0].lstrip("| "): line for line in summarize.targets(data) if line.startswith("| ")}
    assert rows["env overhead, IOU on PETS09-S2L1 (env time / direct loop)"].endswith("| met |")
    iou = rows["IOU speed-up over the plain-Python reference, identical output"]
    assert "base 1, dense40 9" in iou and "not met: at PETS09-S2L1's density" in iou  # one case misses: not met
    assert rows["`mot-bench run` with --workers 2 over --workers 1 (V-IOU, 6 videos)"].endswith("| met |")
    assert "not measured in this run" in rows["metric computation / whole `mot-bench run` (synthetic fold 0)"]
    people = rows["growth exponent in people per frame, 5 -> 80"]
    assert "vmf 2" in people and people.endswith("| met |")  # 256x the cost for 16x the people: exactly quadratic
    text = summarize.summarize(data)
    assert text.index("## Targets") < text.index("## Every benchmark")
