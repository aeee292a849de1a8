"""Paired comparisons of two board rows: is a gain real, or within what the folds scatter?

Two methods on the same protocol are scored on the same folds, so their per-fold differences are paired: a fold that
is hard for one is hard for the other, and the spread of the differences (not of each row's means) is what decides.
The interval is the **paired t interval** of the mean difference, ``mean ± t(0.975, n-1) · sd / sqrt(n)`` over the
n folds both rows have. Why not a bootstrap over folds: with 5 or 10 folds a bootstrap has few distinct resamples and
its percentile interval is known to be too narrow at such n (it ignores that sd itself is estimated from n values),
while the t interval is exact when the fold differences are normal and widens honestly as n shrinks. With fewer than
two common folds there is no interval, and nothing is called significant.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from mot_bench.errors import ConfigError
from mot_bench.metrics.families import LOWER_IS_BETTER

CONFIDENCE = 0.95


@dataclass(frozen=True)
class PairedComparison:
    """Row ``a`` against row ``b`` on one metric, over the folds both have (``diffs`` = a - b per fold)."""

    task: str
    metric: str
    a: str
    b: str
    folds: tuple[str, ...]
    diffs: tuple[float, ...]
    lower_is_better: bool

    @property
    def n(self) -> int:
        return len(self.diffs)

    @property
    def mean(self) -> float:
        return sum(self.diffs) / self.n if self.n else math.nan

    @property
    def interval(self) -> tuple[float, float]:
        """The paired t interval of the mean difference (NaN, NaN with fewer than two folds)."""
        if self.n < 2:
            return math.nan, math.nan
        from scipy.stats import t

        sd = math.sqrt(sum((d - self.mean) ** 2 for d in self.diffs) / (self.n - 1))
        half = float(t.ppf(0.5 + CONFIDENCE / 2, self.n - 1)) * sd / math.sqrt(self.n)
        return self.mean - half, self.mean + half

    @property
    def wins(self) -> int:
        """Folds on which ``a`` is better than ``b`` (by the metric's direction)."""
        return sum(1 for d in self.diffs if (d < 0 if self.lower_is_better else d > 0))

    @property
    def losses(self) -> int:
        return sum(1 for d in self.diffs if (d > 0 if self.lower_is_better else d < 0))

    @property
    def significant(self) -> bool:
        """The interval excludes 0 (never with fewer than two folds)."""
        low, high = self.interval
        return self.n >= 2 and (low > 0 or high < 0)


def _fold_values(row: dict[str, Any], metric: str) -> dict[str, float]:
    out = {}
    for fold, metrics in row["folds"].items():
        value = metrics.get(metric)
        if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
            out[str(fold)] = float(value)
    return out


def paired(task: str, a: dict[str, Any], b: dict[str, Any], metric: str) -> PairedComparison:
    """Row ``a`` against row ``b`` (stored board rows) on ``metric`` over their common folds."""
    va, vb = _fold_values(a, metric), _fold_values(b, metric)
    folds = tuple(sorted(set(va) & set(vb), key=lambda k: (not k.isdigit(), int(k) if k.isdigit() else 0, k)))
    return PairedComparison(task, metric, a["method"], b["method"], folds, tuple(va[f] - vb[f] for f in folds),
                            metric in LOWER_IS_BETTER)


def find_row(data: dict[str, Any], name: str) -> dict[str, Any] | None:
    """The row of a board named ``name``: its method name (case-insensitive), else the one row whose tracker (or
    scorer / model / detector) plug-in is ``name``. Several rows of that plug-in are refused, naming them."""
    rows = data["rows"]
    exact = [r for r in rows if r["method"].lower() == name.lower()]
    if exact:
        return exact[0]
    by_plugin = [r for r in rows if name in {str(v) for k, v in r.get("config", {}).items()
                                              if k in ("tracker", "scorer", "model", "detector")}]
    if len(by_plugin) > 1:
        names = "; ".join(repr(r["method"]) for r in by_plugin)
        raise ConfigError(f"{data['task']}: {name!r} names {len(by_plugin)} rows ({names}); give one by its method "
                          f"name (as TASK/NAME to compare on one task only)")
    return by_plugin[0] if by_plugin else None


def compare(boards: list[dict[str, Any]], a: str, b: str, metric: str | None = None) -> list[PairedComparison]:
    """``a`` against ``b`` on every board that has both (``TASK/NAME`` limits a name to one task), on ``metric`` or
    each board's first column; a task where either name is ambiguous is refused in one line."""
    from mot_bench.leaderboard.tasks import TASKS

    def split(name: str) -> tuple[str | None, str]:
        task, sep, rest = name.partition("/")
        return (task, rest) if sep and task in TASKS else (None, name)

    (task_a, name_a), (task_b, name_b) = split(a), split(b)
    out = []
    for data in boards:
        if task_a not in (None, data["task"]) or task_b not in (None, data["task"]):
            continue
        row_a, row_b = find_row(data, name_a), find_row(data, name_b)
        if row_a is None or row_b is None or row_a is row_b:
            continue
        key = metric or TASKS[data["task"]].keys[0]
        out.append(paired(data["task"], row_a, row_b, key))
    if not out:
        raise ConfigError(f"--compare {a!r} {b!r}: no board has both as rows (a method name, or the plug-in of "
                          "exactly one row; 'mot-bench leaderboard' lists them)")
    return out


def _pct(value: float, metric: str) -> str:
    from mot_bench.metrics.families import COUNT_KEYS

    if math.isnan(value):
        return "-"
    return f"{value:+.1f}" if metric in COUNT_KEYS else f"{100 * value:+.2f}"


def render(comparison: PairedComparison) -> str:
    """The comparison as text: per-fold differences, wins, the mean with its interval and the verdict."""
    c = comparison
    low, high = c.interval
    from mot_bench.metrics.families import COUNT_KEYS

    unit = "" if c.metric in COUNT_KEYS else " points"
    lines = [f"{c.task}: {c.a} - {c.b} on {c.metric} ({'lower' if c.lower_is_better else 'higher'} is better), "
             f"{c.n} common fold(s)"]
    lines.append("  per fold: " + ", ".join(f"{f}: {_pct(d, c.metric)}" for f, d in zip(c.folds, c.diffs)))
    lines.append(f"  {c.a} better on {c.wins} of {c.n} folds, worse on {c.losses}")
    if c.n < 2:
        lines.append(f"  mean difference {_pct(c.mean, c.metric)}{unit}; no interval with fewer than two folds")
    else:
        verdict = "significant" if c.significant else "not significant (the interval contains 0)"
        lines.append(f"  mean difference {_pct(c.mean, c.metric)}{unit}, {int(CONFIDENCE * 100)} % paired t interval "
                     f"[{_pct(low, c.metric)}, {_pct(high, c.metric)}]: {verdict}")
    return "\n".join(lines)


def as_json(comparison: PairedComparison) -> dict[str, Any]:
    low, high = comparison.interval
    clean = lambda v: None if math.isnan(v) else v  # noqa: E731
    return {"task": comparison.task, "metric": comparison.metric, "a": comparison.a, "b": comparison.b,
            "folds": list(comparison.folds), "differences": list(comparison.diffs), "n": comparison.n,
            "wins": comparison.wins, "losses": comparison.losses, "mean": clean(comparison.mean),
            "interval": [clean(low), clean(high)], "confidence": CONFIDENCE, "method": "paired t",
            "significant": comparison.significant, "lower_is_better": comparison.lower_is_better}

