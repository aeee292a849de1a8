"""Regenerate the MOT17-style fixture (gt.txt with distractor / ignored classes, result.txt).

Deterministic (seed 7). The pinned reference values in tests/test_metrics_hota.py were computed from these
two files with TrackEval 1.3.0 (BENCHMARK MOT17, DO_PREPROC True); see that test's docstring.
Run: python tests/data/mot17_synth/make.py
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def main() -> None:
    rng = np.random.default_rng(7)
    n_frames = 40
    # (id, class, flag): pedestrians (some flag 0), distractor classes 2, 7, 8, 12, ignored classes 3, 9.
    objects = [(1, 1, 1), (2, 1, 1), (3, 1, 1), (4, 1, 0), (5, 7, 0), (6, 2, 1), (7, 8, 0),
               (8, 12, 0), (9, 3, 1), (10, 1, 1), (11, 9, 0), (12, 1, 1)]
    gt_rows, res_rows = [], []
    next_track = 100
    for oid, cls, flag in objects:
        start = int(rng.integers(1, 15))
        end = int(rng.integers(start + 10, n_frames + 1))
        x, y = rng.uniform(0, 500), rng.uniform(0, 300)
        vx, vy = rng.uniform(-6, 6), rng.uniform(-3, 3)
        w, h = rng.uniform(25, 60), rng.uniform(60, 150)
        track = next_track
        next_track += 1
        for t in range(start, end + 1):
            bx, by = round(x + vx * (t - start), 2), round(y + vy * (t - start), 2)
            vis = round(float(rng.uniform(0, 1)), 3)
            gt_rows.append((t, oid, bx, by, round(w, 2), round(h, 2), flag, cls, vis))
            if rng.uniform() < 0.2:
                continue  # missed
            if rng.uniform() < 0.06:
                track = next_track  # identity switch
                next_track += 1
            jx, jy = rng.normal(0, 0.12 * w), rng.normal(0, 0.12 * h)
            res_rows.append((t, track, round(bx + jx, 2), round(by + jy, 2), round(w * rng.uniform(0.85, 1.15), 2),
                             round(h * rng.uniform(0.85, 1.15), 2)))
    for t in range(1, n_frames + 1):  # false positives
        for _ in range(int(rng.integers(0, 3))):
            res_rows.append((t, next_track, round(rng.uniform(0, 600), 2), round(rng.uniform(0, 400), 2),
                             round(rng.uniform(20, 60), 2), round(rng.uniform(50, 150), 2)))
            next_track += 1
    gt_rows.sort()
    res_rows.sort()
    (HERE / "gt.txt").write_text("".join(",".join(str(v) for v in r) + "\n" for r in gt_rows))
    (HERE / "result.txt").write_text(
        "".join(",".join(str(v) for v in r) + ",1,-1,-1,-1\n" for r in res_rows)
    )


if __name__ == "__main__":
    main()
