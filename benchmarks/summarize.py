"""Turn a pytest-benchmark JSON file into BENCHMARKS.md: timings plus the in-run ratios each benchmark records.

    python -m pytest benchmarks --benchmark-json=benchmarks/results.json
    python benchmarks/summarize.py benchmarks/results.json BENCHMARKS.md

A file re-measured alone on a quieter machine (``python -m pytest benchmarks/bench_detector.py
--benchmark-json=detector.json``) can follow the whole run: ``summarize.py results.json detector.json BENCHMARKS.md``
takes each benchmark from the last file that has it, and the header says which rows came from where. A ratio is
only ever computed within one file's run.

Ratios (``*_over_*``, ``speedup``, ``*ratio*``) compare two things measured in the same run on the same
machine, which is what survives a noisy shared machine; absolute times are given for orientation only.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

RATIO_HINTS = ("ratio", "speedup", "_over_", "per_second", "fps", "share", "exponent")

# Why a target can be missed on this machine, as measured (shown beside a target that is not met).
GAP_NOTES = {
    "env": "the environment checks every action a tracker sends (integer ids in range, no duplicates, finite boxes "
           "inside the frame's allowed range, revisions), converts the tracker's update into that action and builds "
           "the observation and info dicts: ~15 us per frame (65 us before this was tuned), against a direct loop "
           "of ~100 us per frame at PETS09 density (IOU ~25 us, scoring ~70 us) that checks nothing; the faster "
           "scoring gets, the larger that fixed cost's share (with version 1's scoring the ratio was 1.03)",
    "iou": "below ~10 detections per frame the reference's whole frame costs 10-35 us (a few dozen IoU calls of "
           "~1 us); ours is plain Python there too (iou_matrix's arithmetic written out, no numpy in the greedy "
           "pick), but an online tracker also pays a fixed ~3-5 us per frame that the offline reference does not: "
           "checking the input array, building the (N, 5) output array and its revisions",
    "sort": "the Kalman correction (a batched 4x4 solve and stacked 7x7 products, kept in matrix form so that "
            "the output stays bit-identical) is most of our time at every density",
    "bytetrack": "the batched Kalman correction (a 4x4 solve and stacked 8x8 products, kept in matrix form so "
                 "that the output stays bit-identical), stacking the per-track states for it, and the reference's "
                 "tracked/lost/removed list bookkeeping (kept: the output depends on it) are most of our time",
    "vmf_threads": "the default re-measures the free cores only at each sequence's first embedding and every 10 s",
    "parallel": "the update's sequential parts: the dataset load, planning each method's run and scoring what "
                "comes back, and each pool's start-up",
    "ray": "Ray's own start-up (a few seconds) and its task dispatch, against a forked pool that inherits the loaded "
           "dataset",
    "detect_threads": "frames at once overlap their network passes only: each frame's decoding (peaks, NMS) holds "
                      "Python's GIL, and the adaptive count measures the free cores over a 0.1 s pause, so a "
                      "burst of other work then keeps it at one thread for the next 10 s",
    "working_ap": "higher, not lower: the 4K frames are 640x360 ones upscaled, compressed and averaged back down "
                  "(INTER_AREA over 6x6 pixels), which smooths away the renderer's sensor noise and the 640x360 "
                  "codec's artefacts; this detector scores resampled frames higher (every resampled working size "
                  "on fold 0's validation split: docs/working-resolution-validation.md)",
    "working_fps": "the resize of a 3840x2160 frame (INTER_AREA, ~10 ms) is inside the detector's time",
    "cli": "start-up imports beyond numpy",
    "eval": "the eval path's imports beyond numpy (~0.05 s) and its scoring of the file",
    "in_process": "TrackEval's pipeline is faster here",
    "run_process": "the run imports Gymnasium for its environment (~0.06 s), reads the installed entry points to find "
                   "its plug-ins (~0.04 s), checks every action and scores its result (CLEAR, identity and HOTA, "
                   "~0.1 s on PETS09-S2L1); the bare loop does none of these, and its whole process is ~0.35 s of CPU",
    "vmf": "the per-frame cost is the CNN embedding of every detection (conv2d, ~95% of the tracker's time)",
    "metrics": "scoring a result (preprocessing, CLEAR, identity and HOTA) costs ~0.12 ms per frame at the "
               "synthetic benchmark's density, against a whole run of about a millisecond per frame for IOU, SORT "
               "and ByteTrack (start-up and the dataset load included)",
    "frames": "cost per frame should not grow with sequence length",
    "people": "a growth exponent above 2 means worse than quadratic in people per frame",
    "detector": "the network's convolutions at stride 4 on the whole padded frame are nearly all of the time",
    "workers": "two workers on two cores also share the machine with start-up, the dataset load and result writing, "
               "which stay sequential",
}


def _fmt_seconds(s: float) -> str:
    return f"{s * 1e3:.2f} ms" if s < 1 else f"{s:.2f} s"


def _find(data: dict, fullname_end: str) -> dict | None:
    return next((b for b in data.get("benchmarks", []) if b["fullname"].endswith(fullname_end)), None)


def _extra(data: dict, fullname_end: str) -> dict:
    bench = _find(data, fullname_end)
    return {} if bench is None else bench.get("extra_info", {})


def _ratio(data: dict, numerator: str, denominator: str) -> float | None:
    """Mean time of one benchmark over another's, only when both come from the same run (see :func:`merge`)."""
    top, bottom = _find(data, numerator), _find(data, denominator)
    if top is None or bottom is None or top.get("run", 0) != bottom.get("run", 0) or not bottom["stats"]["mean"]:
        return None
    return float(top["stats"]["mean"]) / float(bottom["stats"]["mean"])


def _reported(label: str, values: list[tuple[str, float | None]]) -> str:
    """A measured rate the issues ask to report but set no goal for."""
    shown = ", ".join(f"{name} {v:.3g}" if name else f"{v:.3g}" for name, v in values if v is not None)
    shown = shown or "not measured in this run"
    return f"| {label} | none set (reported) | {shown} | - |"


def _density_label(data: dict, fullname_end: str, scene: str) -> str:
    per_frame = _extra(data, fullname_end).get("detections_per_frame")
    return f"{scene} ({per_frame:.1f})" if per_frame is not None else scene


def _target(label: str, values: list[tuple[str, float | None]], goal: str, ok, note: str,
            reference: list[tuple[str, float | None]] = ()) -> str:
    """One row; every value in ``values`` must pass ``ok``; ``reference`` values are shown, not judged."""
    shown = [(name, v) for name, v in values if v is not None]
    if not shown:
        return f"| {label} | {goal} | not measured in this run | - |"
    text = ", ".join(f"{name} {v:.3g}" if name else f"{v:.3g}" for name, v in shown)
    extra = [f"{name} {v:.3g}" for name, v in reference if v is not None]
    if extra:
        text += " (for reference: " + ", ".join(extra) + ")"
    met = all(ok(v) for _, v in shown)
    return f"| {label} | {goal} | {text} | {'met' if met else 'not met: ' + GAP_NOTES[note]} |"


def targets(data: dict) -> list[str]:
    """The issue's targets, each read from this run's in-run ratios and marked met or not (with why)."""
    env = _extra(data, "bench_env.py::test_env_overhead_iou").get("env_over_direct")
    iou = [(_density_label(data, f"test_iou_versus_reference[{scene}]", scene),
            _extra(data, f"test_iou_versus_reference[{scene}]").get("speedup"))
           for scene in ("walk4", "base", "walk10", "dense40", "walk90")]
    sort_base, sort_dense, byte_base, byte_dense = (
        [(_density_label(data, f"test_{t}_versus_reference[{scene}]", scene),
          _extra(data, f"test_{t}_versus_reference[{scene}]").get("speedup"))]
        for t in ("sort", "bytetrack") for scene in ("base", "dense40"))
    vmf_threads = [(cond, _extra(data, f"test_vmf_default_threads[{cond}]").get("default_over_best"))
                   for cond in ("loaded", "idle")]
    detect_threads = [(cond, _extra(data, f"test_detector_default_threads[{cond}]").get("default_over_best"))
                      for cond in ("loaded", "idle")]
    parallel = _extra(data, "bench_parallel.py::test_leaderboard_update_on_workers_and_ray")
    working = _extra(data, "bench_working_resolution.py::test_4k_construction_at_the_working_resolution")
    cli = _extra(data, "bench_cli.py::test_cli_startup").get("version_over_import_numpy")
    whole_eval = _extra(data, "bench_cli.py::test_eval_whole_process")
    evals = [(ref, whole_eval.get(f"{ref}_over_mot_bench_eval")) for ref in ("trackeval", "motmetrics")]
    in_process = _extra(data, "bench_metrics.py::test_in_process_eval_against_trackeval").get("trackeval_over_mot_bench")
    whole_run = _extra(data, "bench_cli.py::test_run_whole_process").get("run_over_bare_loop")
    vmf = [("20 people, 2 threads", _extra(data, "test_vmf_realtime[20-2]").get("fps"))]
    vmf_one = [("1 thread", _extra(data, "test_vmf_realtime[20-1]").get("fps"))]
    vmf5, vmf80 = (_extra(data, f"test_vmf_realtime[{n}-2]").get("fps") for n in (5, 80))
    trackers = ("iou", "viou", "sort", "bytetrack", "vmf")
    share = [(t, _extra(data, f"bench_run.py::test_whole_run[{t}]").get("metrics_share")) for t in trackers]
    frames = _extra(data, "test_frames_scaling_iou[800]").get("cost_per_frame_over_shortest")
    people = [(t, _extra(data, f"test_people_scaling[{t}-80]").get("growth_exponent")) for t in ("iou", "sort", "bytetrack")]
    if vmf5 and vmf80:
        people.append(("vmf", math.log(vmf5 / vmf80) / math.log(80 / 5)))
    workers = _extra(data, "bench_run.py::test_workers_speedup").get("workers_speedup")
    detector = [(f"{n} thread{'s' if n > 1 else ''}", _extra(data, f"test_detector_fps_640x360[{n}]").get("fps"))
                for n in (2, 1)]
    bf16 = _ratio(data, "test_training_step_batch16_256x384[fp32]", "test_training_step_batch16_256x384[bf16]")
    onnx = _ratio(data, "test_network_only_pytorch_against_onnxruntime_1_thread[pytorch]",
                  "test_network_only_pytorch_against_onnxruntime_1_thread[onnxruntime]")
    tracktor = [(f"{label}, {n} thread{'s' if n > 1 else ''}",
                 _extra(data, f"test_tracktor_fps_20_people[{encoder}-{n}]").get("fps"))
                for label, encoder, n in (("plain", "none", 2), ("vMF re-ID", "vmf", 2), ("plain", "none", 1))]
    return [
        "## Targets",
        "",
        "Each value is a ratio measured within this run (see the table below for where it comes from).",
        "",
        "| target | goal | measured | verdict |",
        "|---|---|---|---|",
        _target("env overhead, IOU on PETS09-S2L1 (env time / direct loop)", [("", env)], "< 1.05",
                lambda v: v < 1.05, "env"),
        _target("IOU speed-up over bochinski/iou-tracker's `track_iou`, identical output (per frame: detections)",
                iou, ">= 5 at every density from 3 to 80", lambda v: v >= 5, "iou"),
        _target("SORT speed-up over abewley/sort's `Sort.update`, same tracks, MOT15 density", sort_base, ">= 3",
                lambda v: v >= 3, "sort"),
        _target("SORT speed-up over abewley/sort, 40 people", sort_dense, ">= 5", lambda v: v >= 5, "sort"),
        _target("ByteTrack speed-up over ifzhang/ByteTrack's `BYTETracker.update`, same tracks, MOT15 density",
                byte_base, ">= 3", lambda v: v >= 3, "bytetrack"),
        _target("ByteTrack speed-up over ifzhang/ByteTrack, 40 people", byte_dense, ">= 5", lambda v: v >= 5,
                "bytetrack"),
        _target("vMF default threads: time / best fixed count's, beside a CPU hog", vmf_threads[:1], "<= 1.5",
                lambda v: v <= 1.5, "vmf_threads"),
        _target("vMF default threads: time / best fixed count's, nothing started beside it", vmf_threads[1:],
                "<= 1.2", lambda v: v <= 1.2, "vmf_threads"),
        _target("`leaderboard --update` of the tracking task (IOU, V-IOU, SORT, ByteTrack, 10 folds): 2 workers over 1",
                [("", parallel.get("speedup_2_over_1"))], ">= 1.8", lambda v: v >= 1.8, "parallel"),
        _target("the same on a local Ray of 2 CPUs (its start-up included) / a local pool of 2 workers",
                [("", parallel.get("ray_over_pool"))], "<= 1.10", lambda v: v <= 1.10, "ray"),
        _target("learned detector default (frames on the free cores): time / best fixed count's, beside a CPU hog",
                detect_threads[:1], "<= 1.5", lambda v: v <= 1.5, "detect_threads"),
        _target("learned detector default (frames on the free cores): time / best fixed count's, nothing started beside it",
                detect_threads[1:], "<= 1.2", lambda v: v <= 1.2, "detect_threads"),
        _target("learned detector on fold 0's test videos upscaled 6x to 3840x2160 (mp4v) at the working resolution: "
                "AP@0.5 minus the same videos' at 640x360", [("", working.get("ap_4k_minus_640"))], "within +-0.01",
                lambda v: abs(v) <= 0.01, "working_ap",
                reference=[("640x360 rendered", working.get("native_640_AP")), ("640x360 mp4v", working.get("mp4v_640_AP")),
                           ("4K", working.get("4k_auto_AP")), ("4K native", working.get("4k_native_AP"))]),
        _target("the same: the detector's own fps at 4K (the resize to 640x360 included) / at 640x360",
                [("", working.get("fps_4k_over_640"))], ">= 0.9", lambda v: v >= 0.9, "working_fps",
                reference=[("with decoding", working.get("fps_with_decoding_4k_over_640")),
                           ("peak MB 4K", working.get("4k_auto_peak_rss_mb")),
                           ("peak MB 640x360", working.get("native_640_peak_rss_mb"))]),
        _target("`mot-bench --version` / `python -c \"import numpy\"` (whole processes)", [("", cli)], "<= 1.5",
                lambda v: v <= 1.5, "cli"),
        _target("`mot-bench eval` of one PETS09-S2L1 file: reference pipeline's time / mot-bench's (whole processes)",
                evals, "> 1 (faster than each)", lambda v: v > 1, "eval"),
        _target("in-process scoring of one PETS09-S2L1 result (read, preprocess, CLEAR + identity + HOTA): "
                "TrackEval 1.3's time / mot-bench's", [("", in_process)], ">= 1", lambda v: v >= 1, "in_process"),
        _target("`mot-bench run --tracker iou` on PETS09-S2L1 / the bare IOU loop script (whole processes)",
                [("", whole_run)], "<= 2", lambda v: v <= 2, "run_process"),
        _target("vMF tracker frames per second, 2 cores, detection excluded", vmf, ">= 30 at 15-20 people",
                lambda v: v >= 30, "vmf", reference=vmf_one),
        _target("metric computation / whole `mot-bench run` (synthetic fold 0)", share, "< 0.10",
                lambda v: v < 0.10, "metrics"),
        _target("IOU cost per frame, 800 over 200 frames", [("", frames)], "~1 (linear in frames)",
                lambda v: v < 1.25, "frames"),
        _target("growth exponent in people per frame, 5 -> 80", people, "<= 2 (at most quadratic)",
                lambda v: v <= 2.0, "people"),
        _target("`mot-bench run` with --workers 2 over --workers 1 (V-IOU, 6 videos)", [("", workers)], ">= 1.7",
                lambda v: v >= 1.7, "workers"),
        _target("learned detector (`centernet`) frames per second, whole 640x360 frames", detector[:1], ">= 15",
                lambda v: v >= 15, "detector", reference=detector[1:]),
        _reported("detector training step, float32 time / bfloat16 autocast time (batch 16, 1 thread)",
                  [("", bf16)]),
        _reported("detector network, PyTorch time / ONNX Runtime time (one 640x360 frame, 1 thread)", [("", onnx)]),
        _reported("Tracktor frames per second at ~20 people per frame, learned detector included", tracktor),
        "",
    ]


def merge(runs: list[dict]) -> dict:
    """The first run with each benchmark replaced by the last run that has it; ``reruns`` records which."""
    merged = dict(runs[0])
    order = [b["fullname"] for b in runs[0].get("benchmarks", [])]
    by_name = {b["fullname"]: b for b in runs[0].get("benchmarks", [])}
    reruns = []
    for index, run in enumerate(runs[1:], start=1):
        names = [b["fullname"] for b in run.get("benchmarks", [])]
        for bench in run.get("benchmarks", []):
            if bench["fullname"] not in by_name:
                order.append(bench["fullname"])
            by_name[bench["fullname"]] = {**bench, "run": index}  # _ratio pairs only rows of one run
        files = sorted({name.split("::")[0].split("/")[-1] for name in names})
        reruns.append({"datetime": run.get("datetime", ""), "files": files, "count": len(names)})
    merged["benchmarks"] = [by_name[name] for name in order]
    merged["reruns"] = reruns
    return merged


def summarize(data: dict) -> str:
    machine = data.get("machine_info", {})
    rerun_lines = [f"The rows of {', '.join(f'`{f}`' for f in r['files'])} ({r['count']}) were re-measured alone in "
                   f"another run ({r['datetime'][:16].replace('T', ' ')} UTC); every ratio is still from one run."
                   for r in data.get("reruns", [])]
    lines = [
        "# Benchmarks",
        "",
        f"Measured with pytest-benchmark on {machine.get('cpu', {}).get('brand_raw', 'this machine')} "
        f"({machine.get('cpu', {}).get('count', '?')} cores), Python {machine.get('python_version', '?')}, "
        f"{data.get('datetime', '')[:10]}. Produced by `benchmarks/summarize.py`; do not edit by hand.",
        "",
        "Every baseline is the published code or follows it: IOU, SORT and ByteTrack are timed against references that "
        "keep the published repositories' data structures and loops, with identical tracks asserted "
        "(`benchmarks/bench_trackers.py` names each repository and commit); `eval` against TrackEval's and "
        "py-motmetrics' own pipelines, in-process scoring against TrackEval's own classes; whole processes run "
        "with Python's bytecode cache, as on a user's machine.",
        *(["", *rerun_lines] if rerun_lines else []),
        "",
        *targets(data),
        "## Every benchmark",
        "",
        "| benchmark | mean | median | rounds | in-run ratios and rates |",
        "|---|---|---|---|---|",
    ]
    for bench in data.get("benchmarks", []):
        stats = bench["stats"]
        extras = {k: v for k, v in bench.get("extra_info", {}).items()
                  if isinstance(v, (int, float)) and any(h in k for h in RATIO_HINTS)}
        extra_text = ", ".join(f"{k} {v:.3g}" for k, v in sorted(extras.items())) or "-"
        name = bench["fullname"].split("/")[-1]
        lines.append(f"| `{name}` | {_fmt_seconds(stats['mean'])} | {_fmt_seconds(stats['median'])} | "
                     f"{stats['rounds']} | {extra_text} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    sources = [Path(a) for a in argv[1:] if a.endswith(".json")] or [Path("benchmarks/results.json")]
    dst = next((Path(a) for a in argv[1:] if not a.endswith(".json")), Path("BENCHMARKS.md"))
    runs = []
    for src in sources:
        try:
            runs.append(json.loads(src.read_text()))
        except (OSError, ValueError) as exc:
            print(f"summarize.py: error: {src}: not a readable pytest-benchmark JSON file ({exc})", file=sys.stderr)
            return 2
    text = summarize(merge(runs))
    from mot_bench.io import write_text_atomic

    write_text_atomic(dst, text)
    print(f"wrote {dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
