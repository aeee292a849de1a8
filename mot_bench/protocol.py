"""Which sequences a command plays: protocol splits for P-DESTRE-style datasets, everything for the others.

P-DESTRE and the embedded synthetic benchmark follow the versioned ``pdestre-v1`` protocol (folds of
learning / validation / test videos). MOTChallenge, VisDrone and plain-video datasets carry no such
protocol here, so they are played whole (split ``all``) and reported without folds.
"""
from __future__ import annotations

from dataclasses import dataclass

from mot_bench.data.sequence import Dataset
from mot_bench.errors import ConfigError

DEFAULT_PROTOCOL = "pdestre-v1"
PROTOCOL_KINDS = ("synthetic", "pdestre")
SPLITS = ("learning", "validation", "test", "all")


@dataclass(frozen=True)
class Cell:
    """One unit of work: a sequence played in a fold (fold None for datasets without a protocol)."""

    fold: int | None
    sequence: str

    @property
    def key(self) -> str:
        return self.sequence if self.fold is None else f"fold{self.fold}/{self.sequence}"


def has_protocol(dataset: Dataset) -> bool:
    return dataset.kind in PROTOCOL_KINDS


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
    """The folds of a run: ``"all"``, an integer, or None (fold 0); ``[None]`` for datasets without a protocol."""
    if not has_protocol(dataset):
        if value not in (None, "all", 0, "0"):
            raise ConfigError(f"--fold {value}: dataset kind {dataset.kind!r} has no protocol folds; leave --fold out")
        return [None]
    from mot_bench.data.splits import fold_count

    return list(fold_list(value, fold_count(task)))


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
