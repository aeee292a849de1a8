"""Stateful tracking scorer (torchmetrics style) and the two functions built on it.

:class:`SequenceScorer` is fed one frame at a time (the Gymnasium environment does this, and so does
:func:`evaluate_sequence`): ``update`` preprocesses the frame (distractors, ignore regions, not-evaluated
rows; :mod:`mot_bench.metrics.preprocess`), feeds every metric family's accumulator and returns that frame's
counts; ``compute`` gives the full metric set for everything fed so far (HOTA needs the whole sequence:
its global alignment is computed from every frame, so the per-frame data is kept until then).

The environment's reward ``-(FN_t + FP_t + IDSW_t) / gt_total`` sums over all frames to ``MOTA - 1``:
the per-frame counts are the accumulator's own events, so their sums are the totals ``compute`` uses.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Union

import numpy as np

from mot_bench.data.sequence import GroundTruth, Tracks
from mot_bench.data.actions import check_frame_tracks
from mot_bench.metrics.clear import FAMILY as CLEAR
from mot_bench.metrics.families import FAMILIES
from mot_bench.metrics.preprocess import FramePreprocessor, PreparedFrame, frames_to_score
from mot_bench.metrics.summary import add_counts, summarize


@dataclass(frozen=True)
class FrameCounts:
    """What one frame contributed, after preprocessing (matches include ID switches)."""

    frame: int
    gt: int  # evaluated GT boxes in the frame
    matches: int
    fn: int
    fp: int
    idsw: int
    removed: int  # tracker boxes dropped by the distractor / ignore-region rules (not scored)

    @property
    def errors(self) -> int:
        """FN + FP + IDSW: the frame's share of MOTA's numerator."""
        return self.fn + self.fp + self.idsw


class SequenceScorer:
    """Scores one sequence incrementally against its GT.

    Frames must be fed in strictly increasing order; a frame whose tracker output is empty must still be
    fed (its GT boxes count as FN). Frames may be skipped only when they hold no evaluated GT box.
    Tracker boxes are put in id order before matching, so the order of rows never changes a result.
    ``gt_total`` is the number of evaluated GT boxes of the whole sequence (MOTA's denominator once every
    frame is fed).
    """

    def __init__(self, gt: GroundTruth) -> None:
        self.gt = gt
        self._prep = FramePreprocessor(gt)
        self._gt_frames = np.array(
            sorted({int(f) for f in gt.frames[gt.evaluated]}), dtype=np.int64
        )
        self.gt_total = int(gt.evaluated.sum())  # evaluated GT boxes of the whole sequence (MOTA's denominator)
        self.reset()

    def reset(self) -> None:
        """Forget everything fed (start of a new episode)."""
        # every per-frame metric family (CLEAR + identity, HOTA, ...) is fed each preprocessed frame
        self._families = tuple(f for f in FAMILIES if f.per_frame)
        self._accumulators = {f.name: f.accumulator() for f in self._families}
        self._last_frame: int | None = None
        self._gt_fed = 0

    def accumulator(self, family: str) -> Any:
        """The accumulator of one per-frame family of this sequence (e.g. ``"clear"``)."""
        return self._accumulators[family]

    @property
    def last_frame(self) -> int | None:
        return self._last_frame

    def update(self, frame: int, track_ids: np.ndarray, track_boxes: np.ndarray) -> FrameCounts:
        """Score the tracker's output ``track_ids`` (M,) and ``track_boxes`` (M, 4) xywh for ``frame``."""
        frame = int(frame)
        if frame < 1:
            raise ValueError(f"frame numbers start at 1, got {frame}")
        if self._last_frame is not None and frame <= self._last_frame:
            raise ValueError(f"frames must be fed in increasing order: {frame} after {self._last_frame}")
        low = 0 if self._last_frame is None else self._last_frame
        skipped = self._gt_frames[(self._gt_frames > low) & (self._gt_frames < frame)]
        if len(skipped):
            raise ValueError(f"frame {int(skipped[0])} has GT and was not fed before frame {frame}")
        ids, boxes = check_frame_tracks(frame, track_ids, track_boxes)
        order = np.argsort(ids, kind="stable")  # canonical order: results never depend on row order
        return self._feed(self._prep(frame, ids[order], boxes[order]))

    def _feed(self, prepared: PreparedFrame) -> FrameCounts:
        fed = {name: acc.update(prepared) for name, acc in self._accumulators.items()}
        events = fed[CLEAR.name]  # the frame's CLEAR events: the environment's reward
        self._last_frame = prepared.frame
        self._gt_fed += len(prepared.gt_ids)
        return FrameCounts(
            frame=prepared.frame, gt=len(prepared.gt_ids), matches=events["matches"], fn=events["fn"],
            fp=events["fp"], idsw=events["idsw"], removed=prepared.removed,
        )

    def feed_tracks(self, tracks: Tracks) -> None:
        """Score a whole result at once (into a fresh or reset scorer): the frames and values ``update`` would give
        for every frame of GT ∪ tracks in order, with the IoU of all frames computed in one call. A result the
        per-frame checks would refuse goes through ``update`` frame by frame, so the error names its frame."""
        if self._last_frame is not None:
            raise ValueError("feed_tracks() scores a whole result: reset() the scorer first")
        if not _plainly_valid(tracks):
            for frame in frames_to_score(self.gt, tracks):
                rows = tracks.rows(int(frame))
                self.update(int(frame), tracks.ids[rows], tracks.boxes[rows])
            return
        for prepared in self._prep.sequence(tracks):
            self._feed(prepared)

    def counts(self) -> dict[str, Any]:
        """Additive raw counts of everything fed so far (input of :func:`combine`)."""
        counts: dict[str, Any] = {}
        for family in self._families:
            part = self._accumulators[family.name].counts()
            if family.counts_key is None:
                counts.update(part)
            else:
                counts[family.counts_key] = part
        return counts

    def compute(self) -> dict[str, Any]:
        """The full metric set (see :mod:`mot_bench.metrics.summary`) for everything fed so far."""
        return summarize(self.counts())


def evaluate_sequence(gt: GroundTruth, tracks: Tracks) -> dict[str, Any]:
    """Score a whole result against its GT: feeds every frame of GT ∪ tracks in order."""
    scorer = SequenceScorer(gt)
    scorer.feed_tracks(tracks)
    return scorer.compute()


def _plainly_valid(tracks: Tracks) -> bool:
    """Whether every frame of ``tracks`` passes the scorer's per-frame checks (finite boxes, one box per id and
    frame), tested on the whole array at once; ids are int64 in a :class:`Tracks` already."""
    if not np.isfinite(tracks.boxes).all():
        return False
    if len(tracks) < 2:
        return True
    order = np.lexsort((tracks.ids, tracks.frames))
    f, i = tracks.frames[order], tracks.ids[order]
    return not bool(((f[1:] == f[:-1]) & (i[1:] == i[:-1])).any())


Scored = Union[SequenceScorer, Mapping[str, Any]]


def combine(results: Iterable[Scored] | Mapping[str, Scored]) -> dict[str, Any]:
    """One combined row over several sequences: their counts summed, then the metrics re-derived.

    Takes scorers or result dicts from :func:`evaluate_sequence` / :meth:`SequenceScorer.compute`
    (a mapping name -> either is accepted too). CLEAR/identity counts are summed, as TrackEval's
    ``combine_sequences`` does; HOTA sums its per-alpha TP/FN/FP and TP-weighted association sums, as TrackEval's
    ``combine_sequences`` does.
    """
    items = results.values() if isinstance(results, Mapping) and "counts" not in results else results
    all_counts = []
    for item in items:
        if isinstance(item, SequenceScorer):
            all_counts.append(item.counts())
        elif isinstance(item, Mapping) and "counts" in item:
            all_counts.append(item["counts"])
        else:
            raise TypeError("combine() takes SequenceScorer objects or result dicts holding 'counts'")
    return summarize(add_counts(all_counts))
