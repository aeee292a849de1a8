"""The bare IOU tracker loop as a whole process: what a ``mot-bench run`` of IOU is timed against.

``python benchmarks/reference_iou_loop.py SEQUENCE_DIR OUT_FILE``

The least a user's own script needs to track one MOTChallenge sequence with mot-bench's IOU tracker: read
``SEQUENCE_DIR/det/det.txt`` with ``np.loadtxt`` and the length from ``seqinfo.ini``, feed each frame's
detections to ``baselines.iou.IOUTracker`` directly (no environment, no checks), apply its revisions, and write
the tracks as a MOTChallenge result file. No scoring: the run does score (that is the difference measured).
"""
from __future__ import annotations

import configparser
import sys
from pathlib import Path

import numpy as np

from baselines.iou import IOUTracker
from mot_bench.tracker import TrackUpdate


def track(seq_dir: Path) -> list[tuple[int, int, float, float, float, float]]:
    """``(frame, id, x, y, w, h)`` rows of the IOU tracks of one sequence, sorted by frame then id."""
    info = configparser.ConfigParser()
    info.read(seq_dir / "seqinfo.ini")
    length = int(info["Sequence"]["seqLength"])
    det = np.loadtxt(seq_dir / "det" / "det.txt", delimiter=",", ndmin=2)
    frames = det[:, 0].astype(np.int64)
    by_frame = {int(t): det[frames == t][:, 2:7] for t in np.unique(frames)}
    empty = np.zeros((0, 5))

    tracker = IOUTracker()
    tracker.reset(None)
    result: dict[int, dict[int, tuple[float, ...]]] = {}
    for t in range(1, length + 1):
        update = TrackUpdate.coerce(tracker.update(by_frame.get(t, empty), None))
        if t == length:
            update = update.merged(TrackUpdate.coerce(tracker.finish()))
        result[t] = {int(r[0]): tuple(float(v) for v in r[1:5]) for r in update.tracks}
        for f, i, x, y, w, h, keep in update.revisions:
            if keep:
                result.setdefault(int(f), {})[int(i)] = (float(x), float(y), float(w), float(h))
            else:
                result.get(int(f), {}).pop(int(i), None)
    return [(f, i, *b) for f in sorted(result) for i, b in sorted(result[f].items())]


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    rows = track(Path(sys.argv[1]))
    with open(sys.argv[2], "w", encoding="utf-8") as out:
        out.writelines(f"{f},{i},{x!r},{y!r},{w!r},{h!r},1,-1,-1,-1\n" for f, i, x, y, w, h in rows)
