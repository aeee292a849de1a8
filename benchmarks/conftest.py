"""Benchmarks share the tests' data helpers through :mod:`mot_bench.testing`."""
from __future__ import annotations

from pathlib import Path

import pytest

from mot_bench.testing import shared_data_root


@pytest.fixture
def mot15_root() -> Path:
    root = shared_data_root()
    if root is None or not (root / "mot15").is_dir():
        pytest.skip("../shared/data/mot15 is not available")
    return root / "mot15"
