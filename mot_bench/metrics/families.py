"""The registry of tracking-metric families and every key list derived from it.

:data:`FAMILIES` lists the families in result order (CLEAR + identity, HOTA, open-world); each is a
:class:`~mot_bench.metrics.family.MetricFamily` declared in its own module. Everything that names metric keys —
the fixed key set, which keys are counts, what each table shows and in which order — is derived here, so that a
new metric is its module plus one line below. Importing this module does not import SciPy (its assignment
solver loads when a sequence is scored).

For the integrator's display code: :func:`display_keys` (``"run"``, ``"leaderboard"``, ``"eval"``, ``"report"``,
``"report_folds"``, ``"report_bars"``), :data:`COUNT_KEYS` (integral values: formatted as integers, compared with
relative tolerance), :data:`LOWER_IS_BETTER`, :func:`heading`.
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping

from mot_bench.metrics.clear import FAMILY as CLEAR
from mot_bench.metrics.family import DISPLAYS, Counts, MetricFamily, MetricKey
from mot_bench.metrics.hota import FAMILY as HOTA
from mot_bench.metrics.openworld import FAMILY as OPEN_WORLD

FAMILIES: tuple[MetricFamily, ...] = (CLEAR, HOTA, OPEN_WORLD)


def all_keys(families: Iterable[MetricFamily] = FAMILIES) -> tuple[MetricKey, ...]:
    return tuple(k for f in families for k in f.keys)


def key(name: str) -> MetricKey:
    """The declaration of a metric key (KeyError for an unknown one)."""
    for k in all_keys():
        if k.name == name:
            return k
    raise KeyError(name)


def display_keys(display: str, families: Iterable[MetricFamily] = FAMILIES) -> tuple[str, ...]:
    """The keys a display shows, in its order (ties: family order)."""
    if display not in DISPLAYS:
        raise ValueError(f"unknown display {display!r} (known: {', '.join(DISPLAYS)})")
    shown = [(k.show[display], i, k.name) for i, k in enumerate(all_keys(families)) if display in k.show]
    return tuple(name for _, _, name in sorted(shown))


def undefined_reason(name: str) -> str | None:
    """Why ``name`` can be undefined (``-`` in a table), as its family declares; None where it says nothing."""
    found = [k for k in all_keys() if k.name == name]
    return found[0].undefined if found else None


def heading(name: str) -> str:
    """A key's column heading (its short form where it has one: ``Prcn`` for Precision)."""
    return key(name).heading or name


def _names(keys: Iterable[MetricKey]) -> tuple[str, ...]:
    return tuple(k.name for k in keys)


_REQUIRED = tuple(f for f in FAMILIES if f.required)
#: the fixed key set every scored result has, in result order; ratios are floats, counts ints
METRIC_KEYS = _names(k for k in all_keys(_REQUIRED) if k.published)
RATIO_KEYS = _names(k for k in all_keys(_REQUIRED) if k.published and not k.is_count)
PUBLISHED_COUNT_KEYS = _names(k for k in all_keys(_REQUIRED) if k.published and k.is_count)
EXTRA_RATIO_KEYS = _names(k for k in all_keys(_REQUIRED) if not k.published and not k.is_count)
EXTRA_COUNT_KEYS = _names(k for k in all_keys(_REQUIRED) if not k.published and k.is_count)
#: every integral value of any family (counts: shown as integers; a mean over folds is rounded back for one fold)
COUNT_KEYS = frozenset(k.name for k in all_keys() if k.is_count)
#: the keys where a smaller value is better (FPR95: the OOD ranking metric, :mod:`mot_bench.metrics.ranking`)
LOWER_IS_BETTER = frozenset(k.name for k in all_keys() if k.better == "lower") | {"FPR95"}
OPTIONAL_FAMILY_KEYS = {f.name: f.key_names() for f in FAMILIES if not f.required}


def summarize_all(counts: Mapping[str, Any]) -> dict[str, Any]:
    """Every family's values from a result's counts: the required families always, the others when present."""
    out: dict[str, Any] = {}
    for family in FAMILIES:
        part = family.part(counts)
        if part is None:
            if family.required:
                raise KeyError(f"counts lack the {family.name!r} family's counts")
            continue
        out.update(family.summarize(part))
    return out


def add_all(all_counts: Iterable[Mapping[str, Any]]) -> Counts:
    """Several results' counts added family by family; an optional family pools the results that have it."""
    items = list(all_counts)
    total: Counts = {}
    for family in FAMILIES:
        parts = [family.part(c) for c in items]
        present = [p for p in parts if p is not None]
        if len(present) < len(parts) and family.required:
            raise KeyError(f"counts lack the {family.name!r} family's counts")
        if not present:
            continue
        combined = family.combine(present)
        if family.counts_key is None:
            total.update(combined)
        else:
            total[family.counts_key] = combined
    return total
