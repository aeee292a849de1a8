"""SimCLR: NT-Xent against a loop, the seeded augmentations, training (determinism, resume), checkpoints, CLI."""
from __future__ import annotations

import json
import math
import shlex
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mot_bench.cli import main
from mot_bench.errors import ConfigError
from mot_bench.reid.checkpoint import PROBE, probe_embeddings
from mot_bench.training.checkpoint import CheckpointError
from mot_bench.reid.embed import DEFAULT_MODELS_DIR, embed_patches, load_encoder
from mot_bench.reid.models import patches_to_tensor
from mot_bench.reid.simclr import (
    AugmentSettings, SimCLRModel, SimCLRSettings, _gaussian_blur, _jitter_op, nt_xent, simclr_augment, train_simclr,
)
from mot_bench.reid.toy import toy_patches


def _loop_nt_xent(z1: np.ndarray, z2: np.ndarray, t: float) -> float:
    """The paper's definition, term by term: l(i, j) = -log exp(s_ij / t) / sum_{k != i} exp(s_ik / t)."""
    z = np.concatenate([z1, z2]).astype(np.float64)
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    n = len(z1)
    total = 0.0
    for i in range(2 * n):
        j = i + n if i < n else i - n
        denom = sum(math.exp(float(z[i] @ z[k]) / t) for k in range(2 * n) if k != i)
        total += -math.log(math.exp(float(z[i] @ z[j]) / t) / denom)
    return total / (2 * n)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 6), d=st.integers(2, 8), t=st.floats(0.05, 2.0), seed=st.integers(0, 10_000))
def test_nt_xent_equals_the_loop_definition(n, d, t, seed):
    rng = np.random.default_rng(seed)
    z1, z2 = rng.normal(size=(n, d)), rng.normal(size=(n, d))
    got = float(nt_xent(torch.from_numpy(z1), torch.from_numpy(z2), t))
    assert got == pytest.approx(_loop_nt_xent(z1, z2, t), rel=1e-9, abs=1e-9)


def test_nt_xent_rewards_agreeing_views_and_checks_inputs():
    z = torch.nn.functional.normalize(torch.randn(8, 16, generator=torch.Generator().manual_seed(0)), dim=1)
    other = torch.nn.functional.normalize(torch.randn(8, 16, generator=torch.Generator().manual_seed(1)), dim=1)
    assert float(nt_xent(z, z, 0.5)) < float(nt_xent(z, other, 0.5))
    with pytest.raises(ConfigError, match="temperature must be positive"):
        nt_xent(z, z, 0.0)
    with pytest.raises(ValueError, match="views must both be"):
        nt_xent(z, z[:4], 0.5)


@pytest.fixture(scope="module")
def batch() -> torch.Tensor:
    return patches_to_tensor(toy_patches(n_ids=4, per_id=4, seed=2).patches)


def test_augment_keeps_shape_dtype_range_and_is_reproducible(batch):
    a = simclr_augment(batch, torch.Generator().manual_seed(7))
    b = simclr_augment(batch, torch.Generator().manual_seed(7))
    c = simclr_augment(batch, torch.Generator().manual_seed(8))
    assert a.shape == batch.shape and a.dtype == batch.dtype
    assert float(a.min()) >= 0.0 and float(a.max()) <= 1.0
    assert torch.equal(a, b) and not torch.equal(a, c)
    assert not torch.allclose(a, batch, atol=0.05)  # it changes the patches
    # two views drawn one after the other from one generator differ (the positive pair is not trivial)
    g = torch.Generator().manual_seed(7)
    v1, v2 = simclr_augment(batch, g), simclr_augment(batch, g)
    assert torch.equal(v1, a) and not torch.equal(v1, v2)
    no_blur = simclr_augment(batch, torch.Generator().manual_seed(7), AugmentSettings(blur=False))
    assert no_blur.shape == batch.shape and not torch.equal(no_blur, a)
    assert simclr_augment(batch[:0], g).shape == (0, 3, 64, 48)
    with pytest.raises(ConfigError, match="expects \\(B, 3, H, W\\)"):
        simclr_augment(batch[:, :1], g)
    with pytest.raises(ConfigError, match="crop_min_scale"):
        AugmentSettings(crop_min_scale=0.0).check()


def test_colour_operations_and_blur_behave(batch):
    x = batch[:4]
    ones = torch.ones(4)
    assert torch.allclose(_jitter_op(x, 3, torch.zeros(4)), x, atol=1e-5)  # hue shift 0
    assert torch.allclose(_jitter_op(x, 3, ones), x, atol=1e-4)  # a full turn of the colour circle
    assert torch.allclose(_jitter_op(x, 0, 0.5 * ones), 0.5 * x)  # brightness is multiplicative
    grey = _jitter_op(x, 2, torch.zeros(4))  # saturation 0: every channel equals the luma
    assert torch.allclose(grey[:, 0], grey[:, 1], atol=1e-6) and torch.allclose(grey[:, 1], grey[:, 2], atol=1e-6)
    flat = _jitter_op(x, 1, torch.zeros(4))  # contrast 0: one value per patch
    assert torch.allclose(flat.amax(dim=(1, 2, 3)), flat.amin(dim=(1, 2, 3)), atol=1e-6)
    const = torch.full((2, 3, 64, 48), 0.3)
    assert torch.allclose(_gaussian_blur(const, torch.tensor([0.5, 2.0])), const, atol=1e-6)
    blurred = _gaussian_blur(x, torch.full((4,), 1.0))
    assert float((blurred[..., 1:] - blurred[..., :-1]).abs().mean()) < float((x[..., 1:] - x[..., :-1]).abs().mean())


def _settings(**kw) -> SimCLRSettings:
    base = dict(epochs=3, batch_size=16, lr=2e-3, seed=3, threads=1)
    return SimCLRSettings(**{**base, **kw})


def _same_state(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.fixture(scope="module")
def toy():
    return toy_patches(n_ids=4, per_id=8, n_cams=2, seed=1)


def _quiet(**kw):
    return dict(progress=False, log=lambda m: None, **kw)


def test_training_lowers_the_loss_is_deterministic_and_resume_exact(tmp_path, toy):
    full = train_simclr(_settings(), toy.patches, tmp_path / "full", **_quiet())
    losses = [h["loss"] for h in full.history]
    assert losses[-1] < losses[0]
    # an interrupted run resumed from its resume.pt ends with the same weights (so the run is deterministic too)
    train_simclr(_settings(epochs=2), toy.patches, tmp_path / "part", **_quiet())
    resumed = train_simclr(_settings(), toy.patches, tmp_path / "part", resume=True, **_quiet())
    assert _same_state(full.model.state_dict(), resumed.model.state_dict())
    assert [h["loss"] for h in full.history] == [h["loss"] for h in resumed.history]
    assert (tmp_path / "full" / "model.pt").read_bytes() == (tmp_path / "part" / "model.pt").read_bytes()
    other = train_simclr(_settings(seed=4, epochs=1), toy.patches, tmp_path / "c", **_quiet())
    assert not _same_state(full.model.state_dict(), other.model.state_dict())
    with pytest.raises(CheckpointError, match="cannot resume, temperature was 0.5 and is now 0.2"):
        train_simclr(_settings(epochs=4, temperature=0.2), toy.patches, tmp_path / "part", resume=True, **_quiet())
    with pytest.raises(CheckpointError, match="nothing to resume"):
        train_simclr(_settings(), toy.patches, tmp_path / "none", resume=True, **_quiet())


def test_settings_are_checked():
    with pytest.raises(ConfigError, match="--temperature must be positive"):
        SimCLRSettings(temperature=-1).resolved()
    with pytest.raises(ConfigError, match="--batch-size must be >= 2"):
        SimCLRSettings(batch_size=1).resolved()
    with pytest.raises(ConfigError, match="color_strength"):
        SimCLRSettings(color_strength=3.0).resolved()
    with pytest.raises(ConfigError, match="at least 2 training patches"):
        train_simclr(_settings(), toy_patches(1, 1).patches, "/nonexistent/never-written", **_quiet())


def test_checkpoint_loads_as_an_encoder_without_identities(tmp_path, toy):
    gallery, query = toy.select(toy.cams == 0), toy.select(toy.cams == 1)
    r = train_simclr(_settings(epochs=1), toy.patches, tmp_path / "m", validation=(gallery, query),
                     extra_config={"dataset": "toy"}, **_quiet())
    config = json.loads((tmp_path / "m" / "config.json").read_text())
    assert config["model"] == "simclr" and "identities" not in config and config["temperature"] == 0.5
    assert config["validation"]["MeanDirection"] is None and 0.0 <= config["validation"]["mAP"] <= 1.0
    enc = load_encoder(tmp_path / "m", expected_kind="simclr")
    assert isinstance(enc.model, SimCLRModel) and enc.kind == "simclr" and not enc.has_vos
    assert enc.mean_directions is None and len(enc.identities) == 0
    emb = enc.embed(toy.patches[:5])
    assert emb.shape == (5, 128) and np.allclose(np.linalg.norm(emb, axis=1), 1.0, atol=1e-5)
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)  # as the encoder runs each chunk of patches (mot_bench.threads.ThreadPolicy.map)
    try:
        assert np.array_equal(emb, embed_patches(r.model.encoder, toy.patches[:5]).numpy())  # projector dropped
    finally:
        torch.set_num_threads(before)
    for call in (lambda: enc.nearest_identity(emb), lambda: enc.class_directions, lambda: enc.logits(emb)):
        with pytest.raises(ConfigError, match="simclr encoder has no identities"):
            call()
    probe = json.loads((tmp_path / "m" / PROBE).read_text())
    np.testing.assert_allclose(np.array(probe_embeddings(enc.model)), np.array(probe["embeddings"]), atol=1e-6)
    with pytest.raises(CheckpointError, match="holds a 'simclr' model, not 'vmf'"):
        load_encoder(tmp_path / "m", expected_kind="vmf")
    state = torch.load(tmp_path / "m" / "model.pt", weights_only=True)
    assert any(k.startswith("projector.") for k in state)
    del state["projector.net.0.weight"]
    torch.save(state, tmp_path / "m" / "model.pt")
    with pytest.raises(CheckpointError, match="weights do not match the config's architecture"):
        load_encoder(tmp_path / "m")



def test_train_and_reid_commands_on_synthetic_tiny(cache, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "--model", "simclr", "--dataset", "synthetic:tiny", "--epochs", "1", "--per-identity", "3",
            "--batch-size", "16", "--threads", "1", "--temperature", "0.3", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["patch_source"] == "gt" and config["protocol_task"] == "reid" and config["temperature"] == 0.3
    err = capsys.readouterr().err
    assert "no labels used for training" in err and "epoch 1/1 loss" in err
    again = tmp_path / "again"
    recorded = shlex.split(config["command"])
    recorded[recorded.index("--out") + 1] = str(again)
    assert main(recorded[1:] + ["--no-progress"]) == 0
    assert (again / "model.pt").read_bytes() == (out / "model.pt").read_bytes()
    capsys.readouterr()
    assert main(["reid", "--model", str(out), "--dataset", "synthetic:tiny", "--json"]) == 0
    scores = json.loads(capsys.readouterr().out)
    assert scores["MeanDirection"] is None and scores["folds"][0]["model"] == "simclr"
    assert 0.0 <= scores["mAP"] <= 1.0 and 0.0 <= scores["Rank-1"] <= scores["Rank-20"] <= 1.0
    # bad combinations are one-line errors
    for extra, message in [(["--temperature", "0"], "--temperature must be positive"),
                           (["--protocol", "ood"], "simclr uses reid or tracking"),
                           (["--detector", "oracle"], "add --protocol tracking"),
                           (["--vos"], "--vos needs --model vmf")]:
        assert main(argv[:-3] + ["--out", str(tmp_path / "bad"), "--no-progress"] + extra) == 2
        assert message in capsys.readouterr().err


def _write_video(path: Path, frames: int = 8) -> list[str]:
    """Two coloured walkers on a textured background, and their boxes as MOTChallenge det lines."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (160, 120))
    rng = np.random.default_rng(0)
    background = rng.integers(60, 120, size=(120, 160, 3), dtype=np.uint8)
    lines = []
    for k in range(1, frames + 1):
        img = background.copy()
        for j, (colour, x0) in enumerate([((200, 40, 40), 10), ((40, 40, 200), 90)]):
            x, y = x0 + 3 * k, 30
            img[y:y + 64, x:x + 24] = colour
            img[y:y + 16, x + 6:x + 18] = (220, 190, 160)
            lines.append(f"{k},-1,{x},{y},24,64,0.9,-1,-1,-1")
        writer.write(cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    writer.release()
    return lines


def test_train_command_on_a_video_with_detector_patches(tmp_path, capsys):
    video = tmp_path / "walk.avi"
    dets = tmp_path / "dets"
    dets.mkdir()
    (dets / "walk.txt").write_text("\n".join(_write_video(video)) + "\n")
    out = tmp_path / "vid"
    argv = ["train", "--model", "simclr", "--dataset", f"video:{video}", "--detector", "file",
            "--detector-param", f"path={dets}", "--every", "2", "--epochs", "1", "--batch-size", "4",
            "--threads", "1", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["patch_source"] == "detector" and config["detector"] == "file" and config["every"] == 2
    assert config["patch_counts"] == {"learning": 8}  # frames 1, 3, 5, 7 x 2 walkers
    assert not config["validation"] and "fold" not in config  # no labels anywhere, no folds
    assert "walk: 8 detector patches from 4 frames" in capsys.readouterr().err
    assert load_encoder(out).embed(np.zeros((2, 64, 48, 3), np.uint8)).shape == (2, 128)
    assert main(argv[:5] + ["--patch-source", "gt", "--out", str(tmp_path / "x")]) == 2
    assert "has no ground truth" in capsys.readouterr().err


COMMITTED = sorted(p.parent for p in DEFAULT_MODELS_DIR.glob("**/simclr/fold*/model.pt"))


@pytest.mark.parametrize("folder", COMMITTED, ids=[str(p.relative_to(DEFAULT_MODELS_DIR)) for p in COMMITTED])
def test_committed_simclr_checkpoints_load_and_match_their_probe(folder: Path):
    enc = load_encoder(folder, expected_kind="simclr")
    config = enc.config
    assert config["dataset"] == "synthetic" and config["fold"] == int(folder.name[4:])
    assert config["command"].startswith("mot-bench train --model simclr ") and "identities" not in config
    assert config["protocol_task"] == ("tracking" if folder.parent.parent.name == "tracking" else "reid")
    assert (folder / "model.pt").stat().st_size < 5_000_000 and not (folder / "resume.pt").exists()
    probe = json.loads((folder / PROBE).read_text())
    np.testing.assert_allclose(np.array(probe_embeddings(enc.model)), np.array(probe["embeddings"]), atol=1e-5)
