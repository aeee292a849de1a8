"""Protocol ``pdestre-v1`` splits: pinned memberships, ratios, invariants, errors."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mot_bench.data.formats import traits_of
from mot_bench.data.sequence import Dataset, GroundTruth, Sequence, SequenceInfo
from mot_bench.data.splits import (
    PROTOCOLS,
    fold_count,
    ood_split,
    reid_split,
    sequence_day,
    split_identities,
    split_names,
    tracking_counts,
    tracking_split,
)
from mot_bench.errors import ConfigError

DAYS = [f"2019-07-{d:02d}" for d in (10, 11, 12, 15, 16, 18)]
NAMES_75 = [f"v{i:02d}" for i in range(75)]


def _videos(names: list[str], kind: str = "pdestre", meta: dict | None = None) -> Dataset:
    seqs = {n: Sequence(SequenceInfo(n, 30.0, 64, 48, 10, kind)) for n in names}
    return Dataset(spec="test", kind=kind, sequences=seqs, meta=meta or {}, traits=traits_of(kind))


def reid_dataset(n_ids: int = 60, kind: str = "synthetic") -> Dataset:
    """Identity p is seen on 1 + p % 5 consecutive days, 5..15 GT rows a day; no frames at all."""
    per_seq: dict[tuple[str, str], list[tuple[int, int]]] = {}
    for p in range(n_ids):
        for i in range(1 + p % 5):
            day = DAYS[(p + i) % 6]
            per_seq.setdefault((f"{day}-{p % 2}", day), []).append((p + 1, 5 + (p * 7 + i * 3) % 11))
    seqs = {}
    for (name, day), items in sorted(per_seq.items()):
        frames = np.concatenate([np.arange(1, r + 1) for _, r in items])
        ids = np.concatenate([np.full(r, p) for p, r in items])
        gt = GroundTruth(frames=frames, ids=ids, boxes=np.tile([1.0, 2.0, 10.0, 20.0], (len(ids), 1)))
        seqs[name] = Sequence(SequenceInfo(name, 30.0, 640, 480, 20, kind), frames=None, gt=gt, meta={"day": day})
    return Dataset(spec="test", kind=kind, sequences=seqs, traits=traits_of(kind))


# -- tracking ----------------------------------------------------------------------------------------------------
def test_pinned_tracking_memberships() -> None:
    """Changing these means a new protocol version, never an edit of this test."""
    assert split_names(NAMES_75, 0).test == [
        "v08", "v19", "v22", "v29", "v32", "v34", "v35", "v38", "v48", "v51", "v53", "v54", "v60", "v69", "v70"]
    assert split_names(NAMES_75, 9).validation == [
        "v00", "v05", "v09", "v18", "v28", "v37", "v47", "v50", "v55", "v58", "v59", "v62", "v63", "v67", "v72"]
    names_30 = [f"13-11-2019-{i // 3 + 1}-{i % 3 + 1}" for i in range(30)]
    assert split_names(names_30, 3).test == [
        "13-11-2019-1-2", "13-11-2019-1-3", "13-11-2019-10-1", "13-11-2019-10-3", "13-11-2019-3-2", "13-11-2019-7-2"]


def test_permutation_follows_the_documented_algorithm() -> None:
    """Re-derive fold 0 from the docstring's recipe with raw PCG64 words only."""
    bits = np.random.PCG64(np.random.SeedSequence([PROTOCOLS["pdestre-v1"].seed, 1, 0]))
    order = sorted(NAMES_75)
    for i in range(len(order) - 1, 0, -1):
        while True:
            r = int(bits.random_raw())
            if r < 2**64 - 2**64 % (i + 1):
                break
        j = r % (i + 1)
        order[i], order[j] = order[j], order[i]
    split = split_names(NAMES_75, 0)
    assert split.learning == sorted(order[:45]) and split.validation == sorted(order[45:60])


@pytest.mark.parametrize("n, counts", [(75, (45, 15, 15)), (30, (18, 6, 6)), (10, (6, 2, 2)), (3, (1, 1, 1)),
                                       (4, (2, 1, 1)), (8, (4, 2, 2)), (13, (7, 3, 3))])
def test_tracking_counts(n: int, counts: tuple[int, int, int]) -> None:
    assert tracking_counts(n) == counts


def test_tracking_split_of_a_dataset_ignores_order() -> None:
    shuffled = NAMES_75[::-1]
    a = tracking_split(_videos(NAMES_75), 4)
    b = tracking_split(_videos(shuffled), 4)
    assert a == b and len(a.learning) == 45 and not a.official
    assert [tracking_split(_videos(NAMES_75), k).test for k in range(10)].count(a.test) == 1  # folds differ


def test_too_few_videos() -> None:
    with pytest.raises(ConfigError, match="at least 3 videos .* has 2"):
        tracking_split(_videos(["a", "b"]), 0)


def test_official_splits_win() -> None:
    official = {str(k): {"learning": ["a", "b", "gone"], "validation": ["c"], "test": ["d"]} for k in range(10)}
    ds = _videos(["a", "b", "c", "d"], meta={"official_splits": official})
    split = tracking_split(ds, 7)
    assert split.official and split.learning == ["a", "b"] and split.test == ["d"]  # missing videos drop out
    assert fold_count("tracking", dataset=_videos(["a", "b", "c"], meta={"official_splits": {0: official["0"]}})) == 1


def test_fold_errors() -> None:
    ds = _videos(NAMES_75)
    with pytest.raises(ConfigError, match=r"fold 10 is out of range .* valid folds are 0\.\.9"):
        tracking_split(ds, 10)
    with pytest.raises(ConfigError, match=r"valid folds are 0\.\.4"):
        reid_split(reid_dataset(), 5)
    with pytest.raises(ConfigError, match=r"valid folds are 0\.\.4"):
        ood_split(reid_dataset(), -1)
    with pytest.raises(ConfigError, match="unknown split task"):
        fold_count("detection")
    with pytest.raises(ConfigError, match="unknown split protocol 'v0'"):
        tracking_split(ds, 0, protocol="v0")
    assert (fold_count("tracking"), fold_count("reid"), fold_count("ood")) == (10, 5, 5)


@settings(max_examples=60, deadline=None)
@given(names=st.lists(st.text(min_size=1, max_size=12), min_size=3, max_size=90, unique=True),
       fold=st.integers(0, 9))
def test_tracking_folds_partition_the_videos(names: list[str], fold: int) -> None:
    split = split_names(names, fold)
    parts = split.learning + split.validation + split.test
    assert sorted(parts) == sorted(names) and len(set(parts)) == len(names)
    assert all(len(p) >= 1 for p in (split.learning, split.validation, split.test))
    assert len(split.validation) == len(split.test) == max(1, (2 * 20 * len(names) + 100) // 200)
    assert split == split_names(list(reversed(names)), fold)


# -- re-ID ---------------------------------------------------------------------------------------------------------
def test_pinned_reid_and_ood_memberships() -> None:
    ds = reid_dataset()
    split = reid_split(ds, 0)
    assert split.gallery[:5] == ((3, "2019-07-16"), (4, "2019-07-18"), (5, "2019-07-10"), (8, "2019-07-15"),
                                 (10, "2019-07-10"))
    assert split.query[:4] == ((2, "2019-07-11"), (3, "2019-07-12"), (4, "2019-07-15"), (4, "2019-07-16"))
    assert ood_split(ds, 4).ood_identities == (3, 7, 8, 11, 19, 21, 24, 27, 33, 34, 38, 39, 41, 46, 55, 56, 57, 58)
    assert split_identities(range(10), 0) == ([1, 3, 5, 6, 7, 8, 9], [0, 2, 4])


@pytest.mark.parametrize("fold", range(5))
def test_reid_fractions_of_rows_are_50_10_40(fold: int) -> None:
    split = reid_split(reid_dataset(), fold)
    rows = split.fractions("rows")
    assert rows["learning"] == pytest.approx(0.5, abs=0.02)
    assert rows["gallery"] == pytest.approx(0.1, abs=0.02)
    assert rows["query"] == pytest.approx(0.4, abs=0.02)
    tracklets = split.fractions("tracklets")
    assert tracklets["learning"] == pytest.approx(0.5, abs=0.05)


@pytest.mark.parametrize("fold", range(5))
def test_reid_invariants(fold: int) -> None:
    ds = reid_dataset()
    split = reid_split(ds, fold)
    units = split.learning + split.gallery + split.query
    assert len(units) == len(set(units)) == len(split.sizes)  # a partition of all tracklets
    learned = set(split.identities("learning"))
    assert set(split.identities("query")) <= learned  # mean-direction accuracy is computable
    assert set(split.identities("gallery")) <= set(split.identities("query"))
    by_id: dict[int, dict[str, set[str]]] = {}
    for name in ("learning", "gallery", "query"):
        for pid, day in split.part(name):
            by_id.setdefault(pid, {}).setdefault(name, set()).add(day)
    for pid, parts in by_id.items():
        q, g, l = parts.get("query", set()), parts.get("gallery", set()), parts.get("learning", set())
        assert not (q & g) and not (q & l)
        if len({d for p, d in split.sizes if p == pid}) == 1:
            assert parts.keys() == {"learning"}  # single-day identities only train
    assert len(split.identities("gallery")) > 10  # enough identities for rank metrics


def test_reid_split_is_independent_of_sequence_order() -> None:
    ds = reid_dataset()
    reordered = Dataset(spec="x", kind=ds.kind, sequences=dict(reversed(list(ds.sequences.items()))))
    assert reid_split(ds, 2) == reid_split(reordered, 2)


def test_reid_mask_matches_patch_metadata() -> None:
    split = reid_split(reid_dataset(), 1)
    (pid, day), other = split.query[0], split.learning[0]
    pids = np.array([pid, other[0], pid])
    days = np.array([day, other[1], "nowhere"])
    assert split.mask(pids, days, "query").tolist() == [True, False, False]
    assert split.part_of(*other) == "learning" and split.part_of(pid, "nowhere") is None


def test_day_falls_back_to_the_sequence_name() -> None:
    seq = Sequence(SequenceInfo("clip-7", 30.0, 10, 10, 1))
    assert sequence_day(seq) == "clip-7"
    seq.meta["day"] = "08-11-2019"
    assert sequence_day(seq) == "08-11-2019"


def test_reid_errors() -> None:
    with pytest.raises(ConfigError, match="'mot' ids are per sequence"):
        reid_split(reid_dataset(kind="mot"), 0)
    single = reid_dataset()
    for seq in single:
        seq.meta["day"] = "same-day"
    with pytest.raises(ConfigError, match="at least 2 days; .* none on 2 days"):
        reid_split(single, 0)
    forced = reid_dataset(kind="mot")
    forced.meta["identities_global"] = True
    assert len(reid_split(forced, 0).query) > 0


# -- OOD -------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("fold", range(5))
def test_ood_split(fold: int) -> None:
    ds = reid_dataset()
    split = ood_split(ds, fold)
    ids, ood = set(split.id_identities), set(split.ood_identities)
    assert not ids & ood and len(ids | ood) == 60 and len(ood) == 18
    for name in ("learning", "gallery", "query"):
        assert all(pid in ids for pid, _ in getattr(split, name))  # OOD never in training or ID test
    assert set(split.ood) == {u for u in split.sizes if u[0] in ood}  # every OOD tracklet is an OOD sample
    base = reid_split(ds, fold)
    assert set(split.learning) == {u for u in base.learning if u[0] in ids}
    assert len(split.query) > 0 and len(split.ood) > 0


@settings(max_examples=80, deadline=None)
@given(ids=st.sets(st.integers(-10, 10**6), min_size=2, max_size=300), fold=st.integers(0, 4))
def test_id_and_ood_identities_are_disjoint(ids: set[int], fold: int) -> None:
    id_ids, ood_ids = split_identities(ids, fold)
    assert not set(id_ids) & set(ood_ids) and set(id_ids) | set(ood_ids) == ids
    assert 1 <= len(ood_ids) <= len(ids) - 1
    assert abs(len(ood_ids) - 0.3 * len(ids)) <= 1
    assert (id_ids, ood_ids) == split_identities(sorted(ids, reverse=True), fold)


# -- the real synthetic loader ---------------------------------------------------------------------------------------
def _has_synthetic() -> bool:
    try:
        from mot_bench.data.synthetic import load_synthetic  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.skipif(not _has_synthetic(), reason="synthetic loader not available yet")
def test_synthetic_tiny_splits_and_patch_masks(tmp_path: Path) -> None:
    from mot_bench.data.patches import extract_patches
    from mot_bench.data.synthetic import load_synthetic

    ds = load_synthetic("tiny", cache_dir=tmp_path)
    split = tracking_split(ds, 0)
    assert sorted(split.learning + split.validation + split.test) == sorted(ds.names())
    reid = reid_split(ds, 0)
    assert set(reid.identities("query")) <= set(reid.identities("learning")) and reid.query
    max_days = max(len({d for p, d in reid.sizes if p == pid}) for pid, _ in reid.sizes)
    assert bool(reid.gallery) == (max_days >= 3)  # a gallery needs identities seen on >= 3 days
    patches = extract_patches(ds, every=15)
    masks = np.stack([reid.mask(patches.pids, patches.day, part) for part in ("learning", "gallery", "query")])
    assert np.all(masks.sum(axis=0) == 1)  # every cropped patch falls in exactly one part
    ood = ood_split(ds, 0)
    in_ood = ood.mask(patches.pids, patches.day, "ood")
    assert set(patches.pids[in_ood].tolist()) <= set(ood.ood_identities)
    assert not set(patches.pids[ood.mask(patches.pids, patches.day, "learning")].tolist()) & set(ood.ood_identities)


def test_fold_list_accepts_one_fold_lists_and_all():
    from mot_bench.errors import ConfigError
    from mot_bench.protocol import fold_list

    assert fold_list(None, 5, [3]) == [3] and fold_list(None, 5) == [0]
    assert fold_list("all", 4) == [0, 1, 2, 3] and fold_list("2", 5) == [2] and fold_list(4, 5) == [4]
    assert fold_list("3,0", 5) == [3, 0]  # the order given
    for bad, message in (("0,5", "out of range"), ("1,x", "fold numbers 0..4"), ("2,2", "twice"), ("", "fold numbers")):
        with pytest.raises(ConfigError, match=message):
            fold_list(bad, 5)


# -- one split / fold rule for every dataset kind (issue #17 item 4) ------------------------------------------------
def _mot_split(root: Path, names: tuple[str, ...] = ("A", "B", "C")) -> Path:
    for name in names:
        (root / name / "gt").mkdir(parents=True)
        (root / name / "seqinfo.ini").write_text(
            f"[Sequence]\nname={name}\nframeRate=10\nseqLength=3\nimWidth=100\nimHeight=80\n")
        (root / name / "gt" / "gt.txt").write_text("".join(f"{f},1,10,10,20,40,1,1,1\n" for f in (1, 2, 3)))
    return root


def test_select_is_one_rule_for_every_kind(tmp_path: Path) -> None:
    from mot_bench.data.mot import load_mot
    from mot_bench.protocol import select

    with_folds = _videos(NAMES_75)
    assert select(with_folds, None, None) == select(with_folds, "test", "0")
    assert select(with_folds, None, None).split == "test" and select(with_folds, None, "all").folds == list(range(10))
    assert select(with_folds, "all", "2").folds == [2] and select(with_folds, "all", None).note is None
    mot = load_mot(_mot_split(tmp_path / "mot"))
    plain = select(mot, None, None)
    assert (plain.split, plain.folds, plain.recorded_folds) == ("all", [None], None)
    assert "has no protocol folds" in plain.note and "all 3 sequences are played" in plain.note
    assert select(mot, "all", None) == plain
    # one rule for both options: any fold (all too) and any split but all are refused alike
    for fold in ("0", 0, "99", "0,1", "all"):
        with pytest.raises(ConfigError, match=f"--fold {fold}: .* has no protocol folds.*leave --fold and --split out"):
            select(mot, None, fold)
    for split in ("test", "validation", "learning"):
        with pytest.raises(ConfigError, match=f"--split {split}: .* has no protocol folds.*leave --fold and --split out"):
            select(mot, split, None)
    with pytest.raises(ConfigError, match="--fold all and --split test: "):
        select(mot, "test", "all")
    with pytest.raises(ConfigError, match="--split 'train'"):
        select(mot, "train", None)
    with pytest.raises(ConfigError, match="has no protocol folds"):
        tracking_split(mot, 0)  # today's main made up 10 folds for it
    official = Dataset(spec="x", kind="mot", sequences=mot.sequences,
                       meta={"official_splits": {0: {"learning": ["A"], "validation": ["B"], "test": ["C"]}}})
    assert select(official, None, None).folds == [0] and tracking_split(official, 0).test == ["C"]


def test_splits_command_agrees_with_run(tmp_path: Path, capsys) -> None:
    import json

    from mot_bench.cli import main

    root = _mot_split(tmp_path / "mot")
    assert main(["splits", "--dataset", f"mot:{root}"]) == 0
    out = capsys.readouterr().out
    assert "has no protocol folds" in out and "all (3): A, B, C" in out and "fold 0" not in out
    assert main(["splits", "--dataset", f"mot:{root}", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["has_folds"], data["folds"], data["sequences"]) == (False, [], ["A", "B", "C"])
    assert main(["splits", "--dataset", f"mot:{root}", "--fold", "0"]) == 2
    err = capsys.readouterr().err
    assert "--fold 0:" in err and "has no protocol folds" in err
    # run says the same, plays every sequence and records split 'all'
    code = main(["run", "--tracker", "iou", "--dataset", f"mot:{root}", "--detector", "oracle",
                 "-o", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code == 0 and "has no protocol folds" in captured.err and "all 3 sequences are played" in captured.err
    config = json.loads((tmp_path / "out" / "config.json").read_text())["run"]
    assert config["split"] == "all" and config["folds"] is None
    assert sorted(p.stem for p in (tmp_path / "out").glob("*.txt")) == ["A", "B", "C"]
    for asked in (["--fold", "0"], ["--fold", "all"], ["--split", "validation"]):  # refused alike, before any output
        assert main(["run", "--tracker", "iou", "--dataset", f"mot:{root}", *asked, "-o", str(tmp_path / "o2")]) == 2
        assert f"{' '.join(asked)}:" in capsys.readouterr().err and not (tmp_path / "o2").exists()
