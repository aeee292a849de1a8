"""Bundled OOD scorers on toy embeddings (clusters on the sphere vs far-away points), and the plug-in checks."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from mot_bench import plugins
from mot_bench.errors import ConfigError, PluginError
from mot_bench.ood.api import OODContext, OODScorer, build_scorer, check_requirements, checked_scores, fit_scorer
from mot_bench.metrics.ranking import auroc
from mot_bench.reid.embed import ReidEncoder
from mot_bench.reid.models import ReidModel

D, C = 16, 5
BUNDLED = ("vos", "msp", "energy", "maxcos", "mahalanobis", "knn")


def _unit(x):
    return x / np.linalg.norm(x, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def toy():
    """Five identity clusters (unit mean directions, small spread), their training draws, test draws, far points."""
    rng = np.random.default_rng(0)
    mu = _unit(rng.normal(size=(C, D)))

    def draw(n):
        labels = np.repeat(np.arange(C), n)
        return _unit(mu[labels] + 0.12 * rng.normal(size=(C * n, D))), labels + 101

    train, labels = draw(80)  # more than k = 50 per identity, as the KNN default assumes
    test_id, _ = draw(20)
    far = _unit(rng.normal(size=(100, D)))
    far = far[np.max(far @ mu.T, axis=1) < 0.6]  # genuinely away from every identity
    return mu, train, labels, test_id, far


def encoder_with(mu: np.ndarray, vos: bool, train: np.ndarray | None = None, far: np.ndarray | None = None) -> ReidEncoder:
    """A real vMF ReidModel whose mean directions are the toy clusters; its VOS head calibrated on toy data."""
    torch.manual_seed(0)
    model = ReidModel("vmf", "small", D, C, kappa=15.0, vos=vos)
    model.head.set_means(torch.from_numpy(mu).float())
    config = {"model": "vmf", "identities": list(range(101, 101 + C)), "embedding_dim": D}
    enc = ReidEncoder(model, config)
    if vos:
        model.vos_head.calibrate(torch.from_numpy(enc.logits(train)), torch.from_numpy(enc.logits(far)))
    return enc


@pytest.mark.parametrize("name", BUNDLED)
def test_each_bundled_scorer_ranks_identities_above_far_points(toy, name):
    mu, train, labels, test_id, far = toy
    enc = encoder_with(mu, vos=True, train=train, far=far[:20])
    context = OODContext(train, labels, enc, "toy vMF")
    scorer, params = build_scorer(name)
    fit_scorer(scorer, name, context)
    emb = np.concatenate([test_id, far[20:]])
    is_id = np.r_[np.ones(len(test_id), bool), np.zeros(len(far) - 20, bool)]
    scores = checked_scores(scorer, name, emb, context)
    assert scores.dtype == np.float64 and scores.shape == (len(emb),)
    assert auroc(scores, is_id) > 0.99, name
    assert np.median(scores[is_id]) > np.max(scores[~is_id]) or name in ("vos", "msp", "energy")


def test_scores_match_direct_formulas(toy):
    mu, train, labels, test_id, far = toy
    enc = encoder_with(mu, vos=True, train=train, far=far)
    context = OODContext(train, labels, enc)
    x = np.concatenate([test_id[:10], far[:10]])
    logits = 15.0 * x @ mu.T
    p = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)

    def run(name, pairs=None):
        s, _ = build_scorer(name, pairs)
        fit_scorer(s, name, context)
        return checked_scores(s, name, x, context)

    np.testing.assert_allclose(run("msp"), p.max(axis=1), rtol=1e-5)
    np.testing.assert_allclose(run("msp", ["temperature=2"]), (np.exp(logits / 2) / np.exp(logits / 2).sum(1, keepdims=True)).max(1), rtol=1e-5)
    np.testing.assert_allclose(run("energy"), np.log(np.exp(logits).sum(axis=1)), rtol=1e-5)
    np.testing.assert_allclose(run("maxcos"), (x @ mu.T).max(axis=1), atol=1e-6)
    np.testing.assert_allclose(run("vos"), enc.id_logit(x), rtol=1e-12)
    # k-th nearest training embedding, by sorting every similarity
    sims = np.sort(x @ train.T, axis=1)[:, ::-1]
    np.testing.assert_allclose(run("knn", ["k=7"]), sims[:, 6], atol=1e-12)
    np.testing.assert_allclose(run("knn"), sims[:, 49], atol=1e-12)  # default k = 50 (Sun et al. 2022)
    # Mahalanobis with the tied covariance, by explicit loops and a plain inverse
    classes = np.unique(labels)
    means = np.stack([train[labels == c].mean(0) for c in classes])
    cov = sum(np.outer(v, v) for v in train - means[labels - 101]) / len(train)
    cov = cov + 1e-6 * np.trace(cov) / D * np.eye(D)
    inv = np.linalg.inv(cov)
    expected = [-min((xi - m) @ inv @ (xi - m) for m in means) for xi in x]
    np.testing.assert_allclose(run("mahalanobis"), expected, rtol=1e-6)


def test_maxcos_from_fit_data_needs_no_model(toy):
    mu, train, labels, test_id, far = toy
    context = OODContext(train, labels)  # precomputed embeddings, no encoder
    scorer, _ = build_scorer("maxcos", ["directions=fit"])
    fit_scorer(scorer, "maxcos", context)
    x = np.concatenate([test_id, far])
    scores = checked_scores(scorer, "maxcos", x, context)
    assert auroc(scores, np.r_[np.ones(len(test_id), bool), np.zeros(len(far), bool)]) > 0.99
    with pytest.raises(ConfigError, match="directions must be 'model'"):
        build_scorer("maxcos", ["directions=nope"])


def test_requirements_are_checked_against_the_model(toy):
    mu, train, labels, _, _ = toy
    plain = OODContext(train, labels, encoder_with(mu, vos=False), "models/vmf/fold0")
    vos, _ = build_scorer("vos")
    with pytest.raises(ConfigError, match=r"'vos' needs a VOS uncertainty head.*models/vmf/fold0 does not have"):
        check_requirements(vos, "vos", plain)
    msp, _ = build_scorer("msp")
    with pytest.raises(ConfigError, match="needs classifier logits"):
        fit_scorer(msp, "msp", OODContext(train, labels, None, "embeddings only"))
    check_requirements(msp, "msp", plain)  # a plain vMF model has logits
    # an encoder trained without identities (SimCLR) offers neither logits nor class directions
    unlabelled = ReidEncoder(ReidModel("vmf", "small", D, C), {"model": "simclr", "identities": [], "embedding_dim": D})
    context = OODContext(train, labels, unlabelled, "simclr/fold0")
    assert not context.provides("logits") and not context.provides("directions") and context.provides("labels")
    with pytest.raises(ConfigError, match="'maxcos' needs per-identity class directions"):
        check_requirements(build_scorer("maxcos")[0], "maxcos", context)
    check_requirements(build_scorer("knn")[0], "knn", context)


def test_parameters_go_through_plugins_build():
    knn, params = build_scorer("knn", ["k=3"])
    assert knn.k == 3 and params == {"k": 3}
    assert build_scorer("knn")[1] == {"k": 50}
    with pytest.raises(ConfigError, match="unknown parameter for knn"):
        build_scorer("knn", ["kk=3"])
    with pytest.raises(ConfigError, match="expected int"):
        build_scorer("knn", ["k=many"])
    with pytest.raises(ConfigError, match="k must be >= 1"):
        build_scorer("knn", ["k=0"])
    with pytest.raises(PluginError, match="unknown ood scorer 'nope'"):
        build_scorer("nope")


def test_knn_caps_k_at_the_fit_size(toy):
    mu, train, labels, test_id, _ = toy
    context = OODContext(train[:5], labels[:5])
    knn, _ = build_scorer("knn")
    fit_scorer(knn, "knn", context)
    assert knn.k_used == 5
    np.testing.assert_allclose(checked_scores(knn, "knn", test_id, context), (test_id @ train[:5].T).min(axis=1))


@plugins.register_ood_scorer("test-wrong-shape")
class WrongShape(OODScorer):
    """Returns one score too many."""

    def score(self, embeddings, context):
        return np.zeros(len(embeddings) + 1)


@plugins.register_ood_scorer("test-nan")
class NaNScorer(OODScorer):
    """Returns NaN for the second embedding."""

    def score(self, embeddings, context):
        out = np.ones(len(embeddings))
        out[1] = np.nan
        return out


@plugins.register_ood_scorer("test-crash")
class CrashScorer(OODScorer):
    """Fails inside score."""

    def score(self, embeddings, context):
        raise KeyError("boom")


@plugins.register_ood_scorer("test-not-a-scorer")
class NotAScorer:
    """Has no fit / score."""


@plugins.register_ood_scorer("test-odd-requirement")
class OddRequirement(OODScorer):
    """Asks for something the harness does not know."""

    requires = frozenset({"telepathy"})

    def score(self, embeddings, context):
        return np.zeros(len(embeddings))


def test_garbage_from_a_scorer_is_a_plugin_error_naming_it(toy):
    _, train, labels, test_id, _ = toy
    context = OODContext(train, labels)
    for name, message in [("test-wrong-shape", r"'test-wrong-shape' returned shape \(101,\) for 100 embeddings"),
                          ("test-nan", r"'test-nan' returned 1 non-finite score\(s\).*index 1"),
                          ("test-crash", r"'test-crash': score failed: KeyError")]:
        scorer, _ = build_scorer(name)
        fit_scorer(scorer, name, context)
        with pytest.raises(PluginError, match=message):
            checked_scores(scorer, name, test_id, context)
    with pytest.raises(PluginError, match="'test-not-a-scorer': NotAScorer has no fit"):
        build_scorer("test-not-a-scorer")
    odd, _ = build_scorer("test-odd-requirement")
    with pytest.raises(PluginError, match="unknown requirement"):
        fit_scorer(odd, "test-odd-requirement", context)
    # a module:Class reference works without registration
    ref, _ = build_scorer("baselines.ood_scorers:KNNScorer", ["k=2"])
    assert ref.k == 2


def test_bundled_scorers_come_from_entry_points():
    found = plugins.available("ood_scorers")
    for name in BUNDLED:
        assert found[name].origin.startswith("entry point"), name
        assert found[name].summary()
