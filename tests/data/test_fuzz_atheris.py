"""The atheris fuzz target fuzz/fuzz_annotations.py runs clean for a bounded, seeded number of inputs.

Longer runs (minutes) are done by hand (see the target's docstring); every crash they found is a regression
test in tests/data/test_fuzz_parsers.py. Skipped when atheris is not installed (``pip install -e ".[test]"``).
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from paths import REPO

pytest.importorskip("atheris")

TARGET = REPO / "fuzz" / "fuzz_annotations.py"
RUNS = 1500


def test_fuzz_target_runs_clean(tmp_path: Path) -> None:
    corpus = tmp_path / "corpus"
    seeded = subprocess.run([sys.executable, str(TARGET), "--write-seeds", str(corpus)], capture_output=True,
                            text=True, timeout=60)
    assert seeded.returncode == 0, seeded.stderr
    assert len(list(corpus.iterdir())) >= 8  # one valid file per parser family
    proc = subprocess.run(
        [sys.executable, str(TARGET), f"-runs={RUNS}", "-seed=1", "-max_len=512",
         f"-artifact_prefix={tmp_path}/", str(corpus)],
        capture_output=True, text=True, timeout=240, cwd=tmp_path,
    )
    log = proc.stdout + proc.stderr
    crashes = list(tmp_path.glob("crash-*"))
    assert proc.returncode == 0 and not crashes, log[-3000:]
    assert f"Done {RUNS} runs" in log or "DONE" in log, log[-2000:]


def test_the_target_rejects_what_the_parsers_must_not_raise(tmp_path: Path) -> None:
    """The target is not a no-op: an input that makes a parser raise anything but DatasetFormatError is a crash."""
    sys.path.insert(0, str(TARGET.parent))
    try:
        import fuzz_annotations as target
    finally:
        sys.path.remove(str(TARGET.parent))
    target.parse_bytes("mot_results", b"1,1,1,1,10,10\n")  # valid: fine
    target.parse_bytes("mot_results", b"1,1,x,1,10,10\n")  # DatasetFormatError naming the file: fine
    original = target.PARSERS["mot_results"]
    target.PARSERS["mot_results"] = lambda p: int("not a number")  # a parser bug the target must report
    try:
        with pytest.raises(ValueError):
            target.parse_bytes("mot_results", b"1,1,1,1,10,10\n")
    finally:
        target.PARSERS["mot_results"] = original
        target._file.unlink(missing_ok=True)
        target._dir.rmdir()
