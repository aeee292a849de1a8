"""Break a tracker's identity errors down by cause: the analysis behind docs/thesis-comparison.md.

A CLEAR-MOT identity switch has two causes that call for different fixes:
- a *transfer*: a track that followed one person continues on another (an association accepted that should
  have been refused); its size is how far the track's box centre jumped, in box heights per frame;
- a *fragmentation*: a person already tracked gets a new track id (an association refused that should have
  been accepted, or a track that ended too soon).

Each tracker box is matched to ground truth per frame (Hungarian on IoU, at least 0.5, as CLEAR MOT does), and
every matched box is classified against the person its track followed last. Works for any registered tracker.
On the embedded benchmark, transfers between look-alikes (different people who wear the same clothes,
``lookalike_group`` in the identities' attributes) are counted apart: appearance cannot tell them apart.

    python docs/identity_errors.py --tracker vmf --split validation --fold 0 [--param NAME=VALUE ...]
        [--detector NAME --detector-param NAME=VALUE ...]
"""
from __future__ import annotations

import argparse
import json
from collections import Counter

import numpy as np
from scipy.optimize import linear_sum_assignment

from mot_bench.data.sequence import GroundTruth, Tracks
from mot_bench.data.specs import load_dataset
from mot_bench.errors import MotBenchError
from mot_bench.geometry import centre_distances, iou_matrix
from mot_bench.protocol import cells
from mot_bench.run import RunSpec, run_cell


def classify(gt: GroundTruth, tracks: Tracks, counts: Counter, jumps: dict[str, list[float]],
             group_of: dict[int, object]) -> None:
    """Add one sequence's matched boxes to ``counts`` and their per-frame centre jumps to ``jumps``."""
    person_of_track: dict[int, int] = {}  # track id -> the person it was matched to last
    last_box: dict[int, tuple[int, np.ndarray]] = {}  # track id -> (frame, box) when last matched
    track_of_person: dict[int, int] = {}  # person -> the track last matched to them
    frames = np.union1d(np.unique(gt.frames), np.unique(tracks.frames))
    for t in frames:
        g_rows = gt.rows(int(t))
        g_rows = g_rows[gt.evaluated[g_rows]]
        t_rows = tracks.rows(int(t))
        if not len(g_rows) or not len(t_rows):
            continue
        iou = iou_matrix(tracks.boxes[t_rows], gt.boxes[g_rows])
        for r, c in zip(*linear_sum_assignment(-iou)):
            if iou[r, c] < 0.5:
                continue
            tid, person, box = int(tracks.ids[t_rows[r]]), int(gt.ids[g_rows[c]]), tracks.boxes[t_rows[r]]
            if tid in person_of_track:
                seen, before = last_box[tid]
                jump = float(centre_distances(box, before)[0, 0] / box[3] / max(int(t) - seen, 1))
                kind = "continuation" if person_of_track[tid] == person else "transfer"
                counts[kind] += 1
                jumps[kind].append(jump)
                group = group_of.get(person)
                if kind == "transfer" and group is not None and group_of.get(person_of_track[tid]) == group:
                    counts["transfer_between_lookalikes"] += 1
            elif person in track_of_person:
                counts["fragmentation"] += 1
            else:
                counts["first_track_of_person"] += 1
            person_of_track[tid], last_box[tid], track_of_person[person] = person, (int(t), box), tid


def main() -> None:
    try:
        _main()
    except MotBenchError as exc:  # a bad tracker, parameter or dataset: one line, as the CLI prints it
        raise SystemExit(f"identity_errors: error: {exc}") from None


def _main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tracker", required=True)
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--dataset", default="synthetic")
    parser.add_argument("--split", default="validation")
    parser.add_argument("--fold", type=int, default=0)
    parser.add_argument("--detector", default="oracle")
    parser.add_argument("--detector-param", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    dataset = load_dataset(args.dataset)
    spec = RunSpec.of(args.tracker, args.param, detector=args.detector, detector_params=args.detector_param,
                   seed=args.seed)
    group_of = {k: meta.attributes.get("lookalike_group") for k, meta in dataset.identities().items()}
    counts: Counter = Counter()
    jumps: dict[str, list[float]] = {"continuation": [], "transfer": []}
    for cell in cells(dataset, args.split, [args.fold]):
        result = run_cell(dataset, cell, spec)
        if result.status != "ok":
            raise SystemExit(f"{cell.sequence}: {result.error}")
        classify(dataset[cell.sequence].gt, result.tracks, counts, jumps, group_of)
    quantiles = {kind: [round(float(q), 2) for q in np.percentile(values, [10, 50, 90])] if values else []
                 for kind, values in jumps.items()}
    transfers = np.asarray(jumps["transfer"])
    print(json.dumps({
        "tracker": args.tracker, "params": args.param, "detector": args.detector,
        "detector_params": args.detector_param, "split": args.split, "fold": args.fold,
        "counts": dict(counts),
        "jump_heights_per_frame_p10_p50_p90": quantiles,
        "transfers_over_1_height_per_frame": int((transfers > 1).sum()),
    }, indent=1))


if __name__ == "__main__":
    main()
