"""The environment's observation and action spaces (see :mod:`mot_bench.envs.tracking` for what they hold).

Built from the frame size, the longest episode and the tracker's gallery, so an environment is its spaces plus
its episode logic; the boxes' bounds are :class:`~mot_bench.data.actions.BoxBounds`, the same the action check
uses.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from mot_bench.data.actions import MAX_TRACK_ID, BoxBounds

NAME_CHARSET = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.+ ")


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

    def sample(self, mask: Any = None, probability: Any = None) -> dict[str, Any]:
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


def observation_space(width: int, height: int, longest: int, with_frames: bool) -> spaces.Dict:
    """``frame`` (only ``with_frames``), ``detections`` (N, 5), ``frame_index`` and ``sequence``."""
    obs: dict[str, spaces.Space] = {}
    if with_frames:
        obs["frame"] = spaces.Box(0, 255, shape=(height, width, 3), dtype=np.uint8)
    inf = np.inf
    obs["detections"] = spaces.Sequence(
        spaces.Box(np.array([-inf, -inf, 0, 0, -inf]), np.full(5, inf), shape=(5,), dtype=np.float64), stack=True
    )
    obs["frame_index"] = spaces.Box(1, max(longest, 1), shape=(), dtype=np.int64)
    obs["sequence"] = spaces.Text(max_length=128, min_length=1, charset="".join(sorted(NAME_CHARSET)))
    return spaces.Dict(obs)


def action_space(bounds: BoxBounds, longest: int, known_identities: np.ndarray | None) -> TrackActionSpace:
    """``tracks`` (and, with a gallery, their ``identity`` / ``id_score``) and ``revisions``."""
    box = spaces.Box(bounds.low, bounds.high, dtype=np.float64)
    track_id = spaces.Box(1, MAX_TRACK_ID, shape=(), dtype=np.int64)
    track_fields: dict[str, spaces.Space] = {"id": track_id, "box": box}
    if known_identities is not None:
        track_fields["identity"] = spaces.Box(-1, MAX_TRACK_ID, shape=(), dtype=np.int64)
        track_fields["id_score"] = spaces.Box(-np.inf, np.inf, shape=(), dtype=np.float64)
    return TrackActionSpace(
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
        known_identities,
    )
