"""Detector training on synthetic:tiny: determinism, exact --resume, best-epoch checkpoint, weights-only loading,
and the CLI (train, detect, replay through --detector file, run with the detector) with its bad inputs."""
from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from mot_bench.cli import main
from mot_bench.data.specs import load_dataset
from mot_bench.data.splits import tracking_split
from mot_bench.centernet.checkpoint import load_detector
from mot_bench.centernet.train import DetectorSettings, train_detector
from mot_bench.errors import ConfigError
from mot_bench.training.checkpoint import CheckpointError

TINY = dict(epochs=2, batch_size=4, lr=2e-3, lr_step=1, lr_gamma=0.5, seed=1, threads=1, frame_step=30,
            crop_height=64, crop_width=96, val_step=30)
TRAIN_ARGS = ["train", "--model", "detector", "--dataset", "synthetic:tiny", "--epochs", "2", "--batch-size", "4",
              "--frame-step", "30", "--crop", "64x96", "--val-step", "30", "--threads", "1", "--no-progress"]


@pytest.fixture(scope="module")
def tiny(cache):
    ds = load_dataset("synthetic:tiny")
    split = tracking_split(ds, 0)
    return ds, list(split.learning), list(split.validation)


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def _quiet(_: str) -> None:
    pass


def test_training_is_deterministic_keeps_the_best_epoch_and_resumes_exactly(tmp_path, tiny):
    ds, learning, validation = tiny
    full = train_detector(DetectorSettings(**{**TINY, "epochs": 3}), ds, learning, validation, tmp_path / "full",
                          progress=False, log=_quiet)
    again = train_detector(DetectorSettings(**{**TINY, "epochs": 3}), ds, learning, validation, tmp_path / "again",
                           progress=False, log=_quiet)
    assert [h["loss"] for h in full.history] == [h["loss"] for h in again.history]
    assert _same(full.model.state_dict(), again.model.state_dict())
    # interrupted after 2 epochs, resumed to 3: the same history and kept weights
    train_detector(DetectorSettings(**TINY), ds, learning, validation, tmp_path / "part", progress=False, log=_quiet)
    resumed = train_detector(DetectorSettings(**{**TINY, "epochs": 3}), ds, learning, validation, tmp_path / "part",
                             resume=True, progress=False, log=_quiet)
    assert [h["loss"] for h in resumed.history] == [h["loss"] for h in full.history]
    assert _same(resumed.model.state_dict(), full.model.state_dict())
    # model.pt holds the epoch with the best validation AP (the later one on ties), loaded weights-only
    best = max(full.history, key=lambda h: (h["AP"], h["epoch"]))
    loaded, config = load_detector(tmp_path / "full")
    assert config["best_epoch"] == best["epoch"] and config["validation"]["AP"] == best["AP"]
    assert _same(loaded.state_dict(), full.model.state_dict())
    other = train_detector(DetectorSettings(**{**TINY, "seed": 2}), ds, learning, None, tmp_path / "other",
                           progress=False, log=_quiet)
    assert not _same(other.model.state_dict(), full.model.state_dict())


def test_resume_refuses_changed_settings_and_a_folder_without_state(tmp_path, tiny):
    ds, learning, validation = tiny
    train_detector(DetectorSettings(**{**TINY, "epochs": 1}), ds, learning, validation, tmp_path / "a", progress=False,
                   log=_quiet)
    with pytest.raises(CheckpointError, match="lr was"):
        train_detector(DetectorSettings(**{**TINY, "lr": 1e-2}), ds, learning, validation, tmp_path / "a",
                       resume=True, progress=False, log=_quiet)
    with pytest.raises(CheckpointError, match="nothing to resume"):
        train_detector(DetectorSettings(**TINY), ds, learning, validation, tmp_path / "b", resume=True,
                       progress=False, log=_quiet)
    (tmp_path / "a" / "model.pt").unlink()  # as if killed before the end: a fresh start there is refused
    with pytest.raises(CheckpointError, match="holds an interrupted run"):
        train_detector(DetectorSettings(**TINY), ds, learning, validation, tmp_path / "a", progress=False, log=_quiet)
    with pytest.raises(ConfigError, match="--crop"):
        DetectorSettings(crop_height=100).check()


def test_bad_checkpoints_are_one_line_errors(tmp_path):
    with pytest.raises(CheckpointError, match="no config.json"):
        load_detector(tmp_path)
    (tmp_path / "config.json").write_text(json.dumps({"format": "mot-bench-reid-checkpoint"}))
    with pytest.raises(CheckpointError, match="not a mot-bench detector checkpoint"):
        load_detector(tmp_path)
    (tmp_path / "config.json").write_text(json.dumps({"format": "mot-bench-detector-checkpoint", "format_version": 1}))
    (tmp_path / "model.pt").write_bytes(b"not a torch file")
    with pytest.raises(CheckpointError, match="unreadable torch file"):
        load_detector(tmp_path)
    torch.save({"stem.0.weight": torch.zeros(1)}, tmp_path / "model.pt")
    with pytest.raises(CheckpointError, match="do not match"):
        load_detector(tmp_path)


@pytest.fixture(scope="module")
def trained(cache, tmp_path_factory):
    out = tmp_path_factory.mktemp("det") / "model"
    assert main(TRAIN_ARGS + ["--out", str(out)]) == 0
    return out


def test_cli_train_records_the_command_and_detect_replays_through_file(trained, tmp_path, capsys):
    config = json.loads((trained / "config.json").read_text())
    assert config["command"].startswith("mot-bench train --model detector --dataset synthetic:tiny --fold 0")
    assert config["protocol_task"] == "tracking" and config["fold"] == 0
    capsys.readouterr()
    det_dir = tmp_path / "dets"
    assert main(["detect", "--detector", "centernet", "--detector-param", f"model={trained}", "--detector-param",
                 "min_score=0.01", "--dataset", "synthetic:tiny", "--output", str(det_dir), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    for key in ("AP", "AP_small", "AP_medium", "AP_large", "Precision", "Recall", "fps"):
        assert key in first
    assert first["fps"] > 0 and (det_dir / "pr_curve.png").read_bytes()[:4] == b"\x89PNG"
    assert (det_dir / "metrics.json").is_file()
    files = sorted((det_dir / "fold0").glob("*.txt"))
    assert files and all(f.stat().st_size > 0 for f in files)
    assert main(["detect", "--detector", "file", "--detector-param", f"path={det_dir / 'fold0'}",
                 "--dataset", "synthetic:tiny", "--json"]) == 0
    replay = json.loads(capsys.readouterr().out)
    for key in ("AP", "AP_small", "AP_medium", "AP_large", "AP_occluded", "AP_visible", "Precision", "Recall"):
        assert replay[key] == first[key]


def test_tracking_on_the_detector_equals_tracking_on_its_replayed_files(trained, tmp_path, capsys):
    det_dir = tmp_path / "dets"
    assert main(["detect", "--detector", "centernet", "--detector-param", f"model={trained}",
                 "--dataset", "synthetic:tiny", "--output", str(det_dir), "--json"]) == 0
    capsys.readouterr()
    runs = []
    for detector, param in (("centernet", f"model={trained}"), ("file", f"path={det_dir / 'fold0'}")):
        assert main(["run", "--tracker", "iou", "--param", "sigma_h=0", "--param", "t_min=1", "--dataset",
                     "synthetic:tiny", "--detector", detector, "--detector-param", param, "--output",
                     str(tmp_path / detector), "--json"]) == 0
        runs.append({k: v for k, v in json.loads(capsys.readouterr().out).items() if k != "speed"})  # the machine's
    assert runs[0]["TP"] + runs[0]["FP"] > 0  # the tracker did output boxes
    assert runs[0] == runs[1]


@pytest.mark.parametrize("argv, message", [
    (["detect", "--detector", "centernet", "--fold", "7", "--dataset", "synthetic:tiny"],
     "no committed centernet detector for fold 7"),
    (["detect", "--detector", "centernet", "--fold", "0,7", "--dataset", "synthetic:tiny"],
     "no committed centernet detector for fold 7"),
    (["detect", "--detector", "centernet", "--detector-param", "model=/nonexistent", "--dataset", "synthetic:tiny"],
     "not a detector checkpoint folder"),
    (["detect", "--detector", "nosuch", "--dataset", "synthetic:tiny"], "unknown detector 'nosuch'"),
    (["detect", "--detector", "oracle", "--fold", "12", "--dataset", "synthetic:tiny"], "out of range"),
    (TRAIN_ARGS + ["--crop", "100x100"], "--crop must be HxW multiples of 16"),
    (TRAIN_ARGS + ["--crop", "big"], "--crop must be HxW"),
    (TRAIN_ARGS + ["--protocol", "reid"], "trains on a tracking fold"),
    (TRAIN_ARGS + ["--fold", "10"], "out of range"),
    (TRAIN_ARGS + ["--vos"], "--vos"),
])
def test_bad_input_is_one_line_and_exit_2(cache, argv, message, capsys, detector_fold0_only):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_oracle_detection_scores_are_seeded(cache, capsys):
    outs = []
    for seed in ("0", "0", "1"):
        assert main(["detect", "--detector", "oracle", "--dataset", "synthetic:tiny", "--seed", seed, "--json"]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    assert outs[0]["AP"] == outs[1]["AP"] != outs[2]["AP"]
    assert 0.5 < outs[0]["AP"] <= 1.0 and np.isfinite(outs[0]["Recall"])


def test_run_with_a_fold_lacking_its_detector_writes_nothing(cache, tmp_path, capsys, detector_fold0_only):
    """The missing checkpoint is found before the output folder is made (no config.json without results)."""
    out = tmp_path / "o"
    assert main(["run", "--tracker", "iou", "--detector", "centernet", "--fold", "3", "--dataset", "synthetic:tiny",
                 "-o", str(out)]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("mot-bench: note: ")]
    assert len(err) == 1 and "no committed centernet detector for fold 3" in err[0]
    assert not out.exists()


def test_weight_average_follows_the_weights_with_a_ramped_decay_and_round_trips():
    from mot_bench.training.ema import WeightAverage

    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Conv2d(1, 2, 1), torch.nn.BatchNorm2d(2))
    ema = WeightAverage(net, decay=0.9, ramp_steps=1.0)
    start = net[0].weight.detach().clone()
    with torch.no_grad():
        net[0].weight.add_(1.0)
    net[1].num_batches_tracked += 5
    ema.update(net)
    d = 0.9 * (1 - np.exp(-1.0))  # the first step's decay: ramped, so the average moves most of the way
    torch.testing.assert_close(ema.model[0].weight, start * d + (start + 1.0) * (1 - d))
    assert int(ema.model[1].num_batches_tracked) == 5  # integer buffers are copied, not averaged
    assert not any(p.requires_grad for p in ema.model.parameters())
    other = WeightAverage(net)
    other.load_state_dict(ema.state_dict())
    assert other.updates == 1 and _same(other.model.state_dict(), ema.model.state_dict())


def test_raw_weights_without_ema_differ_and_the_choice_must_match_on_resume(tmp_path, tiny):
    ds, learning, validation = tiny
    averaged = train_detector(DetectorSettings(**{**TINY, "epochs": 1}), ds, learning, None, tmp_path / "a",
                              progress=False, log=_quiet)
    raw = train_detector(DetectorSettings(**{**TINY, "epochs": 1, "ema": False}), ds, learning, None, tmp_path / "b",
                         progress=False, log=_quiet)
    assert not _same(averaged.model.state_dict(), raw.model.state_dict())
    with pytest.raises(CheckpointError, match="ema was"):
        train_detector(DetectorSettings(**{**TINY, "epochs": 2, "ema": False}), ds, learning, None, tmp_path / "a",
                       resume=True, progress=False, log=_quiet)


def test_several_folds_train_in_a_pool_like_one_at_a_time(cache, tmp_path, capfd):
    """--fold 0,1 --workers 2 writes DIR/fold0 and DIR/fold1, each the weights a single-fold run gets."""
    assert main(TRAIN_ARGS + ["--epochs", "1", "--fold", "0,1", "--workers", "2", "--out", str(tmp_path / "many")]) == 0
    out = capfd.readouterr()  # the workers print to the process's own stdout
    assert "fold 0: wrote" in out.out and "fold 1: wrote" in out.out
    assert main(TRAIN_ARGS + ["--epochs", "1", "--fold", "1", "--out", str(tmp_path / "one")]) == 0
    many, config = load_detector(tmp_path / "many" / "fold1")
    one, _ = load_detector(tmp_path / "one")
    assert _same(many.state_dict(), one.state_dict())
    assert " --fold 1 " in config["command"]  # each fold records the command that makes it alone


@pytest.mark.parametrize("argv, message", [
    (["train", "--model", "vmf", "--dataset", "synthetic:tiny", "--fold", "7"], "--fold 7 is out of range: valid folds are 0..4"),
    (["train", "--model", "vmf", "--dataset", "synthetic:tiny", "--fold", "x"], "or 'all', not 'x'"),
    (["train", "--model", "vmf", "--dataset", "synthetic:tiny", "--fold", "0,0"], "names fold 0 twice"),
    (TRAIN_ARGS + ["--fold", "0,0"], "names fold 0 twice"),
    (TRAIN_ARGS + ["--fold", "all", "--workers", "0"], "--workers 0"),
])
def test_bad_fold_selections_are_one_line_errors(cache, argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_detection_board_rows_update_check_and_catch_a_retrained_checkpoint(trained, tmp_path, capsys):
    board = tmp_path / "board"
    board.mkdir()
    methods = {"benchmark": "synthetic:tiny", "tasks": {"detection": [
        {"method": "learned", "detector": "centernet", "detector_params": [f"model={trained}"], "folds": "0,1",
         "check_folds": [1], "tolerance": 0.001},  # pool workers run 1 torch thread: float differences
        {"method": "oracle", "detector": "oracle", "folds": "0", "check_folds": [0], "tolerance": 0.0}]}}
    (board / "methods.json").write_text(json.dumps(methods))
    assert main(["leaderboard", "--update", "--leaderboard", str(board), "--workers", "2"]) == 0
    data = json.loads((board / "synthetic-tiny" / "pdestre-v1" / "detection.json").read_text())
    rows = {r["method"]: r for r in data["rows"]}
    assert set(rows["learned"]["folds"]) == {"0", "1"} and "AP" in rows["learned"]["std"]
    assert "fps" not in rows["learned"]["folds"]["0"] and rows["learned"]["folds"]["0"]["checkpoint_sha256"]
    assert rows["oracle"]["metrics"]["AP"] > 0.5 and "checkpoint_sha256" not in rows["oracle"]["folds"]["0"]
    md = (board / "synthetic-tiny" / "pdestre-v1" / "detection.md").read_text()
    assert "| oracle | 1 |" in md and "AP_small" in md
    capsys.readouterr()
    assert main(["leaderboard", "--check", "--leaderboard", str(board)]) == 0
    capsys.readouterr()
    assert main(["leaderboard", "--json", "--leaderboard", str(board)]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert {(r["task"], r["method"]) for r in listed} == {("detection", "learned"), ("detection", "oracle")}
    assert main(TRAIN_ARGS + ["--seed", "5", "--epochs", "1", "--out", str(trained)]) == 0  # same path, new weights
    capsys.readouterr()
    assert main(["leaderboard", "--check", "--leaderboard", str(board), "--method", "detection/learned"]) == 1
    assert "detection/learned fold 1 checkpoint_sha256" in capsys.readouterr().out


def test_bf16_on_a_cpu_that_only_emulates_it_is_said_not_switched(tmp_path, tiny, monkeypatch):
    """An AVX2-only CPU runs bf16 autocast ~10x slower than float32: the trainer says so and keeps bf16."""
    import mot_bench.centernet.train as train_module

    ds, learning, validation = tiny
    said: list[str] = []
    monkeypatch.setattr(train_module, "native_bfloat16", lambda: False)
    result = train_detector(DetectorSettings(**{**TINY, "epochs": 1, "precision": "bf16"}), ds, learning, None,
                            tmp_path / "emulated", progress=False, log=said.append)
    warnings = [line for line in said if "no native bfloat16" in line]
    assert len(warnings) == 1 and "--precision fp32" in warnings[0]
    assert result.config["precision"] == "bf16"
    assert train_module.bf16_warning(DetectorSettings(**{**TINY, "precision": "fp32"}), torch.device("cpu")) is None
    monkeypatch.setattr(train_module, "native_bfloat16", lambda: True)
    assert train_module.bf16_warning(DetectorSettings(**{**TINY, "precision": "bf16"}), torch.device("cpu")) is None
