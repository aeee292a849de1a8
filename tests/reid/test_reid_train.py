"""Training (algorithm 1 and ArcFace), determinism, exact --resume, checkpoints and the embed API."""
from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from mot_bench.errors import ConfigError, MotBenchError
from mot_bench.reid.checkpoint import load_model
from mot_bench.training.checkpoint import CheckpointError
from mot_bench.reid.embed import embed_patches, load_encoder
from mot_bench.reid.losses import estimate_mean_directions
from mot_bench.reid.toy import toy_patches
from mot_bench.reid.train import TrainSettings, train_model


@pytest.fixture(scope="module")
def toy():
    data = toy_patches(n_ids=6, per_id=9, n_cams=3, seed=1)
    return data.select(data.cams == 0), data.select(data.cams == 1), data.select(data.cams == 2)


def _settings(**kw) -> TrainSettings:
    base = dict(model="vmf", epochs=3, batch_size=6, lr=2e-3, seed=3, threads=1)
    return TrainSettings(**{**base, **kw})


def _same_state(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_vmf_training_is_deterministic_and_means_match_eq8(tmp_path, toy):
    learn, gallery, query = toy
    r1 = train_model(_settings(epochs=2), learn, tmp_path / "a", (gallery, query), progress=False, log=lambda m: None)
    r2 = train_model(_settings(epochs=2), learn, tmp_path / "b", (gallery, query), progress=False, log=lambda m: None)
    assert _same_state(r1.model.state_dict(), r2.model.state_dict())
    # the saved means are eq. 8 applied to the saved network over all training patches
    emb = embed_patches(r1.model.encoder, learn.patches)
    labels = torch.from_numpy(np.searchsorted(np.array(r1.config["identities"]), learn.pids))
    assert torch.allclose(r1.model.head.means, estimate_mean_directions(emb, labels, 6), atol=1e-6)
    hist = json.loads((tmp_path / "a" / "history.json").read_text())
    assert [h["epoch"] for h in hist] == [1, 2] and all("mean_shift" in h and "mAP" in h for h in hist)
    assert r1.config["validation"]["MeanDirection"] is not None
    # another seed gives other weights (the test above can fail)
    r3 = train_model(_settings(epochs=2, seed=4), learn, tmp_path / "c", progress=False, log=lambda m: None)
    assert not _same_state(r1.model.state_dict(), r3.model.state_dict())


@pytest.mark.parametrize("kind", ["vmf", "arcface"])
def test_resume_gives_the_same_final_weights(tmp_path, toy, kind):
    learn, gallery, query = toy
    full = train_model(_settings(model=kind, epochs=3), learn, tmp_path / "full", progress=False, log=lambda m: None)
    train_model(_settings(model=kind, epochs=2), learn, tmp_path / "part", progress=False, log=lambda m: None)
    resumed = train_model(_settings(model=kind, epochs=3), learn, tmp_path / "part", resume=True, progress=False,
                          log=lambda m: None)
    assert _same_state(full.model.state_dict(), resumed.model.state_dict())
    assert [h["loss"] for h in full.history] == [h["loss"] for h in resumed.history]
    loaded, config = load_model(tmp_path / "part" / "model.pt")
    assert _same_state(loaded.state_dict(), full.model.state_dict()) and config["epochs"] == 3


def test_resume_refuses_changed_settings_and_missing_state(tmp_path, toy):
    learn = toy[0]
    train_model(_settings(epochs=1), learn, tmp_path / "r", progress=False, log=lambda m: None)
    with pytest.raises(CheckpointError, match="cannot resume, kappa was 15.0 and is now 20.0"):
        train_model(_settings(epochs=2, kappa=20.0), learn, tmp_path / "r", resume=True, progress=False)
    with pytest.raises(CheckpointError, match="nothing to resume"):
        train_model(_settings(epochs=2), learn, tmp_path / "empty", resume=True, progress=False)
    # an interrupted run (its per-epoch state, no model.pt yet) is never overwritten by a fresh start
    (tmp_path / "r" / "model.pt").unlink()
    state = (tmp_path / "r" / "resume.pt").read_bytes()
    with pytest.raises(CheckpointError, match="holds an interrupted run .* continue it with --resume"):
        train_model(_settings(epochs=2), learn, tmp_path / "r", progress=False)
    assert (tmp_path / "r" / "resume.pt").read_bytes() == state
    resumed = train_model(_settings(epochs=2), learn, tmp_path / "r", resume=True, progress=False, log=lambda m: None)
    assert [h["epoch"] for h in resumed.history] == [1, 2]


def test_arcface_trains_class_weights_and_reports_no_mean_direction(tmp_path, toy):
    learn, gallery, query = toy
    r = train_model(_settings(model="arcface", epochs=1), learn, tmp_path / "arc", (gallery, query), progress=False,
                    log=lambda m: None)
    assert r.config["validation"]["MeanDirection"] is None
    enc = load_encoder(tmp_path / "arc")
    assert enc.kind == "arcface" and enc.mean_directions is None and enc.class_directions.shape == (6, 128)


def test_encoder_api_embeds_frames_and_predicts_identities(tmp_path, toy):
    learn = toy[0]
    train_model(_settings(epochs=2), learn, tmp_path / "m", progress=False, log=lambda m: None)
    enc = load_encoder(tmp_path / "m", expected_kind="vmf")
    emb = enc.embed(learn.patches[:20])
    assert emb.shape == (18, 128) and emb.dtype == np.float32
    assert np.allclose(np.linalg.norm(emb, axis=1), 1.0, atol=1e-5)
    assert enc.embed(np.zeros((0, 64, 48, 3), dtype=np.uint8)).shape == (0, 128)
    # batch composition does not change a patch's embedding (eval-mode batch norm)
    assert np.allclose(enc.embed(learn.patches[3:4]), emb[3:4], atol=1e-5)
    means = enc.mean_directions
    assert means.shape == (6, 128) and list(enc.identities) == [1, 2, 3, 4, 5, 6]
    pids, cos = enc.nearest_identity(emb)
    assert pids.shape == (18,) and np.all(cos <= 1.0 + 1e-6)
    with pytest.raises(ConfigError, match="shape"):
        enc.embed(np.zeros((3, 32, 32, 3), dtype=np.uint8))


def test_bad_checkpoints_are_one_line_errors(tmp_path, toy):
    train_model(_settings(epochs=1), toy[0], tmp_path / "ok", progress=False, log=lambda m: None)
    with pytest.raises(CheckpointError, match="no such checkpoint folder"):
        load_model(tmp_path / "missing")
    with pytest.raises(CheckpointError, match="holds a 'vmf' model, not 'arcface'"):
        load_model(tmp_path / "ok", expected_kind="arcface")

    def variant(name, weights=None, config_edit=None):
        d = tmp_path / name
        d.mkdir()
        (d / "model.pt").write_bytes(weights if weights is not None else (tmp_path / "ok" / "model.pt").read_bytes())
        config = json.loads((tmp_path / "ok" / "config.json").read_text())
        if config_edit:
            config_edit(config)
        (d / "config.json").write_text(json.dumps(config))
        return d

    cases = [
        (variant("corrupt", weights=b"not a zip file"), "unreadable torch file"),
        (variant("truncated", weights=(tmp_path / "ok" / "model.pt").read_bytes()[:500]), "unreadable torch file"),
        (variant("version", config_edit=lambda c: c.update(format_version=99)), "format version 99"),
        (variant("kind", config_edit=lambda c: c.update(model="vos")), "model kind 'vos'"),
        (variant("arch", config_edit=lambda c: c.update(embedding_dim=64)), "has shape"),
        (variant("classes", config_edit=lambda c: c.update(identities=[1, 2, 3])), "has shape"),
    ]
    for path, message in cases:
        with pytest.raises(CheckpointError, match=message) as info:
            load_model(path)
        assert "\n" not in str(info.value) and str(path) in str(info.value)
    # a pickle that would run code is refused by weights_only loading
    evil = tmp_path / "evil.pt"
    import pickle

    class Boom:
        def __reduce__(self):
            return (print, ("executed",))

    evil.write_bytes(pickle.dumps(Boom()))
    with pytest.raises(CheckpointError, match="unreadable torch file"):
        load_model(variant("pickle", weights=evil.read_bytes()))
    (tmp_path / "noconf").mkdir()
    with pytest.raises(CheckpointError, match="config is missing"):
        load_model(tmp_path / "noconf")
    assert issubclass(CheckpointError, MotBenchError)


@pytest.mark.parametrize("field, value, message", [
    ("epochs", 0, "--epochs must be >= 1, got 0"),
    ("batch_size", 1, "--batch-size must be >= 2"),
    ("lr", float("nan"), "--lr must be a positive number, got nan"),
    ("lr", -1.0, "--lr must be a positive number"),
    ("lr_step", 0, "--lr-step must be >= 1, got 0"),
    ("lr_gamma", 1.5, r"--lr-gamma must be in \(0, 1\], got 1.5"),
    ("threads", 0, "--threads must be >= 1, got 0"),
    ("embedding_dim", 1, "--embedding-dim must be >= 2, got 1"),
])
def test_every_trainer_checks_its_schedule_alike(field, value, message):
    """vMF/ArcFace and SimCLR share one schedule check (mot_bench.training.schedule): same option, same error."""
    from mot_bench.reid.simclr import SimCLRSettings

    for settings in (TrainSettings, SimCLRSettings):
        with pytest.raises(ConfigError, match=message):
            settings(**{field: value}).resolved()


def test_unset_schedule_fields_take_the_backbone_schedule_and_set_ones_stay():
    from mot_bench.reid.defaults import DEFAULT_SCHEDULES, SIMCLR_SCHEDULE
    from mot_bench.reid.simclr import SimCLRSettings

    s = TrainSettings(backbone="wrn50_2", lr=0.01).resolved()
    assert (s.epochs, s.lr, s.lr_step, s.lr_gamma) == (DEFAULT_SCHEDULES["wrn50_2"]["epochs"], 0.01,
                                                       DEFAULT_SCHEDULES["wrn50_2"]["lr_step"],
                                                       DEFAULT_SCHEDULES["wrn50_2"]["lr_gamma"])
    c = SimCLRSettings(epochs=3).resolved()
    assert (c.epochs, c.lr) == (3, SIMCLR_SCHEDULE["lr"])
    assert TrainSettings().epochs is None  # resolving returns a copy; the given settings are left as they were


def test_settings_validation():
    with pytest.raises(ConfigError, match="--epochs must be >= 1"):
        TrainSettings(epochs=0).resolved()
    with pytest.raises(ConfigError, match="--model must be one of vmf, arcface"):
        TrainSettings(model="softmax").resolved()
    s = TrainSettings(backbone="wrn50_2").resolved()
    assert (s.epochs, s.lr, s.lr_step, s.lr_gamma, s.batch_size) == (50, 0.2, 25, 0.5, 64)  # thesis 6.2.1.3


def test_device_is_checked():
    from mot_bench.training.loop import resolve_device

    assert resolve_device("cpu").type == "cpu"
    with pytest.raises(ConfigError, match="not a torch device"):
        resolve_device("gpu0")
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="CUDA is not available"):
            resolve_device("cuda")
