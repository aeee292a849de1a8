"""The interface every tracking-metric family implements (CLEAR + identity, HOTA, open-world).

Shaped like ``torchmetrics.Metric``: a stateful accumulator is fed (``update``) and read (``counts``, then
``summarize``), and the state is additive, so sequences combine by adding their counts (torchmetrics' ``sum``
reduction) and re-deriving the ratios — never by averaging ratios. A family declares:

- ``name`` and ``counts_key``: where its raw counts live in a result's ``"counts"`` (``None``: at the top level,
  CLEAR's layout since metrics version 1; HOTA's under ``"hota"``, open-world's under ``"openworld"``);
- ``keys``: its published values (:class:`MetricKey`: ratio or count, whether it is in the fixed key set, and
  where it is displayed) — every key list and display list of the project is derived from these
  (:mod:`mot_bench.metrics.families`);
- ``zero`` / ``add``: the additive counts (``combine`` folds them over sequences, in order);
- ``summarize``: the published values from counts (the only place its formulas live);
- ``accumulator()``: a fresh stateful accumulator (``update``, ``counts``, ``reset``). ``per_frame`` families are
  fed every preprocessed frame (:class:`~mot_bench.metrics.preprocess.PreparedFrame`) by
  :class:`~mot_bench.metrics.scorer.SequenceScorer`; the others take what they need in their own ``update``
  (as torchmetrics' metrics each have their own ``update`` signature);
- ``required``: whether every scored result has this family (CLEAR and HOTA), or only results of trackers that
  report what it needs (open-world: identities); a combination then pools the results that have it.

A new metric family is one module defining such an object plus its name in
:data:`mot_bench.metrics.families.FAMILIES`.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Iterable, Literal, Mapping, Protocol

Counts = dict[str, Any]

#: the displays that show a subset of the metrics, each in its own order: ``run`` (the table of ``mot-bench run``),
#: ``leaderboard`` (the committed board's tracking columns), ``eval`` (the table of ``mot-bench eval``), ``report``
#: / ``report_folds`` / ``report_bars`` (``mot-bench report``'s summary table, per-fold table and bar chart)
DISPLAYS = ("run", "leaderboard", "eval", "report", "report_folds", "report_bars")


@dataclass(frozen=True)
class MetricKey:
    """One published value of a family.

    ``kind``: ``"ratio"`` (a float, shown in percent; MOTA may be negative) or ``"count"`` (an int). ``published``:
    part of the fixed key set every result has (``METRIC_KEYS``) rather than a detail. ``show``: display name ->
    position in it (displays order their columns by position; see :data:`DISPLAYS`). ``heading``: a shorter
    column heading where a display has one. ``optional``: the value can be undefined (None, null in JSON).
    ``better``: ``"higher"`` or ``"lower"`` (what a report marks as best), None where neither is (GT, PT).
    ``undefined``: when the value is undefined (shown as ``-``), the reason tables print beneath themselves.
    """

    name: str
    kind: Literal["ratio", "count"]
    published: bool = True
    show: Mapping[str, float] = field(default_factory=dict)
    heading: str | None = None
    optional: bool = False
    better: Literal["higher", "lower"] | None = "higher"
    undefined: str | None = None

    def __post_init__(self) -> None:
        unknown = set(self.show) - set(DISPLAYS)
        if unknown:
            raise ValueError(f"metric {self.name}: unknown display(s) {sorted(unknown)} (known: {', '.join(DISPLAYS)})")

    @property
    def is_count(self) -> bool:
        return self.kind == "count"


class Accumulator(Protocol):
    """The stateful side of a family: fed with ``update`` (family-specific arguments), read with ``counts``."""

    def update(self, *args: Any, **kwargs: Any) -> Any: ...

    def counts(self) -> Counts: ...

    def reset(self) -> None: ...


class MetricFamily(ABC):
    """A family of metrics computed from additive counts (see the module docstring)."""

    name: str
    counts_key: str | None
    keys: tuple[MetricKey, ...]
    required: bool = True
    per_frame: bool = True

    @abstractmethod
    def accumulator(self) -> Accumulator:
        """A fresh accumulator of one sequence's counts."""

    @abstractmethod
    def zero(self) -> Counts:
        """The counts of nothing (the start of a sum)."""

    @abstractmethod
    def add(self, a: Mapping[str, Any], b: Mapping[str, Any]) -> Counts:
        """The counts of two disjoint sets of sequences together."""

    @abstractmethod
    def summarize(self, counts: Mapping[str, Any]) -> dict[str, Any]:
        """This family's published values (``keys``, in order) from its counts."""

    def combine(self, many: Iterable[Mapping[str, Any]]) -> Counts:
        """The sum of several sequences' counts, added in the given order (float sums depend on it)."""
        total = self.zero()
        for counts in many:
            total = self.add(total, counts)
        return total

    def part(self, counts: Mapping[str, Any]) -> Mapping[str, Any] | None:
        """This family's counts within a result's ``counts`` (None when the result has none)."""
        if self.counts_key is None:
            return counts
        return counts.get(self.counts_key)

    def key_names(self, published: bool | None = None) -> tuple[str, ...]:
        return tuple(k.name for k in self.keys if published is None or k.published == published)
