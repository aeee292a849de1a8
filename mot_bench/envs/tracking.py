"""A sequence as a stepwise Gymnasium environment that emits frames and detections and scores tracks.

One episode is one video of the selected sequences (a protocol split, or a given list), played frame by frame.
Which video: ``reset(options={"sequence": NAME})`` plays NAME; without it the video is drawn from the
environment's seeded ``np_random``, so ``reset(seed=s)`` gives the same video and the same detections every
time (Gymnasium's seeding contract), and later unseeded resets draw further videos from that stream. To play
every video once, pass each name of ``env.unwrapped.sequence_names`` in turn.

Observation (``spaces.Dict``):
    ``frame``       uint8 (H, W, 3) RGB, only when ``with_frames=True`` (trackers without pixels skip decoding);
    ``detections``  (N, 5) float64 ``x y w h score`` in the detection source's order (a stacked
                    ``spaces.Sequence`` of Box rows: Gymnasium's own variable-length space, which ``check_env``
                    accepts and which stacks to one array instead of a tuple of rows);
    ``frame_index`` the 1-based frame number;
    ``sequence``    the video's name.
Sequence metadata (size, fps, length, and the fold and split it is played in: None / "all" on data without folds)
is in ``info["sequence_info"]`` from ``reset``.

Action (``spaces.Dict``):
    ``tracks``      stacked Sequence of {``id``: int64 >= 1, ``box``: float64 ``x y w h``}: this frame's boxes;
    ``revisions``   stacked Sequence of {``frame``, ``id``, ``box``, ``keep``}: changes to frames up to the current
                    one (keep 1 sets a box, keep 0 deletes it), applied in order, so a later row for the same
                    (frame, id) wins. Trackers whose output is only final later (IOU's
                    end-of-track length test, V-IOU's backward gap filling) use it; most leave it empty.

Open-world tracking (only for an environment made with ``known_identities``, the gallery of identities the
tracker's model knows): each ``tracks`` row may also carry ``identity`` (int64, a gallery identity or -1 for
an unknown person) and ``id_score`` (float64, finite, higher = more likely a known person). Both are optional
per step (a step without ``identity`` reports every box as unknown; without ``id_score`` its boxes are left
out of the AUC-PR); a box that a revision adds carries no identity, one it moves keeps its own. The terminal
``info["metrics"]`` then also holds ``ReID-Acc``, ``OOD-AUC-PR`` and ``UnknownAsKnown`` (definitions in
:mod:`mot_bench.metrics.openworld`). Without ``known_identities`` the spaces, actions and metrics are exactly
those above, and an action carrying identities is refused.

Reward (``reward_mode="frame"``, the default): ``-(FN_t + FP_t + IDSW_t) / G`` per frame, G the number of
scored GT boxes of the video, so that ``1 + episode return == MOTA`` exactly. Revisions change frames already
scored: the terminal step's reward then also carries the difference, so the return is still ``MOTA - 1`` of
the final result (the episode is then scored twice: per frame, and once more at the end).
``reward_mode="episode"`` scores nothing per frame (reward 0) and pays ``MOTA - 1`` at the terminal step:
the same return, without per-frame scoring cost; ``mot-bench run`` uses it. The terminal
``info["metrics"]`` holds the full metric set of the episode (keys as ``mot-bench eval --json``).

Invalid actions raise :class:`~mot_bench.errors.ActionError` naming the problem; nothing is scored from them.
"""
from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np

from mot_bench.data.sequence import Dataset, Sequence, Tracks
from mot_bench.data.actions import MAX_TRACK_ID, OPTIONAL_TRACK_FIELDS, BoxBounds, parse_action
from mot_bench.envs.spaces import TrackActionSpace, action_space, observation_space
from mot_bench.errors import ActionError, ConfigError
from mot_bench.protocol import draw_episode_seed

__all__ = ["MAX_TRACK_ID", "OPTIONAL_TRACK_FIELDS", "TrackActionSpace", "TrackingEnv", "gallery_array"]


def gallery_array(known: Any) -> np.ndarray | None:
    """A tracker's gallery as sorted unique int64 identities (>= 0), or None (no open-world scoring)."""
    if known is None:
        return None
    arr = np.asarray(list(known) if not isinstance(known, np.ndarray) else known)
    if arr.size and arr.dtype.kind not in "iu":
        raise ConfigError(f"known_identities must be integers, got dtype {arr.dtype}")
    arr = arr.astype(np.int64).reshape(-1)
    if np.any(arr < 0) or np.any(arr > MAX_TRACK_ID):
        raise ConfigError(f"known_identities must be in 0..{MAX_TRACK_ID} (-1 means unknown)")
    return np.unique(arr)


def _name_of(detector: Any) -> str:
    return getattr(detector, "name", type(detector).__name__)


class TrackingEnv(gym.Env):
    """Multi-object tracking over the videos of a dataset, scored with the fixed mot-bench metrics."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        dataset: str | Dataset = "synthetic",
        split: str | None = None,
        fold: int | None = None,
        sequences: list[str] | None = None,
        detector: Any = "oracle",
        detector_params: dict[str, Any] | None = None,
        with_frames: bool = True,
        render_mode: str | None = None,
        max_id_gap: int | None = None,
        protocol: str = "pdestre-v1",
        reward_mode: str = "frame",
        known_identities: Any = None,
    ) -> None:
        """``sequences`` given (a run's cell) play those names; ``fold`` / ``split`` then only say where they belong
        (``reset``'s ``info["sequence_info"]``)."""
        from mot_bench import plugins, protocol as protocol_mod
        from mot_bench.data.specs import load_dataset

        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode {render_mode!r}: only 'rgb_array' is supported")
        self.render_mode = render_mode
        self.dataset = dataset if isinstance(dataset, Dataset) else load_dataset(dataset)
        if sequences is None:
            # the one split/fold rule (mot_bench.protocol.select): on data without folds, every video, said so
            selection = protocol_mod.select(self.dataset, split, fold, protocol=protocol)
            if selection.note:
                gym.logger.warn(selection.note)
            if len(selection.folds) != 1:
                raise ConfigError(f"fold={fold!r}: an environment plays one fold; make one per fold")
            sequences = protocol_mod.select_sequences(self.dataset, selection.split, selection.folds[0], protocol)
            split, fold = selection.split, selection.folds[0]
        self.fold, self.split = fold, split  # told to the tracker in info["sequence_info"]
        unknown = [s for s in sequences if s not in self.dataset.sequences]
        if unknown:
            raise ConfigError(f"unknown sequence(s) {', '.join(unknown)} in dataset {self.dataset.spec!r}")
        if not sequences:
            raise ConfigError(f"no sequences selected from dataset {self.dataset.spec!r}")
        self.sequence_names = list(sequences)
        if isinstance(detector, str):
            self.detector, self.detector_params = plugins.build("detectors", detector, dict(detector_params or {}))
            self.detector_name = detector
        else:
            self.detector, self.detector_params, self.detector_name = detector, dict(detector_params or {}), _name_of(detector)
        self.with_frames = bool(with_frames)
        self._detector_needs_frames = bool(getattr(self.detector, "needs_frames", False))
        self._needs_pixels = self.with_frames or self._detector_needs_frames
        self.max_id_gap = max_id_gap
        if reward_mode not in ("frame", "episode"):
            raise ConfigError(f"reward_mode {reward_mode!r}: expected 'frame' or 'episode'")
        self.reward_mode = reward_mode
        self.known_identities = gallery_array(known_identities)
        seqs = [self.dataset[n] for n in self.sequence_names]
        if self._needs_pixels:
            missing = [s.name for s in seqs if not s.has_frames]
            if missing:
                raise ConfigError(
                    f"sequence(s) {', '.join(missing)} have no frames; use with_frames=False and a detector "
                    "that needs no pixels"
                )
        sizes = {(s.info.height, s.info.width) for s in seqs}
        if self.with_frames and len(sizes) > 1:
            raise ConfigError("the selected sequences have different frame sizes; make one environment per sequence")
        height = max(s.info.height for s in seqs) or 1
        width = max(s.info.width for s in seqs) or 1
        longest = max(self._episode_length(s) for s in seqs)
        self._width, self._height = width, height
        self._bounds = BoxBounds.for_frame(width, height)

        self._longest = longest
        self._observation_space: gym.spaces.Dict | None = None  # built on first use (see the properties below)
        self._action_space: TrackActionSpace | None = None
        self._seq: Sequence | None = None
        self._tracks: Tracks | None = None  # result(), kept until the next step or reset

    # The spaces are built when first read (gym.make's checker, check_env, an agent): building them costs 1-3 ms,
    # which a run that plays one video per environment never needs.
    @property  # type: ignore[override]
    def observation_space(self) -> gym.spaces.Dict:
        if self._observation_space is None:
            self._observation_space = observation_space(self._width, self._height, self._longest, self.with_frames)
        return self._observation_space

    @observation_space.setter
    def observation_space(self, value: gym.spaces.Dict) -> None:
        self._observation_space = value

    @property  # type: ignore[override]
    def action_space(self) -> TrackActionSpace:
        if self._action_space is None:
            self._action_space = action_space(self._bounds, self._longest, self.known_identities)
        return self._action_space

    @action_space.setter
    def action_space(self, value: TrackActionSpace) -> None:
        self._action_space = value

    # --- episode bookkeeping -------------------------------------------------------------------------

    @staticmethod
    def _episode_length(seq: Sequence) -> int:
        length = seq.info.length
        if seq.gt is not None and len(seq.gt) and not seq.has_frames:
            length = max(length, int(seq.gt.frames.max()))
        return int(length)

    @property
    def sequence(self) -> Sequence:
        if self._seq is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        return self._seq

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        # The detector's seed is drawn first and the video second, so a one-video environment (what `mot-bench
        # run` plays) and an explicit options["sequence"] see the same detector seed for a given reset seed.
        # The detector's noise depends on (seed, sequence, frame) only, so episodes are reproducible.
        self._detector_seed = draw_episode_seed(self.np_random)
        if "sequence" in options:
            name = options["sequence"]
            if name not in self.sequence_names:
                raise ConfigError(f"options['sequence']={name!r} is not one of this environment's sequences "
                                  f"({', '.join(self.sequence_names)})")
            index = self.sequence_names.index(name)
        elif len(self.sequence_names) > 1:
            index = int(self.np_random.integers(0, len(self.sequence_names)))
        else:
            index = 0
        seq = self.dataset[self.sequence_names[index]]
        self._seq = seq
        self.detector.reset(seq, self._detector_seed)
        self._length = self._episode_length(seq)
        self._t = 1
        self._result: dict[int, dict[int, list[float]]] = {}  # frame -> id -> box x y w h
        self._tracks = None
        self._labels: dict[tuple[int, int], tuple[int, float]] = {}  # (frame, id) -> (identity, id_score)
        self._last_seen: dict[int, int] = {}
        self._revised = False
        self._return = 0.0
        self._last_frame_image: np.ndarray | None = None
        self._scorer = None
        self.detector_seconds = 0.0  # the detector's own time this episode (detect calls), for speed reports
        self._gt_total = int(seq.gt.evaluated.sum()) if seq.gt is not None else 0
        if seq.gt is not None and self.reward_mode == "frame":
            from mot_bench.metrics import SequenceScorer

            self._scorer = SequenceScorer(seq.gt)
        obs = self._observe()
        info = {
            "sequence_info": {**seq.info.as_dict(), "fold": self.fold, "split": self.split},
            "frames_left": self._length - self._t,
            "last_frame": self._t == self._length,
            "detector_seed": self._detector_seed,
        }
        return obs, info

    def _decode(self, t: int) -> np.ndarray | None:
        seq = self.sequence
        if not seq.has_frames or t > seq.info.length:
            return None
        return seq.frame(t)

    def _observe(self) -> dict[str, Any]:
        t = min(self._t, self._length)
        image = self._decode(t) if self._needs_pixels else None
        self._last_frame_image = image
        started = time.perf_counter()
        dets = np.asarray(self.detector.detect(t, image if self._detector_needs_frames else None),
                          dtype=np.float64).reshape(-1, 5)
        self.detector_seconds += time.perf_counter() - started
        obs: dict[str, Any] = {}
        if self.with_frames:
            obs["frame"] = image
        obs["detections"] = dets
        obs["frame_index"] = np.array(t, dtype=np.int64)
        obs["sequence"] = self.sequence.name
        return obs

    def _check_id_reuse(self, ids: np.ndarray) -> None:
        if self.max_id_gap is None:
            return
        for i in ids.tolist():
            last = self._last_seen.get(i)
            if last is not None and self._t - last - 1 > self.max_id_gap:
                raise ActionError(
                    f"track id {i} reappears in frame {self._t} after {self._t - last - 1} frames without it; "
                    f"this environment forbids reusing an id for a distinct track (max_id_gap={self.max_id_gap})"
                )

    # --- stepping ------------------------------------------------------------------------------------

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        self.sequence  # noqa: B018 - the property raises ResetNeeded before the first reset()
        if self._t > self._length:
            raise gym.error.ResetNeeded("the episode is over; call reset()")
        parsed = parse_action(action, self._t, self._bounds, self.known_identities)
        ids, boxes, rev, labels = parsed.ids, parsed.boxes, parsed.revisions, parsed.labels
        self._check_id_reuse(ids)
        t = self._t
        self._tracks = None
        id_list = ids.tolist()
        # boxes as lists (a copy: a tracker that later reuses its own array in place cannot change what was scored;
        # one tolist() costs less than an array copy and a view per row)
        self._result[t] = dict(zip(id_list, boxes.tolist()))
        if labels is not None:
            for i, identity, score in zip(id_list, labels[0].tolist(), labels[1].tolist()):
                self._labels[(t, i)] = (int(identity), float(score))
        if self.max_id_gap is not None:
            self._last_seen.update(dict.fromkeys(id_list, t))
        if rev is not None and len(rev):
            self._apply_revisions(rev)
        reward = 0.0
        info: dict[str, Any] = {"frame": t}
        if self._scorer is not None:
            frame_tracks = self._result[t]
            counts = self._scorer.update(
                t,
                np.fromiter(frame_tracks.keys(), dtype=np.int64, count=len(frame_tracks)),
                np.array(list(frame_tracks.values()), dtype=np.float64).reshape(-1, 4),
            )
            errors = counts.fn + counts.fp + counts.idsw
            reward = -errors / self._gt_total if self._gt_total else 0.0
            info.update(fn=counts.fn, fp=counts.fp, idsw=counts.idsw)
        self._t += 1
        terminated = self._t > self._length
        if terminated:
            metrics = self._final_metrics()
            if metrics is not None:
                target = metrics["MOTA"] - 1.0 if self._gt_total else 0.0
                reward = target - self._return  # exact settlement, also when revisions changed scored frames
                info["metrics"] = metrics
            info["revised"] = self._revised
        self._return += reward
        obs = self._observe()
        info["frames_left"] = max(self._length - self._t, 0)
        info["last_frame"] = self._t == self._length
        return obs, float(reward), terminated, False, info

    def _apply_revisions(self, rev: np.ndarray) -> None:
        t = self._t
        for frame, tid, x, y, w, h, keep in rev.tolist():
            frame, tid = int(frame), int(tid)
            if frame < t:
                self._revised = True
            tracks = self._result.setdefault(frame, {})
            if keep:
                tracks[tid] = [x, y, w, h]
            else:
                tracks.pop(tid, None)
                self._labels.pop((frame, tid), None)

    def _final_metrics(self) -> dict[str, Any] | None:
        if self.sequence.gt is None:
            return None
        if self._scorer is not None and not self._revised:
            metrics = self._scorer.compute()
        else:
            from mot_bench.metrics import evaluate_sequence

            metrics = evaluate_sequence(self.sequence.gt, self.result())
        if self.known_identities is not None:
            open_world = self._open_world_metrics()
            metrics["counts"] = {**metrics["counts"], "openworld": open_world.pop("counts")}
            metrics.update(open_world)
        return metrics

    def _open_world_metrics(self) -> dict[str, Any]:
        """ReID-Acc, OOD-AUC-PR, UnknownAsKnown of the final result; counts go to ``counts["openworld"]``."""
        from mot_bench.metrics.openworld import evaluate_open_world, person_mapper

        gt, known = self.sequence.gt, self.known_identities
        if gt is None or known is None:  # _final_metrics calls this only for a scored episode with a gallery
            raise RuntimeError("open-world metrics need ground truth and known_identities")
        tracks = self.result()
        identity, id_score = self.labels(tracks)
        return evaluate_open_world(gt, tracks, identity, id_score, known,
                                   person_mapper(self.dataset, self.sequence.name))

    def labels(self, tracks: Tracks | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Identity (-1 = unknown or none given) and id_score (NaN = none) per row of ``tracks`` (default: result())."""
        tracks = self.result() if tracks is None else tracks
        pairs = [self._labels.get((f, i), (-1, np.nan)) for f, i in zip(tracks.frames.tolist(), tracks.ids.tolist())]
        identity = np.array([p[0] for p in pairs], dtype=np.int64)
        return identity, np.array([p[1] for p in pairs], dtype=np.float64)

    def result(self) -> Tracks:
        """The tracks reported so far (revisions applied), ordered by frame then id (the same object until the next
        step or reset: the final metrics and a run's result file read it once between them)."""
        if self._tracks is not None:
            return self._tracks
        self._tracks = self._build_result()
        return self._tracks

    def _build_result(self) -> Tracks:
        frames, ids, boxes = [], [], []
        for frame in sorted(self._result):
            for tid, box in sorted(self._result[frame].items()):
                frames.append(frame)
                ids.append(tid)
                boxes.append(box)
        if not frames:
            return Tracks.empty()
        return Tracks(np.array(frames), np.array(ids), np.array(boxes), np.ones(len(frames)))

    # --- rendering -----------------------------------------------------------------------------------

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from mot_bench.overlay import draw_frame

        seq = self.sequence
        t = min(max(self._t - 1, 1), self._length)
        image = self._decode(t)
        if image is None:
            image = np.full((self._height, self._width, 3), 40, dtype=np.uint8)
        gt_boxes = None
        if seq.gt is not None:
            rows = seq.gt.rows(t)
            gt_boxes = seq.gt.boxes[rows[seq.gt.evaluated[rows]]]
        return draw_frame(image, self._result.get(t, {}), gt_boxes, caption=f"{seq.name}  frame {t}")
