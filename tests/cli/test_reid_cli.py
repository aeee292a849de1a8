"""``mot-bench train`` and ``mot-bench reid`` end to end on small datasets."""
from __future__ import annotations

import json
import shlex

import pytest

from mot_bench.parallel import Executor
from mot_bench.cli import main
from mot_bench.cli.reid_cmd import evaluate_folds, format_report
from mot_bench.reid.data import fold_patches
from mot_bench.reid.train import TrainSettings, train_model
from builders import multi_day_dataset



def test_train_command_on_synthetic_tiny(cache, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "--dataset", "synthetic:tiny", "--epochs", "1", "--per-identity", "3", "--batch-size", "16",
            "--threads", "1", "--seed", "5", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    config = json.loads((out / "config.json").read_text())
    assert {"model.pt", "config.json", "history.json", "resume.pt"} <= {p.name for p in out.iterdir()}
    assert config["dataset"] == "synthetic:tiny" and config["fold"] == 0 and config["seed"] == 5
    assert config["threads"] == 1 and config["model"] == "vmf" and config["versions"]["torch"]
    # the recorded command reproduces the run: same weights
    again = tmp_path / "again"
    recorded = shlex.split(config["command"])
    assert recorded[:2] == ["mot-bench", "train"]
    recorded[recorded.index("--out") + 1] = str(again)
    assert main(recorded[1:] + ["--no-progress"]) == 0
    assert (again / "model.pt").read_bytes() == (out / "model.pt").read_bytes()
    err = capsys.readouterr().err
    assert "learning patches" in err and "epoch 1/1 loss" in err


def test_train_command_errors_are_one_line(cache, tmp_path, capsys):
    assert main(["train", "--dataset", "synthetic:tiny", "--epochs", "0", "--out", str(tmp_path)]) == 2
    assert "--epochs must be >= 1" in capsys.readouterr().err
    assert main(["train", "--dataset", "synthetic:tiny", "--epochs", "1", "--resume", "--out", str(tmp_path / "x"),
                 "--per-identity", "2", "--threads", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "nothing to resume" in err[-1]  # the fold summary line, then the error
    # an interrupted run's folder (resume.pt, no model.pt) is not restarted over: one line, its state kept
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "resume.pt").write_bytes(b"state of an interrupted run")
    assert main(["train", "--dataset", "synthetic:tiny", "--epochs", "1", "--out", str(tmp_path / "x"),
                 "--per-identity", "2", "--threads", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "holds an interrupted run" in err[-1] and "--resume" in err[-1]
    assert (tmp_path / "x" / "resume.pt").read_bytes() == b"state of an interrupted run"


def test_reid_scores_folds_and_guards_against_leakage(cache, tmp_path, capsys):
    ds = multi_day_dataset(n_ids=6, days=4, frames=4)
    root = tmp_path / "per_fold"
    for k in (0, 1):
        parts = fold_patches(ds, k, per_identity=3)
        train_model(TrainSettings(epochs=1, batch_size=8, threads=1), parts.learning, root / f"fold{k}",
                    extra_config={"dataset": ds.spec, "fold": k, "per_identity": 3}, progress=False, log=lambda m: None)
    out = evaluate_folds(str(root), ds)
    out.pop("_results")
    assert [f["fold"] for f in out["folds"]] == [0, 1]
    for key in ("mAP", "Rank-1", "Rank-20", "MeanDirection"):
        assert 0.0 <= out[key] <= 1.0 and out["std"][key] >= 0.0
    assert "mean" in format_report(out) and "MeanDirection" in format_report(out)
    parallel = evaluate_folds(str(root), ds, executor=Executor("local", 2))  # folds in two processes: the same numbers
    parallel.pop("_results")
    assert parallel == out
    # one fold's checkpoint scored on another fold of the same data would test on training data
    with pytest.raises(Exception, match="overlap its training data"):
        evaluate_folds(str(root / "fold0"), ds, "1")
    parts = fold_patches(ds, 0, per_identity=3)
    train_model(TrainSettings(epochs=1, batch_size=8, threads=1), parts.learning, tmp_path / "tracker",
                extra_config={"dataset": ds.spec, "fold": 0, "protocol_task": "tracking"}, progress=False,
                log=lambda m: None)
    with pytest.raises(Exception, match="learning videos of a tracking fold"):
        evaluate_folds(str(tmp_path / "tracker"), ds)
    single = evaluate_folds(str(root / "fold1"), ds)
    assert [f["fold"] for f in single["folds"]] == [1]
    json.dumps({k: v for k, v in single.items() if k != "_results"})  # JSON-serialisable


def test_reid_command_bad_checkpoint(cache, tmp_path, capsys):
    assert main(["reid", "--model", str(tmp_path / "nope"), "--dataset", "synthetic:tiny"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no such checkpoint folder" in err
    from mot_bench.reid.toy import toy_patches

    train_model(TrainSettings(epochs=1, batch_size=8, threads=1), toy_patches(4, 4), tmp_path / "m" / "fold0",
                progress=False, log=lambda m: None)
    assert main(["reid", "--model", str(tmp_path / "m"), "--dataset", "synthetic:tiny", "--fold", "7"]) == 2
    assert "--fold 7 is out of range: valid folds are 0..4" in capsys.readouterr().err
