"""Issue #17 item 5: a model is checked against the data it is applied to (mot_bench.data.fingerprint).

The committed checkpoints were trained on ``synthetic``; applied to ``synthetic:tiny`` (other people, ids numbered
alike) today's main reports mean-direction accuracy, ReID-Acc and one-dataset OOD scores without a word."""
from __future__ import annotations

import json

import pytest

from mot_bench.cli import main
from mot_bench.data.formats import traits_of
from mot_bench.data.sequence import Dataset, GroundTruth, Sequence, SequenceInfo
from mot_bench.data.fingerprint import (
    dataset_fingerprint, differences, model_mismatch, recorded_fingerprint,
)
from paths import REPO

MODELS = REPO / "mot_bench" / "models"
COMMITTED_META = {"variant": "default", "seed": 0, "generator_version": 2}


def _dataset(kind: str = "synthetic", ids=(1, 2, 3), meta=None, spec: str = "synthetic") -> Dataset:
    gt = GroundTruth(frames=[1] * len(ids), ids=list(ids), boxes=[[0, 0, 10, 20]] * len(ids))
    seqs = {"a": Sequence(SequenceInfo("a", 30.0, 64, 48, 1, kind), gt=gt)}
    return Dataset(spec=spec, kind=kind, sequences=seqs, meta=dict(COMMITTED_META if meta is None else meta),
                   traits=traits_of(kind))


def test_fingerprints_tell_people_apart():
    a = dataset_fingerprint(_dataset())
    assert a["kind"] == "synthetic" and a["variant"] == "default" and a["identity_count"] == 3
    assert differences(a, dataset_fingerprint(_dataset())) == []
    other = dataset_fingerprint(_dataset(ids=(1, 2, 4)))
    assert differences(a, other) == [f"identities {a['identities']!r} vs {other['identities']!r}"]
    tiny = dataset_fingerprint(_dataset(meta={**COMMITTED_META, "variant": "tiny"}, spec="synthetic:tiny"))
    assert differences(a, tiny) == ["variant 'default' vs 'tiny'"]
    mot = dataset_fingerprint(_dataset(kind="mot", spec="mot:/x"))
    assert "identities" not in mot and differences(a, mot) == ["kind 'synthetic' vs 'mot'"]


def test_committed_checkpoints_fingerprint_is_derived_from_their_training_config():
    config = json.loads((MODELS / "vmf_vos" / "fold0" / "config.json").read_text())
    assert "fingerprint" not in config  # trained before fingerprints: derived, never retrained
    fp = recorded_fingerprint(config)
    assert fp["derived"] and (fp["kind"], fp["variant"], fp["seed"], fp["generator_version"]) == ("synthetic", "default", 0, 2)
    assert model_mismatch(config, _dataset()) is None  # the embedded benchmark's own people
    tiny = _dataset(meta={**COMMITTED_META, "variant": "tiny"}, spec="synthetic:tiny")
    assert "variant 'default' vs 'tiny'" in model_mismatch(config, tiny)
    assert model_mismatch({"model": "vmf"}, tiny) is None  # nothing recorded: not judged
    assert recorded_fingerprint({"dataset": "synthetic:tiny"})["variant"] == "tiny"


def test_training_records_the_fingerprint(cache, tmp_path):
    out = tmp_path / "m"
    assert main(["train", "--dataset", "synthetic:tiny", "--epochs", "1", "--per-identity", "2", "--batch-size", "16",
                 "--threads", "1", "--out", str(out), "--no-progress", "--no-validation"]) == 0
    fp = json.loads((out / "config.json").read_text())["fingerprint"]
    from mot_bench.data.specs import load_dataset

    assert fp == dataset_fingerprint(load_dataset("synthetic:tiny")) and fp["variant"] == "tiny"


def test_reid_of_a_model_of_other_people_warns_and_drops_mean_direction(cache, capsys):
    assert main(["reid", "--model", "vmf", "--dataset", "synthetic:tiny", "--fold", "0", "--json"]) == 0
    captured = capsys.readouterr()
    assert "whose people differ (variant 'default' vs 'tiny')" in captured.err
    data = json.loads(captured.out)
    assert data["MeanDirection"] is None and data["folds"][0]["MeanDirection"] is None and data["mAP"] > 0


def test_ood_of_a_model_of_other_people(cache, capsys):
    assert main(["ood", "--scorer", "vos", "--model", "vmf_vos", "--setting", "one-dataset",
                 "--dataset", "synthetic:tiny"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "whose people differ" in err and "--dataset synthetic:tiny" in err
    assert main(["ood", "--scorer", "knn", "--model", "vmf_vos", "--dataset", "synthetic:tiny", "--json"]) == 0
    captured = capsys.readouterr()
    assert "mot-bench: warning:" in captured.err and "whose people differ" in captured.err
    assert 0.0 <= json.loads(captured.out)["AUC-PR"] <= 1.0


def test_vmf_tracker_with_an_encoder_of_other_people_reports_no_reid_acc(cache, tmp_path, capsys):
    if not (MODELS / "tracking" / "vmf" / "fold0" / "model.pt").is_file():
        pytest.skip("committed tracking encoder not in this checkout")
    assert main(["run", "--tracker", "vmf", "--dataset", "synthetic:tiny", "-o", str(tmp_path / "o"), "--json"]) == 0
    captured = capsys.readouterr()
    assert "ReID-Acc, OOD-AUC-PR and UnknownAsKnown are not reported" in captured.err
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    row = next(iter(metrics["sequences"].values()))
    assert row["ReID-Acc"] is None and row["OOD-AUC-PR"] is None and 0 < row["MOTA"] <= 1
    assert "openworld" not in row.get("counts", {})
