"""Versioned evaluation splits (protocol ``pdestre-v1``): tracking folds, long-term re-ID folds, OOD folds.

Splits are data, not code behaviour: each is generated from a fixed seed per protocol version and from the
*sorted* video / identity names, so it never depends on dict order, ``hash()``, or a library's sampling
routines. Changing any rule below means a new protocol version; ``tests/data/test_splits.py`` pins exact
memberships so an accidental change fails.

Random source (all tasks): a permutation of ``n`` items is a Fisher-Yates shuffle (``i = n-1 .. 1``, swap
``i`` with ``j`` uniform in ``[0, i]``) driven by raw 64-bit words of ``numpy.random.PCG64(SeedSequence(
[protocol seed, task code, fold]))``; ``j`` comes from rejection sampling (draw ``r``; reject
``r >= 2**64 - 2**64 % (i+1)``; ``j = r % (i+1)``). Only the PCG64 / SeedSequence bit streams are relied on,
which NumPy keeps stable (``Generator`` methods such as ``permutation`` are not guaranteed to be).
Counts use exact round-half-up of ``percent * n / 100``.

Which datasets have folds (one rule for every dataset kind; ``mot-bench run`` and ``mot-bench splits`` both
apply it through :func:`has_folds`): P-DESTRE and the embedded synthetic benchmark (kinds ``pdestre``,
``synthetic``), and any dataset carrying official split files. Every other dataset (MOTChallenge, VisDrone,
plain video) has no protocol folds: it is played whole (split ``all``), and asking it for a fold is an error.

Tracking / detection (10 folds): each fold independently permutes the sorted video names; the first
``n_learn`` go to learning, the next ``n_val`` to validation, the rest to test, with ``n_val = n_test =
round_half_up(0.2 n)`` (at least 1) and ``n_learn = n - n_val - n_test`` (75 videos: 45/15/15; 30: 18/6/6;
10: 6/2/2; 3: 1/1/1). Fewer than 3 videos is an error. Official split files (``Dataset.meta[
"official_splits"]``) win when present (videos missing from the dataset, e.g. skipped corrupt ones, drop out).

Long-term re-ID (5 folds). The unit is the (identity, day) *tracklet*: every evaluated GT row of one
identity on one day (day = sequence ``meta["day"]``, else the sequence name). Target fractions are
50 % learning / 10 % gallery / 40 % query of evaluated GT rows (= of patches when every row is
cropped; per-identity caps in patch extraction shift them a little). Per fold:
1. identities (sorted ids) are permuted; each identity's sorted days are permuted;
2. in that order, an identity seen on one day goes to learning (it cannot be queried across days);
   an identity seen on >= 2 days gets its first day in learning (so every query identity has training data,
   as mean-direction accuracy needs) and its second in query; a third day goes to gallery while the gallery
   is under its target, otherwise it joins the pool; further days join the pool;
3. pool tracklets, in the order they joined (all belong to identities that already have a learning and a
   query tracklet), each go to learning, gallery or query, whichever is furthest below its target in rows
   (ties: learning, gallery, query).
So query and gallery of an identity are always different days, and query days differ from its learning days.
The fractions are met where the data allows (many single-day identities push learning above 50 %).

OOD, one-dataset (5 folds, inside re-ID fold ``k``): the sorted identities of the fold are permuted and the first
``round_half_up(0.3 n)`` (at least 1, at most n - 1) are OOD. OOD identities' tracklets are removed from
learning, gallery and query; all of them are OOD test samples. ID/OOD identity sets are disjoint.

Identities are compared across sequences only for datasets whose ids are global (P-DESTRE, synthetic, or
``Dataset.meta["identities_global"] = True``); MOTChallenge / VisDrone ids are per sequence, so a re-ID split
of them is an error. Nothing here decodes a frame.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence as Seq

import numpy as np

from mot_bench.data.sequence import Dataset, Sequence
from mot_bench.data.formats import dataset_traits
from mot_bench.errors import ConfigError

TASKS = ("tracking", "reid", "ood")
_TASK_CODES = {"tracking": 1, "reid": 2, "ood": 3}
REID_PARTS = ("learning", "gallery", "query")
Unit = tuple[int, str]  # (identity, day)


@dataclass(frozen=True)
class SplitProtocol:
    """One frozen version of the split rules (see the module docstring)."""

    name: str
    seed: int
    tracking_folds: int = 10
    tracking_percent: tuple[int, int, int] = (60, 20, 20)  # learning / validation / test
    reid_folds: int = 5
    reid_percent: tuple[int, int, int] = (50, 10, 40)  # learning / gallery / query, of GT rows
    ood_percent: int = 30  # identities held out as OOD inside each re-ID fold


PROTOCOLS: dict[str, SplitProtocol] = {"pdestre-v1": SplitProtocol(name="pdestre-v1", seed=20191108)}
DEFAULT_PROTOCOL = "pdestre-v1"


# -- deterministic randomness -------------------------------------------------------------------------------
class _Stream:
    """Uniform integers from the raw PCG64 bit stream (stable across NumPy versions)."""

    def __init__(self, words: Seq[int]) -> None:
        self._bits = np.random.PCG64(np.random.SeedSequence([int(w) for w in words]))

    def below(self, bound: int) -> int:
        limit = 2**64 - (2**64 % bound)
        while True:
            r = int(self._bits.random_raw())
            if r < limit:
                return r % bound

    def permutation(self, n: int) -> list[int]:
        order = list(range(n))
        for i in range(n - 1, 0, -1):
            j = self.below(i + 1)
            order[i], order[j] = order[j], order[i]
        return order

    def shuffled(self, items: Seq[Any]) -> list[Any]:
        return [items[i] for i in self.permutation(len(items))]


def _round_half_up(percent: int, n: int) -> int:
    return (2 * percent * n + 100) // 200


def get_protocol(protocol: str) -> SplitProtocol:
    try:
        return PROTOCOLS[protocol]
    except KeyError:
        raise ConfigError(f"unknown split protocol {protocol!r}; known: {', '.join(sorted(PROTOCOLS))}") from None


def fold_count(task: str, protocol: str = DEFAULT_PROTOCOL, dataset: Dataset | None = None) -> int:
    """Number of folds of ``task`` ('tracking', 'reid', 'ood'); official tracking splits of ``dataset`` count."""
    proto = get_protocol(protocol)
    if task == "tracking":
        official = _official(dataset)
        return len(official) if official else proto.tracking_folds
    if task in ("reid", "ood"):
        return proto.reid_folds
    raise ConfigError(f"unknown split task {task!r}; valid tasks: {', '.join(TASKS)}")


def _check_fold(task: str, fold: int, protocol: str, dataset: Dataset | None) -> SplitProtocol:
    proto = get_protocol(protocol)
    n = fold_count(task, protocol, dataset)
    if isinstance(fold, bool) or not isinstance(fold, (int, np.integer)) or not 0 <= int(fold) < n:
        raise ConfigError(f"fold {fold!r} is out of range for task {task!r} of {protocol}: valid folds are 0..{n - 1}")
    return proto


# -- tracking -------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrackingSplit:
    """Video names of one tracking/detection fold, each list sorted."""

    learning: list[str]
    validation: list[str]
    test: list[str]
    fold: int = 0
    protocol: str = DEFAULT_PROTOCOL
    official: bool = False

    def as_dict(self) -> dict[str, Any]:
        return {"fold": self.fold, "protocol": self.protocol, "official": self.official,
                "learning": list(self.learning), "validation": list(self.validation), "test": list(self.test)}


def _official(dataset: Dataset | None) -> dict[int, Mapping[str, Any]]:
    if dataset is None:
        return {}
    raw = dataset.meta.get("official_splits") or {}
    out: dict[int, Mapping[str, Any]] = {}
    for key, value in raw.items():
        try:
            out[int(key)] = value
        except (TypeError, ValueError):
            raise ConfigError(f"official split key {key!r} is not a fold number") from None
    if out and sorted(out) != list(range(len(out))):
        raise ConfigError(f"official split folds {sorted(out)} are not numbered 0..{len(out) - 1}")
    return out


def tracking_counts(n: int, protocol: str = DEFAULT_PROTOCOL) -> tuple[int, int, int]:
    """(learning, validation, test) video counts for ``n`` videos."""
    proto = get_protocol(protocol)
    if n < 3:
        raise ConfigError(f"a tracking split needs at least 3 videos (one per part), the dataset has {n}")
    _, val_pct, test_pct = proto.tracking_percent
    n_val = max(1, _round_half_up(val_pct, n))
    n_test = max(1, _round_half_up(test_pct, n))
    return n - n_val - n_test, n_val, n_test


def split_names(names: Iterable[str], fold: int, protocol: str = DEFAULT_PROTOCOL) -> TrackingSplit:
    """The generated (non-official) tracking split of a list of video names."""
    _check_fold("tracking", fold, protocol, None)
    proto = get_protocol(protocol)
    ordered = sorted(set(names))
    n_learn, n_val, _ = tracking_counts(len(ordered), protocol)
    perm = _Stream([proto.seed, _TASK_CODES["tracking"], int(fold)]).shuffled(ordered)
    return TrackingSplit(
        learning=sorted(perm[:n_learn]),
        validation=sorted(perm[n_learn : n_learn + n_val]),
        test=sorted(perm[n_learn + n_val :]),
        fold=int(fold),
        protocol=protocol,
    )


def has_folds(dataset: Dataset) -> bool:
    """Whether ``dataset`` has protocol folds (its format's traits say so, or official split files do)."""
    return dataset_traits(dataset).protocol_folds or bool(dataset.meta.get("official_splits"))


def no_folds_reason(dataset: Dataset) -> str:
    """Why ``dataset`` has no folds, for messages: ``<spec> (<kind>) has no protocol folds (...)``."""
    from mot_bench.data.formats import kinds_with

    return (f"{dataset.spec} ({dataset.kind}) has no protocol folds (only {' and '.join(kinds_with('protocol_folds'))} "
            "datasets or datasets with official split files have them)")


def no_folds_line(dataset: Dataset) -> str:
    """The line ``run`` and ``splits`` print for a dataset without protocol folds."""
    n = len(dataset)
    played = f"all {n} sequences are played" if n != 1 else "its 1 sequence is played"
    return f"{no_folds_reason(dataset)}: {played} (split 'all')"


def tracking_split(dataset: Dataset, fold: int, protocol: str = DEFAULT_PROTOCOL) -> TrackingSplit:
    """Learning / validation / test videos of tracking fold ``fold`` (official split files win).

    A dataset without protocol folds (:func:`has_folds`) is refused: ``run`` plays all of its sequences.
    """
    if not has_folds(dataset):
        raise ConfigError(f"tracking fold {fold}: {no_folds_reason(dataset)}")
    _check_fold("tracking", fold, protocol, dataset)
    official = _official(dataset)
    if official:
        present = set(dataset.names())
        parts = {}
        for part in ("learning", "validation", "test"):
            names = official[int(fold)].get(part)
            if names is None:
                raise ConfigError(f"official split of fold {fold} has no {part!r} list")
            parts[part] = sorted(n for n in names if n in present)
        return TrackingSplit(**parts, fold=int(fold), protocol=protocol, official=True)
    return split_names(dataset.names(), fold, protocol)


# -- re-identification ----------------------------------------------------------------------------------------
def sequence_day(sequence: Sequence) -> str:
    """The acquisition day of a sequence (``meta["day"]``), else its name: one day per video."""
    day = sequence.meta.get("day")
    return str(day) if day else sequence.name


def identities_are_global(dataset: Dataset) -> bool:
    """Whether the same id in two sequences is the same person (P-DESTRE, synthetic) or not (MOT, VisDrone)."""
    flag = dataset.meta.get("identities_global")
    if flag is not None:
        return bool(flag)
    return dataset_traits(dataset).identities_global


def has_identity_gallery(dataset: Dataset) -> bool:
    """Whether a tracker's gallery identities can be compared with the dataset's people: only where ids name
    people across sequences (:func:`identities_are_global`). A MOT or VisDrone folder numbers its tracks per
    sequence, and open-world scores on it would compare unrelated numbers (a synthetic-trained vMF printed ReID-Acc
    0.0 on MOT15)."""
    return identities_are_global(dataset)


def tracklet_sizes(dataset: Dataset) -> dict[Unit, int]:
    """Evaluated GT rows per (identity, day), identities >= 0; reads annotations only."""
    sizes: dict[Unit, int] = defaultdict(int)
    for seq in dataset:
        if seq.gt is None or len(seq.gt) == 0:
            continue
        day = sequence_day(seq)
        ids = seq.gt.ids[seq.gt.evaluated]
        ids = ids[ids >= 0]
        uniq, counts = np.unique(ids, return_counts=True)
        for pid, count in zip(uniq.tolist(), counts.tolist()):
            sizes[(int(pid), day)] += int(count)
    return dict(sizes)


@dataclass(frozen=True)
class ReidSplit:
    """(identity, day) tracklets of one long-term re-ID fold, with their GT row counts."""

    learning: tuple[Unit, ...]
    gallery: tuple[Unit, ...]
    query: tuple[Unit, ...]
    sizes: Mapping[Unit, int] = field(default_factory=dict, repr=False)
    fold: int = 0
    protocol: str = DEFAULT_PROTOCOL

    def part(self, name: str) -> tuple[Unit, ...]:
        if name not in REID_PARTS:
            raise ConfigError(f"unknown re-ID part {name!r}; valid: {', '.join(REID_PARTS)}")
        return getattr(self, name)

    def part_of(self, identity: int, day: str) -> str | None:
        """Which part the tracklet (identity, day) belongs to (None: not in this split)."""
        key = (int(identity), str(day))
        for name in REID_PARTS:
            if key in set(self.part(name)):
                return name
        return None

    def mask(self, pids: np.ndarray, days: np.ndarray, name: str) -> np.ndarray:
        """Boolean mask of the samples (e.g. a PatchSet's ``pids``, ``day``) that fall in part ``name``."""
        wanted = set(self.part(name))
        return np.array([(int(p), str(d)) in wanted for p, d in zip(pids, days)], dtype=bool)

    def identities(self, name: str) -> list[int]:
        return sorted({pid for pid, _ in self.part(name)})

    def fractions(self, by: str = "rows") -> dict[str, float]:
        """Share of each part in GT rows (``by="rows"``) or in tracklets (``by="tracklets"``)."""
        if by not in ("rows", "tracklets"):
            raise ValueError("by must be 'rows' or 'tracklets'")
        weight = (lambda u: self.sizes.get(u, 0)) if by == "rows" else (lambda u: 1)
        totals = {name: sum(weight(u) for u in self.part(name)) for name in REID_PARTS}
        grand = sum(totals.values()) or 1
        return {name: totals[name] / grand for name in REID_PARTS}

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"fold": self.fold, "protocol": self.protocol}
        for name in REID_PARTS:
            out[name] = [{"identity": p, "day": d, "rows": self.sizes.get((p, d), 0)} for p, d in self.part(name)]
        out["fractions_rows"] = self.fractions("rows")
        out["fractions_tracklets"] = self.fractions("tracklets")
        return out


def _identity_days(dataset: Dataset, task: str) -> tuple[dict[int, list[str]], dict[Unit, int]]:
    if not identities_are_global(dataset):
        raise ConfigError(
            f"a {task} split needs identities shared across videos; {dataset.kind!r} ids are per sequence "
            "(use a P-DESTRE or synthetic dataset)"
        )
    sizes = tracklet_sizes(dataset)
    days: dict[int, list[str]] = defaultdict(list)
    for pid, day in sizes:
        days[pid].append(day)
    if not any(len(d) >= 2 for d in days.values()):
        raise ConfigError(
            f"a long-term {task} split needs identities seen on at least 2 days; dataset {dataset.spec!r} has "
            f"{len(days)} identities, none on 2 days"
        )
    return {pid: sorted(d) for pid, d in days.items()}, sizes


def reid_split(dataset: Dataset, fold: int, protocol: str = DEFAULT_PROTOCOL) -> ReidSplit:
    """Learning / gallery / query tracklets of long-term re-ID fold ``fold`` (rules in the module docstring)."""
    proto = _check_fold("reid", fold, protocol, dataset)
    days, sizes = _identity_days(dataset, "re-ID")
    stream = _Stream([proto.seed, _TASK_CODES["reid"], int(fold)])
    total = sum(sizes.values())
    target = {name: pct * total / 100.0 for name, pct in zip(REID_PARTS, proto.reid_percent)}
    parts: dict[str, list[Unit]] = {name: [] for name in REID_PARTS}
    rows = {name: 0 for name in REID_PARTS}

    def put(name: str, unit: Unit) -> None:
        parts[name].append(unit)
        rows[name] += sizes[unit]

    pool: list[Unit] = []
    for pid in stream.shuffled(sorted(days)):
        order = [(pid, d) for d in stream.shuffled(days[pid])]
        put("learning", order[0])
        if len(order) == 1:
            continue
        put("query", order[1])
        rest = order[2:]
        if rest and rows["gallery"] < target["gallery"]:
            put("gallery", rest.pop(0))
        pool.extend(rest)
    for unit in pool:
        best = max(REID_PARTS, key=lambda name: (target[name] - rows[name], -REID_PARTS.index(name)))
        put(best, unit)
    return ReidSplit(
        learning=tuple(sorted(parts["learning"])),
        gallery=tuple(sorted(parts["gallery"])),
        query=tuple(sorted(parts["query"])),
        sizes=sizes,
        fold=int(fold),
        protocol=protocol,
    )


# -- OOD, one-dataset setting ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class OodSplit:
    """Re-ID fold ``fold`` with 30 % of its identities held out as out-of-distribution."""

    id_identities: tuple[int, ...]
    ood_identities: tuple[int, ...]
    learning: tuple[Unit, ...]  # in-distribution only
    gallery: tuple[Unit, ...]  # in-distribution only
    query: tuple[Unit, ...]  # in-distribution test samples
    ood: tuple[Unit, ...]  # every tracklet of an OOD identity: OOD test samples
    sizes: Mapping[Unit, int] = field(default_factory=dict, repr=False)
    fold: int = 0
    protocol: str = DEFAULT_PROTOCOL

    def mask(self, pids: np.ndarray, days: np.ndarray, name: str) -> np.ndarray:
        if name not in ("learning", "gallery", "query", "ood"):
            raise ConfigError(f"unknown OOD part {name!r}; valid: learning, gallery, query, ood")
        wanted = set(getattr(self, name))
        return np.array([(int(p), str(d)) in wanted for p, d in zip(pids, days)], dtype=bool)

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"fold": self.fold, "protocol": self.protocol,
                               "id_identities": list(self.id_identities), "ood_identities": list(self.ood_identities)}
        for name in ("learning", "gallery", "query", "ood"):
            out[name] = [{"identity": p, "day": d, "rows": self.sizes.get((p, d), 0)} for p, d in getattr(self, name)]
        return out


def ood_counts(n_identities: int, protocol: str = DEFAULT_PROTOCOL) -> int:
    """How many of ``n_identities`` are OOD."""
    if n_identities < 2:
        raise ConfigError(f"an OOD split needs at least 2 identities, the dataset has {n_identities}")
    pct = get_protocol(protocol).ood_percent
    return min(n_identities - 1, max(1, _round_half_up(pct, n_identities)))


def split_identities(identities: Iterable[int], fold: int, protocol: str = DEFAULT_PROTOCOL) -> tuple[list[int], list[int]]:
    """(in-distribution, OOD) identities of OOD fold ``fold``, each sorted."""
    proto = _check_fold("ood", fold, protocol, None)
    ordered = sorted({int(i) for i in identities})
    n_ood = ood_counts(len(ordered), protocol)
    perm = _Stream([proto.seed, _TASK_CODES["ood"], int(fold)]).shuffled(ordered)
    return sorted(perm[n_ood:]), sorted(perm[:n_ood])


def ood_split(dataset: Dataset, fold: int, protocol: str = DEFAULT_PROTOCOL) -> OodSplit:
    """In-distribution re-ID parts and OOD test tracklets of fold ``fold`` (one-dataset setting)."""
    base = reid_split(dataset, fold, protocol)
    id_ids, ood_ids = split_identities({pid for pid, _ in base.sizes}, fold, protocol)
    ood_set = set(ood_ids)

    def keep(units: tuple[Unit, ...]) -> tuple[Unit, ...]:
        return tuple(u for u in units if u[0] not in ood_set)

    return OodSplit(
        id_identities=tuple(id_ids),
        ood_identities=tuple(ood_ids),
        learning=keep(base.learning),
        gallery=keep(base.gallery),
        query=keep(base.query),
        ood=tuple(sorted(u for u in base.sizes if u[0] in ood_set)),
        sizes=base.sizes,
        fold=int(fold),
        protocol=protocol,
    )
