"""Embedding pictures (thesis figures 11 and 12): files are written, valid PNGs, and drawn from real models."""
from __future__ import annotations

import json

import numpy as np

from mot_bench.reid.embed import load_encoder
from mot_bench.reid.plots import make_figures, pick_identities, plot_query_embeddings
from mot_bench.reid.toy import toy_patches
from mot_bench.reid.train import TrainSettings, train_model

PNG = b"\x89PNG\r\n\x1a\n"


def test_make_figures_trains_3d_models_on_7_identities(tmp_path):
    data = toy_patches(n_ids=9, per_id=4, seed=0)
    paths = make_figures(data, tmp_path, epochs=1)
    assert [p.name for p in paths] == ["figure11_embedding_sphere.png", "figure12_kappa.png"]
    for p in paths:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 20_000
    for kappa in (1, 15, 20):
        config = json.loads((tmp_path / f"model_d3_kappa{kappa}" / "config.json").read_text())
        assert config["embedding_dim"] == 3 and config["kappa"] == kappa and len(config["identities"]) == 7


def test_query_plot_projects_high_dimensional_embeddings(tmp_path):
    data = toy_patches(n_ids=8, per_id=3, seed=1)
    train_model(TrainSettings(epochs=1, batch_size=8, threads=1), data, tmp_path / "m", progress=False,
                log=lambda m: None)
    enc = load_encoder(tmp_path / "m")
    path = plot_query_embeddings(enc.embed(data.patches), data.pids, enc, tmp_path / "q.png", title="test")
    assert path.read_bytes()[:8] == PNG


def test_pick_identities_is_seeded_and_sorted():
    pids = np.repeat(np.arange(20), 2)
    a, b = pick_identities(pids, 7, seed=3), pick_identities(pids, 7, seed=3)
    assert np.array_equal(a, b) and len(a) == 7 and np.all(np.diff(a) > 0)
    assert len(pick_identities(np.array([1, 1, 2]), 7)) == 2
