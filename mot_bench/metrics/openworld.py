"""Open-world tracking scores: re-identification of known people and detection of unknown ones.

A tracker that re-identifies people (e.g. the vMF tracker, thesis 5.2 / 6.1.2) attaches to each output box
an ``identity`` from its gallery (the identities its model knows, declared by the tracker; ``-1`` = unknown
person) and optionally an in-distribution score ``id_score`` (higher = more likely a known person, eq. 17).
Over one sequence, on the tracker boxes *matched* to a GT person (the MATCH and SWITCH events of the CLEAR
matching that MOTA counts as TP: IoU >= 0.5 after the shared preprocessing, fed exactly as
:class:`~mot_bench.metrics.scorer.SequenceScorer` feeds it):

- ``ReID-Acc``: of the matched boxes whose GT person is in the gallery ("known"), the fraction given that
  person's identity (a known person reported as ``-1`` counts as wrong; None when no known person was matched);
- ``OOD-AUC-PR``: average precision (:func:`mot_bench.metrics.ranking.auc_pr`, in-distribution = known person is
  the positive class) of ``id_score`` over the matched boxes that carry a score; None (undefined) unless both
  known and unknown people were matched;
- ``UnknownAsKnown``: the number of matched boxes of unknown people that were given a known identity.

GT person identities: the GT ids themselves for datasets whose identities are global (P-DESTRE, synthetic);
for per-sequence-id datasets (MOT, VisDrone) ``sequence_index * 100000 + id``, the renumbering that re-ID patch
extraction (:func:`mot_bench.data.patches.extract_patches`) gives the identities a model is trained on.

Counts are additive (``counts["openworld"]``); a combination over sequences sums them and pools the scores,
so ``OOD-AUC-PR`` of a fold is the AP over all its matched boxes, not a mean of per-sequence APs. To pool
them, every matched box's score is kept in the counts, rounded to :data:`SCORE_DECIMALS` decimals (the AP is
computed from the rounded values, per sequence and pooled alike).

:data:`FAMILY` is the open-world metric family (:mod:`mot_bench.metrics.family`): not required (only results of
trackers that report identities have it), counts under ``counts["openworld"]``.
"""
from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping

import numpy as np

from mot_bench.data.sequence import Dataset, GroundTruth, Tracks
from mot_bench.metrics.family import Counts, MetricFamily, MetricKey

COUNT_FIELDS = ("known_matched", "known_correct", "unknown_matched", "unknown_as_known", "unscored")
PER_SEQUENCE_ID_OFFSET = 100000  # as mot_bench.data.patches.extract_patches renumbers per-sequence ids
UNKNOWN = -1
SCORE_DECIMALS = 6  # scores are stored (and ranked) rounded: metrics.json keeps every matched box's score


def person_mapper(dataset: Dataset, sequence: str) -> Callable[[np.ndarray], np.ndarray]:
    """GT ids of ``sequence`` -> person identities, as the re-ID patches of ``dataset`` label them."""
    from mot_bench.data.splits import identities_are_global

    if identities_are_global(dataset):
        return lambda ids: np.asarray(ids, dtype=np.int64)
    offset = sorted(dataset.names()).index(sequence) * PER_SEQUENCE_ID_OFFSET
    return lambda ids: offset + np.asarray(ids, dtype=np.int64)


def matched_pairs(gt: GroundTruth, tracks: Tracks) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(frame, gt_id, track_id)`` of every matched box (MATCH + SWITCH events of the CLEAR matching)."""
    from mot_bench.metrics.clear import ClearAccumulator
    from mot_bench.metrics.preprocess import FramePreprocessor, frames_to_score

    prep = FramePreprocessor(gt)
    acc = ClearAccumulator()
    frames, gt_ids, track_ids = [], [], []
    for frame in frames_to_score(gt, tracks):
        rows = tracks.rows(int(frame))
        ids = tracks.ids[rows]
        order = np.argsort(ids, kind="stable")  # the scorer's canonical order, so the matches are its matches
        events = acc.update(prep(int(frame), ids[order], tracks.boxes[rows][order]))
        frames.append(np.full(len(events["matched_gt"]), int(frame), dtype=np.int64))
        gt_ids.append(events["matched_gt"])
        track_ids.append(events["matched_tracks"])
    if not frames:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    return np.concatenate(frames), np.concatenate(gt_ids), np.concatenate(track_ids)


def open_world_counts(
    gt: GroundTruth,
    tracks: Tracks,
    identity: np.ndarray,
    id_score: np.ndarray,
    known: Iterable[int],
    person_of: Callable[[np.ndarray], np.ndarray] | None = None,
) -> dict[str, Any]:
    """Additive counts of one sequence; ``identity`` / ``id_score`` are parallel to ``tracks``' rows.

    ``identity`` is ``-1`` for a box reported unknown (or reported without an identity); ``id_score`` is NaN
    for a box without a score (it is left out of the AP and counted in ``unscored``).
    """
    identity = np.asarray(identity, dtype=np.int64).reshape(-1)
    id_score = np.asarray(id_score, dtype=np.float64).reshape(-1)
    if identity.shape[0] != len(tracks) or id_score.shape[0] != len(tracks):
        raise ValueError(f"identity and id_score need one value per track row ({len(tracks)}), "
                         f"got {identity.shape[0]} and {id_score.shape[0]}")
    gallery = np.unique(np.asarray(list(known), dtype=np.int64))
    frames, gt_ids, track_ids = matched_pairs(gt, tracks)
    lookup = {(int(f), int(t)): i for i, (f, t) in enumerate(zip(tracks.frames.tolist(), tracks.ids.tolist()))}
    rows = np.array([lookup[(int(f), int(t))] for f, t in zip(frames, track_ids)], dtype=np.int64)
    persons = (person_of or (lambda ids: ids))(gt_ids)
    given, scores = identity[rows], id_score[rows]
    is_known = np.isin(persons, gallery)
    scored = np.isfinite(scores)
    return {
        "known_matched": int(is_known.sum()),
        "known_correct": int((is_known & (given == persons)).sum()),
        "unknown_matched": int((~is_known).sum()),
        "unknown_as_known": int((~is_known & (given != UNKNOWN)).sum()),
        "unscored": int((~scored).sum()),
        "scores": [round(float(s), SCORE_DECIMALS) for s in scores[scored]],
        "is_id": [int(k) for k in is_known[scored]],
    }


def add_open_world_counts(all_counts: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Sum several sequences' counts; scores are pooled (concatenated in the given order)."""
    return FAMILY.combine(all_counts)


def summarize_open_world(counts: Mapping[str, Any]) -> dict[str, Any]:
    """The published keys (:data:`OPEN_WORLD_KEYS`) from counts; an undefined ratio is None (null in JSON)."""
    from mot_bench.metrics.ranking import auc_pr

    known = int(counts["known_matched"])
    is_id = np.asarray(counts["is_id"], dtype=bool)
    both = bool(is_id.any()) and not bool(is_id.all())
    return {
        "ReID-Acc": counts["known_correct"] / known if known else None,
        "OOD-AUC-PR": auc_pr(np.asarray(counts["scores"], dtype=np.float64), is_id) if both else None,
        "UnknownAsKnown": int(counts["unknown_as_known"]),
    }


class OpenWorldAccumulator:
    """Open-world counts over the sequences fed (one ``update`` per sequence: its final tracks and identities)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._counts = FAMILY.zero()

    def update(self, gt: GroundTruth, tracks: Tracks, identity: np.ndarray, id_score: np.ndarray, known: Iterable[int],
               person_of: Callable[[np.ndarray], np.ndarray] | None = None) -> Counts:
        """Add one sequence (arguments of :func:`open_world_counts`); returns that sequence's counts."""
        counts = open_world_counts(gt, tracks, identity, id_score, known, person_of)
        self._counts = FAMILY.add(self._counts, counts)
        return counts

    def counts(self) -> Counts:
        return dict(self._counts)


class OpenWorldFamily(MetricFamily):
    """ReID-Acc, OOD-AUC-PR and UnknownAsKnown from the counts of :func:`open_world_counts` (scores pooled)."""

    name = "openworld"
    counts_key = "openworld"
    required = False
    per_frame = False
    keys = (
        MetricKey("ReID-Acc", "ratio", optional=True, show={"run": 8, "leaderboard": 10},
                  undefined="no matched box of a person in the tracker's gallery; or not scored: the data numbers "
                            "its identities per sequence (MOT, VisDrone), or the tracker's model learned other people "
                            "(the run's warning says which)"),
        MetricKey("OOD-AUC-PR", "ratio", optional=True, show={"run": 9},
                  undefined="needs matched boxes of both known and unknown people with id scores: on a split whose "
                            "people are all in the tracker's gallery (the embedded benchmark's tracking folds) "
                            "there is no unknown person to detect; `mot-bench ood` scores OOD detection"),
        MetricKey("UnknownAsKnown", "count", better="lower", show={"run": 10},
                  undefined="not scored, as ReID-Acc (identities per sequence, or a model of other people)"),
    )

    def accumulator(self) -> OpenWorldAccumulator:
        return OpenWorldAccumulator()

    def zero(self) -> Counts:
        total: Counts = {f: 0 for f in COUNT_FIELDS}
        total["scores"], total["is_id"] = [], []
        return total

    def add(self, a: Mapping[str, Any], b: Mapping[str, Any]) -> Counts:
        total: Counts = {f: int(a[f]) + int(b[f]) for f in COUNT_FIELDS}
        total["scores"] = list(a["scores"]) + list(b["scores"])
        total["is_id"] = list(a["is_id"]) + list(b["is_id"])
        return total

    def summarize(self, counts: Mapping[str, Any]) -> dict[str, Any]:
        return summarize_open_world(counts)


FAMILY = OpenWorldFamily()
OPEN_WORLD_KEYS = FAMILY.key_names()  # ("ReID-Acc", "OOD-AUC-PR", "UnknownAsKnown")


def evaluate_open_world(
    gt: GroundTruth,
    tracks: Tracks,
    identity: np.ndarray,
    id_score: np.ndarray,
    known: Iterable[int],
    person_of: Callable[[np.ndarray], np.ndarray] | None = None,
) -> dict[str, Any]:
    """The open-world keys of one sequence plus their raw counts under ``"counts"``."""
    counts = open_world_counts(gt, tracks, identity, id_score, known, person_of)
    return {**summarize_open_world(counts), "counts": counts}


def without_open_world(metrics: dict[str, Any] | None) -> dict[str, Any] | None:
    """``metrics`` with the open-world scores set to None and their pooled counts removed (a tracker whose
    gallery is not the dataset's people, or data without an identity gallery)."""
    if metrics is None:
        return None
    out: dict[str, Any] = {**metrics, **{k: None for k in OPEN_WORLD_KEYS if k in metrics}}
    counts = out.get("counts")
    if isinstance(counts, dict) and "openworld" in counts:
        out["counts"] = {k: v for k, v in counts.items() if k != "openworld"}
    return out
