"""The tracking environment: spaces, check_env, reward = MOTA - 1, revisions, invalid actions, rendering."""
from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from conftest import walking_dataset
from mot_bench.data.actions import update_to_action
from mot_bench.envs.tracking import TrackingEnv
from mot_bench.errors import ActionError, ConfigError
from mot_bench.metrics import evaluate_sequence
from mot_bench.tracker import TrackUpdate


def gt_action(env: TrackingEnv, frame: int) -> dict:
    gt = env.sequence.gt
    rows = gt.rows(frame)
    return {"tracks": {"id": gt.ids[rows].astype(np.int64), "box": gt.boxes[rows]}}


def play(env: TrackingEnv, policy, seed: int = 0):
    obs, info = env.reset(seed=seed)
    total, terminated, steps = 0.0, False, 0
    while not terminated:
        obs, reward, terminated, truncated, info = env.step(policy(env, int(obs["frame_index"])))
        assert not truncated
        total += reward
        steps += 1
    return total, info, steps


@pytest.mark.parametrize("with_frames", [True, False])
def test_check_env_passes(walk, with_frames):
    env = TrackingEnv(walk, sequences=["walk"], with_frames=with_frames, render_mode="rgb_array")
    check_env(env, skip_render_check=False)


def test_observation_contents(walk):
    env = TrackingEnv(walk, sequences=["walk"], detector_params={"fp_rate": 0.0, "miss_rate": 0.0})
    obs, info = env.reset(seed=1)
    assert obs["frame"].shape == (120, 160, 3) and obs["frame"].dtype == np.uint8
    assert obs["detections"].shape[1] == 5 and obs["frame_index"] == 1 and obs["sequence"] == "walk"
    assert info["sequence_info"]["length"] == 20 and info["frames_left"] == 19
    assert env.observation_space.contains(obs)
    no_frames = TrackingEnv(walk, sequences=["walk"], with_frames=False)
    obs2, _ = no_frames.reset(seed=1)
    assert "frame" not in obs2


def test_perfect_tracks_score_one(walk):
    env = TrackingEnv(walk, sequences=["walk"])
    total, info, steps = play(env, gt_action)
    assert steps == 20
    metrics = info["metrics"]
    assert metrics["MOTA"] == pytest.approx(1.0) and metrics["IDF1"] == pytest.approx(1.0)
    assert metrics["HOTA"] == pytest.approx(1.0)
    assert total == pytest.approx(0.0, abs=1e-12)


def test_return_equals_mota_minus_one_for_noisy_tracks(walk):
    rng = np.random.default_rng(3)

    def noisy(env, frame):
        a = gt_action(env, frame)
        ids = a["tracks"]["id"].copy()
        boxes = a["tracks"]["box"] + rng.normal(0, 3.0, size=a["tracks"]["box"].shape)
        keep = rng.random(len(ids)) > 0.2
        if frame % 7 == 0 and len(ids) >= 2:
            ids[[0, 1]] = ids[[1, 0]]  # an identity switch
        return {"tracks": {"id": ids[keep], "box": boxes[keep]}}

    env = TrackingEnv(walk, sequences=["walk"])
    total, info, _ = play(env, noisy)
    assert 1.0 + total == pytest.approx(info["metrics"]["MOTA"], abs=1e-12)
    assert info["metrics"]["IDSW"] > 0 and info["metrics"]["FN"] > 0
    again = evaluate_sequence(env.sequence.gt, env.result())
    assert again["MOTA"] == pytest.approx(info["metrics"]["MOTA"])


def test_random_action_episode_is_consistent(walk):
    env = TrackingEnv(walk, sequences=["walk"])
    env.action_space.seed(5)
    total, info, _ = play(env, lambda e, f: e.action_space.sample())
    assert 1.0 + total == pytest.approx(info["metrics"]["MOTA"], abs=1e-12)
    assert info["metrics"]["MOTA"] < 0.2


def test_revisions_settle_at_the_terminal_step(walk):
    """Deleting a track retroactively (as IOU does) changes MOTA; the return still equals MOTA - 1."""

    def policy(env, frame):
        a = gt_action(env, frame)
        if frame == env.sequence.info.length:
            # delete every box of track 1 in all frames so far, including this one
            n = frame
            a["revisions"] = {"frame": np.arange(1, n + 1), "id": np.ones(n, dtype=np.int64),
                              "box": np.zeros((n, 4)), "keep": np.zeros(n, dtype=np.int64)}
        return a

    env = TrackingEnv(walk, sequences=["walk"])
    total, info, _ = play(env, policy)
    assert info["revised"] is True
    assert info["metrics"]["MOTA"] == pytest.approx(2 / 3)
    assert 1.0 + total == pytest.approx(info["metrics"]["MOTA"], abs=1e-12)
    assert 1 not in set(env.result().ids.tolist())


def test_same_seed_same_detections(walk):
    env = TrackingEnv(walk, sequences=["walk"])
    a, _ = env.reset(seed=11)
    b, _ = env.reset(seed=11)
    c, _ = env.reset(seed=12)
    np.testing.assert_array_equal(a["detections"], b["detections"])
    other = TrackingEnv(walk, sequences=["walk"])
    d, _ = other.reset(seed=11)
    np.testing.assert_array_equal(a["detections"], d["detections"])
    env2 = TrackingEnv(walk, sequences=["walk"], detector_params={"fp_rate": 3.0})
    e, _ = env2.reset(seed=12)
    assert not np.array_equal(c["detections"], e["detections"]) or len(c["detections"]) == 0


@pytest.mark.parametrize(
    "action, message",
    [
        ({"tracks": {"id": np.array([1, 2]), "box": np.ones((3, 4))}}, "shape"),
        ({"tracks": {"id": np.array([1.5]), "box": np.ones((1, 4))}}, "integers"),
        ({"tracks": {"id": np.array([1]), "box": np.array([[1.0, 2.0, np.nan, 4.0]])}}, "NaN"),
        ({"tracks": {"id": np.array([1]), "box": np.array([[1.0, 2.0, -3.0, 4.0]])}}, "non-positive"),
        ({"tracks": {"id": np.array([4, 4]), "box": np.ones((2, 4))}}, "twice"),
        ({"tracks": {"id": np.array([0]), "box": np.ones((1, 4))}}, "1.."),
        ({"tracks": {"id": np.array([1]), "box": np.array([[1e6, 2.0, 3.0, 4.0]])}}, "outside"),
        ({"boxes": np.ones((1, 4))}, "'tracks'"),
        ({"tracks": {"id": np.array([1]), "box": np.ones((1, 4))}, "extra": 1}, "unknown entries"),
        ({"tracks": {"id": np.array([1]), "box": np.ones((1, 4))},
          "revisions": {"frame": np.array([5]), "id": np.array([1]), "box": np.ones((1, 4)), "keep": np.array([1])}},
         "current frame"),
        ({"tracks": {"id": np.array([1]), "box": np.ones((1, 4))},
          "revisions": {"frame": np.array([1]), "id": np.array([1]), "box": np.ones((1, 3)), "keep": np.array([1])}},
         r"'box' must be numeric with shape \(1, 4\)"),
        ({"tracks": {"id": np.array([1]), "box": np.ones((1, 4))},
          "revisions": {"frame": np.array([1]), "id": np.array([1]), "box": np.ones((1, 4)), "keep": np.array([2])}},
         "'keep' must be 0"),
        ({"tracks": {"id": np.arange(40, 0, -1), "box": np.ones((40, 4))}}, None),  # many rows: the NumPy checks
        ({"tracks": {"id": np.r_[np.arange(1, 30), 0], "box": np.ones((30, 4))}}, r"1\.\.2147483647, got 0\.\.29"),
        ({"tracks": {"id": np.arange(1, 31), "box": np.r_[np.ones((29, 4)), [[1.0, 1.0, 0.0, 1.0]]]}},
         "box 29 has a non-positive"),
    ],
)
def test_invalid_actions_raise_and_score_nothing(walk, action, message):
    env = TrackingEnv(walk, sequences=["walk"])
    env.reset(seed=0)
    if message is None:  # the valid control case of the many-row checks
        env.step(action)
        assert env.result().ids.tolist() == list(range(1, 41))
        return
    with pytest.raises(ActionError, match=message):
        env.step(action)
    assert env.result().frames.size == 0  # nothing stored
    env.step(gt_action(env, 1))  # the episode goes on from the same frame
    assert env.result().frames.tolist() == [1, 1, 1]


def test_id_reuse_forbidden_when_asked(walk):
    env = TrackingEnv(walk, sequences=["walk"], max_id_gap=2)
    env.reset(seed=0)
    box = np.array([[10.0, 10.0, 5.0, 5.0]])
    env.step({"tracks": {"id": np.array([9]), "box": box}})
    for _ in range(3):
        env.step({"tracks": {"id": np.zeros(0, dtype=np.int64), "box": np.zeros((0, 4))}})
    with pytest.raises(ActionError, match="reappears"):
        env.step({"tracks": {"id": np.array([9]), "box": box}})


def test_render_draws_boxes(walk):
    env = TrackingEnv(walk, sequences=["walk"], render_mode="rgb_array")
    env.reset(seed=0)
    env.step(gt_action(env, 1))
    image = env.render()
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    assert not np.array_equal(image, walk["walk"].frame(1))


def test_step_after_end_and_before_reset(walk):
    env = TrackingEnv(walk, sequences=["walk"])
    with pytest.raises(gym.error.ResetNeeded):
        env.step(gt_action)
    play(env, gt_action)
    with pytest.raises(gym.error.ResetNeeded):
        env.step({"tracks": {"id": np.zeros(0, dtype=np.int64), "box": np.zeros((0, 4))}})


def test_bad_configuration(walk):
    with pytest.raises(ConfigError, match="unknown sequence"):
        TrackingEnv(walk, sequences=["nope"])
    with pytest.raises(ConfigError, match="render_mode"):
        TrackingEnv(walk, sequences=["walk"], render_mode="human")
    no_pixels = walking_dataset(with_frames=False)
    with pytest.raises(ConfigError, match="no frames"):
        TrackingEnv(no_pixels, sequences=["walk"], with_frames=True)
    TrackingEnv(no_pixels, sequences=["walk"], with_frames=False)


def test_update_to_action_round_trip():
    update = TrackUpdate(tracks=np.array([[3, 1.0, 2.0, 3.0, 4.0]]),
                         revisions=np.array([[1, 3, 0.0, 0.0, 1.0, 1.0, 0]]))
    action = update_to_action(update)
    assert action["tracks"]["id"].tolist() == [3] and action["revisions"]["keep"].tolist() == [0]
    with pytest.raises(ActionError, match="non-integer"):
        update_to_action(TrackUpdate(tracks=np.array([[1.5, 1, 2, 3, 4]])))
    for n in (3, 40):  # both sides of actions.SMALL: NaN, infinity and fractions are refused alike
        for bad in (np.nan, np.inf, 2.5):
            tracks = np.column_stack([np.arange(1.0, n + 1), np.ones((n, 4))])
            tracks[n - 1, 0] = bad
            with pytest.raises(ActionError, match="non-integer track ids"):
                update_to_action(TrackUpdate(tracks=tracks))
    empty = update_to_action(TrackUpdate(tracks=np.array([[3, 1.0, 2.0, 3.0, 4.0]])))["revisions"]
    with pytest.raises(ValueError, match="read-only"):  # the one shared empty value cannot be edited
        empty["frame"][...] = 1


def test_registered_ids_make_envs():
    import mot_bench  # noqa: F401  - importing registers the envs

    assert "mot_bench/Tracking-v0" in gym.registry and "mot_bench/TrackingNoFrames-v0" in gym.registry


def test_revisions_apply_in_order(walk):
    env = TrackingEnv(walk, sequences=["walk"])
    env.reset(seed=0)
    env.step(gt_action(env, 1))
    a = gt_action(env, 2)
    box = np.array([[50.0, 50.0, 10.0, 10.0]] * 2)
    a["revisions"] = {"frame": np.array([1, 1]), "id": np.array([7, 7]), "box": box, "keep": np.array([1, 0])}
    env.step(a)
    assert 7 not in env.result().ids.tolist()  # set, then deleted: the later row wins
    a = gt_action(env, 3)
    a["revisions"] = {"frame": np.array([1, 1]), "id": np.array([7, 7]), "box": box, "keep": np.array([0, 1])}
    env.step(a)
    res = env.result()
    assert res.frames[res.ids == 7].tolist() == [1]


# --- seeding (Gymnasium's contract) and the registered ids -------------------------------------------------

@pytest.mark.parametrize("env_id", ["mot_bench/Tracking-v0", "mot_bench/TrackingNoFrames-v0"])
def test_check_env_passes_for_every_registered_id_with_default_arguments(env_id):
    """The default environment has several videos: reset(seed=s) must still give the same first observation."""
    import mot_bench.envs

    assert env_id in mot_bench.envs.ENV_IDS
    env = gym.make(env_id)
    assert len(env.unwrapped.sequence_names) > 1  # the case a one-video environment would hide
    check_env(env.unwrapped)
    env.close()


def test_every_registered_id_is_checked():
    import mot_bench.envs

    registered = {k for k in gym.registry if k.startswith("mot_bench/")}
    assert registered == set(mot_bench.envs.ENV_IDS)


def _first_obs(env, **kwargs):
    obs, info = env.reset(**kwargs)
    return obs["sequence"], obs["detections"].copy()


def test_same_seed_same_video_and_detections():
    env = TrackingEnv("synthetic:tiny", split="all", fold=None, with_frames=False)
    names = env.sequence_names
    assert len(names) > 1
    a = _first_obs(env, seed=7)
    env.reset()  # an unseeded reset in between changes nothing for the next seeded one
    b = _first_obs(env, seed=7)
    assert a[0] == b[0] and np.array_equal(a[1], b[1])
    other = TrackingEnv("synthetic:tiny", split="all", fold=None, with_frames=False)
    c = _first_obs(other, seed=7)  # another instance: same video, same detections
    assert c[0] == a[0] and np.array_equal(c[1], a[1])
    videos = {_first_obs(env, seed=s)[0] for s in range(12)}
    assert len(videos) > 1  # the seed picks the video: not always the first one


def test_options_sequence_picks_the_video_and_the_seed_its_detections():
    env = TrackingEnv("synthetic:tiny", split="all", fold=None, with_frames=False)
    for name in env.sequence_names:
        assert _first_obs(env, seed=3, options={"sequence": name})[0] == name
    one = TrackingEnv("synthetic:tiny", sequences=[env.sequence_names[-1]], with_frames=False)
    # a one-video environment and options["sequence"] share the detector seed: `mot-bench run`'s numbers
    a = _first_obs(env, seed=3, options={"sequence": env.sequence_names[-1]})
    b = _first_obs(one, seed=3)
    assert np.array_equal(a[1], b[1])
    with pytest.raises(ConfigError, match="not one of this environment's sequences"):
        env.reset(options={"sequence": "nope"})


def test_negative_width_is_reported_with_plain_numbers(walk):
    env = TrackingEnv(walk, sequences=["walk"])
    env.reset(seed=0)
    with pytest.raises(ActionError) as info:
        env.step({"tracks": {"id": np.array([1]), "box": np.array([[5.0, 5.0, -121.0, 10.0]])}})
    assert "[-121.0, 10.0]" in str(info.value) and "np.float64" not in str(info.value)


def test_one_action_check_serves_env_runner_and_scorer():
    """The scorer's check (mot_bench.data.actions.check_frame_tracks): integral float ids, any id, no bounds."""
    from mot_bench.data.actions import BoxBounds, check_boxes, check_frame_tracks

    ids, boxes = check_frame_tracks(3, np.array([2.0, -5.0]), [[1, 2, 3, 4], [-1e6, 0, 5, 5]])
    assert ids.dtype == np.int64 and ids.tolist() == [2, -5] and boxes.shape == (2, 4)
    with pytest.raises(ActionError, match="frame 3: duplicate track id 2"):
        check_frame_tracks(3, np.array([2, 2]), np.ones((2, 4)))
    with pytest.raises(ActionError, match="frame 3: track ids must be integers"):
        check_frame_tracks(3, np.array([1.5]), np.ones((1, 4)))
    with pytest.raises(ActionError, match="NaN"):
        check_frame_tracks(3, np.array([1]), np.array([[np.nan, 0, 1, 1]]))
    bounds = BoxBounds.for_frame(100, 50)
    assert check_boxes(np.array([[-100.0, -50.0, 1.0, 1.0]]), "t", 1, bounds).shape == (1, 4)
    with pytest.raises(ActionError, match=r"outside the allowed range \[-100.0, -50.0, 0.0, 0.0\]"):
        check_boxes(np.array([[-101.0, 0.0, 1.0, 1.0]]), "t", 1, bounds)


# --- the action check as a property: the space and the check agree -----------------------------------------


@functools.lru_cache(maxsize=1)
def _space_env() -> TrackingEnv:
    return TrackingEnv(walking_dataset(), sequences=["walk"], with_frames=False)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_every_sampled_action_passes_the_check(seed):
    """What the action space samples (and so what check_env feeds) is what parse_action accepts, unchanged."""
    from mot_bench.data.actions import BoxBounds, parse_action

    space = _space_env().action_space
    space.seed(seed)
    action = space.sample()
    assert space.contains(action)
    parsed = parse_action(action, 1, BoxBounds.for_frame(160, 120), None)
    assert np.array_equal(parsed.ids, action["tracks"]["id"])
    assert np.array_equal(parsed.boxes, action["tracks"]["box"])
    assert parsed.revisions is None and parsed.labels is None


@settings(max_examples=300, deadline=None)
@given(boxes=arrays(np.float64, st.tuples(st.integers(1, 40), st.just(4)),  # both sides of actions.SMALL
                    elements=st.floats(-500, 500) | st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 320.0, -160.0])))
def test_box_check_accepts_exactly_the_boxes_inside_the_bounds(boxes):
    from mot_bench.data.actions import BoxBounds, check_boxes

    bounds = BoxBounds.for_frame(160, 120)
    inside = bool(np.isfinite(boxes).all() and (boxes[:, 2:] > 0).all()
                  and (boxes >= bounds.low).all() and (boxes <= bounds.high).all())
    try:
        out = check_boxes(boxes, "tracks", len(boxes), bounds)
    except ActionError as exc:
        assert not inside, exc
        assert "np.float64" not in str(exc)
    else:
        assert inside and np.array_equal(out, boxes)


def test_a_dataset_without_folds_plays_every_video_and_says_so(tmp_path):
    """The one split/fold rule (mot_bench.protocol.select) holds in the environment too: with gym.make's defaults
    (no split, no fold) a MOT folder plays every video and the environment says why; a split or a fold asked for
    there is refused, as by ``mot-bench run``."""
    import warnings

    from builders import mot_folder

    root = mot_folder(tmp_path / "mot")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make("mot_bench/TrackingNoFrames-v0", dataset=f"mot:{root}", detector="oracle")
    assert env.unwrapped.sequence_names == ["S1", "S2", "S3"]
    said = " ".join(str(w.message) for w in caught)
    assert "has no protocol folds" in said and "all 3 sequences are played" in said
    for asked in ({"split": "test"}, {"fold": 0}, {"fold": "all"}):
        with pytest.raises(ConfigError, match="has no protocol folds .*; leave --fold and --split out"):
            gym.make("mot_bench/TrackingNoFrames-v0", dataset=f"mot:{root}", detector="oracle", **asked)
