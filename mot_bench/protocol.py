"""Which sequences a command plays: one rule for every dataset kind, applied by :func:`select`.

- A dataset **with protocol folds** (P-DESTRE, the embedded synthetic benchmark, or any dataset with official
  split files: :func:`mot_bench.data.splits.has_folds`) follows the versioned ``pdestre-v1`` protocol:
  ``--split learning|validation|test`` (default test) of ``--fold K`` (default 0; a list or ``all``), or
  ``--split all`` for every sequence of each fold. ``--fold`` outside the protocol's folds is refused.
- A dataset **without protocol folds** (MOTChallenge, VisDrone, plain video) plays every sequence once, split
  ``all``, and :func:`select` returns the line saying so (commands print it). Any ``--fold`` (``all`` too) and
  any ``--split`` but ``all`` are refused alike, in one line: there is no fold or split to pick.

``mot-bench splits`` lists exactly what this rule plays: the folds, or the line and the whole sequence list.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mot_bench.data.sequence import Dataset
from mot_bench.errors import ConfigError

DEFAULT_PROTOCOL = "pdestre-v1"
SPLITS = ("learning", "validation", "test", "all")


@dataclass(frozen=True)
class Cell:
    """One unit of work: a sequence played in a fold (fold None for datasets without a protocol)."""

    fold: int | None
    sequence: str

    @property
    def key(self) -> str:
        return self.sequence if self.fold is None else f"fold{self.fold}/{self.sequence}"

    @classmethod
    def from_key(cls, key: str) -> "Cell":
        """The cell of a :attr:`key` (``fold<K>/<seq>`` or ``<seq>``)."""
        head, sep, tail = key.partition("/")
        if sep and head.startswith("fold") and head[4:].isdigit():
            return cls(int(head[4:]), tail)
        return cls(None, key)


def has_protocol(dataset: Dataset) -> bool:
    """Whether ``dataset`` has protocol folds (the rule of :func:`mot_bench.data.splits.has_folds`)."""
    from mot_bench.data.splits import has_folds

    return has_folds(dataset)


@dataclass(frozen=True)
class Selection:
    """What a command plays: the effective split, the folds (``[None]`` without folds) and a line to print."""

    split: str
    folds: list[int | None]
    note: str | None = None  # said to the user (stderr) for a dataset without protocol folds

    @property
    def recorded_folds(self) -> list[int] | None:
        """The folds as a run's config.json records them (None without folds)."""
        return [f for f in self.folds if f is not None] or None


def select(dataset: Dataset, split: str | None, fold: str | int | None, task: str = "tracking",
           protocol: str = DEFAULT_PROTOCOL) -> Selection:
    """The one split / fold rule (module docstring): ``split`` None means the default (test with folds).

    Refuses a ``--fold`` on a dataset without folds, a fold outside the protocol's and an unknown split.
    """
    if split is not None and split not in SPLITS:
        raise ConfigError(f"--split {split!r}: expected one of {', '.join(SPLITS)}")
    if has_protocol(dataset):
        from mot_bench.data.splits import fold_count

        return Selection(split or "test", list(fold_list(fold, fold_count(task, protocol, dataset))))
    from mot_bench.data.splits import no_folds_line, no_folds_reason

    # one rule for both options: a fold or a split asked for on data that has none is refused alike (playing
    # every sequence instead would answer another question than the one asked); left out, every sequence is
    # played and the line says so
    asked = [f"--fold {fold}"] if fold is not None else []
    asked += [f"--split {split}"] if split not in (None, "all") else []
    if asked:
        raise ConfigError(f"{' and '.join(asked)}: {no_folds_reason(dataset)}; leave --fold and --split out "
                          f"(all {len(dataset)} sequence(s) are then played)")
    return Selection("all", [None], no_folds_line(dataset))


def fold_list(value: str | int | None, count: int, default: list[int] | None = None) -> list[int]:
    """``--fold`` as a list: ``"all"``, fold numbers in 0..count-1 (``"2"`` or ``"0,2"``), or None (``default``)."""
    if value is None:
        return list(default) if default is not None else [0]
    if value == "all":
        return list(range(count))
    folds: list[int] = []
    for part in str(value).split(","):
        try:
            fold = int(part)
        except (TypeError, ValueError):
            raise ConfigError(f"--fold must be fold numbers 0..{count - 1} (e.g. 2 or 0,2) or 'all', "
                              f"not {value!r}") from None
        if not 0 <= fold < count:
            raise ConfigError(f"--fold {fold} is out of range: valid folds are 0..{count - 1}")
        if fold in folds:
            raise ConfigError(f"--fold {value!r} names fold {fold} twice")
        folds.append(fold)
    return folds


def parse_folds(value: str | int | None, dataset: Dataset, task: str = "tracking") -> list[int | None]:
    """The folds of a run: ``"all"``, an integer, or None (fold 0); ``[None]`` for datasets without a protocol.

    Kept for callers of the folds alone; :func:`select` gives the split and the line to print too.
    """
    return select(dataset, None, value, task).folds


def select_sequences(dataset: Dataset, split: str, fold: int | None, protocol: str = DEFAULT_PROTOCOL) -> list[str]:
    """Names of the sequences of ``split`` in ``fold`` (protocol datasets) or all of them (others)."""
    if split not in SPLITS:
        raise ConfigError(f"--split {split!r}: expected one of {', '.join(SPLITS)}")
    if split == "all" or not has_protocol(dataset) or fold is None:
        if has_protocol(dataset) and split != "all" and fold is None:
            raise ConfigError(f"split {split!r} of a protocol dataset needs a fold")
        return dataset.names()
    from mot_bench.data.splits import tracking_split

    parts = tracking_split(dataset, fold, protocol=protocol)
    return list(getattr(parts, split))


def cells(dataset: Dataset, split: str, folds: list[int | None], protocol: str = DEFAULT_PROTOCOL) -> list[Cell]:
    """All (fold, sequence) cells of a run, in a fixed order.

    Sequence names become file names of the run's outputs, so a name that could leave the output folder (from a
    third-party loader: the bundled ones already refuse them) is refused here, once for every engine.
    """
    out = [Cell(fold, name) for fold in folds for name in select_sequences(dataset, split, fold, protocol)]
    for cell in out:
        check_file_name(cell.sequence, f"sequence name in {dataset.spec}")
    return out


def check_file_name(name: str, what: str) -> str:
    """``name`` unchanged if it is safe as one path component, else a ConfigError naming ``what``."""
    if not name or name in (".", "..") or any(c in name for c in "/\\\0"):
        raise ConfigError(f"{what} {name!r} cannot be a file name (empty, '.' or '..', or has a path separator)")
    return name


def draw_episode_seed(rng: np.random.Generator) -> int:
    """The detector's seed of an episode, drawn from the episode's generator: the tracking environment draws it
    from its ``np_random`` at reset, before the video (so one-video and named-video episodes of a reset seed see the
    same detector seed)."""
    return int(rng.integers(0, 2**31 - 1))


def episode_seed(run_seed: int) -> int:
    """The seed a detector gets in ``mot-bench run --seed run_seed``: :func:`draw_episode_seed` of Gymnasium's
    ``np_random(run_seed)``. ``mot-bench detect`` and the detection cache reset detectors with it too, so their det
    files replay to ``run``'s numbers."""
    return draw_episode_seed(np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(run_seed)))))
