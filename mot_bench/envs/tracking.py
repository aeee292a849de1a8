"""A sequence as a stepwise Gymnasium environment that emits frames and detections and scores tracks.

One episode is one video, played frame by frame; ``reset()`` moves to the next video of the selected
sequences (a protocol split, or a given list), or to ``options={"sequence": NAME}``.

Observation (``spaces.Dict``):
    ``frame``       uint8 (H, W, 3) RGB, only when ``with_frames=True`` (trackers without pixels skip decoding);
    ``detections``  (N, 5) float64 ``x y w h score`` in the detection source's order (a stacked
                    ``spaces.Sequence`` of Box rows: Gymnasium's own variable-length space, which ``check_env``
                    accepts and which stacks to one array instead of a tuple of rows);
    ``frame_index`` the 1-based frame number;
    ``sequence``    the video's name.
Sequence metadata (size, fps, length) is in ``info["sequence_info"]`` from ``reset``.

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

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mot_bench.data.sequence import Dataset, Sequence, Tracks
from mot_bench.errors import ActionError, ConfigError

MAX_TRACK_ID = 2**31 - 1
NAME_CHARSET = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.+ ")


OPTIONAL_TRACK_FIELDS = ("identity", "id_score")


class TrackActionSpace(spaces.Dict):
    """The action space; ``sample()`` draws *valid* actions (distinct ids, no revisions) for ``check_env``.

    With a gallery (``known_identities``) the track rows also have ``identity`` and ``id_score``; ``contains``
    then accepts rows without them too, as the environment does.
    """

    def __init__(self, spaces_: dict[str, spaces.Space], known_identities: np.ndarray | None = None) -> None:
        super().__init__(spaces_)
        self.known_identities = known_identities

    def contains(self, x: Any) -> bool:
        if self.known_identities is not None and isinstance(x, dict) and isinstance(x.get("tracks"), dict):
            tracks = x["tracks"]
            n = len(np.asarray(tracks.get("id", ())).reshape(-1))
            filled = {"identity": np.full(n, -1, dtype=np.int64), "id_score": np.zeros(n, dtype=np.float64)}
            x = {**x, "tracks": {**filled, **tracks}}
        return super().contains(x)

    def sample(self, mask: Any = None, probability: Any = None) -> dict[str, Any]:  # type: ignore[override]
        track_space = self.spaces["tracks"].feature_space  # type: ignore[attr-defined]
        box_space = track_space.spaces["box"]
        n = int(self.np_random.integers(0, 6))
        ids = self.np_random.choice(np.arange(1, 1000, dtype=np.int64), size=n, replace=False)
        low, high = box_space.low, box_space.high
        boxes = self.np_random.uniform(low, high, size=(n, 4))
        tracks: dict[str, np.ndarray] = {"id": ids.astype(np.int64), "box": boxes.astype(np.float64)}
        if self.known_identities is not None:
            choices = np.concatenate([[-1], self.known_identities]).astype(np.int64)
            tracks["identity"] = self.np_random.choice(choices, size=n).astype(np.int64)
            tracks["id_score"] = self.np_random.uniform(-1.0, 1.0, size=n).astype(np.float64)
        return {
            "tracks": tracks,
            "revisions": {
                "frame": np.zeros(0, dtype=np.int64),
                "id": np.zeros(0, dtype=np.int64),
                "box": np.zeros((0, 4), dtype=np.float64),
                "keep": np.zeros(0, dtype=np.int64),
            },
        }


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
        split: str = "test",
        fold: int | None = 0,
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
        from mot_bench import plugins, protocol as protocol_mod
        from mot_bench.data.specs import load_dataset

        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode {render_mode!r}: only 'rgb_array' is supported")
        self.render_mode = render_mode
        self.dataset = dataset if isinstance(dataset, Dataset) else load_dataset(dataset)
        if sequences is None:
            if not protocol_mod.has_protocol(self.dataset):
                fold = None
            sequences = protocol_mod.select_sequences(self.dataset, split, fold, protocol)
        unknown = [s for s in sequences if s not in self.dataset.sequences]
        if unknown:
            raise ConfigError(f"unknown sequence(s) {', '.join(unknown)} in dataset {self.dataset.spec!r}")
        if not sequences:
            raise ConfigError(f"no sequences selected from dataset {self.dataset.spec!r}")
        self.sequence_names = list(sequences)
        if isinstance(detector, str):
            pairs = [f"{k}={v}" for k, v in (detector_params or {}).items()]
            self.detector, self.detector_params = plugins.build("detectors", detector, pairs)
            self.detector_name = detector
        else:
            self.detector, self.detector_params, self.detector_name = detector, dict(detector_params or {}), _name_of(detector)
        self.with_frames = bool(with_frames)
        self.max_id_gap = max_id_gap
        if reward_mode not in ("frame", "episode"):
            raise ConfigError(f"reward_mode {reward_mode!r}: expected 'frame' or 'episode'")
        self.reward_mode = reward_mode
        self.known_identities = gallery_array(known_identities)
        seqs = [self.dataset[n] for n in self.sequence_names]
        if self.with_frames or getattr(self.detector, "needs_frames", False):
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
        self._box_low = np.array([-width, -height, 0, 0], dtype=np.float64)
        self._box_high = np.array([2 * width, 2 * height, 2 * width, 2 * height], dtype=np.float64)
        tiny = np.finfo(np.float64).smallest_subnormal
        self._box_low_open = np.array([-width, -height, tiny, tiny], dtype=np.float64)  # w, h > 0 as >=

        obs: dict[str, spaces.Space] = {}
        if self.with_frames:
            obs["frame"] = spaces.Box(0, 255, shape=(height, width, 3), dtype=np.uint8)
        inf = np.inf
        obs["detections"] = spaces.Sequence(
            spaces.Box(np.array([-inf, -inf, 0, 0, -inf]), np.full(5, inf), shape=(5,), dtype=np.float64), stack=True
        )
        obs["frame_index"] = spaces.Box(1, max(longest, 1), shape=(), dtype=np.int64)
        obs["sequence"] = spaces.Text(max_length=128, min_length=1, charset="".join(sorted(NAME_CHARSET)))
        self.observation_space = spaces.Dict(obs)
        box = spaces.Box(
            np.array([-width, -height, 0, 0], dtype=np.float64),
            np.array([2 * width, 2 * height, 2 * width, 2 * height], dtype=np.float64),
            dtype=np.float64,
        )
        track_id = spaces.Box(1, MAX_TRACK_ID, shape=(), dtype=np.int64)
        track_fields: dict[str, spaces.Space] = {"id": track_id, "box": box}
        if self.known_identities is not None:
            track_fields["identity"] = spaces.Box(-1, MAX_TRACK_ID, shape=(), dtype=np.int64)
            track_fields["id_score"] = spaces.Box(-np.inf, np.inf, shape=(), dtype=np.float64)
        self.action_space = TrackActionSpace(
            {
                "tracks": spaces.Sequence(spaces.Dict(track_fields), stack=True),
                "revisions": spaces.Sequence(
                    spaces.Dict({
                        "frame": spaces.Box(1, max(longest, 1), shape=(), dtype=np.int64),
                        "id": track_id,
                        "box": box,
                        "keep": spaces.Discrete(2),
                    }),
                    stack=True,
                ),
            },
            self.known_identities,
        )
        self._next_index = 0
        self._seq: Sequence | None = None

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

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "sequence" in options:
            name = options["sequence"]
            if name not in self.sequence_names:
                raise ConfigError(f"options['sequence']={name!r} is not one of this environment's sequences")
            index = self.sequence_names.index(name)
        else:
            index = self._next_index
        self._next_index = (index + 1) % len(self.sequence_names)
        seq = self.dataset[self.sequence_names[index]]
        self._seq = seq
        # The detector's noise depends on (seed, sequence, frame) only, so episodes are reproducible.
        self._detector_seed = int(self.np_random.integers(0, 2**31 - 1))
        self.detector.reset(seq, self._detector_seed)
        self._length = self._episode_length(seq)
        self._t = 1
        self._result: dict[int, dict[int, np.ndarray]] = {}
        self._labels: dict[tuple[int, int], tuple[int, float]] = {}  # (frame, id) -> (identity, id_score)
        self._last_seen: dict[int, int] = {}
        self._revised = False
        self._return = 0.0
        self._last_frame_image: np.ndarray | None = None
        self._scorer = None
        self._gt_total = int(seq.gt.evaluated.sum()) if seq.gt is not None else 0
        if seq.gt is not None and self.reward_mode == "frame":
            from mot_bench.metrics import SequenceScorer

            self._scorer = SequenceScorer(seq.gt)
        obs = self._observe()
        info = {
            "sequence_info": seq.info.as_dict(),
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
        need_pixels = self.with_frames or getattr(self.detector, "needs_frames", False)
        image = self._decode(t) if need_pixels else None
        self._last_frame_image = image
        dets = np.asarray(self.detector.detect(t, image if getattr(self.detector, "needs_frames", False) else None),
                          dtype=np.float64).reshape(-1, 5)
        obs: dict[str, Any] = {}
        if self.with_frames:
            obs["frame"] = image
        obs["detections"] = dets
        obs["frame_index"] = np.array(t, dtype=np.int64)
        obs["sequence"] = self.sequence.name
        return obs

    # --- action validation ---------------------------------------------------------------------------

    def _check_boxes(self, boxes: Any, where: str, n: int) -> np.ndarray:
        arr = np.asarray(boxes)
        if arr.dtype == np.float64 and arr.shape == (n, 4) and n:
            # the common case, two passes: NaN fails both comparisons, and w, h >= the smallest float means > 0
            if (arr >= self._box_low_open).all() and (arr <= self._box_high).all():
                return arr
        if arr.size == 0 and n == 0:
            return np.zeros((0, 4), dtype=np.float64)
        if arr.dtype.kind not in "fiu":
            raise ActionError(f"{where}: boxes must be numeric, got dtype {arr.dtype}")
        arr = arr.astype(np.float64).reshape(-1, 4) if arr.ndim == 2 and arr.shape[1] == 4 else arr
        if arr.ndim != 2 or arr.shape != (n, 4):
            raise ActionError(f"{where}: boxes must have shape ({n}, 4) 'x y w h', got {np.shape(boxes)}")
        if (np.isfinite(arr).all() and (arr[:, 2:] > 0).all()
                and (arr >= self._box_low).all() and (arr <= self._box_high).all()):
            return arr  # the common case: one pass, no diagnosis needed
        if not np.all(np.isfinite(arr)):
            raise ActionError(f"{where}: boxes contain NaN or infinity")
        if np.any(arr[:, 2:] <= 0):
            i = int(np.flatnonzero(np.any(arr[:, 2:] <= 0, axis=1))[0])
            raise ActionError(f"{where}: box {i} has a non-positive width or height {arr[i, 2:].tolist()}")
        i = int(np.flatnonzero(np.any((arr < self._box_low) | (arr > self._box_high), axis=1))[0])
        raise ActionError(f"{where}: box {i} {arr[i].tolist()} lies outside the allowed range "
                          f"{self._box_low.tolist()}..{self._box_high.tolist()}")
        return arr

    @staticmethod
    def _check_ids(ids: Any, where: str) -> np.ndarray:
        arr = np.asarray(ids)
        if arr.dtype == np.int64 and arr.ndim == 1 and arr.size:  # the common case: two reductions
            if arr.min() >= 1 and arr.max() <= MAX_TRACK_ID:
                return arr
        if arr.size == 0:
            return np.zeros(0, dtype=np.int64)
        if arr.dtype.kind not in "iu":
            raise ActionError(f"{where}: track ids must be integers, got dtype {arr.dtype}")
        arr = arr.astype(np.int64).reshape(-1) if arr.ndim <= 1 else arr
        if arr.ndim != 1:
            raise ActionError(f"{where}: track ids must be a 1-D array, got shape {np.shape(ids)}")
        if np.any(arr < 1) or np.any(arr > MAX_TRACK_ID):
            raise ActionError(f"{where}: track ids must be in 1..{MAX_TRACK_ID}, got {int(arr.min())}..{int(arr.max())}")
        return arr

    def _check_labels(self, tracks: dict[str, Any], n: int) -> tuple[np.ndarray, np.ndarray] | None:
        """The optional open-world columns of ``tracks``: (identity (n,), id_score (n,), NaN = none) or None."""
        given = [k for k in OPTIONAL_TRACK_FIELDS if k in tracks]
        if not given:
            return None
        if self.known_identities is None:
            raise ActionError(f"tracks carry {given} but this environment was made without known_identities "
                              "(a tracker that reports identities declares its gallery with known_identities())")
        if "identity" not in tracks:
            raise ActionError("tracks: 'id_score' given without 'identity'")
        identity = np.asarray(tracks["identity"])
        if identity.size and identity.dtype.kind not in "iu":
            raise ActionError(f"tracks: identities must be integers, got dtype {identity.dtype}")
        identity = identity.astype(np.int64).reshape(-1) if identity.ndim <= 1 else identity
        if identity.shape != (n,):
            raise ActionError(f"tracks: 'identity' must have shape ({n},), got {np.shape(tracks['identity'])}")
        bad = identity[(identity != -1) & ~np.isin(identity, self.known_identities)]
        if bad.size:
            raise ActionError(f"tracks: identity {int(bad[0])} is neither -1 (unknown) nor in the declared gallery "
                              f"of {len(self.known_identities)} known identities")
        score = np.full(n, np.nan)
        if "id_score" in tracks:
            raw = np.asarray(tracks["id_score"])
            if raw.size and raw.dtype.kind not in "fiu":
                raise ActionError(f"tracks: 'id_score' must be numeric, got dtype {raw.dtype}")
            score = raw.astype(np.float64).reshape(-1) if raw.ndim <= 1 else raw
            if score.shape != (n,):
                raise ActionError(f"tracks: 'id_score' must have shape ({n},), got {np.shape(tracks['id_score'])}")
            if not np.all(np.isfinite(score)):
                raise ActionError("tracks: 'id_score' contains NaN or infinity")
        return identity, score

    def _parse_action(self, action: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray | None,
                                                 tuple[np.ndarray, np.ndarray] | None]:
        if not isinstance(action, dict) or "tracks" not in action:
            raise ActionError("action must be a dict with a 'tracks' entry ({'id': (N,), 'box': (N, 4)})")
        extra = set(action) - {"tracks", "revisions"}
        if extra:
            raise ActionError(f"action has unknown entries {sorted(extra)}; expected 'tracks' and 'revisions'")
        tracks = action["tracks"]
        if (not isinstance(tracks, dict) or not {"id", "box"} <= set(tracks)
                or not set(tracks) <= {"id", "box", *OPTIONAL_TRACK_FIELDS}):
            optional = " (and optionally 'identity', 'id_score')" if self.known_identities is not None else ""
            raise ActionError(f"action['tracks'] must be a dict with exactly the keys 'id' and 'box'{optional}")
        ids = self._check_ids(tracks["id"], "tracks")
        boxes = self._check_boxes(tracks["box"], "tracks", len(ids))
        labels = self._check_labels(tracks, len(ids))
        if len(set(ids.tolist())) != len(ids):
            uniq, counts = np.unique(ids, return_counts=True)
            raise ActionError(f"tracks: track id {int(uniq[counts > 1][0])} appears twice in frame {self._t}")
        revisions = action.get("revisions")
        rev = None
        if revisions is not None and not (isinstance(revisions, dict) and np.size(revisions.get("id", 1)) == 0
                                          and set(revisions) == {"frame", "id", "box", "keep"}):
            if not isinstance(revisions, dict) or set(revisions) != {"frame", "id", "box", "keep"}:
                raise ActionError("action['revisions'] must be a dict with the keys 'frame', 'id', 'box', 'keep'")
            r_ids = self._check_ids(revisions["id"], "revisions")
            r_frames = np.asarray(revisions["frame"])
            r_keep = np.asarray(revisions["keep"])
            n = len(r_ids)
            if r_frames.size != n or r_keep.size != n:
                raise ActionError("revisions: 'frame', 'id' and 'keep' must have the same length")
            if n:
                if r_frames.dtype.kind not in "iu" or r_keep.dtype.kind not in "iub":
                    raise ActionError("revisions: 'frame' and 'keep' must be integers")
                r_frames = r_frames.astype(np.int64).reshape(-1)
                r_keep = r_keep.astype(np.int64).reshape(-1)
                if np.any((r_frames < 1) | (r_frames > self._t)):
                    raise ActionError(f"revisions: frames must be in 1..{self._t} (the current frame), got "
                                      f"{int(r_frames.min())}..{int(r_frames.max())}")
                if np.any((r_keep != 0) & (r_keep != 1)):
                    raise ActionError("revisions: 'keep' must be 0 (delete) or 1 (set)")
                r_boxes = np.asarray(revisions["box"], dtype=np.float64).reshape(n, 4)
                kept = r_keep == 1
                self._check_boxes(r_boxes[kept], "revisions", int(kept.sum()))
                rev = np.column_stack([r_frames, r_ids, r_boxes, r_keep]).astype(np.float64)
        return ids, boxes, rev, labels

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

    def step(self, action: Any):
        self.sequence  # noqa: B018 - the property raises ResetNeeded before the first reset()
        if self._t > self._length:
            raise gym.error.ResetNeeded("the episode is over; call reset()")
        ids, boxes, rev, labels = self._parse_action(action)
        self._check_id_reuse(ids)
        t = self._t
        id_list = ids.tolist()
        # rows of a copy: a tracker that later reuses its own array in place cannot change what was scored
        self._result[t] = dict(zip(id_list, np.array(boxes, dtype=np.float64)))
        if labels is not None:
            for i, identity, score in zip(id_list, labels[0].tolist(), labels[1].tolist()):
                self._labels[(t, i)] = (int(identity), float(score))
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
                tracks[tid] = np.array([x, y, w, h])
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

        tracks = self.result()
        identity, id_score = self.labels(tracks)
        return evaluate_open_world(self.sequence.gt, tracks, identity, id_score, self.known_identities,
                                   person_mapper(self.dataset, self.sequence.name))

    def labels(self, tracks: Tracks | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Identity (-1 = unknown or none given) and id_score (NaN = none) per row of ``tracks`` (default: result())."""
        tracks = self.result() if tracks is None else tracks
        pairs = [self._labels.get((f, i), (-1, np.nan)) for f, i in zip(tracks.frames.tolist(), tracks.ids.tolist())]
        identity = np.array([p[0] for p in pairs], dtype=np.int64)
        return identity, np.array([p[1] for p in pairs], dtype=np.float64)

    def result(self) -> Tracks:
        """The tracks reported so far (revisions applied), ordered by frame then id."""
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
