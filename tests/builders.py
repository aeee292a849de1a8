"""Small datasets and folders that tests in several packages build (one definition each)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mot_bench.data.sequence import ArrayFrames, Dataset, GroundTruth, Sequence, SequenceInfo, Tracks
from mot_bench.metrics.preprocess import FramePreprocessor, PreparedFrame, frames_to_score


def multi_day_dataset(n_ids: int = 6, days: int = 3, frames: int = 5) -> Dataset:
    """One video per day; every identity walks in every video, drawn as a two-colour box (global ids)."""
    rng = np.random.default_rng(0)
    looks = rng.integers(20, 236, size=(n_ids, 2, 3)).astype(np.uint8)
    sequences = {}
    for d in range(days):
        images = np.full((frames, 120, 40 * n_ids, 3), 100, dtype=np.uint8)
        f_col, i_col, b_col = [], [], []
        for t in range(frames):
            for i in range(n_ids):
                x, y = 40 * i + 8, 10 + 3 * t
                images[t, y:y + 32, x:x + 24] = looks[i, 0]
                images[t, y + 32:y + 64, x:x + 24] = looks[i, 1]
                f_col.append(t + 1)
                i_col.append(i + 1)
                b_col.append((x, y, 24, 64))
        name = f"day{d}-video"
        gt = GroundTruth(np.array(f_col), np.array(i_col), np.array(b_col, dtype=float))
        info = SequenceInfo(name, 30.0, 40 * n_ids, 120, frames, "test")
        sequences[name] = Sequence(info, ArrayFrames(images), gt, meta={"day": f"2019-11-0{d + 1}"})
    return Dataset(spec="test:multiday", kind="test", sequences=sequences, meta={"identities_global": True})


SEQINFO = "[Sequence]\nname={name}\nframeRate=10\nseqLength=3\nimWidth=64\nimHeight=48\n"
GT = "1,1,1,1,10,10,1,1,1\n2,1,2,1,10,10,1,1,1\n3,1,3,1,10,10,1,1,1\n"
DET = "1,-1,1,1,10,10,0.9\n2,-1,2,1,10,10,0.9\n3,-1,3,1,10,10,0.9\n"


def mot_folder(root: Path, names=("S1", "S2", "S3"), without_det=()) -> Path:
    for name in names:
        (root / name / "gt").mkdir(parents=True)
        (root / name / "seqinfo.ini").write_text(SEQINFO.format(name=name))
        (root / name / "gt" / "gt.txt").write_text(GT)
        if name not in without_det:
            (root / name / "det").mkdir()
            (root / name / "det" / "det.txt").write_text(DET)
    return root


def prepared_frames(gt: GroundTruth, tracks: Tracks) -> list[PreparedFrame]:
    """The preprocessed frames :func:`~mot_bench.metrics.evaluate_sequence` feeds (every frame of GT ∪ tracks,
    tracker rows in id order, as ``SequenceScorer.update`` puts them)."""
    prep = FramePreprocessor(gt)
    out = []
    for frame in frames_to_score(gt, tracks):
        rows = tracks.rows(int(frame))
        ids = np.asarray(tracks.ids[rows], dtype=np.int64)
        order = np.argsort(ids, kind="stable")
        out.append(prep(int(frame), ids[order], np.asarray(tracks.boxes[rows])[order]))
    return out
