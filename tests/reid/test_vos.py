"""Virtual Outlier Synthesis (thesis 6.1, algorithm 2): queues, shared covariance, sublevel-set sampling,
eq. 15/16, deterministic + resume-exact training, the uncertainty head, checkpoints and the encoder API."""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.stats import multivariate_normal

from mot_bench.errors import ConfigError
from mot_bench.reid import vos
from mot_bench.reid.checkpoint import load_model
from mot_bench.training.checkpoint import CONFIG, WEIGHTS, CheckpointError
from mot_bench.reid.embed import DEFAULT_MODELS_DIR, default_checkpoint, load_encoder
from mot_bench.reid.toy import toy_patches
from mot_bench.reid.train import TrainSettings, train_model

QUIET = {"progress": False, "log": lambda m: None}


def _settings(**kw) -> TrainSettings:
    base = dict(model="vmf", epochs=3, batch_size=8, lr=2e-3, lr_step=10, seed=3, threads=1, embedding_dim=16,
                vos=True, vos_queue=6, vos_samples=200, vos_epsilon=0.01, vos_warmup=1)
    return TrainSettings(**{**base, **kw})


def _same_state(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.fixture(autouse=True)
def one_thread():
    """Small tensor ops: one thread (on a shared, loaded machine two threads make them ~10x slower)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def toy():
    return toy_patches(n_ids=4, per_id=10, n_cams=2, seed=2)


# --- queues and the class-conditional Gaussians -------------------------------------------------------------

def test_queues_are_fifo_with_capacity_min_of_queue_and_patches():
    labels = torch.tensor([0] * 7 + [1] * 3)
    q = vos.ClassQueues.for_labels(labels, queue_size=5, dim=2, num_classes=2)
    assert q.capacity.tolist() == [5, 3]
    emb = torch.arange(20, dtype=torch.float32).reshape(10, 2)
    q.push(emb[:7], labels[:7])
    assert not q.full()  # identity 1 has no entry yet
    q.push(emb[7:], labels[7:])
    assert q.full()
    # identity 0 saw 7 embeddings: the two oldest were dropped
    assert sorted(q.contents(0)[:, 0].tolist()) == [4.0, 6.0, 8.0, 10.0, 12.0]
    assert sorted(q.contents(1)[:, 0].tolist()) == [14.0, 16.0, 18.0]
    with pytest.raises(ConfigError):
        vos.ClassQueues(torch.tensor([1, 4]), 2)


def test_shared_covariance_is_the_pooled_covariance_of_the_queues():
    rng = np.random.default_rng(0)
    caps = [5, 9, 7]
    q = vos.ClassQueues(torch.tensor(caps), 4)
    pushed: dict[int, list[np.ndarray]] = {k: [] for k in range(3)}
    for _ in range(4):  # more than fills every queue: only the most recent entries count
        labels = rng.integers(0, 3, size=6)
        emb = rng.normal(size=(6, 4)).astype(np.float32) + labels[:, None]
        q.push(torch.from_numpy(emb), torch.from_numpy(labels))
        for e, k in zip(emb, labels):
            pushed[int(k)].append(e)
    while not q.full():
        k = int(np.argmin([len(pushed[i]) - caps[i] for i in range(3)]))
        e = rng.normal(size=4).astype(np.float32)
        q.push(torch.from_numpy(e[None]), torch.tensor([k]))
        pushed[k].append(e)
    recent = [np.array(pushed[k][-caps[k]:], dtype=np.float64) for k in range(3)]
    means = np.array([r.mean(axis=0) for r in recent])
    centred = np.concatenate([r - m for r, m in zip(recent, means)])
    pooled = centred.T @ centred / len(centred)
    got_means, got_cov = q.gaussian(ridge=0.0)
    np.testing.assert_allclose(got_means.numpy(), means, atol=1e-6)
    np.testing.assert_allclose(got_cov.numpy(), pooled, atol=1e-6)
    _, with_ridge = q.gaussian()
    np.testing.assert_allclose(with_ridge.numpy(), pooled + vos.DEFAULT_RIDGE * np.eye(4), atol=1e-6)


def test_kept_samples_are_the_lowest_likelihood_candidates():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(5, 5))
    cov = torch.from_numpy(a @ a.T + 0.5 * np.eye(5))
    means = torch.from_numpy(rng.normal(size=(3, 5)))
    gen = torch.Generator().manual_seed(7)
    kept, candidates, logp, idx = vos.sample_outliers(means, cov, samples=400, keep=4, generator=gen,
                                                      return_candidates=True)
    assert kept.shape == (12, 5) and candidates.shape == (3, 400, 5)
    for k in range(3):
        ref = multivariate_normal(means[k].numpy(), cov.numpy()).logpdf(candidates[k].numpy())
        np.testing.assert_allclose(logp[k].numpy(), ref, rtol=1e-6, atol=1e-6)
        lowest = set(np.argsort(ref)[:4].tolist())
        assert set(idx[k].tolist()) == lowest
        assert ref[list(lowest)].max() < np.delete(ref, list(lowest)).min()  # a strict sublevel set
        np.testing.assert_allclose(kept[4 * k:4 * k + 4].numpy(), candidates[k, idx[k]].numpy(), atol=1e-5)
    # the same generator state draws the same outliers (seeded training)
    again = vos.sample_outliers(means, cov, 400, 4, torch.Generator().manual_seed(7))[0]
    assert torch.equal(again, kept)


def test_epsilon_is_the_kept_fraction():
    assert vos.kept_per_identity(1e-4, 1000) == 1  # at least one
    assert vos.kept_per_identity(1e-3, 1000) == 1
    assert vos.kept_per_identity(1e-2, 1000) == 10
    assert vos.kept_per_identity(0.015, 1000) == 15
    for bad in (0.0, 1.0, -1e-3):
        with pytest.raises(ConfigError, match="--vos-epsilon"):
            vos.kept_per_identity(bad, 1000)


# --- the uncertainty head and eq. 15 / 16 ----------------------------------------------------------------------

def _hand_id_logit(logits: np.ndarray, w: np.ndarray, a: float, b: float) -> np.ndarray:
    neg_energy = np.log((np.abs(w) * np.exp(logits)).sum(axis=1))
    return a * neg_energy + b


def test_novelty_and_total_loss_match_a_hand_computation():
    head = vos.VosHead(3)
    with torch.no_grad():
        head.energy_weight.copy_(torch.tensor([0.5, -0.2, 1.5]))  # |w|: a negative weight counts by its size
        head.logistic.weight.fill_(0.7)
        head.logistic.bias.fill_(-2.0)
    x = np.array([[3.0, 1.0, -1.0], [0.5, 2.5, 0.0]])
    v = np.array([[0.1, 0.2, 0.3], [-1.0, 0.0, 1.0], [2.0, 2.0, 2.0]])
    z_x, z_v = _hand_id_logit(x, np.array([0.5, -0.2, 1.5]), 0.7, -2.0), _hand_id_logit(v, np.array([0.5, -0.2, 1.5]), 0.7, -2.0)
    # eq. 15 as written, with theta_u . E(.) = -id_logit(.)
    want = np.mean(-np.log(1 / (1 + np.exp(z_v)))) + np.mean(-np.log(np.exp(z_x) / (1 + np.exp(z_x))))
    got = vos.novelty_loss(head, torch.tensor(x), torch.tensor(v)).detach()
    assert float(got) == pytest.approx(want, rel=1e-6)
    assert float(vos.total_loss(torch.tensor(1.25, dtype=torch.float64), got, 0.1)) == pytest.approx(1.25 + 0.1 * want)
    np.testing.assert_allclose(head.id_logit(torch.tensor(x)).detach().numpy(), z_x, rtol=1e-6)
    # stable for logits far beyond exp's range (kappa-scaled logits of a sharp model)
    big = head.id_logit(torch.tensor([[900.0, 899.0, 0.0]], dtype=torch.float64))
    assert torch.isfinite(big).all()
    # |w| = (0.5, 0.2, 1.5): log(0.5 e^900 + 0.2 e^899 + 1.5) = 900 + log(0.5 + 0.2 / e) (float32 parameters)
    assert float(big) == pytest.approx(0.7 * (900.0 + math.log(0.5 + 0.2 * math.exp(-1.0))) - 2.0, rel=1e-7)


def test_calibration_puts_the_threshold_between_id_and_outliers():
    head = vos.VosHead(2)
    id_logits, out_logits = torch.tensor([[10.0, 0.0], [9.0, 1.0]]), torch.tensor([[4.0, 4.0], [5.0, 3.0]])
    head.calibrate(id_logits, out_logits)
    assert bool(head.calibrated)
    assert (head.id_logit(id_logits) > 0).all() and (head.id_logit(out_logits) < 0).all()


# --- training ----------------------------------------------------------------------------------------------

def test_vos_training_is_deterministic_and_resume_exact(tmp_path, toy):
    full = train_model(_settings(), toy, tmp_path / "full", **QUIET)
    again = train_model(_settings(), toy, tmp_path / "again", **QUIET)
    assert _same_state(full.model.state_dict(), again.model.state_dict())
    assert any(k.startswith("vos_head.") for k in full.model.state_dict())
    assert [h["vos_synthesis_iterations"] for h in full.history][0] == 0  # warm-up epoch
    assert all(h["vos_synthesis_iterations"] > 0 for h in full.history[1:])
    train_model(_settings(epochs=2), toy, tmp_path / "part", **QUIET)
    resumed = train_model(_settings(), toy, tmp_path / "part", resume=True, **QUIET)
    assert _same_state(full.model.state_dict(), resumed.model.state_dict())
    assert [h["loss"] for h in full.history] == [h["loss"] for h in resumed.history]
    other = train_model(_settings(seed=4), toy, tmp_path / "other", **QUIET)
    assert not _same_state(full.model.state_dict(), other.model.state_dict())
    # a resume with other VOS settings is refused
    with pytest.raises(CheckpointError, match="vos_gamma"):
        train_model(_settings(epochs=4, vos_gamma=0.5), toy, tmp_path / "part", resume=True, **QUIET)
    config = full.config
    assert config["vos"] is True and config["vos_queue"] == 6 and config["vos_epsilon"] == 0.01


def _auroc(pos: np.ndarray, neg: np.ndarray) -> float:
    """P(score of a positive > score of a negative), ties half."""
    diff = pos[:, None] - neg[None, :]
    return float((diff > 0).mean() + 0.5 * (diff == 0).mean())


def _sphere_clusters(rng: np.random.Generator, n_ids: int, per_id: int, dim: int, cos: float, spread: float):
    """Toy ID embeddings: per identity, unit vectors at cosine ~N(cos, spread) from a random mean direction."""
    mu = rng.normal(size=(n_ids, dim))
    mu /= np.linalg.norm(mu, axis=1, keepdims=True)
    rows, labels = [], []
    for k in range(n_ids):
        t = rng.normal(size=(per_id, dim))
        t -= (t @ mu[k])[:, None] * mu[k]
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        c = np.clip(rng.normal(cos, spread, size=(per_id, 1)), -1, 1)
        rows.append(c * mu[k] + np.sqrt(1 - c * c) * t)
        labels.append(np.full(per_id, k))
    return np.concatenate(rows).astype(np.float32), np.concatenate(labels), mu


def test_the_head_learns_to_separate_id_embeddings_from_virtual_outliers():
    rng = np.random.default_rng(0)
    emb, labels, mu = _sphere_clusters(rng, n_ids=5, per_id=120, dim=16, cos=0.8, spread=0.05)
    x, y = torch.from_numpy(emb), torch.from_numpy(labels)
    queues = vos.ClassQueues.for_labels(y, 100, 16, 5)
    queues.push(x, y)
    means, cov = queues.gaussian()
    kappa_mu = 15.0 * torch.from_numpy(mu).float()
    torch.manual_seed(0)
    head = vos.VosHead(5)
    opt = torch.optim.Adam(head.parameters(), lr=0.02)
    gen = torch.Generator().manual_seed(1)
    losses = []
    for _ in range(300):
        idx = torch.randint(0, len(x), (64,), generator=gen)
        (v,) = vos.sample_outliers(means, cov, 500, 4, gen)
        id_logits, out_logits = x[idx] @ kappa_mu.t(), vos.project_to_sphere(v) @ kappa_mu.t()
        if not bool(head.calibrated):
            head.calibrate(id_logits, out_logits)
        loss = vos.novelty_loss(head, id_logits, out_logits)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    (v,) = vos.sample_outliers(means, cov, 500, 40, torch.Generator().manual_seed(2))
    with torch.no_grad():
        z_id = head.id_logit(x @ kappa_mu.t()).numpy()
        z_out = head.id_logit(vos.project_to_sphere(v) @ kappa_mu.t()).numpy()
    assert _auroc(z_id, z_out) > 0.8
    # training lowers the loss from its calibrated start, and ends well below chance (log 2 per term)
    assert np.mean(losses[-50:]) < np.mean(losses[:10]) and np.mean(losses[-50:]) < 2 * math.log(2) - 0.3
    # the virtual outliers lie outside the identities: lower cosine to their own mean than the ID embeddings
    own = np.repeat(np.arange(5), 40)
    assert (vos.project_to_sphere(v).numpy() * mu[own]).sum(1).mean() < (emb * mu[labels]).sum(1).mean() - 0.02


# --- settings, CLI, checkpoints and the inference API --------------------------------------------------------

@pytest.mark.parametrize("kw, message", [
    ({"model": "arcface"}, "--vos needs --model vmf"),
    ({"vos_queue": 1}, "--vos-queue must be >= 2"),
    ({"vos_samples": 0}, "--vos-samples must be >= 1"),
    ({"vos_epsilon": 0.0}, "--vos-epsilon must be in (0, 1)"),
    ({"vos_epsilon": 1.5}, "--vos-epsilon must be in (0, 1)"),
    ({"vos_gamma": 0.0}, "--vos-gamma must be a positive number"),
    ({"vos_gamma": float("nan")}, "--vos-gamma must be a positive number"),
    ({"vos_warmup": -1}, "--vos-warmup must be >= 0"),
])
def test_bad_vos_settings_are_config_errors(kw, message):
    with pytest.raises(ConfigError) as err:
        _settings(**kw).resolved()
    assert message in str(err.value) and "\n" not in str(err.value)


def _train_parser() -> argparse.ArgumentParser:
    from mot_bench.cli import train_cmd

    parser = argparse.ArgumentParser()
    train_cmd.register(parser.add_subparsers())
    return parser


def test_cli_flags_and_canonical_command(capsys):
    from mot_bench.cli import main
    from mot_bench.cli.train_cmd import _vos_settings, canonical_command

    assert main(["train", "--model", "arcface", "--vos", "--out", "/nonexistent/x"]) == 2
    assert "--vos needs --model vmf" in capsys.readouterr().err
    assert main(["train", "--model", "simclr", "--vos", "--out", "/nonexistent/x"]) == 2
    assert "--vos needs --model vmf" in capsys.readouterr().err
    parser = _train_parser()
    args = parser.parse_args(["train", "--vos", "--protocol", "ood", "--vos-queue", "50", "--vos-gamma", "0.2"])
    fields = _vos_settings(args)
    assert fields["vos_epsilon"] == vos.DEFAULT_EPSILON_ONE_DATASET  # one-dataset default with --protocol ood
    assert _vos_settings(parser.parse_args(["train", "--vos"]))["vos_epsilon"] == vos.DEFAULT_EPSILON_TWO_DATASETS
    assert _vos_settings(parser.parse_args(["train"])) == {}
    settings = TrainSettings(**fields).resolved()
    cmd = canonical_command(args, settings, Path("out"))
    for part in ("--protocol ood", "--vos --vos-queue 50 --vos-samples 1000 --vos-epsilon 0.001 --vos-gamma 0.2",
                 f"--vos-warmup {vos.DEFAULT_WARMUP}"):
        assert part in cmd
    assert "--vos" not in canonical_command(parser.parse_args(["train"]), TrainSettings().resolved(), Path("o"))


@pytest.fixture(scope="module")
def vos_checkpoint(tmp_path_factory, toy):
    folder = tmp_path_factory.mktemp("vos") / "m"
    train_model(_settings(epochs=2), toy, folder, **QUIET)
    return folder


def test_encoder_logits_and_id_logit(vos_checkpoint, toy, tmp_path):
    enc = load_encoder(vos_checkpoint)
    assert enc.has_vos
    emb = enc.embed(toy.patches[:7])
    logits = enc.logits(emb)
    assert logits.dtype == np.float64 and logits.shape == (7, 4)
    np.testing.assert_allclose(logits, 15.0 * emb.astype(np.float64) @ enc.mean_directions.astype(np.float64).T, rtol=1e-6)
    z = enc.id_logit(emb)
    assert z.dtype == np.float64 and z.shape == (7,)
    with torch.no_grad():
        torch_z = enc.model.vos_head.id_logit(enc.model.head.logits(torch.from_numpy(emb)))
    np.testing.assert_allclose(z, torch_z.numpy(), rtol=1e-4, atol=1e-4)
    with pytest.raises(ConfigError, match=r"shape \(N, 16\)"):
        enc.logits(emb[:, :3])
    # a model without VOS: logits work (ArcFace: s * cos), id_logit names the checkpoint
    plain = tmp_path / "arc"
    train_model(_settings(model="arcface", vos=False, epochs=1), toy, plain, **QUIET)
    arc = load_encoder(plain)
    e = arc.embed(toy.patches[:3])
    np.testing.assert_allclose(arc.logits(e), 30.0 * e.astype(np.float64) @ arc.class_directions.astype(np.float64).T,
                               rtol=1e-6)
    assert not arc.has_vos
    with pytest.raises(ConfigError, match="no VOS head") as err:
        arc.id_logit(e)
    assert str(plain) in str(err.value)


def test_checkpoint_and_config_must_agree_on_vos(vos_checkpoint, tmp_path):
    import json
    import shutil

    stripped = tmp_path / "stripped"
    shutil.copytree(vos_checkpoint, stripped)
    state = torch.load(stripped / WEIGHTS, weights_only=True)
    torch.save({k: v for k, v in state.items() if not k.startswith("vos_head.")}, stripped / WEIGHTS)
    with pytest.raises(CheckpointError, match="VOS head but the weights hold none") as err:
        load_model(stripped)
    assert "\n" not in str(err.value) and str(stripped) in str(err.value)
    claims = tmp_path / "claims"
    shutil.copytree(stripped, claims)
    config = json.loads((claims / CONFIG).read_text())
    config["vos"] = False
    (claims / CONFIG).write_text(json.dumps(config))
    load_model(claims)  # a plain vMF model now: loads
    config["vos"] = True
    plain_weights = tmp_path / "plain"
    shutil.copytree(claims, plain_weights)
    (plain_weights / CONFIG).write_text(json.dumps(config))
    with pytest.raises(CheckpointError, match="weights hold none"):
        load_model(plain_weights)
    config["vos"] = False
    shutil.copy(vos_checkpoint / WEIGHTS, claims / WEIGHTS)
    (claims / CONFIG).write_text(json.dumps(config))
    with pytest.raises(CheckpointError, match="config does not say vos"):
        load_model(claims)


def test_default_checkpoint_names_and_protocols():
    for name, protocol, folder in [("vmf_vos", "reid", DEFAULT_MODELS_DIR / "vmf_vos" / "fold0"),
                                   ("vmf", "ood", DEFAULT_MODELS_DIR / "ood" / "vmf" / "fold0"),
                                   ("vmf_vos", "ood", DEFAULT_MODELS_DIR / "ood" / "vmf_vos" / "fold0")]:
        try:
            assert default_checkpoint(name, 0, protocol) == folder
        except CheckpointError as exc:  # not committed (yet): the error names where it looked
            assert str(folder) in str(exc)
    with pytest.raises(ConfigError, match="protocol"):
        default_checkpoint("vmf", 0, "tracking")
    with pytest.raises(ConfigError, match="unknown default model"):
        default_checkpoint("vos", 0)


def test_a_training_state_from_before_vos_still_resumes(tmp_path, toy):
    from mot_bench.training.checkpoint import RESUME

    plain = _settings(vos=False, epochs=1)
    train_model(plain, toy, tmp_path / "old", **QUIET)
    state = torch.load(tmp_path / "old" / RESUME, weights_only=True)
    state["settings"] = {k: v for k, v in state["settings"].items() if not k.startswith("vos")}
    torch.save(state, tmp_path / "old" / RESUME)
    resumed = train_model(_settings(vos=False, epochs=2), toy, tmp_path / "old", resume=True, **QUIET)
    assert [h["epoch"] for h in resumed.history] == [1, 2]


def test_ood_protocol_learns_on_in_distribution_identities_only(tmp_path, monkeypatch):
    from mot_bench.cli.reid_cmd import evaluate_folds
    from mot_bench.cli.train_cmd import _ood_fold_patches
    from mot_bench.data.splits import ood_split
    from builders import multi_day_dataset

    monkeypatch.setenv("MOT_BENCH_CACHE", str(tmp_path / "cache"))
    ds = multi_day_dataset(n_ids=10, days=4, frames=3)
    split = ood_split(ds, 0)
    parts = _ood_fold_patches(ds, 0, 3)
    held_out = set(split.ood_identities)
    assert held_out and len(parts.learning) > 0
    for part in (parts.learning, parts.gallery, parts.query):
        assert not set(part.pids.tolist()) & held_out
    assert set(parts.learning.pids.tolist()) <= set(split.id_identities)
    # an ood-protocol checkpoint may be scored on its own re-ID fold (it learnt on a subset of its learning split)
    train_model(_settings(vos=False, epochs=1), parts.learning, tmp_path / "m",
                extra_config={"dataset": ds.spec, "fold": 0, "per_identity": 3, "protocol_task": "ood"}, **QUIET)
    out = evaluate_folds(str(tmp_path / "m"), ds)
    assert [f["fold"] for f in out["folds"]] == [0]
