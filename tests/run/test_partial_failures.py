"""Issue #17 item 2: a failed fold or method makes the result partial: it stops the command, or with --keep-going
is listed (``"failed": [{"fold"|"method": ..., "reason": ...}]``, ``"partial": true``) and exits 1."""
from __future__ import annotations

import json

import pytest

from mot_bench.cli import main
from mot_bench.cli.reid_cmd import evaluate_folds, format_report
from mot_bench.partial import failure, guarded, mark
from mot_bench.reid.data import fold_patches
from mot_bench.reid.train import TrainSettings, train_model


def test_partial_helpers_shape():
    assert failure("fold", 3, "bad\n  thing") == {"fold": 3, "reason": "bad thing"}
    assert mark({}, []) == {"failed": [], "partial": False}
    assert guarded(int, "7") == (7, None)
    value, reason = guarded(int, "x")
    assert value is None and reason.startswith("ValueError: invalid literal")


def _per_fold_models(ds, root, folds=(0, 1)):
    for k in folds:
        parts = fold_patches(ds, k, per_identity=3)
        train_model(TrainSettings(epochs=1, batch_size=8, threads=1), parts.learning, root / f"fold{k}",
                    extra_config={"dataset": ds.spec, "fold": k, "per_identity": 3}, progress=False, log=lambda m: None)
    return root


def test_reid_failed_fold_stops_or_is_partial(cache, tmp_path):
    from builders import multi_day_dataset

    ds = multi_day_dataset(n_ids=6, days=4, frames=4)
    root = _per_fold_models(ds, tmp_path / "m")
    (root / "fold1" / "model.pt").write_bytes(b"not a checkpoint")
    from mot_bench.training.checkpoint import CheckpointError

    with pytest.raises(CheckpointError):
        evaluate_folds(str(root), ds, "0,1")
    out = evaluate_folds(str(root), ds, "0,1", keep_going=True)
    results = out.pop("_results")
    assert [r["fold"] for r in results] == [0] and [f["fold"] for f in out["folds"]] == [0]
    assert out["partial"] is True and [f["fold"] for f in out["failed"]] == [1] and out["failed"][0]["reason"]
    assert out["mAP"] == out["folds"][0]["mAP"]  # the mean is over the fold that finished
    assert "partial mean" in format_report(out)
    json.dumps(out)
    whole = evaluate_folds(str(root), ds, "0", keep_going=True)
    assert whole["partial"] is False and whole["failed"] == []


@pytest.fixture(scope="module")
def tiny_models(cache, tmp_path_factory):
    """vMF encoders of re-ID folds 0 and 1 of synthetic:tiny (1 epoch), fold 1's weights then broken."""
    from mot_bench.data.specs import load_dataset

    root = _per_fold_models(load_dataset("synthetic:tiny"), tmp_path_factory.mktemp("models"))
    (root / "fold1" / "model.pt").write_bytes(b"not a checkpoint")
    return root


def test_reid_cli_exit_status_and_json_of_a_partial_run(tiny_models, capsys):
    root = tiny_models
    argv = ["reid", "--model", str(root), "--dataset", "synthetic:tiny", "--fold", "0,1", "--json"]
    assert main(argv) == 2  # stops at the failing fold, one line
    assert capsys.readouterr().err.count("mot-bench: error:") == 1
    assert main(argv + ["--keep-going"]) == 1
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["partial"] is True and [f["fold"] for f in data["failed"]] == [1]
    assert "PARTIAL result: 1 of 2 folds failed" in captured.err
    assert main(argv + ["--allow-partial"]) == 0 and json.loads(capsys.readouterr().out)["partial"] is True


def test_ood_cli_exit_status_and_json_of_a_partial_run(tiny_models, tmp_path, capsys):
    argv = ["ood", "--scorer", "energy", "--model", str(tiny_models), "--dataset", "synthetic:tiny", "--fold", "0,1"]
    assert main(argv + ["--json"]) == 2
    assert capsys.readouterr().err.count("mot-bench: error:") == 1
    assert main(argv + ["--json", "--keep-going", "--out", str(tmp_path / "o")]) == 1
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert list(data["folds"]) == ["0"] and data["partial"] is True and [f["fold"] for f in data["failed"]] == [1]
    assert data["AUC-PR"] == data["folds"]["0"]["AUC-PR"]
    assert json.loads((tmp_path / "o" / "ood.json").read_text())["partial"] is True  # the report sees it too
    assert "PARTIAL result: 1 of 2 folds failed" in captured.err
    assert main(argv + ["--keep-going"]) == 1 and "partial mean" in capsys.readouterr().out


class CursedTracker:
    """A plain tracker that raises on every frame: its method fails at run time, not on load."""

    def reset(self, info):
        pass

    def update(self, detections, frame):
        raise RuntimeError("cursed")


def test_leaderboard_failed_method_stops_or_is_listed(cache, tmp_path, capsys):
    board = tmp_path / "board"
    board.mkdir()
    methods = {"benchmark": "synthetic:tiny", "tasks": {"tracking": [
        {"method": "IOU", "tracker": "iou", "detector": "oracle", "folds": "0", "check_folds": [0]},
        {"method": "Broken", "tracker": f"{__name__}:CursedTracker", "detector": "oracle", "folds": "0",
         "check_folds": [0]},
    ]}}
    (board / "methods.json").write_text(json.dumps(methods))
    argv = ["leaderboard", "--leaderboard", str(board)]
    assert main(argv + ["--update"]) == 2
    assert "cursed" in capsys.readouterr().err
    assert main(argv + ["--update", "--keep-going"]) == 1
    captured = capsys.readouterr()
    assert "failed: method tracking/Broken" in captured.err and "PARTIAL result: 1 of 2 methods failed" in captured.err
    rows = json.loads((board / "synthetic-tiny" / "pdestre-v1" / "tracking.json").read_text())["rows"]
    assert [r["method"] for r in rows] == ["IOU"]  # the failed method has no row, the other one is written
    # the committed IOU row's method now fails to re-run (its tracker raises)
    methods["tasks"]["tracking"][0]["tracker"] = f"{__name__}:CursedTracker"
    (board / "methods.json").write_text(json.dumps(methods))
    assert main(argv + ["--check", "--method", "IOU"]) == 2
    assert "cursed" in capsys.readouterr().err
    assert main(argv + ["--check", "--keep-going"]) == 1
    out = capsys.readouterr().out
    assert "tracking/IOU: re-run failed:" in out and "cursed" in out and "tracking/Broken: no committed row" in out


def test_a_declaration_naming_an_unknown_tracker_is_refused_on_load(tmp_path, capsys):
    """Declarations are checked when methods.json is read, before anything runs (--keep-going too): one line naming
    the file and the key."""
    board = tmp_path / "board"
    board.mkdir()
    (board / "methods.json").write_text(json.dumps({"benchmark": "synthetic:tiny", "tasks": {"tracking": [
        {"method": "IOU", "tracker": "iou", "params": ["t_min=x"], "folds": "0"},
    ]}}))
    for extra in ([], ["--keep-going"]):
        assert main(["leaderboard", "--leaderboard", str(board), "--update", *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "methods.json: tasks.tracking[0] (IOU).params: --param of tracker 'iou'" in err[0]
        assert "expected int" in err[0] and not (board / "synthetic-tiny").exists()
