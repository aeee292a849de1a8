"""Faults (issue #9): a run killed at a random point (SIGKILL, SIGINT), a full disk, an unwritable output folder.

Invariants: the output folder never holds a half-written file (every present config / metrics / cell JSON
parses and every result file reads), re-running the same command in the same folder completes the run from
the finished cells and gives exactly the numbers of an uninterrupted run, and every failure is one line on
stderr with a non-zero exit status, leaving what was written before intact.
"""
from __future__ import annotations

import errno
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from baselines.iou import IOUTracker
from mot_bench.cli import main
from mot_bench.data.mot import read_mot_results
from paths import REPO, TESTS

HERE = Path(__file__).resolve().parent  # this module's folder: its plug-in classes are imported by name

ROOT = REPO
RUN = ["run", "--tracker", "test_faults:SlowIOU", "--dataset", "synthetic:tiny", "--fold", "all", "--workers", "1",
       "--json"]


class SlowIOU(IOUTracker):
    """The IOU tracker, 20 ms slower per frame: the same numbers, and a run long enough (about 1 s of play per
    distinct test video of synthetic:tiny, 4 of them) that a signal sent after the first cells, plus at most
    0.4 s, lands inside it however fast the rest of the harness gets."""

    def update(self, detections, frame):
        time.sleep(0.02)
        return super().update(detections, frame)


ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), str(TESTS), str(ROOT)])}


def argv(out: Path) -> list[str]:
    return [*RUN, "--output", str(out)]


@pytest.fixture(scope="module")
def baseline(tmp_path_factory) -> dict:
    """metrics.json of an uninterrupted run (in-process: the same code the subprocess runs)."""
    out = tmp_path_factory.mktemp("baseline") / "run"
    assert main(argv(out)) == 0
    return numbers_of(out)


def numbers_of(out: Path) -> dict:
    """metrics.json without ``speed`` (frames per second: the machine's, not the seed's)."""
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics.pop("speed")["combined"]["frames"] > 0
    return metrics


def temporaries(out: Path) -> list[Path]:
    return sorted(p for p in out.rglob("*") if p.name.endswith(".tmp"))


def check_no_partial_file(out: Path) -> None:
    """Every file a reader would open is complete: JSON parses, result files read back."""
    for path in out.rglob("*"):
        if not path.is_file() or path.name.endswith(".tmp"):
            continue
        if path.suffix == ".json":
            json.loads(path.read_text())
        elif path.suffix == ".txt":
            read_mot_results(path)
        else:
            raise AssertionError(f"unexpected file in a run folder: {path}")


def cell_files(out: Path) -> list[Path]:
    return list((out / "cells").glob("*.json")) if (out / "cells").is_dir() else []


def _default_sigint() -> None:
    """The child starts as from a terminal: SIGINT neither ignored nor blocked, whatever an earlier test in this
    pytest process left (an ignored or blocked signal is inherited through exec, and Python then never raises
    KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def interrupt(out: Path, sig: signal.Signals, after_cells: int, seed: int) -> subprocess.CompletedProcess:
    """Start the run in a real process; send ``sig`` once ``after_cells`` cell files exist, plus a seeded delay."""
    delay = random.Random(seed).uniform(0.0, 0.4)
    proc = subprocess.Popen([sys.executable, "-m", "mot_bench.cli", *argv(out)], cwd=out.parent, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    deadline = time.monotonic() + 120
    while len(cell_files(out)) < after_cells and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(delay)
    if proc.poll() is None:
        proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


@pytest.mark.parametrize("sig, after_cells, seed", [(signal.SIGKILL, 1, 0), (signal.SIGINT, 2, 2)],
                         ids=["sigkill-after-1-cell", "sigint-after-2-cells"])
def test_interrupted_run_resumes_to_the_same_numbers(tmp_path, capsys, baseline, sig, after_cells, seed) -> None:
    out = tmp_path / "run"
    proc = interrupt(out, sig, after_cells, seed)
    assert proc.stdout == "", "the run finished before the signal: nothing was interrupted"
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and "Traceback" not in proc.stderr, proc.stderr
        assert proc.stderr.strip().splitlines()[-1] == "mot-bench: interrupted"
        assert temporaries(out) == []  # the interrupted write removed its temporary file
    else:
        assert proc.returncode == -signal.SIGKILL
        # SIGKILL cannot clean up: at most the hidden temporary of the one write in progress remains
        assert len(temporaries(out)) <= 1 and all(p.name.startswith(".") for p in temporaries(out))
    assert not (out / "metrics.json").exists()
    check_no_partial_file(out)
    done_before = {p.name for p in cell_files(out)}
    assert main(argv(out)) == 0, capsys.readouterr().err  # the same command again: resume
    capsys.readouterr()
    check_no_partial_file(out)
    assert numbers_of(out) == baseline
    cells = [json.loads(p.read_text()) for p in cell_files(out)]
    assert len(cells) == 10 and all(c["status"] == "ok" for c in cells)
    assert done_before <= {p.name for p in cell_files(out)}


def _fail_replace_after(monkeypatch, allowed: int, code: int = errno.ENOSPC) -> list[str]:
    """Let ``allowed`` atomic renames succeed, then fail every later one as a full disk would."""
    real, done = os.replace, []

    def replace(src, dst, *args, **kwargs):
        if len(done) >= allowed:
            raise OSError(code, os.strerror(code))
        done.append(str(dst))
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", replace)
    return done


def test_disk_full_on_resume_leaves_every_file_as_it_was(tmp_path, capsys, monkeypatch) -> None:
    out = tmp_path / "run"
    assert main(argv(out)) == 0
    capsys.readouterr()
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    _fail_replace_after(monkeypatch, 0)
    assert main(argv(out)) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"mot-bench: error: {out / 'config.json'}: No space left on device"]
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before  # no temporary, nothing changed


@pytest.mark.parametrize("allowed", [1, 4, 9])
def test_disk_full_mid_run_leaves_only_complete_files(tmp_path, capsys, monkeypatch, allowed) -> None:
    out = tmp_path / "run"
    written = _fail_replace_after(monkeypatch, allowed)
    assert main(argv(out)) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mot-bench: error: ") and err[0].endswith("No space left on device")
    assert temporaries(out) == []
    check_no_partial_file(out)
    assert sorted(str(p) for p in out.rglob("*") if p.is_file()) == sorted(written)


def test_output_below_a_file_is_a_one_line_error(tmp_path, capsys) -> None:
    """The read-only case as root can test it: a folder that cannot be created (chmod does not stop root)."""
    blocker = tmp_path / "results.txt"
    blocker.write_text("not a folder\n")
    assert main(argv(blocker / "run")) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"mot-bench: error: {blocker / 'run'}: Not a directory"]
    assert blocker.read_text() == "not a folder\n"


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores folder permissions (covered by the test above)")
def test_read_only_output_folder(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    assert main(argv(out)) == 0
    capsys.readouterr()
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    os.chmod(out, 0o555)
    try:
        assert main(argv(out)) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "Permission denied" in err[0] and str(out) in err[0]
        assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    finally:
        os.chmod(out, 0o755)


def test_real_process_reports_disk_errors_without_traceback(tmp_path) -> None:
    blocker = tmp_path / "f"
    blocker.write_text("")
    proc = subprocess.run([sys.executable, "-m", "mot_bench.cli", *argv(blocker / "o")], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path, env=ENV)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [f"mot-bench: error: {blocker / 'o'}: Not a directory"]
