"""``mot-bench run`` and ``mot-bench list`` end to end on tiny generated data and the real MOT15 files."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mot_bench.cli import main

TINY = "synthetic:tiny"


def run_json(capsys, *args: str) -> dict:
    rc = main(["run", *args, "--json"])
    out = capsys.readouterr().out
    assert rc == 0, out
    return json.loads(out)


def test_run_writes_results_metrics_and_config(tmp_path, capsys):
    out = tmp_path / "iou"
    combined = run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--output", str(out))
    for key in ("MOTA", "MOTP", "IDF1", "HOTA", "F1", "IDSW", "FP", "FN"):
        assert key in combined
    assert isinstance(combined["IDSW"], int) and 0.0 <= combined["MOTP"] <= 1.0
    config = json.loads((out / "config.json").read_text())
    assert config["run"]["tracker"] == "iou" and config["run"]["protocol"] == "pdestre-v1"
    assert config["run"]["tracker_params"]["sigma_iou"] == 0.5 and config["run"]["seed"] == 0
    assert config["code_version"] and config["libraries"]["numpy"]
    results = sorted((out / "fold0").glob("*.txt"))
    assert results, "one MOTChallenge result file per test sequence"
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["sequences"]) == {f"fold0/{p.stem}" for p in results}
    # the result files score the same through `mot-bench eval`
    from mot_bench.data.specs import load_dataset

    ds = load_dataset(TINY)
    name = results[0].stem
    seq_gt = tmp_path / "gt.txt"
    from mot_bench.data.mot import write_mot_gt

    write_mot_gt(seq_gt, ds[name].gt)
    assert main(["eval", "--gt", str(seq_gt), "--results", str(results[0]), "--json"]) == 0
    evaluated = json.loads(capsys.readouterr().out)
    assert evaluated["MOTA"] == pytest.approx(metrics["sequences"][f"fold0/{name}"]["MOTA"])


def test_table_output_and_progress(tmp_path, capsys):
    assert main(["run", "--tracker", "sort", "--dataset", TINY, "--output", str(tmp_path / "s")]) == 0
    text = capsys.readouterr().out
    assert "MOTA" in text and "fold 0 combined" in text and "results written to" in text


def test_all_folds_report_mean_and_std(tmp_path, capsys):
    assert main(["run", "--tracker", "iou", "--dataset", TINY, "--fold", "all", "--output", str(tmp_path / "a")]) == 0
    text = capsys.readouterr().out
    assert "mean over folds" in text and "std over folds" in text
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert metrics["fold_count"] == 10 and set(metrics["combined_std"]) >= {"MOTA", "IDF1"}


def test_same_seed_same_numbers_other_seed_other_numbers(tmp_path, capsys):
    a = run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--output", str(tmp_path / "a"))
    b = run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--output", str(tmp_path / "b"))
    c = run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--seed", "1", "--output", str(tmp_path / "c"))
    assert a == b and a != c
    for f in (tmp_path / "a" / "fold0").glob("*.txt"):
        assert f.read_bytes() == (tmp_path / "b" / "fold0" / f.name).read_bytes()


def test_same_numbers_in_a_fresh_process(tmp_path, capsys):
    a = run_json(capsys, "--tracker", "bytetrack", "--dataset", TINY, "--output", str(tmp_path / "a"))
    proc = subprocess.run([sys.executable, "-m", "mot_bench.cli", "run", "--tracker", "bytetrack", "--dataset", TINY,
                           "--output", str(tmp_path / "b"), "--json"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == a


def test_parallel_workers_give_identical_results(tmp_path, capsys):
    seq = run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--fold", "all", "--output", str(tmp_path / "1"))
    par = run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--fold", "all", "--workers", "2",
                   "--output", str(tmp_path / "2"))
    assert seq == par


def test_resume_reuses_finished_cells(tmp_path, capsys):
    out = tmp_path / "r"
    first = run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--split", "all", "--output", str(out))
    cells = sorted((out / "cells").glob("*.json"))
    assert len(cells) >= 2
    keep_mtime = cells[1].stat().st_mtime_ns
    cells[0].unlink()  # as if the run had been killed before this cell finished
    second = run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--split", "all", "--output", str(out))
    assert second == first
    assert cells[0].is_file() and cells[1].stat().st_mtime_ns == keep_mtime
    # another configuration in the same folder does not reuse the old cells
    third = run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--split", "all", "--param", "sigma_iou=0.3",
                     "--output", str(out))
    assert third != first


def test_real_mot_folder_with_file_detections(mot15_root, tmp_path, capsys):
    combined = run_json(capsys, "--tracker", "iou", "--dataset", f"mot:{mot15_root}", "--output", str(tmp_path / "m"))
    assert 0.2 < combined["MOTA"] < 0.9
    assert sorted(p.name for p in (tmp_path / "m").glob("*.txt")) == [
        "PETS09-S2L1.txt", "TUD-Campus.txt", "TUD-Stadtmitte.txt"]


def test_video_dataset_writes_tracks_and_overlay(tmp_path, capsys):
    import cv2
    import numpy as np

    video = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (160, 120))
    for t in range(12):
        frame = np.full((120, 160, 3), 100, np.uint8)
        cv2.rectangle(frame, (10 + 3 * t, 20), (40 + 3 * t, 100), (20, 20, 200), -1)
        writer.write(frame)
    writer.release()
    rc = main(["run", "--tracker", "iou", "--dataset", f"video:{video}", "--detector", "hog",
               "--output", str(tmp_path / "v")])
    assert rc == 0, capsys.readouterr().err
    assert (tmp_path / "v" / "clip.txt").is_file()
    overlay = tmp_path / "v" / "clip.overlay.mp4"
    cap = cv2.VideoCapture(str(overlay))
    assert cap.isOpened() and int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 12


@pytest.mark.parametrize(
    "args, message",
    [
        (["--tracker", "nope"], "unknown tracker 'nope'"),
        (["--tracker", "iou", "--param", "sigma=1"], "unknown parameter"),
        (["--tracker", "iou", "--param", "t_min=abc"], "--param t_min=abc"),
        (["--tracker", "iou", "--fold", "12"], "out of range"),
        (["--tracker", "iou", "--split", "train"], "--split"),
        (["--tracker", "iou", "--dataset", "nosuch:thing"], "nosuch"),
        (["--tracker", "iou", "--detector", "yolo"], "unknown detector 'yolo'"),
        (["--tracker", "iou", "--workers", "0"], "--workers"),
    ],
)
def test_bad_arguments_one_line_exit_2(tmp_path, capsys, args, message):
    rc = main(["run", "--dataset", TINY, *args, "--output", str(tmp_path / "x")] if "--dataset" not in args
              else ["run", *args, "--output", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and message in err and "Traceback" not in err


def test_console_script_bad_input_has_no_traceback(tmp_path):
    proc = subprocess.run(["mot-bench", "run", "--tracker", "iou", "--dataset", f"mot:{tmp_path / 'missing'}"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith("mot-bench: error:") and len(proc.stderr.strip().splitlines()) == 1


def test_failing_tracker_reported_and_run_goes_on(tmp_path, capsys):
    rc = main(["run", "--tracker", "test_plugins:RaisingTracker", "--dataset", TINY, "--output", str(tmp_path / "f")])
    out = capsys.readouterr().out
    assert "FAILED: frame 3: tracker raised RuntimeError: boom" in out
    assert rc == 1  # every cell failed
    cells = [json.loads(p.read_text()) for p in (tmp_path / "f" / "cells").glob("*.json")]
    assert cells and all(c["status"] == "failed" for c in cells)


def test_list_shows_every_kind(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("iou", "viou", "sort", "bytetrack", "oracle", "file", "hog", "mot_bench/Tracking-v0"):
        assert name in out
    assert "entry point (mot-bench)" in out


def test_help_texts():
    proc = subprocess.run(["mot-bench", "run", "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "--tracker" in proc.stdout and "--fold" in proc.stdout
    assert Path(sys.executable).exists()


def test_cli_help_and_list_do_not_import_torch():
    """torch costs seconds to import: the parser (every sub-command's defaults) and ``list`` stay without it."""
    code = ("import sys, contextlib, io\n"
            "from mot_bench.cli import build_parser, main\n"
            "build_parser()\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    assert main(['list']) == 0\n"
            "print(sorted(m for m in sys.modules if m == 'torch' or m.startswith('torch.')))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


@pytest.mark.parametrize("tracker", ["sort", "bytetrack", "viou"])
def test_every_baseline_on_real_mot_files(mot15_root, tmp_path, capsys, tracker):
    """det.txt detections on the real MOT15 sequences; V-IOU plays only PETS09-S2L1 (the one with a video)."""
    rc = main(["run", "--tracker", tracker, "--dataset", f"mot:{mot15_root}", "--output", str(tmp_path / tracker)])
    out = capsys.readouterr().out
    assert rc == 0
    metrics = json.loads((tmp_path / tracker / "metrics.json").read_text())
    assert metrics["sequences"]["PETS09-S2L1"]["MOTA"] > 0.3
    if tracker == "viou":
        assert set(metrics["failed"]) == {"TUD-Campus", "TUD-Stadtmitte"} and "needs frames" in out
    else:
        assert not metrics["failed"] and len(metrics["sequences"]) == 3


@pytest.mark.parametrize("tracker", ["viou", "sort", "bytetrack"])
def test_every_baseline_on_synthetic_with_oracle(tmp_path, capsys, tracker):
    combined = run_json(capsys, "--tracker", tracker, "--dataset", TINY, "--detector", "oracle",
                        "--output", str(tmp_path / tracker))
    assert 0.3 < combined["MOTA"] <= 1.0 and combined["IDF1"] > 0.2
