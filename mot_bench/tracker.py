"""The tracker plug-in API.

A tracker is a class built from keyword hyper-parameters (each with a documented default). Per sequence:
``reset(info)`` once, ``update(detections, frame)`` for every frame in order, ``finish()`` after the last.

Only ``reset`` and ``update`` are required (:class:`TrackerProtocol`): a plain class with those two methods is
a tracker. Everything else is optional (``finish``, ``needs_frames``, ``known_identities``); the harness
reaches a tracker only through :class:`TrackerAdapter`, which supplies the defaults of :class:`Tracker`, the
optional base class, for whatever a plug-in leaves out.

``update`` returns the tracks of the current frame as an ``(M, 5)`` array ``track_id x y w h`` or, for
trackers that revise earlier output (IOU drops short tracks when they end, V-IOU fills gaps backwards) or
attach identities and in-distribution scores, a :class:`TrackUpdate`. Revisions are how an online
interface carries a tracker whose final output is only known later: the harness applies them to what it
has stored, so the written result is exactly the reference algorithm's.

Joint detector-trackers (Tracktor-style): a tracker that sets ``needs_detector = True`` is handed the cell's
detector (the very instance that produces its detections) through ``attach_detector(detector)``, once per
sequence before ``reset``. ``detector_methods`` names the optional detector capabilities it calls (e.g.
``("regress",)``: re-localising given boxes in the current frame, :mod:`mot_bench.detectors.base`); a run whose
detector lacks one is refused in one line before any frame is played (:func:`missing_detector_methods`).
A tracker that declares neither sees exactly what it saw before.

Open-world tracking: a tracker that re-identifies people declares its gallery with ``known_identities()``
(the identities its model knows; None, the default, means it reports none) and puts in its TrackUpdate an
``identity`` per box (a gallery identity, or -1 for a person it judges unknown) and optionally an
``id_score`` (higher = more likely known). The harness then also scores ReID-Acc, OOD-AUC-PR and
UnknownAsKnown (:mod:`mot_bench.metrics.openworld`). ``known_identities()`` is asked once per sequence,
before ``reset``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from mot_bench.data.sequence import SequenceInfo
from mot_bench.errors import ConfigError

REVISION_COLUMNS = ("frame", "id", "x", "y", "w", "h", "keep")


def _empty(cols: int) -> np.ndarray:
    return np.zeros((0, cols), dtype=np.float64)


@dataclass
class TrackUpdate:
    """What a tracker reports for one frame.

    tracks: (M, 5) ``track_id x y w h`` for the current frame.
    revisions: (K, 7) ``frame track_id x y w h keep`` for frames up to the current one. ``keep=1`` sets
        (adds or replaces) that track's box in that frame; ``keep=0`` deletes it (the box is ignored). Rows are
        applied in order: a later row for the same (frame, track_id) wins.
    identity: optional (M,) gallery identity per track box (-1 = unknown / new person).
    id_score: optional (M,) in-distribution score per track box (higher = more likely a known person).
    """

    tracks: np.ndarray = field(default_factory=lambda: _empty(5))
    revisions: np.ndarray = field(default_factory=lambda: _empty(7))
    identity: np.ndarray | None = None
    id_score: np.ndarray | None = None

    @classmethod
    def coerce(cls, value: Any) -> "TrackUpdate":
        """Accept a TrackUpdate, an (M, 5) array-like, or None (no tracks)."""
        if isinstance(value, TrackUpdate):
            return value
        if value is None:
            return cls()
        arr = np.asarray(value, dtype=np.float64)
        if arr.size == 0:
            return cls()
        if arr.ndim != 2 or arr.shape[1] != 5:
            raise ValueError(f"tracks must be an (M, 5) array 'track_id x y w h', got shape {arr.shape}")
        return cls(tracks=arr)

    def merged(self, later: "TrackUpdate") -> "TrackUpdate":
        """This frame's update followed by ``later``'s revisions (used to fold ``finish()`` into the last frame)."""
        return TrackUpdate(
            tracks=self.tracks,
            revisions=np.concatenate([np.asarray(self.revisions, float).reshape(-1, 7),
                                      np.asarray(later.revisions, float).reshape(-1, 7)]),
            identity=self.identity,
            id_score=self.id_score,
        )


class Tracker:
    """Base class for trackers (optional: any class with the same methods works).

    Subclasses set ``needs_frames = True`` when they read pixels, so the harness decodes frames only when
    some tracker needs them, and ``needs_detector = True`` (with the detector methods they call in
    ``detector_methods``) when they use the cell's detector themselves.
    """

    needs_frames: ClassVar[bool] = False
    needs_detector: ClassVar[bool] = False
    detector_methods: ClassVar[tuple[str, ...]] = ()

    def attach_detector(self, detector: Any) -> None:
        """Keep the cell's detector (called before ``reset`` when ``needs_detector``): ``self.detector``."""
        self.detector = detector

    def reset(self, info: SequenceInfo) -> None:
        """Start a new sequence; forget all tracks."""

    def update(self, detections: np.ndarray, frame: np.ndarray | None) -> np.ndarray | TrackUpdate:
        """Consume one frame's detections ``(N, 5) x y w h score`` (source order) and report tracks."""
        raise NotImplementedError

    def finish(self) -> TrackUpdate | None:
        """End of sequence: return final revisions (e.g. drop tracks that fail a length test), or None."""
        return None

    def known_identities(self) -> np.ndarray | None:
        """The gallery of identities this tracker may report per box (open-world scoring), or None for none."""
        return None


@runtime_checkable
class TrackerProtocol(Protocol):
    """What every tracker has: ``reset(info)`` and ``update(detections, frame)`` (the rest is optional)."""

    def reset(self, info: SequenceInfo) -> None: ...

    def update(self, detections: np.ndarray, frame: np.ndarray | None) -> Any: ...


REQUIRED_METHODS = ("reset", "update")
# TrackerAdapter supplies what a class lacks
OPTIONAL_PARTS = ("needs_frames", "needs_detector", "detector_methods", "attach_detector", "finish", "known_identities",
                  "uses_fold")
REQUIRED_SIGNATURE = "reset(info) and update(detections, frame)"
DETECTOR_HOOK = "attach_detector"  # required only with needs_detector = True


def uses_fold(tracker: Any) -> bool:
    """Whether a tracker (class or instance) says its output depends on the fold it is played in (it reads
    ``info.fold`` in ``reset``, e.g. to load that fold's model): a run then plays each fold's cells, never copies a
    video's result from one fold to another."""
    return bool(getattr(tracker, "uses_fold", False))


def missing_methods(tracker: Any) -> list[str]:
    """The required tracker methods ``tracker`` (a class or an instance) lacks, in order (empty: it is a tracker).

    ``attach_detector`` is required only of a tracker that declares ``needs_detector``."""
    required = REQUIRED_METHODS + ((DETECTOR_HOOK,) if bool(getattr(tracker, "needs_detector", False)) else ())
    return [name for name in required if not callable(getattr(tracker, name, None))]


def detector_methods_of(tracker: Any) -> tuple[str, ...]:
    """The detector capabilities a tracker (class or instance) declares it calls; () unless it needs the detector."""
    if not bool(getattr(tracker, "needs_detector", False)):
        return ()
    methods = getattr(tracker, "detector_methods", ())
    if isinstance(methods, str):
        methods = (methods,)
    return tuple(str(m) for m in methods)


def missing_detector_methods(tracker: Any, detector: Any) -> list[str]:
    """The detector methods ``tracker`` calls that ``detector`` (a class or an instance) lacks (empty: it fits)."""
    return [m for m in detector_methods_of(tracker) if not callable(getattr(detector, m, None))]


#: What each optional detector capability does, for the one-line refusal (mot_bench.detectors.base documents them).
DETECTOR_CAPABILITIES = {"regress": "regress(frame_number, frame, boxes): re-localising the previous frame's boxes"}


def detector_mismatch(tracker: str, detector: str, missing: list[str], fitting: list[str] | None = None) -> str:
    """The one line refusing a detector that lacks what a tracker calls (``fitting``: detectors that have it)."""
    what = "; ".join(DETECTOR_CAPABILITIES.get(m, f"{m}()") for m in missing)
    hint = f"; detectors that have it: {', '.join(fitting)}" if fitting else ""
    return f"tracker {tracker!r} needs a detector with {what}; detector {detector!r} has no {', '.join(m + '()' for m in missing)}{hint}"


class TrackerAdapter:
    """One tracker seen through the full interface: optional parts a plug-in lacks get :class:`Tracker`'s defaults.

    ``update`` always returns a :class:`TrackUpdate`; ``finish`` and ``known_identities`` return None when the
    plug-in has no such method; ``needs_frames`` and ``needs_detector`` are False unless the plug-in says otherwise,
    and ``attach_detector`` hands the detector over only to a plug-in that asked for it.
    """

    def __init__(self, tracker: TrackerProtocol) -> None:
        missing = missing_methods(tracker)
        if missing:
            raise TypeError(f"{type(tracker).__name__} has no {' or '.join(m + '()' for m in missing)}; "
                            f"a tracker needs {REQUIRED_SIGNATURE}")
        self.tracker = tracker
        self.needs_frames = bool(getattr(tracker, "needs_frames", False))
        self.needs_detector = bool(getattr(tracker, "needs_detector", False))
        self.uses_fold = uses_fold(tracker)
        self.detector_methods = detector_methods_of(tracker)
        self._finish = getattr(tracker, "finish", None)
        self._known = getattr(tracker, "known_identities", None)

    def attach_detector(self, detector: Any) -> None:
        """Hand ``detector`` to a plug-in that declared ``needs_detector`` (call before ``reset``); a no-op for
        any other. A detector without a method the plug-in declared in ``detector_methods`` is a one-line
        ConfigError naming both."""
        if not self.needs_detector:
            return
        missing = missing_detector_methods(self.tracker, detector)
        if missing:
            raise ConfigError(detector_mismatch(type(self.tracker).__name__, getattr(detector, "name", None)
                                                or type(detector).__name__, missing))
        getattr(self.tracker, DETECTOR_HOOK)(detector)  # present: checked when the adapter was made

    def reset(self, info: SequenceInfo) -> None:
        self.tracker.reset(info)

    def update(self, detections: np.ndarray, frame: np.ndarray | None) -> TrackUpdate:
        return TrackUpdate.coerce(self.tracker.update(detections, frame))

    def finish(self) -> TrackUpdate | None:
        if self._finish is None:
            return None
        final = self._finish()
        return None if final is None else TrackUpdate.coerce(final)

    def known_identities(self) -> np.ndarray | None:
        if self._known is None:
            return None
        known = self._known()
        return None if known is None else np.asarray(known)


# --- checking a tracker, as Gymnasium's check_env checks an environment ------------------------------------

#: how many positional arguments (besides self) each required method is called with
CALLED_WITH = {"reset": ("info",), "update": ("detections", "frame")}


def signature_problems(tracker: Any) -> list[str]:
    """What in ``tracker``'s (a class or an instance) required methods cannot take the harness's call: ``reset(info)``
    and ``update(detections, frame)`` by position (empty: they can). Cheap: nothing is built or run."""
    import inspect

    problems = []
    for name, args in CALLED_WITH.items():
        method = getattr(tracker, name, None)
        if not callable(method):
            continue  # missing_methods says so
        try:
            signature = inspect.signature(method)
        except (TypeError, ValueError):
            continue  # a builtin or C method: nothing to inspect
        placeholders = [None] * len(args)
        bound_self = isinstance(tracker, type) and not isinstance(inspect.getattr_static(tracker, name), staticmethod)
        try:
            signature.bind(*([None] if bound_self else []), *placeholders)
        except TypeError:
            label = tracker.__name__ if isinstance(tracker, type) else type(tracker).__name__
            problems.append(f"{label}.{name}{signature} cannot be called as {name}({', '.join(args)})")
    return problems


def _probe_sequence(needs_frames: bool, frames: int, fold: int | None
                    ) -> tuple[SequenceInfo, list[np.ndarray], list[np.ndarray | None]]:
    """A small scene for :func:`check_tracker`: three people walking, with a missed box and a low-score one."""
    rng = np.random.default_rng(0)
    info = SequenceInfo("check_tracker", 30.0, 160, 120, frames, "test", fold=fold,
                        split="all" if fold is None else "test")
    dets, images = [], []
    for t in range(1, frames + 1):
        rows = [[10 + 3 * t + 40 * p, 20 + 10 * p + t, 14, 36, 0.9 - 0.3 * (p == 2)] for p in range(3) if (t + p) % 5]
        dets.append(np.array(rows, dtype=np.float64).reshape(-1, 5))
        images.append(rng.integers(0, 255, (120, 160, 3), dtype=np.uint8) if needs_frames else None)
    return info, dets, images


def check_tracker(tracker: Any, frames: int = 6) -> None:
    """Check a tracker (a class, built with its defaults, or an instance) as the harness will call it, raising a
    one-line :class:`~mot_bench.errors.PluginError` at the first problem: the required methods and what they can
    be called with; on a small generated scene, ``update``'s output (an ``(M, 5)`` array or a :class:`TrackUpdate`,
    finite boxes, positive integer ids, none twice in a frame), that it changes neither its ``detections`` nor its
    ``frame`` argument, ``finish()``'s output, and that the same input after ``reset`` gives the same output.
    The harness runs the cheap part (methods and signatures) before any frame is played."""
    from mot_bench.data.actions import check_frame_tracks
    from mot_bench.errors import MotBenchError, PluginError

    label = tracker.__name__ if isinstance(tracker, type) else type(tracker).__name__
    problems = [f"{label} has no {m}()" for m in missing_methods(tracker)] + signature_problems(tracker)
    if problems:
        raise PluginError(f"check_tracker: {problems[0]}; a tracker needs {REQUIRED_SIGNATURE}")
    instance = tracker() if isinstance(tracker, type) else tracker
    adapter = TrackerAdapter(instance)
    if adapter.needs_detector:
        return  # a joint detector-tracker needs the run's detector to be driven: the harness checks it there
    # a tracker that uses its fold (its model) is checked as played in fold 0
    info, dets, images = _probe_sequence(adapter.needs_frames, frames, 0 if adapter.uses_fold else None)

    def play() -> list[TrackUpdate]:
        adapter.reset(info)
        out = []
        for k, (d, image) in enumerate(zip(dets, images), start=1):
            d_in, image_in = d.copy(), None if image is None else image.copy()
            try:
                update = adapter.update(d_in, image_in)
                check_frame_tracks(k, update.tracks[:, 0], update.tracks[:, 1:])
            except MotBenchError as exc:
                raise PluginError(f"check_tracker: {label}.update: {exc}") from None  # it names the frame
            except Exception as exc:  # noqa: BLE001 - whatever the plug-in raises is the problem reported
                raise PluginError(f"check_tracker: {label}.update raised {type(exc).__name__} at frame {k}: {exc}") from None
            if not np.array_equal(d_in, d) or (image is not None and image_in is not None
                                               and not np.array_equal(image_in, image)):
                raise PluginError(f"check_tracker: {label}.update changed its detections or frame argument in place "
                                  f"at frame {k}; work on a copy")
            if (update.tracks[:, 0] < 1).any():
                raise PluginError(f"check_tracker: {label}.update at frame {k}: track ids must be >= 1")
            out.append(update)
        final = adapter.finish()
        if final is not None:
            out.append(final)
        return out

    first, second = play(), play()
    same = len(first) == len(second) and all(
        np.array_equal(a.tracks, b.tracks) and np.array_equal(a.revisions, b.revisions) for a, b in zip(first, second))
    if not same:
        raise PluginError(f"check_tracker: {label} gave other tracks for the same input after reset(); reset must "
                          "forget the previous sequence")
