"""Where the tests' files are, in one place (test modules live in folders that mirror ``mot_bench/``)."""
from __future__ import annotations

from pathlib import Path

from mot_bench.testing import shared_data_root

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
FIXTURES = TESTS / "fixtures"  # small files made for the tests (MOT folders, motmetrics' data, a plug-in package)
#: the real MOTChallenge data beside the checkout (``../shared/data``); tests that use it skip when it is absent
SHARED_DATA = shared_data_root() or REPO.parent / "shared" / "data"
