"""``mot-bench run`` and ``mot-bench list`` end to end on tiny generated data and the real MOT15 files."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mot_bench.cli import main
from builders import mot_folder
from paths import REPO

TINY = "synthetic:tiny"


def run_json(capsys, *args: str) -> dict:
    """``run --json``'s object without ``speed`` (frames per second: the machine's, never the seed's)."""
    rc = main(["run", *args, "--json"])
    out = capsys.readouterr().out
    assert rc == 0, out
    data = json.loads(out)
    speed = data.pop("speed")
    assert speed is None or speed["frames"] > 0 and speed["tracker_fps"] > 0
    return data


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
    fresh = json.loads(proc.stdout)
    assert fresh.pop("speed")["frames"] > 0 and fresh == a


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
    rc = main(["run", "--tracker", "iou", "--dataset", TINY, "--split", "all", "--output", str(out), "--json"])
    captured = capsys.readouterr()
    again = json.loads(captured.out)
    assert rc == 0 and again.pop("speed") is not None and again == first
    assert f"reused {len(cells) - 1} finished cell(s)" in captured.err  # said, on stderr
    assert cells[0].is_file() and cells[1].stat().st_mtime_ns == keep_mtime
    # another configuration in the same folder is refused (the old cells stay) unless --overwrite
    rc = main(["run", "--tracker", "iou", "--dataset", TINY, "--split", "all", "--param", "sigma_iou=0.3",
               "--output", str(out), "--json"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "holds a run of another configuration" in err[0]
    assert "tracker_params.sigma_iou: 0.5 -> 0.3" in err[0] and "--overwrite" in err[0]
    assert cells[1].stat().st_mtime_ns == keep_mtime
    third = run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--split", "all", "--param", "sigma_iou=0.3",
                     "--output", str(out), "--overwrite")
    assert third != first
    config = json.loads((out / "config.json").read_text())
    assert config["run"]["tracker_params"]["sigma_iou"] == 0.3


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


def test_no_help_text_shows_an_escaped_percent_sign(capsys):
    """A command's description is printed as written (argparse formats only the options' help strings), so a
    "%%" there reaches the user as "%%"."""
    from mot_bench.cli import COMMANDS, build_parser

    for command in COMMANDS:
        with pytest.raises(SystemExit):
            build_parser(only=command).parse_args([command, "--help"])
        out = capsys.readouterr().out
        assert "%%" not in out, (command, [line for line in out.splitlines() if "%%" in line])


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


@pytest.mark.parametrize("tracker", ["sort", "bytetrack"])
def test_every_baseline_on_real_mot_files(mot15_root, tmp_path, capsys, tracker):
    """det.txt detections on the real MOT15 sequences."""
    rc = main(["run", "--tracker", tracker, "--dataset", f"mot:{mot15_root}", "--output", str(tmp_path / tracker)])
    assert rc == 0
    metrics = json.loads((tmp_path / tracker / "metrics.json").read_text())
    assert metrics["sequences"]["PETS09-S2L1"]["MOTA"] > 0.3
    assert not metrics["failed"] and len(metrics["sequences"]) == 3


def test_a_tracker_that_needs_frames_is_refused_before_play_on_data_without_them(mot15_root, tmp_path, capsys):
    """V-IOU reads pixels; two of the three MOT15 sequences have none: one line naming V-IOU (not the file detector,
    which reads no pixels) and the two sequences, exit 2, nothing written. On PETS09-S2L1 alone (with its video)
    it plays."""
    out = tmp_path / "viou"
    assert main(["run", "--tracker", "viou", "--dataset", f"mot:{mot15_root}", "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "tracker 'viou' needs frames" in err and "detector 'file'" not in err
    assert "2 of 3 sequence(s) have no images or video: TUD-Campus, TUD-Stadtmitte" in err and not out.exists()
    assert main(["run", "--tracker", "viou", "--dataset", f"mot:{mot15_root / 'PETS09-S2L1'}", "--output", str(out),
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["MOTA"] > 0.3


@pytest.mark.parametrize("tracker", ["viou", "sort", "bytetrack"])
def test_every_baseline_on_synthetic_with_oracle(tmp_path, capsys, tracker):
    combined = run_json(capsys, "--tracker", tracker, "--dataset", TINY, "--detector", "oracle",
                        "--output", str(tmp_path / tracker))
    assert 0.3 < combined["MOTA"] <= 1.0 and combined["IDF1"] > 0.2


# --- detection source, partial failures, progress, messages (issues #16, #17) --------------------------------

class FailsOnS2:
    """A plain tracker (no base class) that raises on sequence S2 and echoes detections elsewhere."""

    def reset(self, info):
        self.name = info.name

    def update(self, detections, frame):
        if self.name == "S2":
            raise RuntimeError("S2 is cursed")
        return np.column_stack([np.arange(1, len(detections) + 1), detections[:, :4]])


class AlwaysFails(FailsOnS2):
    def update(self, detections, frame):
        raise RuntimeError("never works")


@pytest.mark.parametrize("without_det", [("S2",), ("S1", "S2", "S3")], ids=["one-lacks", "all-lack"])
def test_detector_file_default_needs_every_det_file(tmp_path, capsys, without_det):
    root = mot_folder(tmp_path / "mot", without_det=without_det)
    rc = main(["run", "--tracker", "iou", "--dataset", f"mot:{root}", "--output", str(tmp_path / "o")])
    err = [line for line in capsys.readouterr().err.strip().splitlines()
           if not line.startswith("mot-bench: note: ")]  # the split note is said, not the error
    assert rc == 2 and len(err) == 1, err
    assert f"{len(without_det)} of 3 sequence(s) have no detection file" in err[0]
    assert ", ".join(without_det) in err[0] and "--detector oracle" in err[0]
    assert not (tmp_path / "o").exists()  # refused before anything is played or written
    rc = main(["run", "--tracker", "iou", "--dataset", f"mot:{root}", "--detector", "oracle",
               "--output", str(tmp_path / "o"), "--json"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["partial"] is False


def test_tud_campus_without_det_is_refused_not_scored_on_the_oracle(mot15_root, tmp_path, capsys):
    import shutil

    seq = tmp_path / "mot" / "TUD-Campus"
    shutil.copytree(mot15_root / "TUD-Campus", seq, ignore=shutil.ignore_patterns("det"))
    assert main(["run", "--tracker", "iou", "--dataset", f"mot:{seq.parent}", "--output", str(tmp_path / "o")]) == 2
    assert "TUD-Campus" in capsys.readouterr().err
    shutil.copytree(mot15_root / "TUD-Campus" / "det", seq / "det")
    with_file = run_json(capsys, "--tracker", "iou", "--dataset", f"mot:{seq.parent}", "--output", str(tmp_path / "f"))
    assert with_file["MOTA"] < 0.7  # 55.7 with the published detections (the oracle gave 88.0)


def test_a_failed_sequence_is_loud_in_json_and_exit_code(tmp_path, capsys):
    root = mot_folder(tmp_path / "mot")
    argv = ["run", "--tracker", "test_run_cli:FailsOnS2", "--dataset", f"mot:{root}", "--output", str(tmp_path / "o"),
            "--json"]
    assert main(argv) == 1
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert report["partial"] is True and report["failed"] == [
        {"cell": "S2", "reason": report["failed"][0]["reason"]}]  # the shape of every command (mot_bench.partial)
    assert "tracker raised RuntimeError: S2 is cursed" in report["failed"][0]["reason"]
    assert "MOTA" in report  # the means over S1 and S3, marked partial
    assert "S2 failed: frame 1: tracker raised RuntimeError: S2 is cursed" in captured.err
    assert "1 of 3 sequence(s) failed" in captured.err and "--allow-partial" in captured.err
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["partial"] is True and list(metrics["failed"]) == ["S2"]
    # opted in: the same run exits 0 (the finished cells are reused)
    assert main([*argv, "--allow-partial"]) == 0
    assert json.loads(capsys.readouterr().out)["partial"] is True


def test_all_cells_failed_is_not_an_empty_object(tmp_path, capsys):
    root = mot_folder(tmp_path / "mot", names=("S1", "S2"))
    rc = main(["run", "--tracker", "test_run_cli:AlwaysFails", "--dataset", f"mot:{root}",
               "--output", str(tmp_path / "o"), "--json", "--allow-partial"])
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert rc == 1 and report["partial"] is True and [f["cell"] for f in report["failed"]] == ["S1", "S2"]
    assert "MOTA" not in report and "all 2 sequence(s) failed" in captured.err


def test_progress_off_a_terminal_is_a_status_line(tmp_path, capsys, monkeypatch):
    """stderr is not a terminal under capsys: a one-line status instead of a bar (a log or CI sees progress)."""
    monkeypatch.setenv("MOT_BENCH_PROGRESS_INTERVAL", "0")  # a line at every update, and a last one
    assert main(["run", "--tracker", "iou", "--dataset", TINY, "--output", str(tmp_path / "p")]) == 0
    err = capsys.readouterr().err
    assert "iou: 1/1 sequences, 60/60 frames" in err and "\r" not in err
    assert main(["run", "--tracker", "iou", "--dataset", TINY, "--output", str(tmp_path / "q"), "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_progress_counts_each_frame_once_whatever_the_executor():
    """--workers 2 with one pending sequence showed 796 of 398 frames: the executor now counts once."""
    import io

    from mot_bench.data.specs import load_dataset
    from mot_bench.parallel import Executor
    from mot_bench.protocol import cells
    from mot_bench.run.execute import run_cells
    from mot_bench.progress import Progress
    from mot_bench.run import RunSpec

    dataset = load_dataset(TINY)
    todo = cells(dataset, "all", [None], "pdestre-v1")
    spec = RunSpec.of("iou")
    for pending, workers in ((todo[:1], 2), (todo[:2], 2), (todo[:2], 1)):
        total = sum(dataset[c.sequence].info.length for c in pending)
        bar = Progress(total, len(pending), "iou", stream=io.StringIO(), interval=0.0)
        results = list(run_cells(dataset, TINY, False, pending, spec, Executor("local", workers), progress=bar))
        assert len(results) == len(pending) and bar.frames_done == total and bar.cells_done == len(pending)
        assert f"{total}/{total} frames" in bar.stream.getvalue().splitlines()[-1]
        assert all(f"/{total} frames" in line and int(line.split(", ")[1].split("/")[0]) <= total
                   for line in bar.stream.getvalue().splitlines())


def test_bad_detector_param_names_the_detector_option(tmp_path, capsys):
    rc = main(["run", "--tracker", "iou", "--dataset", TINY, "--detector", "oracle",
               "--detector-param", "miss_rate=lots", "--output", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "--detector-param miss_rate=lots: expected float" in err and "--param " not in err


def test_module_class_resolves_from_the_current_folder(tmp_path, capsys, monkeypatch):
    """``--tracker my_module:Class`` finds my_module.py in the current folder, as ``python -m`` would."""
    (tmp_path / "my_cwd_tracker.py").write_text(
        "import numpy as np\n\n"
        "class Echo:\n"
        "    def reset(self, info):\n        pass\n\n"
        "    def update(self, detections, frame):\n"
        "        return np.column_stack([np.arange(1, len(detections) + 1), detections[:, :4]])\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(tmp_path))])
    report = run_json(capsys, "--tracker", "my_cwd_tracker:Echo", "--dataset", TINY, "--output", "o")
    assert report["partial"] is False and "MOTA" in report
    proc = subprocess.run([sys.executable, "-c", "import sys; sys.path = [p for p in sys.path if p]; "
                           "from mot_bench.cli import main; sys.exit(main(['run', '--tracker', 'my_cwd_tracker:Echo', "
                           "'--dataset', 'synthetic:tiny', '--output', 'o2', '--json']))"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={k: v for k, v in __import__("os").environ.items() if k != "PYTHONPATH"})
    assert proc.returncode == 0, proc.stderr


def test_vmf_on_a_mot_folder_does_not_score_reid(tmp_path, capsys):
    """A MOT folder numbers tracks per sequence: no identity gallery, so ReID-Acc is "-" (not scored), not 0.0."""
    import cv2

    if not (REPO / "mot_bench" / "models" / "tracking" / "vmf" / "fold0").is_dir():
        pytest.skip("committed vMF tracking encoder not available")
    root = tmp_path / "mot"
    seq = root / "S1"
    (seq / "img1").mkdir(parents=True)
    (seq / "gt").mkdir()
    (seq / "det").mkdir()
    (seq / "seqinfo.ini").write_text("[Sequence]\nname=S1\nimDir=img1\nframeRate=10\nseqLength=3\n"
                                     "imWidth=160\nimHeight=120\n")
    rows = "".join(f"{t},1,{20 + 5 * t},20,30,80,1,1,1\n{t},2,100,30,30,80,1,1,1\n" for t in (1, 2, 3))
    (seq / "gt" / "gt.txt").write_text(rows)
    (seq / "det" / "det.txt").write_text("".join(f"{r.split(',')[0]},-1,{','.join(r.split(',')[2:6])},0.9\n"
                                                 for r in rows.splitlines()))
    for t in (1, 2, 3):
        image = np.full((120, 160, 3), 90, np.uint8)
        cv2.rectangle(image, (20 + 5 * t, 20), (50 + 5 * t, 100), (30, 30, 200), -1)
        cv2.rectangle(image, (100, 30), (130, 110), (200, 60, 30), -1)
        cv2.imwrite(str(seq / "img1" / f"{t:06d}.jpg"), image)
    assert main(["run", "--tracker", "vmf", "--dataset", f"mot:{root}", "--output", str(tmp_path / "o")]) == 0
    text = capsys.readouterr().out
    row = next(line for line in text.splitlines() if line.startswith("S1 "))
    assert "ReID-Acc" in text and row.split()[-4:-1] == ["-", "-", "-"], text  # the last column: fps
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["sequences"]["S1"]["ReID-Acc"] is None and "openworld" not in metrics["sequences"]["S1"]["counts"]


def test_the_run_says_when_it_builds_the_embedded_benchmark(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MOT_BENCH_CACHE", str(tmp_path / "cache"))
    assert main(["run", "--tracker", "iou", "--dataset", TINY, "--output", str(tmp_path / "o"), "--json"]) == 0
    first = capsys.readouterr().err
    assert "building the embedded benchmark synthetic:tiny" in first and str(tmp_path / "cache") in first
    assert main(["run", "--tracker", "iou", "--dataset", TINY, "--output", str(tmp_path / "p"), "--json"]) == 0
    assert "building" not in capsys.readouterr().err  # built once, said once


def test_progress_on_a_terminal_is_a_bar_and_a_log_gets_lines_in_time():
    import io

    from mot_bench.progress import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    term = Terminal()
    bar = Progress(10, 2, "iou", stream=term)
    for _ in range(4):
        bar.frame()
    bar.cell_done(5)
    bar.cell_done(5)
    assert bar.frames_done == 10 and bar._bar.n == 10
    bar.close()
    assert "\r" in term.getvalue() and "iou (2 sequences)" in term.getvalue()  # tqdm's bar, redrawn in place
    now = [0.0]
    log = io.StringIO()
    status = Progress(10, 2, "iou", stream=log, interval=10.0, clock=lambda: now[0])
    status.frame()
    assert log.getvalue() == ""  # not yet 10 s
    now[0] = 11.0
    status.frame()
    now[0] = 12.0
    status.cell_done(5)  # within 10 s of the last line: silent
    status.close()
    assert log.getvalue().splitlines() == ["iou: 0/2 sequences, 2/10 frames, 11 s",
                                           "iou: 1/2 sequences, 5/10 frames, 12 s"]


def test_overwrite_removes_the_old_runs_cells_and_result_files(tmp_path, capsys):
    out = tmp_path / "o"
    run_json(capsys, "--tracker", "iou", "--dataset", TINY, "--split", "all", "--output", str(out))
    old = sorted(p.name for p in out.rglob("*.txt"))
    assert len(old) == 6
    report = run_json(capsys, "--tracker", "sort", "--dataset", TINY, "--output", str(out), "--overwrite")
    assert report["partial"] is False
    new = sorted(p.name for p in out.rglob("*.txt"))
    assert len(new) == 1 and len(list((out / "cells").glob("*.json"))) == 1  # nothing of the iou run is left
    assert json.loads((out / "config.json").read_text())["run"]["tracker"] == "sort"


def test_edited_detection_files_are_played_again_in_the_same_folder(tmp_path, capsys):
    """The configuration names the det files; the cells' keys digest them: a plain re-run after an edit plays the
    cells again and says why, with the numbers of a fresh folder; unchanged, it resumes."""
    from mot_bench.data.mot import read_mot_detections, write_mot_detections
    from mot_bench.data.sequence import Detections

    dets = tmp_path / "dets"
    assert main(["detect", "--detector", "oracle", "--dataset", TINY, "--output", str(dets), "--json"]) == 0
    capsys.readouterr()
    out = tmp_path / "o"
    args = ("--tracker", "iou", "--dataset", TINY, "--detector", "file", "--detector-param", f"path={dets}",
            "--output", str(out))
    first = run_json(capsys, *args)
    for f in (dets / "fold0").glob("*.txt"):  # keep every other detection only
        d = read_mot_detections(f)
        write_mot_detections(f, Detections(d.frames[::2], d.boxes[::2], d.scores[::2]))
    assert main(["run", *args, "--json"]) == 0
    captured = capsys.readouterr()
    assert "detector's files changed (parameter path): 1 finished cell(s)" in captured.err
    again = json.loads(captured.out)
    again.pop("speed")
    fresh = run_json(capsys, *args[:-1], str(tmp_path / "fresh"))
    assert again == fresh and again["FN"] > first["FN"]
    rc = main(["run", *args])
    err = capsys.readouterr().err
    assert rc == 0 and "reused 1 finished cell(s)" in err and "played again" not in err


def test_an_unreadable_config_in_the_output_is_refused(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "config.json").write_text("{not json")
    assert main(["run", "--tracker", "iou", "--dataset", TINY, "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "config.json is unreadable" in err[0] and "--overwrite" in err[0]
    assert (out / "config.json").read_text() == "{not json"
