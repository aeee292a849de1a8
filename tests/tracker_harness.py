"""A minimal driver for tracker tests: feed frames, apply revisions, return the final result as rows.

It checks every output it stores (positive integer ids, one box per id and frame, finite boxes with positive
size, revisions only for frames already seen, deletions only of stored boxes), so a test that uses it also
checks the tracker keeps the API contract. It is not the project's runner (``mot_bench``'s env is).
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Iterator, Sequence

import cv2
import numpy as np

from mot_bench.data.mot import read_mot_detections, read_mot_gt, read_seqinfo
from mot_bench.data.sequence import SequenceInfo, Tracks
from mot_bench.geometry import iou_matrix
from mot_bench.metrics import evaluate_sequence
from mot_bench.tracker import TrackUpdate
from paths import SHARED_DATA

DATA = SHARED_DATA
MOT15 = DATA / "mot15"
SEQUENCES = ("TUD-Campus", "TUD-Stadtmitte", "PETS09-S2L1")


class Run:
    """What one run produced: final rows and the raw per-frame updates (to inspect revisions)."""

    def __init__(self, rows: np.ndarray, updates: list[TrackUpdate]) -> None:
        self.rows = rows  # (K, 6) frame id x y w h, sorted by (frame, id)
        self.updates = updates

    def tracks(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """id -> (frames, boxes) in frame order."""
        out = {}
        for tid in np.unique(self.rows[:, 1]).astype(int):
            r = self.rows[self.rows[:, 1] == tid]
            out[tid] = (r[:, 0].astype(int), r[:, 2:6])
        return out


def _check_boxes(boxes: np.ndarray, what: str) -> None:
    assert np.isfinite(boxes).all(), f"{what}: non-finite box"
    assert (boxes[:, 2] > 0).all() and (boxes[:, 3] > 0).all(), f"{what}: box without positive size"


def run_tracker(
    tracker,
    info: SequenceInfo,
    detections: Sequence[np.ndarray],
    frames: Iterable[np.ndarray] | None = None,
) -> Run:
    """Drive ``tracker`` over ``detections[k-1]`` for frames k = 1..len(detections)."""
    store: dict[tuple[int, int], np.ndarray] = {}
    updates: list[TrackUpdate] = []
    frame_iter: Iterator[np.ndarray] | None = iter(frames) if frames is not None else None
    tracker.reset(info)

    def apply_revisions(revisions: np.ndarray, current: int) -> None:
        for row in np.asarray(revisions, dtype=np.float64).reshape(-1, 7):
            f, tid, keep = int(row[0]), int(row[1]), row[6]
            assert row[0] == f and row[1] == tid and 1 <= f <= current and tid >= 1, f"bad revision {row}"
            if keep == 1:
                _check_boxes(row[None, 2:6], f"revision frame {f}")
                store[(f, tid)] = row[2:6].copy()
            else:
                assert keep == 0, f"revision keep must be 0 or 1: {row}"
                assert (f, tid) in store, f"revision deletes a box that is not there: frame {f} id {tid}"
                del store[(f, tid)]

    for k, dets in enumerate(detections, start=1):
        image = next(frame_iter) if frame_iter is not None else None
        upd = TrackUpdate.coerce(tracker.update(np.asarray(dets, dtype=np.float64).reshape(-1, 5), image))
        updates.append(upd)
        tracks = np.asarray(upd.tracks, dtype=np.float64).reshape(-1, 5)
        ids = tracks[:, 0]
        assert (ids == np.round(ids)).all() and (ids >= 1).all(), f"frame {k}: ids must be positive integers"
        assert len(np.unique(ids)) == len(ids), f"frame {k}: an id appears twice"
        _check_boxes(tracks[:, 1:], f"frame {k}")
        for row in tracks:
            store[(k, int(row[0]))] = row[1:].copy()
        apply_revisions(upd.revisions, k)
    last = tracker.finish()
    if last is not None:
        updates.append(last)
        apply_revisions(TrackUpdate.coerce(last).revisions, len(detections))
    keys = sorted(store)
    rows = np.array([[f, tid, *store[(f, tid)]] for f, tid in keys], dtype=np.float64).reshape(-1, 6)
    return Run(rows, updates)


def load_mot_sequence(name: str) -> tuple[SequenceInfo, list[np.ndarray]]:
    """SequenceInfo and per-frame ``(N, 5)`` detections (file order) of one MOT15 sequence in shared/data."""
    seq_dir = MOT15 / name
    info = read_seqinfo(seq_dir / "seqinfo.ini")
    dets = read_mot_detections(seq_dir / "det" / "det.txt")
    return info, [dets.frame(k) for k in range(1, info.length + 1)]


def evaluate(name: str, rows: np.ndarray) -> dict:
    """The project's metrics of result ``rows`` (frame id x y w h) against the sequence's GT."""
    gt = read_mot_gt(MOT15 / name / "gt" / "gt.txt")
    return evaluate_sequence(gt, Tracks(rows[:, 0], rows[:, 1], rows[:, 2:6]))


def video_frames(path: Path, count: int) -> Iterator[np.ndarray]:
    """The first ``count`` frames of a video as RGB uint8 arrays."""
    cap = cv2.VideoCapture(str(path))
    try:
        for _ in range(count):
            ok, bgr = cap.read()
            if not ok:
                raise RuntimeError(f"{path}: could not read a frame")
            yield cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    finally:
        cap.release()


# --- known-answer box scenes for the motion-model trackers -----------------------------------------------

def walk(n_frames: int, start: tuple[float, float], velocity: tuple[float, float],
         size: tuple[float, float] = (40.0, 100.0)) -> np.ndarray:
    """(n_frames, 4) boxes x y w h of a person walking in a straight line."""
    k = np.arange(n_frames, dtype=np.float64)[:, None]
    xy = np.asarray(start, dtype=np.float64) + k * np.asarray(velocity, dtype=np.float64)
    return np.column_stack([xy, np.tile(size, (n_frames, 1))])


def frames_of(people: list[np.ndarray], present: list[np.ndarray] | None = None,
              scores: list[np.ndarray] | None = None) -> list[np.ndarray]:
    """Per-frame (N, 5) detections of several walks; ``present`` masks frames, ``scores`` sets scores."""
    n = len(people[0])
    out = []
    for f in range(n):
        rows = []
        for p, boxes in enumerate(people):
            if present is not None and not present[p][f]:
                continue
            s = 0.9 if scores is None else float(scores[p][f])
            rows.append([*boxes[f], s])
        out.append(np.array(rows, dtype=np.float64).reshape(-1, 5))
    return out


def ids_per_person(rows: np.ndarray, people: list[np.ndarray], min_iou: float = 0.5) -> list[set[int]]:
    """For each person, the set of track ids whose box best covers them (IoU >= min_iou) in some frame."""
    out: list[set[int]] = [set() for _ in people]
    for f in np.unique(rows[:, 0]).astype(int):
        r = rows[rows[:, 0] == f]
        truth = np.array([p[f - 1] for p in people])
        m = iou_matrix(truth, r[:, 2:6])
        for p in range(len(people)):
            j = int(np.argmax(m[p]))
            if m[p, j] >= min_iou:
                out[p].add(int(r[j, 1]))
    return out
