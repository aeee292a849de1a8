"""``mot-bench ood`` end to end on synthetic:tiny with toy-trained checkpoints; ood.json read by the report."""
from __future__ import annotations

import json

import numpy as np
import pytest

from mot_bench.parallel import Executor
from mot_bench.cli import main
from mot_bench.data.specs import load_dataset
from mot_bench.data.splits import ood_split
from mot_bench.leaderboard import TASKS
from mot_bench.ood.data import fold_data
from mot_bench.reid.data import fold_patches
from mot_bench.reid.train import TrainSettings, train_model
from mot_bench.report import build_report

TINY = "synthetic:tiny"
TRAIN = ["--epochs", "1", "--per-identity", "3", "--batch-size", "16", "--threads", "1", "--no-progress"]



@pytest.fixture(scope="module")
def reid_model(cache, tmp_path_factory):
    """A vMF encoder trained 1 epoch on re-ID fold 0 of synthetic:tiny (what two-dataset evaluation needs)."""
    out = tmp_path_factory.mktemp("models") / "fold0"
    parts = fold_patches(load_dataset(TINY), 0, per_identity=3)
    train_model(TrainSettings(epochs=1, batch_size=16, threads=1), parts.learning, out,
                extra_config={"dataset": TINY, "fold": 0, "per_identity": 3, "protocol_task": "reid"},
                progress=False, log=lambda m: None)
    return out


def run_json(argv, capsys):
    code = main(argv + ["--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def test_two_dataset_end_to_end_and_report(reid_model, tmp_path, capsys):
    out_dir, plot_dir = tmp_path / "run", tmp_path / "plots"
    result = run_json(["ood", "--scorer", "maxcos", "--model", str(reid_model), "--dataset", TINY,
                       "--out", str(out_dir), "--plot", str(plot_dir)], capsys)
    fold = result["folds"]["0"]
    ds = load_dataset(TINY)
    assert fold["n_ood"] == sum(ds.meta["ood"]["counts"].values())  # every patch of the street acquisition
    parts = fold_patches(ds, 0, per_identity=3)
    assert fold["n_id"] == len(parts.gallery) + len(parts.query)
    for key in ("AUC-PR", "AUROC", "AUPR-OUT", "FPR95"):
        assert 0.0 <= fold[key] <= 1.0 and result[key] == fold[key] and result["std"][key] == 0.0
    assert sum(map(sum, fold["confusion"])) == fold["n_id"] + fold["n_ood"]
    assert fold["confusion"][1][1] >= 0.95 * fold["n_id"]  # default threshold: 95% of ID accepted
    assert result["setting"] == "two-dataset" and result["method"] == "maxcos"
    assert json.loads((out_dir / "ood.json").read_text()) == result
    config = json.loads((out_dir / "config.json").read_text())
    assert config["run"]["scorer"] == "maxcos" and config["run"]["dataset"] == TINY
    for name in ("ood_pr.png", "ood_confusion.png"):
        assert (plot_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = build_report([out_dir], tmp_path / "report", fmt="md")
    text = (tmp_path / "report" / "report.md").read_text()
    assert "OOD detection" in text and "two-dataset" in text and report is not None

    # the same second acquisition given explicitly as a CUHK03-NP folder gives the same numbers; a fixed
    # threshold (above every cosine) is used for the confusion matrix
    again = run_json(["ood", "--scorer", "maxcos", "--model", str(reid_model), "--dataset", TINY,
                      "--ood-data", ds.meta["ood_patch_root"], "--threshold", "2"], capsys)
    assert again["folds"]["0"]["AUC-PR"] == fold["AUC-PR"]
    assert again["folds"]["0"]["threshold"] == 2.0 and again["folds"]["0"]["confusion"] == [[fold["n_ood"], 0],
                                                                                          [fold["n_id"], 0]]


def test_one_dataset_with_an_ood_protocol_model(cache, reid_model, tmp_path, capsys):
    model = tmp_path / "ood-model"
    assert main(["train", "--dataset", TINY, "--protocol", "ood", "--fold", "0", "--out", str(model)] + TRAIN) == 0
    capsys.readouterr()
    result = run_json(["ood", "--scorer", "knn", "--param", "k=5", "--model", str(model), "--dataset", TINY,
                       "--setting", "one-dataset"], capsys)
    fold = result["folds"]["0"]
    ds = load_dataset(TINY)
    split = ood_split(ds, 0)
    data = fold_data(ds, 0, "one-dataset", per_identity=3)
    assert set(np.unique(data.ood_eval.pids).tolist()) == set(split.ood_identities)
    assert set(np.unique(data.fit.pids).tolist()) <= set(split.id_identities)
    assert fold["n_ood"] == len(data.ood_eval) and fold["n_id"] == len(data.id_eval)
    assert result["params"] == {"k": 5} and 0.0 <= fold["AUC-PR"] <= 1.0

    # a re-ID checkpoint of the same data learned the held-out identities: refused
    assert main(["ood", "--scorer", "knn", "--model", str(reid_model), "--dataset", TINY,
                 "--setting", "one-dataset"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "including the one-dataset OOD identities" in err


@pytest.mark.parametrize("argv, message", [
    (["--scorer", "nope"], "unknown ood scorer 'nope'"),
    (["--scorer", "knn", "--param", "k=x"], "--param k=x: expected int"),
    (["--scorer", "vos"], "'vos' needs a VOS uncertainty head"),
    (["--scorer", "knn", "--fold", "1"], "was trained on fold 0"),
    (["--scorer", "knn", "--fold", "9"], "--fold 9 is out of range"),
    (["--scorer", "knn", "--threshold", "nan"], "--threshold must be a finite number"),
    (["--scorer", "knn", "--workers", "0"], "--workers 0: must be >= 1"),
    (["--scorer", "knn", "--ood-data", "/nonexistent/cuhk03"], "OOD data folder does not exist"),
    (["--scorer", "knn", "--setting", "one-dataset", "--ood-data", "/tmp"], "--ood-data is for the two-dataset"),
])
def test_bad_input_is_one_line_exit_2(reid_model, capsys, argv, message):
    assert main(["ood", "--model", str(reid_model), "--dataset", TINY] + argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message in err, err


def test_missing_committed_checkpoint_names_the_train_command(cache, capsys, monkeypatch, tmp_path):
    import mot_bench.reid.embed

    monkeypatch.setattr(mot_bench.reid.embed, "DEFAULT_MODELS_DIR", tmp_path)  # a checkout without fold 4's models
    assert main(["ood", "--scorer", "vos", "--model", "vmf_vos", "--setting", "one-dataset", "--fold", "4",
                 "--dataset", TINY]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no committed 'vmf_vos' checkpoint for one-dataset fold 4" in err
    assert "mot-bench train --model vmf --vos --protocol ood --fold 4 --out mot_bench/models/ood/vmf_vos/fold4" in err


def test_leaderboard_update_and_check(reid_model, tmp_path):
    from mot_bench import leaderboard

    decl = {"method": "maxcos", "scorer": "maxcos", "model": str(reid_model), "setting": "two-dataset",
            "folds": "0", "check_folds": [0], "tolerance": 0.0}
    (tmp_path / "methods.json").write_text(json.dumps({"benchmark": TINY, "tasks": {"ood": [decl]}}))
    [row] = leaderboard.update(tmp_path, log=lambda m: None)
    assert set(row["folds"]["0"]) == {"AUC-PR", "AUROC", "AUPR-OUT", "FPR95", "n_id", "n_ood", "checkpoint_sha256"}
    assert row["config"]["scorer"] == "maxcos" and row["config"]["setting"] == "two-dataset"
    assert leaderboard.check(tmp_path, log=lambda m: None) == []  # the same checkpoint reproduces its row
    assert TASKS["ood"].runner == "mot_bench.leaderboard.tasks.ood:run"  # registered in the leaderboard's one place


def test_folder_of_fold_checkpoints(reid_model, capsys):
    root = str(reid_model.parent)  # holds fold0/ only
    result = run_json(["ood", "--scorer", "energy", "--model", root, "--dataset", TINY], capsys)
    assert list(result["folds"]) == ["0"] and result["folds"]["0"]["checkpoint"] == str(reid_model)
    assert main(["ood", "--scorer", "energy", "--model", root, "--dataset", TINY, "--fold", "all"]) == 2
    assert "no checkpoint for fold(s) 1, 2, 3, 4" in capsys.readouterr().err


def test_default_names_resolve_per_setting(cache):
    from mot_bench.ood.evaluate import resolve_models
    from mot_bench.reid.embed import DEFAULT_MODELS_DIR

    ds = load_dataset(TINY)
    for name, setting, folder in [("vmf_vos", "two-dataset", DEFAULT_MODELS_DIR / "vmf_vos" / "fold0"),
                                  ("vmf", "one-dataset", DEFAULT_MODELS_DIR / "ood" / "vmf" / "fold0")]:
        if not (folder / "model.pt").is_file():
            continue  # not committed in this checkout
        assert resolve_models(name, setting, [0], ds) == {0: folder}


def test_workers_give_the_sequential_numbers(reid_model, tmp_path, capsys):
    """Two folds scored in two processes equal the sequential run, scores and all; the embeddings come back."""
    import shutil

    from mot_bench.ood import evaluate as ood_evaluate

    root = tmp_path / "two_folds"
    shutil.copytree(reid_model, root / "fold0")
    parts = fold_patches(load_dataset(TINY), 1, per_identity=3)
    train_model(TrainSettings(epochs=1, batch_size=16, threads=1), parts.learning, root / "fold1",
                extra_config={"dataset": TINY, "fold": 1, "per_identity": 3, "protocol_task": "reid"},
                progress=False, log=lambda m: None)
    ood_evaluate._EMBEDDINGS.clear()
    parallel = ood_evaluate.evaluate("knn", TINY, str(root), fold_text="0,1", executor=Executor("local", 2))
    assert len(ood_evaluate._EMBEDDINGS) == 2  # the workers' embeddings are kept for the next scorer
    ood_evaluate._EMBEDDINGS.clear()
    sequential = ood_evaluate.evaluate("knn", TINY, str(root), fold_text="0,1", executor=Executor("local", 1))
    assert ood_evaluate.ood_json(parallel) == ood_evaluate.ood_json(sequential)
    for k in (0, 1):
        np.testing.assert_array_equal(parallel["_scores"][k][0], sequential["_scores"][k][0])
    cached = ood_evaluate.evaluate("knn", TINY, str(root), fold_text="0,1", executor=Executor("local", 2))  # from the kept embeddings
    assert ood_evaluate.ood_json(cached) == ood_evaluate.ood_json(sequential)
    cli = run_json(["ood", "--scorer", "energy", "--model", str(root), "--dataset", TINY, "--fold", "0,1",
                    "--workers", "2"], capsys)
    assert cli == run_json(["ood", "--scorer", "energy", "--model", str(root), "--dataset", TINY, "--fold", "0,1"],
                           capsys)
