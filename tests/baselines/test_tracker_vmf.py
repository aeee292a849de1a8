"""The vMF tracker: equation 14, Hungarian association, and mean-direction re-identification after a gap."""
from __future__ import annotations

import numpy as np
import pytest

from mot_bench.data.patches import extract_patches
from mot_bench.data.sequence import Dataset, Sequence
from mot_bench.errors import ConfigError
from mot_bench.protocol import Cell
from mot_bench.reid.train import TrainSettings, train_model
from mot_bench.run import RunSpec, run_cell
from mot_bench.testing import walking_dataset
from mot_bench.tracker import TrackUpdate

from baselines.vmf import VMFTracker


@pytest.fixture(scope="module")
def walkers():
    """Four walkers; person 1 is missing from the detections (hidden) in frames 9-14."""
    base = walking_dataset(n_people=4, n_frames=30, width=200, height=140)
    seq = base["walk"]
    gt = seq.gt
    hidden = (gt.ids == 1) & (gt.frames >= 9) & (gt.frames <= 14)
    return base, Dataset("test:hidden", "test", {"walk": Sequence(seq.info, seq.frames, gt.select(~hidden))})


@pytest.fixture(scope="module")
def model_dir(walkers, tmp_path_factory):
    """A real vMF encoder trained (algorithm 1, a few epochs) on the walkers' own patches."""
    full, _ = walkers
    patches = extract_patches(full)
    out = tmp_path_factory.mktemp("vmf")
    settings = TrainSettings(model="vmf", epochs=6, batch_size=16, lr=3e-3, seed=0, threads=1, embedding_dim=16)
    train_model(settings, patches, out, progress=False, log=lambda _: None)
    return out


def test_equation_14_by_hand():
    det_emb = np.array([[1.0, 0.0], [0.0, 1.0]])
    trk_emb = np.array([[1.0, 0.0], [np.sqrt(0.5), np.sqrt(0.5)]])
    det_boxes = np.array([[0, 0, 2, 2], [10, 0, 2, 2.0]])
    trk_boxes = np.array([[0, 0, 2, 2], [4, 0, 2, 2.0]])
    sim = VMFTracker.similarity(det_emb, det_boxes, trk_emb, trk_boxes)
    dist = np.array([[0.0, 4.0], [10.0, 6.0]])
    position = (10.0 - dist) / 10.0
    appearance = (np.array([[1.0, np.sqrt(0.5)], [0.0, np.sqrt(0.5)]]) + 1) / 2
    np.testing.assert_allclose(sim, appearance * position)


def _ids_of_person_1(dataset: Dataset, result) -> set[int]:
    gt = dataset["walk"].gt
    ids = set()
    for f, tid, box in zip(result.frames, result.ids, result.boxes):
        rows = gt.rows(int(f))
        for r in rows:
            if gt.ids[r] == 1 and np.allclose(gt.boxes[r], box, atol=1e-6):
                ids.add(int(tid))
    return ids


@pytest.mark.parametrize("reid, lost_matching, expected_ids", [(True, False, 1), (False, True, 1), (False, False, 2)])
def test_reidentification_after_occlusion(walkers, model_dir, reid, lost_matching, expected_ids):
    """Eq. 13 (mean directions) or the lost-track stage each bring person 1 back; neither: a new id."""
    _, hidden = walkers
    spec = RunSpec.of("vmf", [f"encoder={model_dir}", f"reid={reid}", f"lost_matching={lost_matching}",
                           "reid_min_cos=0.3", "min_score=0"],
                   detector="oracle",
                   detector_params=["miss_rate=0", "occlusion_miss=0", "small_miss=0", "jitter=0", "fp_rate=0",
                                    "score_noise=0"])
    result = run_cell(hidden, Cell(None, "walk"), spec)
    assert result.status == "ok", result.error
    assert len(_ids_of_person_1(hidden, result.tracks)) == expected_ids
    assert result.metrics["IDSW"] == expected_ids - 1 and result.metrics["FP"] == 0  # a new id is a switch


def test_missing_committed_model_is_a_clear_error(tmp_path, monkeypatch):
    import mot_bench.reid.embed

    monkeypatch.setattr(mot_bench.reid.embed, "DEFAULT_MODELS_DIR", tmp_path)  # a checkout without models
    with pytest.raises(ConfigError, match="no committed vMF tracking encoder for fold 9"):
        VMFTracker(fold=9)


def test_needs_frames(model_dir):
    tracker = VMFTracker(encoder=str(model_dir))
    tracker.reset(None)
    with pytest.raises(ValueError, match="needs frames"):
        tracker.update(np.zeros((0, 5)), None)
    assert VMFTracker.needs_frames
    out = TrackUpdate.coerce(tracker.update(np.zeros((0, 5)), np.zeros((40, 40, 3), np.uint8)))
    assert out.tracks.shape == (0, 5) and out.identity.shape == (0,) and out.id_score.shape == (0,)


def _jump_ids(model_dir, xs: list[float | None], **params) -> list[int | None]:
    """Track ids of one person drawn at x = xs[k] in frame k + 1 (None: not detected that frame)."""
    tracker = VMFTracker(encoder=str(model_dir), reid=False, min_score=0.0, **params)
    tracker.reset(None)
    rng = np.random.default_rng(0)
    person = rng.integers(0, 255, size=(40, 20, 3), dtype=np.uint8)
    ids: list[int | None] = []
    for x in xs:
        frame = np.full((140, 400, 3), 90, np.uint8)
        dets = np.zeros((0, 5))
        if x is not None:
            frame[50:90, int(x):int(x) + 20] = person  # the same pixels wherever it is: appearance cos = 1
            dets = np.array([[x, 50.0, 20.0, 40.0, 1.0]])
        tracks = TrackUpdate.coerce(tracker.update(dets, frame)).tracks
        ids.append(int(tracks[0, 0]) if len(tracks) else None)
    return ids


def test_max_jump_gates_what_equation_14_alone_lets_through(model_dir):
    """Eq. 14's min-max position term cannot rule a pair out: a lone track takes a detection 7 heights away."""
    assert _jump_ids(model_dir, [10, 290]) == [1, 1]  # the thesis' scheme: any jump is a continuation
    assert _jump_ids(model_dir, [10, 290], max_jump=1.0) == [1, 2]  # 7 box heights in a frame: a new track
    assert _jump_ids(model_dir, [10, 40], max_jump=1.0) == [1, 1]  # 0.75 heights: the same person
    # a lost track's gate grows with the frames it was not seen (lost-track stage; eq. 13 is off here)
    assert _jump_ids(model_dir, [10, None, None, 110], max_jump=1.0) == [1, None, None, 1]  # 2.5 of 3 allowed
    assert _jump_ids(model_dir, [10, None, None, 170], max_jump=1.0) == [1, None, None, 2]  # 4 of 3 allowed
    with pytest.raises(ConfigError, match="max_jump must be a positive number"):
        VMFTracker(encoder=str(model_dir), max_jump=0.0)
