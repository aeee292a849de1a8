"""The tracker contract: reset/update required (TrackerProtocol), the rest supplied by TrackerAdapter (issue #16)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import walking_dataset
from mot_bench import plugins
from mot_bench.cli import main
from mot_bench.errors import PluginError
from mot_bench.protocol import Cell
from mot_bench.run import RunSpec, run_cell
from mot_bench.tracker import Tracker, TrackerAdapter, TrackerProtocol, TrackUpdate, missing_methods

PLAIN_TRACKER = '''\
"""A plain duck-typed tracker: keyword hyper-parameters, reset and update; no base class, no finish."""
import numpy as np


class NearestTracker:
    """Keeps an id per detection row order (a tracker as the README's plain form writes it)."""

    def __init__(self, min_score: float = 0.0):
        self.min_score = min_score

    def reset(self, info):
        self.frames = 0

    def update(self, detections, frame):
        self.frames += 1
        keep = detections[detections[:, 4] >= self.min_score]
        return np.column_stack([np.arange(1, len(keep) + 1), keep[:, :4]])
'''


class Plain:
    def reset(self, info):
        self.info = info

    def update(self, detections, frame):
        return np.column_stack([np.arange(1, len(detections) + 1), detections[:, :4]])


class NoUpdate:
    def reset(self, info):
        pass


class Nothing:
    """Neither reset nor update."""


class UpdateNotCallable:
    update = 3

    def reset(self, info):
        pass


def test_a_plain_class_is_a_tracker_and_the_adapter_supplies_the_rest():
    plain = Plain()
    assert isinstance(plain, TrackerProtocol) and missing_methods(plain) == []
    adapter = TrackerAdapter(plain)
    assert adapter.needs_frames is False and adapter.finish() is None and adapter.known_identities() is None
    adapter.reset(walking_dataset()["walk"].info)
    update = adapter.update(np.array([[1.0, 2.0, 3.0, 4.0, 0.9]]), None)
    assert isinstance(update, TrackUpdate) and update.tracks.tolist() == [[1.0, 1.0, 2.0, 3.0, 4.0]]


def test_the_adapter_keeps_what_a_tracker_does_supply():
    class Full(Tracker):
        needs_frames = True

        def update(self, detections, frame):
            return None

        def finish(self):
            return TrackUpdate(revisions=np.array([[1, 1, 0, 0, 1, 1, 0]]))

        def known_identities(self):
            return [3, 1]

    adapter = TrackerAdapter(Full())
    assert adapter.needs_frames is True and adapter.known_identities().tolist() == [3, 1]
    assert adapter.finish().revisions.shape == (1, 7) and adapter.update(np.zeros((0, 5)), None).tracks.shape == (0, 5)


@pytest.mark.parametrize("cls, missing", [(NoUpdate, "update()"), (UpdateNotCallable, "update()"),
                                          (Nothing, "reset() or update()")])
def test_build_refuses_an_object_without_reset_and_update(cls, missing):
    assert missing_methods(cls())  # (isinstance with a runtime Protocol checks presence only, not callability)
    with pytest.raises(PluginError, match=rf"has no {missing.replace('(', '[(]').replace(')', '[)]')} method; "
                                          r"a tracker needs reset\(info\) and update\(detections, frame\)"):
        plugins.build("trackers", f"{__name__}:{cls.__name__}")


def test_a_tracker_without_update_is_refused_before_any_frame(tmp_path, capsys):
    rc = main(["run", "--tracker", f"{__name__}:NoUpdate", "--dataset", "synthetic:tiny",
               "--output", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "NoUpdate has no update() method" in err[0]
    assert not (tmp_path / "o").exists()  # nothing played, nothing written


def test_plain_tracker_without_finish_plays_every_sequence():
    """A tracker without finish() used to fail every cell ("object has no attribute 'finish'")."""
    result = run_cell(walking_dataset(), Cell(None, "walk"), RunSpec.of(f"{__name__}:Plain"))
    assert result.status == "ok", result.error
    assert result.frames == 20 and np.isfinite(result.metrics["MOTA"]) and len(result.tracks.frames) > 0


def _install_dist(site: Path) -> None:
    """A real installed distribution: a module plus its .dist-info with a ``mot_bench.trackers`` entry point."""
    site.mkdir()
    (site / "plain_nearest.py").write_text(PLAIN_TRACKER)
    info = site / "plain_nearest-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: plain-nearest\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[mot_bench.trackers]\nplain-nearest = plain_nearest:NearestTracker\n")
    (info / "RECORD").write_text("")


def test_duck_typed_plugin_installed_through_an_entry_point_runs(tmp_path):
    site = tmp_path / "site"
    _install_dist(site)
    env = {**os.environ, "PYTHONPATH": str(site) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    listing = subprocess.run([sys.executable, "-m", "mot_bench.cli", "list", "trackers"], env=env, cwd=tmp_path,
                             capture_output=True, text=True, timeout=120)
    assert listing.returncode == 0 and "plain-nearest" in listing.stdout and "plain-nearest)" in listing.stdout
    run = subprocess.run(
        [sys.executable, "-m", "mot_bench.cli", "run", "--tracker", "plain-nearest", "--param", "min_score=0.2",
         "--dataset", "synthetic:tiny", "--split", "all", "--output", str(tmp_path / "out"), "--json", "--quiet"],
        env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert report["failed"] == [] and report["partial"] is False and 0.0 < report["MOTA"] <= 1.0
    config = json.loads((tmp_path / "out" / "config.json").read_text())
    assert config["run"]["tracker"] == "plain-nearest" and config["run"]["tracker_params"] == {"min_score": 0.2}


def test_list_says_which_optional_parts_a_tracker_has(capsys):
    assert main(["list", "trackers", f"{__name__}:Plain"]) == 0
    out = capsys.readouterr().out
    assert ("optional parts it has: none; defaults supplied for: needs_frames, needs_detector, detector_methods, "
            "attach_detector, finish, known_identities") in out
    assert main(["list", "trackers", "iou"]) == 0
    assert ("optional parts it has: needs_frames, needs_detector, detector_methods, attach_detector, finish, "
            "known_identities") in capsys.readouterr().out


class DetectorWithoutDetect:
    def reset(self, sequence, seed=0):
        pass


def test_build_refuses_a_detector_without_detect():
    with pytest.raises(PluginError, match=r"DetectorWithoutDetect has no detect\(\) method; a detector needs"):
        plugins.build("detectors", f"{__name__}:DetectorWithoutDetect")
