"""One sequence of a run: play one (fold, sequence) cell through the environment, failures contained.

A cell builds its own tracker and detector from the run's resolved plug-ins (:class:`RunSpec`), so cells are
independent and can run in any order or process with identical results. A tracker that raises, overruns its
per-frame time budget or returns malformed tracks fails *that cell* (the reason is recorded) and the run goes on.
"""
from __future__ import annotations

import signal
import threading
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Any, Iterator

from mot_bench.data.sequence import Dataset, Tracks
from mot_bench.data.actions import update_to_action
from mot_bench.errors import ActionError, MotBenchError
from mot_bench.protocol import Cell
from mot_bench.run.models import open_world_applies
from mot_bench.run.spec import RunSpec
from mot_bench.tracker import TrackerAdapter, TrackUpdate


class TrackerTimeout(Exception):
    """The tracker spent longer than its per-frame budget on one frame."""


@contextmanager
def time_budget(seconds: float | None) -> Iterator[None]:
    """Raise :class:`TrackerTimeout` if the block runs longer than ``seconds`` (main thread, Unix only).

    Uses ``SIGALRM``: pure-Python code is interrupted at once; a long call inside a C extension is
    interrupted when it returns. Elsewhere (other threads, Windows) the budget is not enforced.
    """
    usable = seconds is not None and seconds > 0 and hasattr(signal, "setitimer") and (
        threading.current_thread() is threading.main_thread()
    )
    if not usable:
        yield
        return

    def on_alarm(signum: int, frame: Any) -> None:
        raise TrackerTimeout(f"tracker exceeded its per-frame budget of {seconds} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, float(seconds or 0.0))  # usable: seconds > 0
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


class TrackerAgent:
    """Drives a tracker plug-in (through its :class:`~mot_bench.tracker.TrackerAdapter`) through an episode."""

    def __init__(self, tracker: Any, frame_budget: float | None = None) -> None:
        self.tracker = tracker if isinstance(tracker, TrackerAdapter) else TrackerAdapter(tracker)
        self.frame_budget = frame_budget
        self.seconds = 0.0  # the tracker's own time (update and finish; reset excluded), for its frames per second

    def begin(self, info: dict[str, Any]) -> None:
        from mot_bench.data.sequence import SequenceInfo

        with time_budget(self.frame_budget):
            self.tracker.reset(SequenceInfo(**info["sequence_info"]))

    def act(self, obs: dict[str, Any], info: dict[str, Any]) -> dict[str, Any]:
        if self.frame_budget is None:  # no timer to arm: the common case skips the context manager's cost
            return update_to_action(self._update(obs, info))
        with time_budget(self.frame_budget):
            update = self._update(obs, info)
        return update_to_action(update)

    def _update(self, obs: dict[str, Any], info: dict[str, Any]) -> TrackUpdate:
        started = time.perf_counter()
        try:
            update = self.tracker.update(obs["detections"], obs.get("frame"))
            if info.get("last_frame"):
                final = self.tracker.finish()
                if final is not None:
                    update = update.merged(final)
        finally:
            self.seconds += time.perf_counter() - started
        return update


@dataclass
class CellResult:
    cell: Cell
    status: str  # "ok" | "failed"
    error: str | None = None
    metrics: dict[str, Any] | None = None
    tracks: Tracks | None = None
    frames: int = 0
    seconds: float = 0.0  # the whole cell: building, decoding, detecting, tracking, scoring
    tracker_seconds: float = 0.0  # the tracker's own update / finish time
    detector_seconds: float = 0.0  # the detector's own detect time
    boxes: int = 0  # detections the tracker was given, all frames

    def summary(self) -> dict[str, Any]:
        return {
            "fold": self.cell.fold,
            "sequence": self.cell.sequence,
            "status": self.status,
            "error": self.error,
            "metrics": self.metrics,
            "frames": self.frames,
            "seconds": round(self.seconds, 3),
            "speed": {"tracker_seconds": round(self.tracker_seconds, 4),
                      "detector_seconds": round(self.detector_seconds, 4), "boxes": self.boxes},
        }

    @classmethod
    def from_summary(cls, cell: Cell, summary: dict[str, Any], tracks: Tracks | None) -> "CellResult":
        """A finished cell read back from its JSON (:meth:`summary`) and result file."""
        speed = summary.get("speed") or {}
        return cls(cell, str(summary.get("status")), summary.get("error"), summary.get("metrics"), tracks,
                   int(summary.get("frames", 0)), float(summary.get("seconds", 0.0)),
                   float(speed.get("tracker_seconds", 0.0)), float(speed.get("detector_seconds", 0.0)),
                   int(speed.get("boxes", 0)))


def run_cell(dataset: Dataset, cell: Cell, spec: RunSpec, on_frame: Any = None) -> CellResult:
    """Play one sequence with a fresh tracker; never raises for tracker faults (they fail the cell).

    A tracker that declares ``needs_detector`` is handed the cell's detector (the instance the environment
    detects with) before its ``reset``.
    A tracker that declares a gallery (``known_identities()``) is also scored open-world (ReID-Acc,
    OOD-AUC-PR, UnknownAsKnown: :mod:`mot_bench.metrics.openworld`) on a dataset with an identity gallery
    whose people its model learned (:func:`mot_bench.run.models.open_world_applies`); elsewhere those keys are
    None (not scored).
    """
    from mot_bench.envs.tracking import TrackingEnv, gallery_array

    started = time.perf_counter()
    tracker = TrackerAdapter(spec.tracker_plugin.build(**spec.tracker_overrides(cell)))
    detector = spec.detector_plugin.build(**spec.detector_overrides(cell))
    tracker.attach_detector(detector)  # a joint detector-tracker (needs_detector) gets the cell's own detector
    needing = [f"{what} {name!r}" for what, name, needs in (
        ("tracker", spec.tracker, tracker.needs_frames), ("detector", spec.detector, getattr(detector, "needs_frames", False)))
        if needs]
    if needing and not dataset[cell.sequence].has_frames:  # a run refuses this at plan time (check_frames_available)
        return CellResult(cell, "failed", f"{' and '.join(needing)} need(s) frames and this sequence has no "
                          "images or video", seconds=time.perf_counter() - started)
    try:
        if tracker.uses_fold:  # its gallery is its fold's model's, which it loads at reset(info)
            tracker.reset(replace(dataset[cell.sequence].info, fold=cell.fold, split=spec.split))
        known = gallery_array(tracker.known_identities())
    except MotBenchError:
        raise  # a missing model or a bad parameter is the run's error, not the cell's
    except Exception as exc:  # noqa: BLE001 - a faulty plug-in fails its cell
        return CellResult(cell, "failed", f"tracker's known_identities(): {type(exc).__name__}: {exc}",
                          seconds=time.perf_counter() - started)
    env = TrackingEnv(
        dataset,
        sequences=[cell.sequence],
        fold=cell.fold,
        split=spec.split,
        detector=detector,
        with_frames=tracker.needs_frames,
        reward_mode="episode",  # the run needs the final metrics only, not per-frame rewards
        known_identities=known,
    )
    agent = TrackerAgent(tracker, spec.frame_budget)
    frames = boxes = 0

    def failed(reason: str) -> CellResult:
        return CellResult(cell, "failed", reason, frames=frames, seconds=time.perf_counter() - started)

    obs, info = env.reset(seed=spec.seed)
    terminated = False
    while True:
        boxes += len(obs["detections"])
        try:
            if frames == 0:
                agent.begin(info)
            action = agent.act(obs, info)
        except (TrackerTimeout, ActionError) as exc:
            return failed(f"frame {frames + 1}: {exc}")
        except MotBenchError:
            raise
        except Exception as exc:  # noqa: BLE001 - whatever the tracker plug-in raises fails its cell
            where = traceback.extract_tb(exc.__traceback__)[-1]
            return failed(f"frame {frames + 1}: tracker raised {type(exc).__name__}: {exc} "
                          f"(at {where.filename}:{where.lineno})")
        try:
            obs, _, terminated, _, info = env.step(action)
        except ActionError as exc:
            return failed(f"frame {frames + 1}: malformed tracks: {exc}")
        frames += 1
        if on_frame is not None:
            on_frame()
        if terminated:
            break
    metrics = info.get("metrics")
    if known is not None and not open_world_applies(tracker.tracker, dataset):  # (said at plan time)
        from mot_bench.metrics.openworld import without_open_world

        metrics = without_open_world(metrics)
    return CellResult(
        cell, "ok", metrics=metrics, tracks=env.result(), frames=frames,
        seconds=time.perf_counter() - started, tracker_seconds=agent.seconds,
        detector_seconds=env.detector_seconds, boxes=boxes,
    )
