"""Shared fixtures: the real MOTChallenge data beside the checkout, and small in-memory datasets."""
from __future__ import annotations

from pathlib import Path

import pytest

from mot_bench.testing import walking_dataset  # noqa: F401  (re-exported for tests)
from paths import SHARED_DATA


@pytest.fixture
def mot15_root() -> Path:
    """``../shared/data/mot15`` (real MOTChallenge sequences); tests using it skip when it is absent."""
    root = SHARED_DATA / "mot15"
    if not root.is_dir():
        pytest.skip("../shared/data/mot15 is not available")
    return root


@pytest.fixture
def walk():
    return walking_dataset()


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A private cache per test module: its synthetic:tiny build and patch caches go there, not to the user's."""
    path = tmp_path_factory.mktemp("cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("MOT_BENCH_CACHE", str(path))
    yield path
    mp.undo()


@pytest.fixture
def detector_fold0_only(tmp_path, monkeypatch):
    """The committed detectors as if only fold 0 had been trained (for the missing-checkpoint errors)."""
    from mot_bench.centernet import checkpoint

    root = tmp_path / "detector-models"
    (root / "centernet").mkdir(parents=True)
    (root / "centernet" / "fold0").symlink_to(checkpoint.MODELS_DIR / "centernet" / "fold0")
    monkeypatch.setattr(checkpoint, "MODELS_DIR", root)
    return root
