"""The embedded synthetic benchmark: build, determinism, pixels vs boxes, visibility, identities, cache, OOD."""
from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from mot_bench.data.pdestre import read_pdestre_annotation
from mot_bench.data.sequence import FrameSource
from mot_bench.data.synthetic import config as C
from mot_bench.data.synthetic import dataset as synth_dataset
from mot_bench.data.synthetic import load_synthetic, variant_dir
from mot_bench.data.synthetic.annotate import annotate
from mot_bench.data.synthetic.build import read_manifest
from mot_bench.data.synthetic.model import SCENE_KEYS, SceneModel, load_scene
from mot_bench.data.synthetic.stats import dataset_statistics
from mot_bench.errors import ConfigError

NAME = re.compile(r"^(\d{2})-(\d{2})-(\d{4})-(\d+)-(\d+)$")


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("synthetic-cache")


@pytest.fixture(scope="module")
def tiny(cache: Path):
    return load_synthetic("tiny", cache_dir=cache)


def test_tiny_builds_in_pdestre_layout(tiny, cache: Path) -> None:
    root = variant_dir("tiny", 0, cache)
    assert tiny.kind == "synthetic" and tiny.spec == "synthetic:tiny" and tiny.root == str(root)
    assert len(tiny) == C.VARIANTS["tiny"].days * C.VARIANTS["tiny"].videos_per_day
    days = set()
    for seq in tiny:
        m = NAME.match(seq.name)
        assert m, seq.name
        days.add(seq.meta["day"])
        assert seq.meta["day"] == seq.name.rsplit("-", 2)[0]
        assert (root / "annotation" / f"{seq.name}.txt").is_file() and (root / "scene" / f"{seq.name}.npz").is_file()
        assert (seq.info.width, seq.info.height, seq.info.fps) == (320, 180, 30.0)
        assert seq.info.dataset == "synthetic" and len(seq.frames) == seq.info.length
        assert isinstance(seq.frames, FrameSource)
        assert seq.gt.frames.min() >= 1 and seq.gt.frames.max() <= seq.info.length
        # the annotations are exactly what the real P-DESTRE reader reads from the cache
        assert read_pdestre_annotation(root / "annotation" / f"{seq.name}.txt").equals(seq.gt)
    assert len(days) == C.VARIANTS["tiny"].days
    assert read_manifest(root)["generator_version"] == C.GENERATOR_VERSION


def test_frames_shape_dtype_and_range(tiny) -> None:
    seq = tiny[tiny.names()[0]]
    img = seq.frame(1)
    assert img.shape == (180, 320, 3) and img.dtype == np.uint8
    assert img.std() > 5  # not a blank image
    assert np.array_equal(seq.frame(seq.info.length), seq.frames[seq.info.length])
    with pytest.raises(IndexError):
        seq.frames[0]
    with pytest.raises(IndexError):
        seq.frames[seq.info.length + 1]


def test_people_per_frame_match_the_variant(tiny) -> None:
    counts = np.concatenate([np.bincount(s.gt.frames, minlength=s.info.length + 1)[1:] for s in tiny])
    lo, hi = C.VARIANTS["tiny"].people
    assert lo <= counts.mean() <= hi + 4  # GT also counts people only partly in view


def test_same_seed_same_data_other_seed_other_data(tiny, tmp_path: Path) -> None:
    again = load_synthetic("tiny", cache_dir=tmp_path, seed=0)
    assert again.names() == tiny.names()
    for name in tiny.names():
        a, b = tiny[name], again[name]
        assert Path(a.meta["annotation"]).read_bytes() == Path(b.meta["annotation"]).read_bytes()
        for k in (1, a.info.length // 2):
            assert np.array_equal(a.frames[k], b.frames[k])
    name = tiny.names()[0]
    assert np.array_equal(tiny[name].frames[3], tiny[name].frames[3])  # frame k is always the same pixels
    other = load_synthetic("tiny", cache_dir=tmp_path, seed=1)
    assert other.names() != tiny.names() or any(
        not other[n].gt.equals(tiny[n].gt) for n in tiny.names()
    )
    assert not np.array_equal(other[other.names()[0]].frames[1], tiny[name].frames[1])


def test_boxes_lie_in_frames_and_cover_drawn_pixels_tightly(tiny) -> None:
    checked = 0
    for seq in tiny:
        W, H = seq.info.width, seq.info.height
        b = seq.gt.boxes
        inter_w = np.clip(np.minimum(b[:, 0] + b[:, 2], W) - np.maximum(b[:, 0], 0), 0, None)
        inter_h = np.clip(np.minimum(b[:, 1] + b[:, 3], H) - np.maximum(b[:, 1], 0), 0, None)
        assert (inter_w * inter_h > 0).all()  # every row is at least partly inside the image
        inside_frac = inter_w * inter_h / (b[:, 2] * b[:, 3])
        assert np.median(inside_frac) > 0.9 and inside_frac.mean() > 0.6  # mostly inside
        for k in (5, seq.info.length // 2, seq.info.length - 3):
            with_people = seq.frames.render(k, noise=False).astype(np.int16)
            without = seq.frames.render(k, people=False, noise=False).astype(np.int16)
            drawn = np.abs(with_people - without).max(axis=2) > 12
            rows = seq.gt.rows(k)
            inside = np.zeros((H, W), bool)
            for r in rows:
                x, y, w, h = seq.gt.boxes[r].astype(int)
                inside[max(0, y - 2):y + h + 2, max(0, x - 2):x + w + 2] = True
            assert drawn.sum() > 0
            assert (drawn & ~inside).sum() <= 0.01 * drawn.sum()  # nothing drawn outside the boxes
            for r in rows:  # each fully visible box is touched by drawn pixels near all four edges
                x, y, w, h = seq.gt.boxes[r].astype(int)
                if seq.gt.visibility[r] < 0.999 or x < 2 or y < 2 or x + w > W - 2 or y + h > H - 2:
                    continue
                box = drawn[y - 1:y + h + 1, x - 1:x + w + 1]
                assert box[:3].any() and box[-3:].any() and box[:, :3].any() and box[:, -3:].any()
                checked += 1
    assert checked >= 10


def _two_people_scene(scene: dict[str, np.ndarray], gap: float, sideways: float = 0.0) -> dict[str, np.ndarray]:
    """One frame, no objects, two people: the second ``gap`` metres nearer the camera along its line of
    sight and ``sideways`` metres across it."""
    s = {k: np.asarray(v)[:1] if k.startswith("cam_") else v for k, v in scene.items()}
    model = SceneModel(s)
    cam = model.camera(0)
    centre = cam.ground_point(np.array([[cam.width / 2, cam.height * 0.55]]))[0]
    toward = cam.C[:2] - centre
    toward /= np.linalg.norm(toward)
    near = centre + gap * toward + sideways * np.array([-toward[1], toward[0]])
    states = np.array([[[centre[0], centre[1], 0.0, 0.0, 0.0]], [[near[0], near[1], 0.0, 0.0, 0.0]]], np.float32)
    s.update(agent_pids=np.array([1, 2]), agent_states=states, objects=np.zeros((0, 9)),
             agent_height=np.array([1.75, 1.75]), agent_build=np.array([1.0, 1.0]), agent_arm=np.array([0.3, 0.3]),
             agent_leg=np.array([0.4, 0.4]), agent_styles=np.array([[1, 0, 0, 0, 4]] * 2),
             agent_colours=np.full((2, 7, 3), 128.0))
    return s


def test_visibility_is_a_fraction_and_drops_when_people_overlap(tiny) -> None:
    for seq in tiny:
        v = seq.gt.visibility
        assert ((v >= 0) & (v <= 1)).all()
        low = v < C.MIN_EVAL_VISIBILITY
        assert np.array_equal(seq.gt.evaluated, ~low) and np.array_equal(seq.gt.distractor, low)
    scene = load_scene(tiny[tiny.names()[0]].meta["scene"])
    apart = annotate(SceneModel(_two_people_scene(scene, 0.0, sideways=1.5)), {})
    assert len(apart) == 2 and (apart.visibility == 1.0).all()
    close = annotate(SceneModel(_two_people_scene(scene, 0.35)), {})
    vis = dict(zip(close.ids.tolist(), close.visibility.tolist()))
    assert vis[2] == 1.0  # the person nearer the camera is fully visible
    assert vis[1] < 0.8  # the one behind is partly hidden


def test_visibility_lower_for_overlapping_rows(tiny) -> None:
    overlapping, alone = [], []
    for seq in tiny:
        gt = seq.gt
        for f in gt.frame_numbers():
            rows = gt.rows(f)
            b = gt.boxes[rows]
            x1, y1, x2, y2 = b[:, 0], b[:, 1], b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
            iw = np.clip(np.minimum(x2[:, None], x2[None]) - np.maximum(x1[:, None], x1[None]), 0, None)
            ih = np.clip(np.minimum(y2[:, None], y2[None]) - np.maximum(y1[:, None], y1[None]), 0, None)
            inter = iw * ih
            np.fill_diagonal(inter, 0)
            frac = inter.max(axis=1) / (b[:, 2] * b[:, 3])
            overlapping.extend(gt.visibility[rows][frac > 0.3].tolist())
            alone.extend(gt.visibility[rows][frac == 0].tolist())
    assert len(overlapping) > 20 and np.mean(overlapping) < np.mean(alone)


def test_identities_recur_across_days_in_other_clothes(tiny) -> None:
    manifest = read_manifest(Path(tiny.meta["cache_root"]))
    ids = tiny.identities()
    several = [m for m in ids.values() if len(m.days) >= 2]
    assert len(several) >= 3
    changed = 0
    for m in several:
        a, b = (m.attributes[f"clothing@{d}"] for d in m.days[:2])
        traits = manifest["identities"][str(m.identity)]["traits"]
        assert m.attributes["height_m"] == traits["height_m"]  # body traits persist
        changed += a["upper_rgb"] != b["upper_rgb"] or a["lower_rgb"] != b["lower_rgb"]
    assert changed >= len(several) / 2
    # look-alikes: different people, same clothing on every day both are filmed
    groups: dict[int, list[str]] = {}
    for pid, entry in manifest["identities"].items():
        if entry["traits"]["lookalike_group"] is not None:
            groups.setdefault(entry["traits"]["lookalike_group"], []).append(pid)
    assert groups
    for members in groups.values():
        first = manifest["identities"][members[0]]
        for other in members[1:]:
            o = manifest["identities"][other]
            for day in set(first["clothing"]) & set(o["clothing"]):
                assert first["clothing"][day]["upper_rgb"] == o["clothing"][day]["upper_rgb"]


def test_gt_attributes_come_from_the_identity_model(tiny) -> None:
    manifest = read_manifest(Path(tiny.meta["cache_root"]))
    seq = tiny[tiny.names()[-1]]
    day = seq.meta["day"]
    for i in range(0, len(seq.gt), 37):
        entry = manifest["identities"][str(seq.gt.ids[i])]
        assert seq.gt.attributes["gender"][i] == entry["traits"]["gender"]
        assert seq.gt.attributes["hairstyle"][i] == entry["traits"]["hairstyle"]
        assert seq.gt.attributes["upper_body"][i] == entry["clothing"][day]["upper"]
        assert seq.gt.attributes["attr_11"][i] == -1


def test_cache_is_reused_and_rebuilt_on_version_change(tiny, cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    root = variant_dir("tiny", 0, cache)
    stamp = (root / "manifest.json").stat().st_mtime_ns

    def no_build(*args, **kwargs):
        raise AssertionError("the cache should have been reused")

    monkeypatch.setattr(synth_dataset, "build_variant", no_build)
    again = load_synthetic("tiny", cache_dir=cache)
    assert (root / "manifest.json").stat().st_mtime_ns == stamp and again.names() == tiny.names()
    monkeypatch.undo()
    monkeypatch.setattr(C, "GENERATOR_VERSION", C.GENERATOR_VERSION + 100)
    newer = load_synthetic("tiny", cache_dir=cache)
    new_root = variant_dir("tiny", 0, cache)
    assert new_root != root and newer.meta["cache_root"] == str(new_root)
    assert read_manifest(new_root)["generator_version"] == C.GENERATOR_VERSION
    assert (root / "manifest.json").stat().st_mtime_ns == stamp  # the old cache is left alone


def test_interrupted_build_leaves_no_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = synth_dataset.build_variant

    def crash(cfg, seed, out):
        real(cfg, seed, out)
        raise KeyboardInterrupt

    monkeypatch.setattr(synth_dataset, "build_variant", crash)
    with pytest.raises(KeyboardInterrupt):
        load_synthetic("tiny", cache_dir=tmp_path)
    assert not variant_dir("tiny", 0, tmp_path).exists()
    assert list((tmp_path / "synthetic").iterdir()) == []


def test_cache_dir_comes_from_the_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MOT_BENCH_CACHE", str(tmp_path / "env-cache"))
    assert variant_dir("tiny", 3).parent == tmp_path / "env-cache" / "synthetic"
    with pytest.raises(ConfigError, match="unknown synthetic variant"):
        load_synthetic("huge")


def test_ood_patch_set_is_cuhk03_style(tiny) -> None:
    root = Path(tiny.meta["ood_patch_root"])
    assert root.name == "ood_cuhk03"
    pids = {}
    for part in ("bounding_box_train", "bounding_box_test", "query"):
        files = sorted((root / "detected" / part).glob("*.png"))
        assert files, part
        for path in files:
            m = re.match(r"([-\d]+)_c(\d)", path.name)
            assert m and re.fullmatch(r"\d{4}_c[12]_\d+\.png", path.name)
            pids.setdefault(part, set()).add((int(m.group(1)), int(m.group(2))))
        img = cv2.imread(str(files[0]), cv2.IMREAD_UNCHANGED)
        assert img.shape == (64, 48, 3) and img.dtype == np.uint8
    train = {p for p, _ in pids["bounding_box_train"]}
    test = {p for p, _ in pids["bounding_box_test"]} | {p for p, _ in pids["query"]}
    assert not train & test
    for pid, cam in pids["query"]:  # every query has a match from the other camera in the gallery
        assert (pid, 3 - cam) in pids["bounding_box_test"] or (pid, 3 - cam) in pids["query"]
    from mot_bench.data.patches import load_cuhk03_np

    sets = load_cuhk03_np(root)
    assert sets["query"].patches.shape[1:] == (64, 48, 3)


def test_scene_files_hold_every_key(tiny) -> None:
    scene = load_scene(tiny[tiny.names()[0]].meta["scene"])
    assert set(SCENE_KEYS) <= set(scene)


def test_statistics_of_tiny(tiny) -> None:
    st = dataset_statistics(tiny)
    assert st["sequences"] == 6 and st["rows"] == sum(len(s.gt) for s in tiny)
    assert 0 <= st["visibility_below_0.5"] <= 1 and st["camera_motion_px_per_frame"] > 0
    assert st["identities_on_several_days"] > 0
    json.dumps(st)
