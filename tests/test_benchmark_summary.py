"""``benchmarks/summarize.py``: BENCHMARKS.md's target verdicts come from the run's own ratios."""
from __future__ import annotations

import importlib.util
from paths import REPO

SUMMARIZE = REPO / "benchmarks" / "summarize.py"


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
        _bench("benchmarks/bench_trackers.py::test_iou_versus_reference[base]", speedup=1.0,
               detections_per_frame=5.48),
        _bench("benchmarks/bench_trackers.py::test_iou_versus_reference[dense40]", speedup=9.0),
        _bench("benchmarks/bench_trackers.py::test_sort_versus_reference[base]", speedup=3.5),
        _bench("benchmarks/bench_trackers.py::test_sort_versus_reference[dense40]", speedup=4.0),
        _bench("benchmarks/bench_vmf_threads.py::test_vmf_default_threads[loaded]", default_over_best=1.1),
        _bench("benchmarks/bench_cli.py::test_cli_startup", version_over_import_numpy=0.4),
        _bench("benchmarks/bench_cli.py::test_eval_whole_process", trackeval_over_mot_bench_eval=0.95,
               motmetrics_over_mot_bench_eval=1.4),
        _bench("benchmarks/bench_cli.py::test_run_whole_process", run_over_bare_loop=1.9),
        _bench("benchmarks/bench_run.py::test_workers_speedup", workers_speedup=1.8),
        _bench("benchmarks/bench_scaling.py::test_vmf_realtime[5-2]", fps=100.0),
        _bench("benchmarks/bench_scaling.py::test_vmf_realtime[80-2]", fps=100.0 / 256),
    ]}
    rows = {line.split(" | ")[0].lstrip("| "): line for line in summarize.targets(data) if line.startswith("| ")}
    assert rows["env overhead, IOU on PETS09-S2L1 (env time / direct loop)"].endswith("| met |")
    iou = rows["IOU speed-up over bochinski/iou-tracker's `track_iou`, identical output (per frame: detections)"]
    assert "base (5.5) 1, dense40 9" in iou and "not met: below ~10 detections" in iou  # one case misses
    assert rows["SORT speed-up over abewley/sort's `Sort.update`, same tracks, MOT15 density"].endswith("| met |")
    assert "4 | not met" in rows["SORT speed-up over abewley/sort, 40 people"]
    assert "not measured" in rows["ByteTrack speed-up over ifzhang/ByteTrack, 40 people"]
    assert rows["vMF default threads: time / best fixed count's, beside a CPU hog"].endswith("| met |")
    assert rows['`mot-bench --version` / `python -c "import numpy"` (whole processes)'].endswith("| met |")
    assert rows["`mot-bench run` with --workers 2 over --workers 1 (V-IOU, 6 videos)"].endswith("| met |")
    whole_eval = rows["`mot-bench eval` of one PETS09-S2L1 file: reference pipeline's time / mot-bench's (whole processes)"]
    assert "trackeval 0.95, motmetrics 1.4 | not met: the eval path's imports" in whole_eval
    assert rows["`mot-bench run --tracker iou` on PETS09-S2L1 / the bare IOU loop script (whole processes)"].endswith(
        "| 1.9 | met |")
    assert "not measured in this run" in rows["metric computation / whole `mot-bench run` (synthetic fold 0)"]
    in_process = next(line for label, line in rows.items() if label.startswith("in-process scoring"))
    assert "not measured in this run" in in_process
    people = rows["growth exponent in people per frame, 5 -> 80"]
    assert "vmf 2" in people and people.endswith("| met |")  # 256x the cost for 16x the people: exactly quadratic
    text = summarize.summarize(data)
    assert text.index("## Targets") < text.index("## Every benchmark")


def test_the_detector_and_tracktor_rows_are_ratios_of_this_runs_own_means():
    summarize = _module()

    def timed(fullname: str, mean: float, **extra) -> dict:
        return {"fullname": fullname, "extra_info": extra, "stats": {"mean": mean, "median": mean, "rounds": 3}}

    data = {"benchmarks": [
        timed("benchmarks/bench_detector.py::test_detector_fps_640x360[1]", 0.1, fps=10.0),
        timed("benchmarks/bench_detector.py::test_detector_fps_640x360[2]", 0.08, fps=12.5),
        timed("benchmarks/bench_detector.py::test_training_step_batch16_256x384[fp32]", 0.9),
        timed("benchmarks/bench_detector.py::test_training_step_batch16_256x384[bf16]", 0.3),
        timed("benchmarks/bench_detector.py::test_network_only_pytorch_against_onnxruntime_1_thread[pytorch]", 0.02),
        timed("benchmarks/bench_detector.py::test_network_only_pytorch_against_onnxruntime_1_thread[onnxruntime]",
              0.04),
        timed("benchmarks/bench_tracktor.py::test_tracktor_fps_20_people[none-2]", 1.0, fps=8.0),
    ]}
    rows = {line.split(" | ")[0].lstrip("| "): line for line in summarize.targets(data) if line.startswith("| ")}
    detector = rows["learned detector (`centernet`) frames per second, whole 640x360 frames"]
    assert "| 2 threads 12.5 (for reference: 1 thread 10) | not met:" in detector
    assert "| 3 | - |" in rows["detector training step, float32 time / bfloat16 autocast time (batch 16, 1 thread)"]
    assert "| 0.5 | - |" in rows["detector network, PyTorch time / ONNX Runtime time (one 640x360 frame, 1 thread)"]
    tracktor = rows["Tracktor frames per second at ~20 people per frame, learned detector included"]
    assert "none set (reported) | plain, 2 threads 8 |" in tracktor and "vMF" not in tracktor  # only what was run


def test_a_file_rerun_alone_replaces_its_rows_and_the_header_says_so():
    summarize = _module()
    whole = {"datetime": "2026-12-22T00:49:00", "benchmarks": [
        _bench("benchmarks/bench_cli.py::test_cli_startup", version_over_import_numpy=0.4),
        _bench("benchmarks/bench_detector.py::test_detector_fps_640x360[2]", fps=4.0)]}
    alone = {"datetime": "2026-12-22T01:05:00", "benchmarks": [
        _bench("benchmarks/bench_detector.py::test_detector_fps_640x360[2]", fps=20.0)]}
    merged = summarize.merge([whole, alone])
    assert [b["fullname"] for b in merged["benchmarks"]] == [b["fullname"] for b in whole["benchmarks"]]
    assert merged["benchmarks"][1]["extra_info"]["fps"] == 20.0 and whole["benchmarks"][1]["extra_info"]["fps"] == 4.0
    text = summarize.summarize(merged)
    assert "The rows of `bench_detector.py` (1) were re-measured alone in another run (2026-12-22 01:05 UTC)" in text
    assert "2 threads 20 |" in text


def test_a_ratio_is_never_taken_across_two_runs():
    summarize = _module()
    step = "benchmarks/bench_detector.py::test_training_step_batch16_256x384"
    whole = {"benchmarks": [_bench(f"{step}[fp32]"), _bench(f"{step}[bf16]")]}
    only_bf16 = {"benchmarks": [{**_bench(f"{step}[bf16]"), "stats": {"mean": 5.0, "median": 5.0, "rounds": 3}}]}
    rows = {line.split(" | ")[0].lstrip("| "): line for line in summarize.targets(summarize.merge([whole, only_bf16]))
            if line.startswith("| ")}
    assert "not measured in this run" in rows[
        "detector training step, float32 time / bfloat16 autocast time (batch 16, 1 thread)"]
    both = summarize.merge([whole, {"benchmarks": whole["benchmarks"]}])
    assert "| 1 | - |" in [line for line in summarize.targets(both) if "float32 time" in line][0]


def test_an_unreadable_results_file_is_one_line_and_writes_nothing(tmp_path, capsys):
    summarize = _module()
    out = tmp_path / "BENCHMARKS.md"
    assert summarize.main(["summarize.py", str(tmp_path / "missing.json"), str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "missing.json" in err and not out.exists()
