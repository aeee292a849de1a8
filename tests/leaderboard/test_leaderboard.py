"""The leaderboard: --update writes rows, --check re-runs and catches any change, --json, bad files."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from mot_bench.cli import main
from paths import REPO


def make_board(tmp_path: Path, params: list[str] | None = None) -> Path:
    board = tmp_path / "board"
    board.mkdir(exist_ok=True)
    methods = {
        "benchmark": "synthetic:tiny",
        "tasks": {
            "tracking": [
                {"method": "IOU", "tracker": "iou", "params": params or [], "detector": "oracle",
                 "folds": "all", "check_folds": [0], "tolerance": 0.0},
                {"method": "SORT", "tracker": "sort", "detector": "oracle", "folds": "all", "check_folds": [1, 3]},
            ]
        },
    }
    (board / "methods.json").write_text(json.dumps(methods))
    return board


def test_update_then_check_passes_and_json_lists_rows(tmp_path, capsys):
    board = make_board(tmp_path)
    assert main(["leaderboard", "--update", "--leaderboard", str(board)]) == 0
    data = json.loads((board / "synthetic-tiny" / "pdestre-v1" / "tracking.json").read_text())
    assert [r["method"] for r in data["rows"]] == ["IOU", "SORT"]
    row = data["rows"][0]
    assert len(row["folds"]) == 10 and set(row["std"]) >= {"MOTA"} and row["config"]["tracker"] == "iou"
    assert row["libraries"]["numpy"] and row["code_version"] and row["date"]
    md = (board / "synthetic-tiny" / "pdestre-v1" / "tracking.md").read_text()
    assert "| IOU |" in md and "MOTA" in md
    capsys.readouterr()
    assert main(["leaderboard", "--check", "--leaderboard", str(board), "--workers", "2"]) == 0
    captured = capsys.readouterr()
    assert "check passed" in captured.out and "tracking/SORT on folds [1, 3]" in captured.err  # one pool
    assert main(["leaderboard", "--json", "--leaderboard", str(board)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {(r["task"], r["method"]) for r in rows} == {("tracking", "IOU"), ("tracking", "SORT")}
    assert all(r["benchmark"] == "synthetic:tiny" and "MOTA" in r["metrics"] for r in rows)
    assert main(["leaderboard", "--leaderboard", str(board)]) == 0
    assert "IOU" in capsys.readouterr().out


def test_changed_parameter_fails_the_check_with_a_diff(tmp_path, capsys):
    board = make_board(tmp_path)
    assert main(["leaderboard", "--update", "--leaderboard", str(board), "--method", "IOU"]) == 0
    make_board(tmp_path, params=["sigma_iou=0.3"])  # a deliberate change of a tracker parameter
    capsys.readouterr()
    assert main(["leaderboard", "--check", "--leaderboard", str(board), "--method", "IOU"]) == 1
    out = capsys.readouterr().out
    assert "check FAILED" in out and "tracking/IOU fold 0" in out
    assert "config tracker_params" in out


def test_check_without_row_and_unknown_method(tmp_path, capsys):
    board = make_board(tmp_path)
    assert main(["leaderboard", "--check", "--leaderboard", str(board), "--method", "SORT"]) == 1
    assert "no committed row" in capsys.readouterr().out
    assert main(["leaderboard", "--check", "--leaderboard", str(board), "--method", "XYZ"]) == 2
    assert "not declared" in capsys.readouterr().err


@pytest.mark.parametrize("content, message", [("{not json", "not valid JSON"), ('{"rows": 3}', "no 'rows'"),
                                              ('{"format": 99, "rows": []}', "format 99")])
def test_corrupt_board_file_is_a_one_line_error(tmp_path, capsys, content, message):
    board = make_board(tmp_path)
    path = board / "synthetic-tiny" / "pdestre-v1" / "tracking.json"
    path.parent.mkdir(parents=True)
    path.write_text(content)
    assert main(["leaderboard", "--leaderboard", str(board)]) == 2
    err = capsys.readouterr().err
    assert message in err and str(path) in err and len(err.strip().splitlines()) == 1


def test_missing_methods_file(tmp_path, capsys):
    assert main(["leaderboard", "--leaderboard", str(tmp_path)]) == 2
    assert "method list not found" in capsys.readouterr().err


def _train_tiny(out: Path, seed: int) -> None:
    assert main(["train", "--dataset", "synthetic:tiny", "--epochs", "1", "--per-identity", "3", "--batch-size", "16",
                 "--threads", "1", "--seed", str(seed), "--out", str(out), "--no-progress", "--no-validation"]) == 0


def test_reid_rows_update_check_and_catch_a_retrained_checkpoint(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MOT_BENCH_CACHE", str(tmp_path / "cache"))
    ckpt = tmp_path / "ckpt"
    _train_tiny(ckpt, seed=1)
    board = tmp_path / "board"
    board.mkdir()
    methods = {"benchmark": "synthetic:tiny", "tasks": {
        "tracking": [{"method": "mine", "tracker": "iou", "detector": "oracle", "folds": "0"}],
        "reid": [{"method": "mine", "model": str(ckpt), "folds": "0", "check_folds": [0], "tolerance": 0.0}]}}
    (board / "methods.json").write_text(json.dumps(methods))
    assert main(["leaderboard", "--update", "--leaderboard", str(board), "--method", "reid/mine"]) == 0
    assert not (board / "synthetic-tiny" / "pdestre-v1" / "tracking.json").exists()  # TASK/NAME picks one task
    row = json.loads((board / "synthetic-tiny" / "pdestre-v1" / "reid.json").read_text())["rows"][0]
    fold = row["folds"]["0"]
    assert set(fold) >= {"mAP", "Rank-1", "Rank-20", "MeanDirection", "queries", "checkpoint_sha256"}
    assert 0.0 <= row["metrics"]["mAP"] <= 1.0 and fold["queries"] > 0
    assert main(["leaderboard", "--check", "--leaderboard", str(board), "--method", "reid/mine"]) == 0
    assert main(["leaderboard", "--check", "--leaderboard", str(board), "--method", "reid"]) == 0  # a whole task
    _train_tiny(ckpt, seed=2)  # same path, other weights
    capsys.readouterr()
    assert main(["leaderboard", "--check", "--leaderboard", str(board), "--method", "reid/mine"]) == 1
    assert "reid/mine fold 0 checkpoint_sha256" in capsys.readouterr().out


def test_hand_edited_table_fails_the_check(tmp_path, capsys):
    board = make_board(tmp_path)
    assert main(["leaderboard", "--update", "--leaderboard", str(board), "--method", "IOU"]) == 0
    md = board / "synthetic-tiny" / "pdestre-v1" / "tracking.md"
    md.write_text(md.read_text().replace("| IOU | 10 |", "| IOU (best!) | 10 |"))
    capsys.readouterr()
    assert main(["leaderboard", "--check", "--leaderboard", str(board), "--method", "IOU"]) == 1
    assert "tracking.md: does not match its rows" in capsys.readouterr().out


# --- which board: the committed one from any folder, --update only into a checkout ------------------------



def test_committed_board_is_found_from_any_folder(tmp_path):
    """Run as a user would, outside the repository: the committed rows, not 'methods.json not found'."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-m", "mot_bench", "leaderboard", "--json"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)
    committed = json.loads((REPO / "leaderboards" / "synthetic" / "pdestre-v1" / "tracking.json").read_text())
    shown = {(r["task"], r["method"]): r["metrics"] for r in rows}
    assert {r["method"] for r in committed["rows"]} <= {m for t, m in shown if t == "tracking"}
    for row in committed["rows"]:
        assert shown[("tracking", row["method"])] == row["metrics"]
    table = subprocess.run([sys.executable, "-m", "mot_bench", "leaderboard"], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=120)
    assert table.returncode == 0 and "tracking — synthetic (pdestre-v1)" in table.stdout


def test_default_board_is_the_checkouts_and_its_readme(monkeypatch):
    from mot_bench import leaderboard as lb

    assert lb.PACKAGED_BOARD == REPO / "leaderboards"  # an editable install: the repository's own folder
    assert lb.in_checkout(lb.PACKAGED_BOARD)
    assert lb.resolve_board(None) == lb.resolve_board(None, writing=True) == REPO / "leaderboards"
    assert lb.readme_for(lb.PACKAGED_BOARD, None) == REPO / "README.md"
    assert lb.readme_for(Path("elsewhere/board"), None) is None  # a lab's board has no README section
    assert lb.readme_for(Path("elsewhere/board"), Path("X.md")) == Path("X.md")


def test_update_into_an_installed_copy_is_refused(tmp_path, monkeypatch, capsys):
    """A package-data copy (no pyproject.toml beside it, as in site-packages) is read, never silently rewritten."""
    import shutil

    from mot_bench import leaderboard as lb

    installed = tmp_path / "site-packages" / "leaderboards"
    shutil.copytree(REPO / "leaderboards", installed)
    monkeypatch.setattr(lb.board, "PACKAGED_BOARD", installed)  # the module that resolves the default board
    before = {p: p.read_bytes() for p in installed.rglob("*") if p.is_file()}
    assert main(["leaderboard"]) == 0
    assert "\nIOU " in capsys.readouterr().out  # read from the installed copy
    assert main(["leaderboard", "--update", "--method", "IOU"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(installed) in err and "--leaderboard DIR" in err
    assert {p: p.read_bytes() for p in installed.rglob("*") if p.is_file()} == before


def test_a_board_on_cached_detections_equals_tracking_on_the_live_detector(tmp_path, cache, capsys):
    """tracking-learned rows replay det files made once per fold; their numbers are the live detector's."""
    from mot_bench.run.detection_cache import COMPLETE, source_dir
    from mot_bench.data.specs import worker_dataset

    board = tmp_path / "board"
    board.mkdir()
    methods = {"benchmark": "synthetic:tiny", "tasks": {
        "tracking": [{"method": "IOU", "tracker": "iou", "detector": "oracle", "folds": "0,1", "check_folds": [1]}],
        "tracking-learned": [
            {"method": "IOU", "tracker": "iou", "detections": {"detector": "oracle"}, "folds": "0,1",
             "check_folds": [1]},
            {"method": "SORT", "tracker": "sort", "detections": {"detector": "oracle"}, "folds": "0,1",
             "check_folds": [0]}]}}
    (board / "methods.json").write_text(json.dumps(methods))
    assert main(["leaderboard", "--update", "--leaderboard", str(board)]) == 0
    folder = board / "synthetic-tiny" / "pdestre-v1"
    live = json.loads((folder / "tracking.json").read_text())["rows"][0]
    replayed = {r["method"]: r for r in json.loads((folder / "tracking-learned.json").read_text())["rows"]}
    assert replayed["IOU"]["folds"] == live["folds"] and replayed["IOU"]["folds"]["0"]["MOTA"] > 0
    assert replayed["IOU"]["config"]["detector"] == "oracle" and "detections" in replayed["IOU"]["config"]
    root = source_dir(worker_dataset("synthetic:tiny"), "oracle", [], 0)  # the dataset object the runner used
    assert (root / "fold0" / COMPLETE).is_file() and (root / "fold1" / COMPLETE).is_file()
    assert "tracking-learned" in (folder / "tracking-learned.md").read_text()
    assert "Tracked on the boxes of: `oracle`" in (folder / "tracking-learned.md").read_text()
    capsys.readouterr()
    assert main(["leaderboard", "--check", "--leaderboard", str(board)]) == 0
    capsys.readouterr()
    assert main(["leaderboard", "--json", "--leaderboard", str(board)]) == 0
    tasks = {(r["task"], r["method"], r["config"]["detector"]) for r in json.loads(capsys.readouterr().out)}
    assert ("tracking-learned", "SORT", "oracle") in tasks and ("tracking", "IOU", "oracle") in tasks


def test_a_replayed_boards_min_score_filters_the_cached_boxes_as_the_file_detector_does(tmp_path, cache, capsys):
    """detections.min_score keeps the cache of the whole output and replays only the boxes scoring at least T."""
    from mot_bench.run.detection_cache import source_dir
    from mot_bench.data.specs import worker_dataset

    board = tmp_path / "board"
    board.mkdir()
    decl = {"method": "SORT", "tracker": "sort", "detections": {"detector": "oracle", "min_score": 0.6},
            "folds": "0", "check_folds": [0]}
    methods = {"benchmark": "synthetic:tiny", "tasks": {"tracking-learned": [
        decl, dict(decl, method="SORT, all boxes", detections={"detector": "oracle"})]}}
    (board / "methods.json").write_text(json.dumps(methods))
    assert main(["leaderboard", "--update", "--leaderboard", str(board)]) == 0
    rows = {r["method"]: r for r in json.loads(
        (board / "synthetic-tiny" / "pdestre-v1" / "tracking-learned.json").read_text())["rows"]}
    assert rows["SORT"]["config"]["detections_min_score"] == 0.6
    assert rows["SORT, all boxes"]["config"]["detections_min_score"] is None
    root = source_dir(worker_dataset("synthetic:tiny"), "oracle", [], 0)
    capsys.readouterr()
    assert main(["run", "--tracker", "sort", "--dataset", "synthetic:tiny", "--detector", "file", "--detector-param",
                 f"path={root}", "--detector-param", "min_score=0.6", "--fold", "0", "--quiet", "--json",
                 "-o", str(tmp_path / "run")]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert rows["SORT"]["folds"]["0"]["MOTA"] == direct["MOTA"]
    assert rows["SORT"]["folds"]["0"]["FP"] < rows["SORT, all boxes"]["folds"]["0"]["FP"]  # low-score boxes dropped
    decl["detections"]["min_score"] = "high"
    (board / "methods.json").write_text(json.dumps(methods))
    rows_file = board / "synthetic-tiny" / "pdestre-v1" / "tracking-learned.json"
    before = rows_file.read_bytes()
    capsys.readouterr()
    assert main(["leaderboard", "--update", "--leaderboard", str(board), "--method", "SORT"]) == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(errors) == 1 and "detections.min_score" in errors[0] and "'high'" in errors[0]
    assert rows_file.read_bytes() == before


def test_relative_model_paths_are_the_boards_parents_from_any_folder(tmp_path, cache, capsys, monkeypatch):
    """A declaration's relative model folder is found from another current folder (it broke outside the checkout)."""
    _train_tiny(tmp_path / "models" / "mine", seed=1)
    board = tmp_path / "board"
    board.mkdir()
    methods = {"benchmark": "synthetic:tiny", "tasks": {
        "reid": [{"method": "mine", "model": "models/mine", "folds": "0", "check_folds": [0], "tolerance": 0.0}]}}
    (board / "methods.json").write_text(json.dumps(methods))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["leaderboard", "--update", "--leaderboard", str(board)]) == 0
    capsys.readouterr()
    assert main(["leaderboard", "--check", "--leaderboard", str(board)]) == 0
    assert Path.cwd() == elsewhere  # the current folder is given back


class FailsOnFold3:
    """IOU-like plug-in that fails its cells of fold 3 while a flag file exists (an interrupted, failed update)."""

    uses_fold = True
    flag: Path | None = None

    def __init__(self) -> None:
        from baselines.iou import IOUTracker

        self.inner, self.fold = IOUTracker(), None

    def reset(self, info):
        self.fold = info.fold
        self.inner.reset(info)

    def update(self, detections, frame=None):
        if self.fold == 3 and FailsOnFold3.flag is not None and FailsOnFold3.flag.exists():
            raise RuntimeError("interrupted")
        return self.inner.update(detections, frame)

    def finish(self):
        return self.inner.finish()


def test_an_interrupted_update_resumes_its_finished_cells(tmp_path, capsys, monkeypatch):
    """A failed --update keeps its work folder under the cache; the next one reuses the finished cells (same keys)
    and writes the row a full run writes; then the folder is gone."""
    monkeypatch.setenv("MOT_BENCH_CACHE", str(tmp_path / "cache"))
    flag = tmp_path / "fail"
    flag.touch()
    monkeypatch.setattr(FailsOnFold3, "flag", flag)
    board = tmp_path / "board"
    board.mkdir()
    decl = {"method": "flaky", "tracker": f"{__name__}:FailsOnFold3", "detector": "oracle", "folds": "all",
            "check_folds": [0], "tolerance": 0.0}
    (board / "methods.json").write_text(json.dumps({"benchmark": "synthetic:tiny", "tasks": {"tracking": [decl]}}))
    assert main(["leaderboard", "--update", "--leaderboard", str(board)]) != 0
    kept = list((tmp_path / "cache" / "leaderboard-runs").iterdir())
    assert len(kept) == 1 and list((kept[0] / "cells").glob("fold0__*.json"))
    capsys.readouterr()
    flag.unlink()
    assert main(["leaderboard", "--update", "--leaderboard", str(board)]) == 0
    assert "flaky: resuming the interrupted update in" in capsys.readouterr().err and not kept[0].exists()
    resumed = json.loads((board / "synthetic-tiny" / "pdestre-v1" / "tracking.json").read_text())["rows"][0]
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    (fresh / "methods.json").write_text((board / "methods.json").read_text())
    assert main(["leaderboard", "--update", "--leaderboard", str(fresh)]) == 0
    again = json.loads((fresh / "synthetic-tiny" / "pdestre-v1" / "tracking.json").read_text())["rows"][0]
    assert resumed["folds"] == again["folds"] and resumed["metrics"] == again["metrics"]
