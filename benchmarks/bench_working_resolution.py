"""The learned detector's working resolution on the 4K construction of issue #31: fold 0's test videos of the
embedded benchmark (640x360) upscaled 6x to P-DESTRE's 3840x2160 and written as P-DESTRE videos (mp4v) with their
boxes scaled alike, loaded through the P-DESTRE loader.

Each condition runs in a process of its own (``python benchmarks/bench_working_resolution.py CONDITION ROOT``, its
peak resident memory read from ``getrusage``): ``native_640`` (the rendered frames, what the boards score),
``mp4v_640`` (the same frames written as 640x360 P-DESTRE videos: the baseline, through the same codec as the 4K
ones), ``4k_auto`` (the 4K videos at the default working size, scaled to fit 640x360), and ``4k_native`` (the 4K
frames as they come, what the detector did before the working resolution; only ``NATIVE_FRAMES`` frames a video, as
it runs at ~0.3 fps). Reported: AP@0.5 and its difference to ``mp4v_640`` (the issue's target: within a point), the detector's own fps
(``fps``: the detect calls, frames decoded outside them) and with decoding (``fps_with_decoding``), and peak memory.
``FRAMES`` frames a video keep the construction to a few minutes.
"""
from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

FACTOR, FRAMES, NATIVE_FRAMES = 6, 150, 12


def build(root: Path, frames: int = FRAMES, factor: int = FACTOR) -> Path:
    """Fold 0's test videos upscaled ``factor`` times as a P-DESTRE folder (:func:`mot_bench.testing.upscaled_pdestre`)."""
    from mot_bench.data.specs import load_dataset
    from mot_bench.protocol import select_sequences
    from mot_bench.testing import upscaled_pdestre

    source = load_dataset("synthetic")
    return upscaled_pdestre(source, list(select_sequences(source, "test", 0)), root, factor, frames)


def measure(condition: str, root: Path) -> dict:
    """One condition in this process: AP, fps (detector only, and with decoding), peak memory."""
    from mot_bench.data.pdestre import load_pdestre
    from mot_bench.data.specs import load_dataset
    from mot_bench.detectors.centernet import CenterNetDetector
    from mot_bench.protocol import select_sequences
    from mot_bench.run.detect import run_detector, score_fold

    from mot_bench.data.sequence import Dataset

    if condition == "native_640":  # the rendered frames (ROOT unused)
        dataset = load_dataset("synthetic")
        names = list(select_sequences(dataset, "test", 0))
    else:
        dataset = load_pdestre(root)
        names = sorted(dataset.names())
    frames = NATIVE_FRAMES if condition == "4k_native" else FRAMES
    det = CenterNetDetector(fold=0, input_size="native" if condition == "4k_native" else "auto")
    clipped = Dataset(dataset.spec, dataset.kind, {n: _clip(dataset[n], frames) for n in names})
    t0 = time.perf_counter()
    result = run_detector(clipped, det, "centernet", None, "all")
    wall = time.perf_counter() - t0
    scores = score_fold(clipped, result)
    return {"condition": condition, "AP": scores["AP"], "Precision": scores["Precision"], "frames": result.frames,
            "fps": scores["fps"], "fps_with_decoding": result.frames / wall,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def _clip(seq, frames: int):
    """The first ``frames`` frames of ``seq`` and their GT."""
    import dataclasses

    n = min(frames, seq.info.length)
    return dataclasses.replace(seq, info=dataclasses.replace(seq.info, length=n), gt=seq.gt.select(seq.gt.frames <= n))


def _run(condition: str, root: Path) -> dict:
    out = subprocess.run([sys.executable, __file__, condition, str(root)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_4k_construction_at_the_working_resolution(benchmark):
    from mot_bench.centernet.checkpoint import committed_path

    if not (committed_path("centernet", 0) / "model.pt").is_file():
        pytest.skip("no committed centernet checkpoint")
    with tempfile.TemporaryDirectory() as tmp:
        roots = {"mp4v_640": build(Path(tmp) / "pdestre640", factor=1), "4k": build(Path(tmp) / "pdestre4k")}
        results = {c: _run(c, roots["mp4v_640" if c == "mp4v_640" else "4k"])
                   for c in ("native_640", "mp4v_640", "4k_auto", "4k_native")}
    base = results["mp4v_640"]  # the same frames through the same video codec, at the size the detector learned
    info = {f"{c}_{k}": v for c, r in results.items() for k, v in r.items() if k != "condition"}
    info.update(ap_4k_minus_640=results["4k_auto"]["AP"] - base["AP"],
                fps_4k_over_640=results["4k_auto"]["fps"] / base["fps"],
                fps_with_decoding_4k_over_640=results["4k_auto"]["fps_with_decoding"] / base["fps_with_decoding"])
    benchmark.extra_info.update(info)
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)


if __name__ == "__main__":
    print(json.dumps(measure(sys.argv[1], Path(sys.argv[2]))))
