"""The vMF tracker in the open world: reported identities, OOD gating (maxcos / vos / none), encoder choice."""
from __future__ import annotations

import numpy as np
import pytest

from mot_bench.data.patches import crop_patch, extract_patches
from mot_bench.errors import ConfigError
from mot_bench.metrics.openworld import OPEN_WORLD_KEYS
from mot_bench.protocol import Cell
from mot_bench.reid.embed import load_encoder
from mot_bench.reid.train import TrainSettings, train_model
from mot_bench.run import RunSpec, run_cell
from mot_bench.testing import walking_dataset
from mot_bench.tracker import TrackUpdate

from baselines import vmf as vmf_module
from baselines.vmf import VMFTracker

UNSEEN = 4  # walker 4 is never shown to the encoder: an unknown person
FRAMES = 16
CLEAN = ["miss_rate=0", "occlusion_miss=0", "small_miss=0", "jitter=0", "fp_rate=0", "score_noise=0"]


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    """Per-frame batches are tiny: a second thread only adds contention on a shared machine."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def walkers():
    return walking_dataset(n_people=4, n_frames=FRAMES, width=200, height=140)


@pytest.fixture(scope="module")
def known_patches(walkers):
    patches = extract_patches(walkers)
    return patches.select(patches.pids != UNSEEN)


@pytest.fixture(scope="module")
def vmf_dir(known_patches, tmp_path_factory):
    """A real vMF encoder (algorithm 1, a few epochs) trained on walkers 1-3 only."""
    out = tmp_path_factory.mktemp("vmf")
    settings = TrainSettings(model="vmf", epochs=3, batch_size=16, lr=3e-3, seed=0, threads=1, embedding_dim=16)
    train_model(settings, known_patches, out, progress=False, log=lambda _: None)
    return out


@pytest.fixture(scope="module")
def vos_dir(known_patches, tmp_path_factory):
    """The same with VOS (thesis 6.1): the encoder has an uncertainty head behind ``id_logit``."""
    out = tmp_path_factory.mktemp("vmf_vos")
    settings = TrainSettings(model="vmf", epochs=3, batch_size=16, lr=3e-3, seed=0, threads=1, embedding_dim=16,
                             vos=True, vos_queue=8, vos_samples=50, vos_warmup=1)
    train_model(settings, known_patches, out, progress=False, log=lambda _: None)
    return out


@pytest.fixture(scope="module")
def simclr_dir(walkers, tmp_path_factory):
    """A real SimCLR encoder (one epoch): no identities at all."""
    from mot_bench.reid.simclr import SimCLRSettings, train_simclr

    out = tmp_path_factory.mktemp("simclr")
    settings = SimCLRSettings(epochs=1, batch_size=16, embedding_dim=16, threads=1, seed=0)
    train_simclr(settings, extract_patches(walkers).patches, out, progress=False, log=lambda _: None)
    return out


def drive(tracker: VMFTracker, dataset) -> list[TrackUpdate]:
    """Feed the GT boxes of every frame as detections; collect the coerced updates."""
    seq = dataset["walk"]
    tracker.reset(seq.info)
    out = []
    for t in range(1, seq.info.length + 1):
        rows = seq.gt.rows(t)
        dets = np.column_stack([seq.gt.boxes[rows], np.ones(len(rows))])
        out.append(TrackUpdate.coerce(tracker.update(dets, seq.frame(t))))
    return out


def run(dataset, params: list[str]):
    result = run_cell(dataset, Cell(None, "walk"), RunSpec.of("vmf", params, "oracle", CLEAN))
    assert result.status == "ok", result.error
    return result.metrics


def test_first_frame_scores_are_nearest_mean_cosines(walkers, vmf_dir):
    tracker = VMFTracker(encoder=str(vmf_dir))
    first = drive(tracker, walkers)[0]
    seq = walkers["walk"]
    rows = seq.gt.rows(1)
    emb = tracker.encoder.embed(np.stack([crop_patch(seq.frame(1), b) for b in seq.gt.boxes[rows]]))
    pids, cos = tracker.encoder.nearest_identity(emb / np.linalg.norm(emb, axis=1, keepdims=True))
    np.testing.assert_allclose(first.id_score, cos, rtol=1e-6)
    assert first.identity.tolist() == np.where(cos >= 0.7, pids, -1).tolist()
    assert set(tracker.known_identities().tolist()) == {1, 2, 3}


def test_reported_identity_is_minus_one_exactly_below_the_threshold(walkers, vmf_dir):
    """Without eq.-13 re-identification the tracks do not depend on T: the gate is then visible directly."""
    free = drive(VMFTracker(encoder=str(vmf_dir), reid=False, reid_min_cos=-1.0), walkers)
    scores = np.concatenate([u.id_score for u in free])
    threshold = float(np.median(scores))
    gated = drive(VMFTracker(encoder=str(vmf_dir), reid=False, reid_min_cos=threshold), walkers)
    for a, b in zip(free, gated):
        np.testing.assert_array_equal(a.tracks, b.tracks)
        np.testing.assert_array_equal(a.id_score, b.id_score)
        assert b.identity.tolist() == np.where(a.id_score < threshold, -1, a.identity).tolist()
    assert (np.concatenate([u.identity for u in free]) >= 0).all()  # T = -1: nobody is unknown


def test_open_world_metrics_at_the_extreme_thresholds(walkers, vmf_dir):
    everyone_known = run(walkers, [f"encoder={vmf_dir}", "reid_min_cos=-1"])
    counts = everyone_known["counts"]["openworld"]
    assert counts["unknown_matched"] == FRAMES  # walker 4 in every frame
    assert everyone_known["UnknownAsKnown"] == FRAMES  # nobody judged unknown: walker 4 always gets a known identity
    assert everyone_known["ReID-Acc"] > 0.5 and 0.0 <= everyone_known["OOD-AUC-PR"] <= 1.0
    nobody_known = run(walkers, [f"encoder={vmf_dir}", "reid_min_cos=1.01"])  # a cosine never exceeds 1
    assert nobody_known["ReID-Acc"] == 0.0 and nobody_known["UnknownAsKnown"] == 0
    assert nobody_known["OOD-AUC-PR"] == pytest.approx(everyone_known["OOD-AUC-PR"])  # same boxes, same scores


def test_ood_none_reports_identities_without_scores(walkers, vmf_dir):
    updates = drive(VMFTracker(encoder=str(vmf_dir), ood="none"), walkers)
    assert all(u.id_score is None and (u.identity >= 0).all() for u in updates)
    metrics = run(walkers, [f"encoder={vmf_dir}", "ood=none"])
    assert metrics["OOD-AUC-PR"] is None and metrics["UnknownAsKnown"] == FRAMES


def test_vos_gate_uses_the_uncertainty_head(walkers, vos_dir):
    tracker = VMFTracker(encoder=str(vos_dir), ood="vos", reid=False)
    free = drive(tracker, walkers)
    seq = walkers["walk"]
    rows = seq.gt.rows(1)
    emb = tracker.encoder.embed(np.stack([crop_patch(seq.frame(1), b) for b in seq.gt.boxes[rows]]))
    logit = tracker.encoder.id_logit(emb / np.linalg.norm(emb, axis=1, keepdims=True))
    np.testing.assert_allclose(free[0].id_score, logit, rtol=1e-5, atol=1e-6)
    threshold = float(np.median(np.concatenate([u.id_score for u in free])))
    gated = drive(VMFTracker(encoder=str(vos_dir), ood="vos", reid=False, ood_threshold=threshold), walkers)
    for a, b in zip(free, gated):
        assert b.identity.tolist() == np.where(a.id_score < threshold, -1, a.identity).tolist()


def test_vos_needs_a_vos_head(vmf_dir):
    with pytest.raises(ConfigError, match="ood=vos needs an encoder with a VOS head"):
        VMFTracker(encoder=str(vmf_dir), ood="vos")


@pytest.mark.parametrize("params, message", [
    ({"ood": "energy"}, "ood='energy': expected one of none, maxcos, vos"),
    ({"ood_threshold": 0.5}, "ood=maxcos is thresholded by reid_min_cos"),
    ({"ood": "none", "ood_threshold": 0.5}, "ood=none has no threshold"),
    ({"threads": -1}, "threads must be >= 0"),
])
def test_bad_parameters(vmf_dir, params, message):
    with pytest.raises(ConfigError, match=message):
        VMFTracker(**{"encoder": str(vmf_dir), **params})


def test_committed_encoder_names(tmp_path, monkeypatch):
    import mot_bench.reid.embed

    monkeypatch.setattr(mot_bench.reid.embed, "DEFAULT_MODELS_DIR", tmp_path / "models")  # none committed
    with pytest.raises(ConfigError, match="no committed SimCLR tracking encoder for fold 9"):
        VMFTracker(encoder="simclr", fold=9)
    with pytest.raises(ConfigError, match="no committed vMF tracking encoder for fold 9"):
        VMFTracker(encoder="vmf", fold=9)
    monkeypatch.undo()
    from mot_bench.training.checkpoint import CheckpointError

    with pytest.raises(CheckpointError, match="no such checkpoint folder"):
        VMFTracker(encoder=str(tmp_path / "missing"))


def test_encoder_without_identities_turns_reid_off(walkers, simclr_dir, capsys, monkeypatch):
    monkeypatch.setattr(vmf_module, "_REID_OFF_NOTED", set())
    tracker = VMFTracker(encoder=str(simclr_dir))
    VMFTracker(encoder=str(simclr_dir))
    note = capsys.readouterr().err
    assert note.count("no identities: eq.-13 re-identification is off") == 1  # said once
    assert not tracker.reid and tracker.known_identities() is None
    assert load_encoder(simclr_dir).mean_directions is None
    updates = drive(tracker, walkers)
    assert all(u.identity is None and u.id_score is None for u in updates)
    metrics = run(walkers, [f"encoder={simclr_dir}"])
    assert not set(OPEN_WORLD_KEYS) & set(metrics) and "openworld" not in metrics["counts"]
    with pytest.raises(ConfigError, match="reid=true needs an encoder with identities"):
        VMFTracker(encoder=str(simclr_dir), reid=True)
    VMFTracker(encoder=str(simclr_dir), reid=False)  # explicitly off: fine
