"""One check for what a tracker reports, shared by the environment, the runner and the scorer.

Tracks travel one way: a tracker's ``update`` result (an ``(M, 5)`` array or a
:class:`~mot_bench.tracker.TrackUpdate`) becomes an environment action (:func:`update_to_action`); the
environment checks the action (:func:`parse_action`) and stores it; the scorer checks a frame's ids and boxes
(:func:`check_frame_tracks`) before matching. Each check lives here once, so a message names the same problem
the same way wherever it is found, and the fast paths (the common, valid case) stay cheap: the environment runs
them once per step.

At the few boxes per frame of a typical sequence, a NumPy call costs about a microsecond however small its
array, which made the checks a third of an episode's time; so arrays of up to :data:`SMALL` rows are checked
on their ``tolist()`` with plain comparisons (the same answers: NaN fails every comparison), larger ones with
NumPy.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mot_bench.errors import ActionError

MAX_TRACK_ID = 2**31 - 1
SMALL = 16  # rows up to which a check compares Python floats instead of calling NumPy
OPTIONAL_TRACK_FIELDS = ("identity", "id_score")
ACTION_KEYS = frozenset({"tracks", "revisions"})
REQUIRED_TRACK_KEYS = frozenset({"id", "box"})
TRACK_KEYS = REQUIRED_TRACK_KEYS | frozenset(OPTIONAL_TRACK_FIELDS)
REVISION_KEYS = frozenset({"frame", "id", "box", "keep"})



def _read_only(arr: np.ndarray) -> np.ndarray:
    arr.flags.writeable = False
    return arr


# The empty revisions of most steps: one shared value (empty, read-only arrays), recognised by identity
NO_REVISIONS: dict[str, np.ndarray] = {
    "frame": _read_only(np.zeros(0, dtype=np.int64)), "id": _read_only(np.zeros(0, dtype=np.int64)),
    "box": _read_only(np.zeros((0, 4))), "keep": _read_only(np.zeros(0, dtype=np.int64)),
}


@dataclass(frozen=True)
class BoxBounds:
    """Where a box ``x y w h`` may lie for a frame of ``width`` x ``height``: up to one frame beyond each edge."""

    low: np.ndarray
    high: np.ndarray
    low_open: np.ndarray  # low with w, h >= the smallest float, i.e. w, h > 0 as one >= comparison
    _limits: tuple[list[float], list[float]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_limits", (self.low_open.tolist(), self.high.tolist()))

    def contains(self, boxes: np.ndarray) -> bool:
        """Whether every row of an ``(n, 4)`` float64 array has w, h > 0 and lies within the bounds (NaN: no)."""
        if len(boxes) > SMALL:
            return bool((boxes >= self.low_open).all() and (boxes <= self.high).all())
        (lx, ly, lw, lh), (hx, hy, hw, hh) = self._limits
        for x, y, w, h in boxes.tolist():
            if not (lx <= x <= hx and ly <= y <= hy and lw <= w <= hw and lh <= h <= hh):
                return False
        return True

    @classmethod
    def for_frame(cls, width: int, height: int) -> "BoxBounds":
        width, height = max(int(width), 1), max(int(height), 1)
        tiny = np.finfo(np.float64).smallest_subnormal
        return cls(
            np.array([-width, -height, 0, 0], dtype=np.float64),
            np.array([2 * width, 2 * height, 2 * width, 2 * height], dtype=np.float64),
            np.array([-width, -height, tiny, tiny], dtype=np.float64),
        )


def _plain(values: np.ndarray) -> list[float]:
    """Numbers as a message prints them: ``[-121.0, 3.0]``, never ``np.float64(-121.0)``."""
    return [float(v) for v in np.asarray(values, dtype=np.float64).reshape(-1)]


def value_range(values: np.ndarray) -> tuple[int, int]:
    """(min, max) of a non-empty 1-D integer array, as Python ints."""
    if len(values) <= SMALL:
        as_list = values.tolist()
        return min(as_list), max(as_list)
    return int(values.min()), int(values.max())


def check_ids(ids: Any, where: str, integral_floats: bool = False, bounded: bool = True) -> np.ndarray:
    """Track ids as a 1-D int64 array; ``integral_floats`` also accepts 3.0 (an ``(M, 5)`` float array's column).

    ``bounded``: ids must lie in 1..MAX_TRACK_ID (the environment); the scorer takes any integer.
    """
    arr = np.asarray(ids)
    if arr.dtype == np.int64 and arr.ndim == 1 and arr.size:  # the common case
        if not bounded:
            return arr
        low, high = value_range(arr)
        if low >= 1 and high <= MAX_TRACK_ID:
            return arr
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    if arr.dtype.kind == "f" and integral_floats:
        as_int = arr.astype(np.int64)
        if (as_int != arr).any():  # NaN, infinity and fractions all differ from their integer cast
            raise ActionError(f"{where}: track ids must be integers, got non-integer values")
        arr = as_int
    elif arr.dtype.kind not in "iu":
        raise ActionError(f"{where}: track ids must be integers, got dtype {arr.dtype}")
    arr = arr.astype(np.int64).reshape(-1) if arr.ndim <= 1 else arr
    if arr.ndim != 1:
        raise ActionError(f"{where}: track ids must be a 1-D array, got shape {np.shape(ids)}")
    if bounded and (np.any(arr < 1) or np.any(arr > MAX_TRACK_ID)):
        raise ActionError(f"{where}: track ids must be in 1..{MAX_TRACK_ID}, got {int(arr.min())}..{int(arr.max())}")
    return arr


def check_boxes(boxes: Any, where: str, n: int, bounds: BoxBounds | None = None) -> np.ndarray:
    """Boxes as an ``(n, 4)`` float64 array ``x y w h``: finite and, with ``bounds``, w, h > 0 and inside them."""
    arr = np.asarray(boxes)
    if bounds is not None and arr.dtype == np.float64 and arr.shape == (n, 4) and n:
        if bounds.contains(arr):  # the common case: NaN fails the comparisons, w, h >= the smallest float means > 0
            return arr
    if arr.size == 0 and n == 0:
        return np.zeros((0, 4), dtype=np.float64)
    if arr.dtype.kind not in "fiu":
        raise ActionError(f"{where}: boxes must be numeric, got dtype {arr.dtype}")
    arr = arr.astype(np.float64).reshape(-1, 4) if arr.ndim == 2 and arr.shape[1] == 4 else arr
    if arr.ndim != 2 or arr.shape != (n, 4):
        raise ActionError(f"{where}: boxes must have shape ({n}, 4) 'x y w h', got {np.shape(boxes)}")
    if not np.all(np.isfinite(arr)):
        raise ActionError(f"{where}: boxes contain NaN or infinity")
    if bounds is None:
        return arr
    if (arr[:, 2:] > 0).all() and (arr >= bounds.low).all() and (arr <= bounds.high).all():
        return arr  # one pass, no diagnosis needed
    if np.any(arr[:, 2:] <= 0):
        i = int(np.flatnonzero(np.any(arr[:, 2:] <= 0, axis=1))[0])
        raise ActionError(f"{where}: box {i} has a non-positive width or height {_plain(arr[i, 2:])}")
    i = int(np.flatnonzero(np.any((arr < bounds.low) | (arr > bounds.high), axis=1))[0])
    raise ActionError(f"{where}: box {i} {_plain(arr[i])} lies outside the allowed range "
                      f"{_plain(bounds.low)}..{_plain(bounds.high)} (one frame beyond each edge)")


def check_unique(ids: np.ndarray, where: str) -> None:
    """One box per track id and frame."""
    if len(ids) > 1 and len(set(ids.tolist())) != len(ids):  # a set: ~10x cheaper than np.unique at tens of ids
        uniq, counts = np.unique(ids, return_counts=True)
        raise ActionError(f"{where}: duplicate track id {int(uniq[counts > 1][0])} "
                          "(it appears twice; one box per id and frame)")


def check_frame_tracks(frame: int, ids: Any, boxes: Any) -> tuple[np.ndarray, np.ndarray]:
    """The scorer's check of one frame of a result: integer ids (3.0 counts), finite (M, 4) boxes, no repeats.

    No range check: a result file read by ``mot-bench eval`` may use any integer id and any box it scores.
    """
    where = f"frame {frame}"
    id_arr = np.asarray(ids)
    if id_arr.ndim != 1 and id_arr.size:
        raise ActionError(f"{where}: track ids must be a 1-D array, got shape {id_arr.shape}")
    ids_int = check_ids(id_arr, where, integral_floats=True, bounded=False)
    box_arr = check_boxes(boxes, where, len(ids_int))
    check_unique(ids_int, where)
    return ids_int, box_arr


def check_labels(tracks: dict[str, Any], n: int, known_identities: np.ndarray | None
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """The optional open-world columns of ``tracks``: (identity (n,), id_score (n,), NaN = none) or None."""
    given = [k for k in OPTIONAL_TRACK_FIELDS if k in tracks]
    if not given:
        return None
    if known_identities is None:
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
    bad = identity[(identity != -1) & ~np.isin(identity, known_identities)]
    if bad.size:
        raise ActionError(f"tracks: identity {int(bad[0])} is neither -1 (unknown) nor in the declared gallery "
                          f"of {len(known_identities)} known identities")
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


def check_revisions(revisions: Any, frame: int, bounds: BoxBounds) -> np.ndarray | None:
    """Revision rows ``frame id x y w h keep`` (K, 7) for frames 1..``frame``, or None when there are none."""
    if revisions is None or revisions is NO_REVISIONS:
        return None
    if not isinstance(revisions, dict) or revisions.keys() != REVISION_KEYS:
        raise ActionError("action['revisions'] must be a dict with the keys 'frame', 'id', 'box', 'keep'")
    r_ids = check_ids(revisions["id"], "revisions")
    r_frames = np.asarray(revisions["frame"])
    r_keep = np.asarray(revisions["keep"])
    n = len(r_ids)
    if r_frames.size != n or r_keep.size != n:
        raise ActionError("revisions: 'frame', 'id' and 'keep' must have the same length")
    if not n:
        return None
    if r_frames.dtype.kind not in "iu" or r_keep.dtype.kind not in "iub":
        raise ActionError("revisions: 'frame' and 'keep' must be integers")
    r_frames = r_frames.astype(np.int64, copy=False).reshape(-1)
    r_keep = r_keep.astype(np.int64, copy=False).reshape(-1)
    low, high = value_range(r_frames)
    if low < 1 or high > frame:
        raise ActionError(f"revisions: frames must be in 1..{frame} (the current frame), got {low}..{high}")
    low, high = value_range(r_keep)
    if low < 0 or high > 1:
        raise ActionError("revisions: 'keep' must be 0 (delete) or 1 (set)")
    r_boxes = np.asarray(revisions["box"])
    if r_boxes.dtype.kind not in "fiu" or r_boxes.size != 4 * n:
        raise ActionError(f"revisions: 'box' must be numeric with shape ({n}, 4), got {r_boxes.dtype} "
                          f"{np.shape(revisions['box'])}")
    r_boxes = r_boxes.astype(np.float64, copy=False).reshape(n, 4)
    if high:  # some rows set a box: those boxes must be valid
        kept = r_keep == 1
        check_boxes(r_boxes[kept], "revisions", int(kept.sum()), bounds)
    return np.column_stack([r_frames, r_ids, r_boxes, r_keep]).astype(np.float64)


@dataclass
class ParsedAction:
    """A checked action: this frame's ids (M,) and boxes (M, 4), revision rows (K, 7) or None, labels or None."""

    ids: np.ndarray
    boxes: np.ndarray
    revisions: np.ndarray | None
    labels: tuple[np.ndarray, np.ndarray] | None


def parse_action(action: Any, frame: int, bounds: BoxBounds, known_identities: np.ndarray | None) -> ParsedAction:
    """Check an environment action (see :mod:`mot_bench.envs.tracking`); raises ActionError naming the problem."""
    if not isinstance(action, dict) or "tracks" not in action:
        raise ActionError("action must be a dict with a 'tracks' entry ({'id': (N,), 'box': (N, 4)})")
    if not action.keys() <= ACTION_KEYS:
        extra = set(action) - ACTION_KEYS
        raise ActionError(f"action has unknown entries {sorted(extra)}; expected 'tracks' and 'revisions'")
    tracks = action["tracks"]
    if not isinstance(tracks, dict) or not REQUIRED_TRACK_KEYS <= tracks.keys() <= TRACK_KEYS:
        optional = " (and optionally 'identity', 'id_score')" if known_identities is not None else ""
        raise ActionError(f"action['tracks'] must be a dict with exactly the keys 'id' and 'box'{optional}")
    ids = check_ids(tracks["id"], "tracks")
    boxes = check_boxes(tracks["box"], "tracks", len(ids), bounds)
    labels = check_labels(tracks, len(ids), known_identities)
    check_unique(ids, f"tracks of frame {frame}")
    return ParsedAction(ids, boxes, check_revisions(action.get("revisions"), frame, bounds), labels)


# --- a tracker's update -> an action ---------------------------------------------------------------

def _as_int(values: np.ndarray, what: str) -> np.ndarray:
    if len(values) <= SMALL:
        if not all(v.is_integer() for v in values.tolist()):  # False for NaN, infinity and fractions
            raise ActionError(f"tracker returned non-integer {what}")
        return values.astype(np.int64)
    as_int = values.astype(np.int64)
    if (as_int != values).any():  # NaN, infinity and fractions all differ from their integer cast
        raise ActionError(f"tracker returned non-integer {what}")
    return as_int


def _per_track(values: Any, n: int, what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    if arr.shape[0] != n:
        raise ActionError(f"tracker returned {arr.shape[0]} {what} values for {n} tracks")
    return arr


def update_to_action(update: Any) -> dict[str, Any]:
    """Convert a tracker's update (a :class:`~mot_bench.tracker.TrackUpdate`) into the environment's action dict.

    Only the conversion is checked here (integral ids, one identity per box); :func:`parse_action` checks the
    rest once, in the environment. ``identity`` / ``id_score`` become the tracks' optional open-world columns.
    """
    tracks = np.asarray(update.tracks, dtype=np.float64).reshape(-1, 5)
    action: dict[str, Any] = {"tracks": {"id": _as_int(tracks[:, 0], "track ids"), "box": tracks[:, 1:5]}}
    if update.identity is not None:
        action["tracks"]["identity"] = _as_int(_per_track(update.identity, len(tracks), "identity"), "identities")
        if update.id_score is not None:
            action["tracks"]["id_score"] = _per_track(update.id_score, len(tracks), "id_score")
    elif update.id_score is not None:
        raise ActionError("tracker returned id_score without identity")
    rev = update.revisions
    if not (isinstance(rev, np.ndarray) and rev.size == 0):
        rev = np.asarray(rev, dtype=np.float64).reshape(-1, 7)
    if len(rev) == 0:
        action["revisions"] = NO_REVISIONS
        return action
    action["revisions"] = {
        "frame": _as_int(rev[:, 0], "revision frames"),
        "id": _as_int(rev[:, 1], "revision track ids"),
        "box": rev[:, 2:6],
        "keep": _as_int(rev[:, 6], "revision keep flags"),
    }
    return action
