"""Plug-in discovery (entry points, decorator, module:Class), parameter validation, failure containment."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import walking_dataset
from mot_bench import plugins
from mot_bench.errors import ConfigError, PluginError
from mot_bench.protocol import Cell
from mot_bench.run import RunSpec, TrackerTimeout, run_cell, time_budget
from mot_bench.tracker import Tracker
from paths import FIXTURES

PLUGIN_PKG = FIXTURES / "plugin_pkg"


@plugins.register_tracker("test-echo")
class EchoTracker(Tracker):
    """Test tracker: every detection becomes its own new track (ids never repeat)."""

    def __init__(self, gain: float = 1.0, count: int = 3, flag: bool = False, label: str = "x") -> None:
        self.gain, self.count, self.flag, self.label = gain, count, flag, label

    def reset(self, info):
        self.next_id = 1

    def update(self, detections, frame):
        ids = np.arange(self.next_id, self.next_id + len(detections))
        self.next_id += len(detections)
        return np.column_stack([ids, detections[:, :4]])


class RaisingTracker(EchoTracker):
    """Fails on frame 3."""

    def update(self, detections, frame):
        self.calls = getattr(self, "calls", 0) + 1
        if self.calls == 3:
            raise RuntimeError("boom")
        return super().update(detections, frame)


class GarbageTracker(EchoTracker):
    """Returns a wrongly shaped array."""

    def update(self, detections, frame):
        return np.ones((2, 3))


class NaNTracker(EchoTracker):
    def update(self, detections, frame):
        out = super().update(detections, frame)
        out[:, 3] = np.nan
        return out


class SlowTracker(EchoTracker):
    def update(self, detections, frame):
        time.sleep(0.5)
        return super().update(detections, frame)


def test_decorator_registration_and_build():
    assert "test-echo" in plugins.available("trackers")
    tracker, params = plugins.build("trackers", "test-echo", ["gain=2.5", "count=7", "flag=yes", "label=abc"])
    assert (tracker.gain, tracker.count, tracker.flag, tracker.label) == (2.5, 7, True, "abc")
    assert params == {"gain": 2.5, "count": 7, "flag": True, "label": "abc"}


def test_reference_resolution():
    tracker, _ = plugins.build("trackers", f"{__name__}:EchoTracker")
    assert isinstance(tracker, EchoTracker)
    with pytest.raises(PluginError, match="cannot import module"):
        plugins.resolve("trackers", "no_such_module_xyz:Thing").load()
    with pytest.raises(PluginError, match="has no attribute"):
        plugins.resolve("trackers", f"{__name__}:Nope").load()


@pytest.mark.parametrize(
    "pairs, message",
    [
        (["speed=3"], "unknown parameter"),
        (["count=3.5"], "expected int"),
        (["gain=fast"], "expected float"),
        (["flag=maybe"], "expected bool"),
        (["gain"], "NAME=VALUE"),
    ],
)
def test_bad_params_name_the_valid_ones(pairs, message):
    with pytest.raises(ConfigError, match=message) as err:
        plugins.build("trackers", "test-echo", pairs)
    if "unknown" in message or "expected" in message:
        assert "gain=1.0" in str(err.value) and "count=3" in str(err.value)


def test_unknown_tracker_lists_available():
    with pytest.raises(PluginError, match="unknown tracker 'nope'.*test-echo"):
        plugins.resolve("trackers", "nope")


def test_list_one_plugin_prints_its_documentation_and_param_defaults(capsys):
    from mot_bench.cli import main

    assert main(["list", "trackers", "test-echo"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("test-echo  (") and "decorator" in out.splitlines()[0]
    assert "parameters (--param NAME=VALUE):" in out
    assert "Test tracker: every detection becomes its own new track" in out
    assert [line.split() for line in out.splitlines() if line.startswith("  ")][-4:] == [
        ["gain", "1.0"], ["count", "3"], ["flag", "False"], ["label", "'x'"]]
    assert main(["list", "detectors", "oracle"]) == 0
    out = capsys.readouterr().out
    assert "parameters (--detector-param NAME=VALUE):" in out and "  jitter" in out
    assert main(["list", "trackers", "vmf"]) == 0  # the bundled ones through their entry points, no model loaded
    out = capsys.readouterr().out
    assert "max_jump" in out and "threshold       0.2" in out


@pytest.mark.parametrize("argv, message", [
    (["list", "trackers", "nope"], "unknown tracker 'nope'"),
    (["list", "envs", "mot_bench/Tracking-v0"], "environments take no --param"),
])
def test_list_one_plugin_bad_names_are_one_line_errors(argv, message, capsys):
    from mot_bench.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_bundled_detectors_come_from_entry_points():
    found = plugins.available("detectors")
    assert {"oracle", "file", "hog"} <= set(found)
    assert found["oracle"].origin.startswith("entry point")


@pytest.mark.parametrize(
    "cls, reason",
    [(RaisingTracker, "tracker raised RuntimeError: boom"), (GarbageTracker, "shape"), (NaNTracker, "NaN")],
)
def test_faulty_tracker_fails_its_cell_only(cls, reason):
    ds = walking_dataset()
    result = run_cell(ds, Cell(None, "walk"), RunSpec.of(f"{__name__}:{cls.__name__}"))
    assert result.status == "failed" and reason in result.error
    good = run_cell(ds, Cell(None, "walk"), RunSpec.of("test-echo"))
    assert good.status == "ok" and good.metrics is not None and good.frames == 20


def test_hanging_tracker_hits_frame_budget():
    ds = walking_dataset(n_frames=3)
    result = run_cell(ds, Cell(None, "walk"), RunSpec.of(f"{__name__}:SlowTracker", frame_budget=0.05))
    assert result.status == "failed" and "per-frame budget" in result.error


def test_time_budget_interrupts_python_loop():
    with pytest.raises(TrackerTimeout):
        with time_budget(0.05):
            while True:
                pass


def test_installed_plugin_package_appears_in_list_and_runs(tmp_path):
    """A user's package with a ``mot_bench.trackers`` entry point, installed for real with pip."""
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "--no-index",
         "--target", str(target), str(PLUGIN_PKG)],
        check=True, capture_output=True, timeout=300,
    )
    env = {**os.environ, "PYTHONPATH": str(target) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    listing = subprocess.run([sys.executable, "-m", "mot_bench.cli", "list", "trackers"], env=env,
                             capture_output=True, text=True, timeout=120)
    assert listing.returncode == 0, listing.stderr
    assert "example-greedy" in listing.stdout and "mot-bench-example-plugin" in listing.stdout
    run = subprocess.run(
        [sys.executable, "-m", "mot_bench.cli", "run", "--tracker", "example-greedy", "--dataset", "synthetic:tiny",
         "--param", "threshold=0.4", "--output", str(tmp_path / "out"), "--json"],
        env=env, capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert '"MOTA"' in run.stdout
