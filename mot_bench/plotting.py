"""The project's figures as PNG bytes (matplotlib, Agg): one function per figure, methods in fixed colours; the
report's, ``mot-bench ood --plot``'s and ``mot-bench detect --output``'s PR curve.

Every figure takes plain numbers (ratios in [0, 1]) and draws them in percent, so the figures can be
tested and reused without run folders. Method ``i`` is drawn in matplotlib colour ``C{i}`` everywhere.
"""
from __future__ import annotations

import io
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from mot_bench.metrics.families import COUNT_KEYS, display_keys

BAR_KEYS = display_keys("report_bars")
SEQUENCE_KEYS = ("MOTA", "IDF1", "HOTA", "IDSW")
COUNTS = COUNT_KEYS  # drawn as counts, not percent
MARKERS = "osD^vP*Xh<>"
DPI = 100


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def colour(index: int) -> str:
    return f"C{index % 10}"


def _percent_axis(axis: Any) -> None:
    from matplotlib.ticker import PercentFormatter

    axis.set_major_formatter(PercentFormatter(100, decimals=0))


def png_bytes(fig: Any) -> bytes:
    """Render and close ``fig``."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight")
    _pyplot().close(fig)
    return buf.getvalue()


@dataclass
class MethodSummary:
    """What the bar chart needs of one method: combined means, std over folds and each fold's value."""

    label: str
    mean: dict[str, float]
    std: dict[str, float] = field(default_factory=dict)
    folds: dict[str, list[float]] = field(default_factory=dict)
    fold_count: int = 1


def metric_bars(methods: Sequence[MethodSummary], keys: Sequence[str] = BAR_KEYS, note: str = "") -> bytes:
    """Grouped bars (one group per metric, one bar per method): mean, std error bar and fold points."""
    plt = _pyplot()
    keys = [k for k in keys if any(m.mean.get(k) is not None for m in methods)]
    n = len(methods)
    fig, ax = plt.subplots(figsize=(max(9.5, 1.35 * len(keys) * max(1.0, n / 3)), 4.6))
    x = np.arange(len(keys), dtype=float)
    width = 0.8 / n
    low = 0.0
    for i, m in enumerate(methods):
        pos = x + (i - (n - 1) / 2) * width
        mean = np.array([100 * m.mean[k] if m.mean.get(k) is not None else np.nan for k in keys])
        std = np.array([100 * (m.std.get(k) or 0.0) for k in keys]) if m.fold_count > 1 else None
        label = m.label if m.fold_count <= 1 else f"{m.label} ({m.fold_count} folds)"
        ax.bar(pos, np.nan_to_num(mean), width * 0.92, color=colour(i), label=label, zorder=2,
               yerr=std, capsize=3, error_kw={"elinewidth": 1, "ecolor": "0.15", "zorder": 3})
        for j, k in enumerate(keys):
            values = np.asarray(m.folds.get(k) or [], dtype=float) * 100
            top = max(mean[j], 0) + (std[j] if std is not None else 0) if np.isfinite(mean[j]) else 0.0
            if m.fold_count > 1 and len(values):
                jitter = np.linspace(-0.25, 0.25, len(values)) * width
                ax.scatter(pos[j] + jitter, values, s=7, color="0.1", alpha=0.5, zorder=4, linewidths=0)
                low = min(low, float(values.min()))
                top = max(top, float(values.max()))
            if np.isfinite(mean[j]):
                top += 1.2
                ax.text(pos[j], top, f"{mean[j]:.1f}", ha="center", va="bottom", zorder=5,
                        fontsize=8 if n <= 3 else 7, rotation=0 if n <= 3 else 90)
        low = min(low, float(np.nanmin(mean)) if np.isfinite(mean).any() else 0.0)
    ax.set_xticks(x, keys, fontsize=10)
    ax.set_ylim(min(0.0, low - 5), 112 if n <= 3 else 118)
    ax.set_yticks(np.arange(0 if low >= 0 else 20 * np.floor(low / 20), 101, 20))
    _percent_axis(ax.yaxis)
    ax.set_ylabel("score (higher is better)")
    ax.grid(axis="y", color="0.88", zorder=0)
    ax.axhline(0, color="0.3", linewidth=0.8)
    ax.spines[["top", "right"]].set_visible(False)
    folds = max(m.fold_count for m in methods)
    detail = "mean ± std over folds; dots: single folds" if folds > 1 else ""
    detail = ", ".join(d for d in (note, detail) if d)
    ax.set_title("Combined metrics" + (f" ({detail})" if detail else ""), fontsize=11)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=min(n, 5), frameon=False, fontsize=9)
    return png_bytes(fig)


def hota_idsw(methods: Sequence[MethodSummary]) -> bytes:
    """HOTA (percent, higher is better) beside IDSW (identity switches per fold, lower is better) per method:
    bar = mean over folds, error bar = std, dots = single folds; the value is written on each bar."""
    plt = _pyplot()
    n = len(methods)
    fig, axes = plt.subplots(1, 2, figsize=(max(9.5, 1.1 * n + 5), 3.9), squeeze=False)
    for ax, key in zip(axes[0], ("HOTA", "IDSW")):
        scale = 1.0 if key in COUNTS else 100.0
        top = 0.0
        for i, m in enumerate(methods):
            mean = m.mean.get(key)
            if mean is None:
                continue
            value = scale * float(mean)
            std = scale * float(m.std.get(key) or 0.0) if m.fold_count > 1 else 0.0
            ax.bar(i, value, 0.7, color=colour(i), yerr=std if m.fold_count > 1 else None, capsize=3, zorder=2,
                   error_kw={"elinewidth": 1, "ecolor": "0.15", "zorder": 3})
            folds = np.asarray(m.folds.get(key) or [], dtype=float) * scale
            if m.fold_count > 1 and len(folds):
                ax.scatter(i + np.linspace(-0.18, 0.18, len(folds)), folds, s=7, color="0.1", alpha=0.5, zorder=4,
                           linewidths=0)
            peak = max(value + std, float(folds.max()) if len(folds) else value)
            top = max(top, peak)
            ax.text(i, peak, f" {value:.0f}" if key in COUNTS else f" {value:.1f}", ha="center", va="bottom",
                    fontsize=8, zorder=5)
        ax.set_xticks(range(n), [m.label for m in methods], fontsize=9, rotation=0 if n <= 4 else 30,
                      ha="center" if n <= 4 else "right")
        if key in COUNTS:
            ax.set_ylim(0, 1.15 * max(top, 1.0))
            ax.set_ylabel("identity switches per fold (lower is better)")
            ax.set_title("IDSW", fontsize=11)
        else:
            ax.set_ylim(0, min(112.0, max(10.0, 1.15 * top)))
            _percent_axis(ax.yaxis)
            ax.set_ylabel("HOTA (higher is better)")
            ax.set_title("HOTA", fontsize=11)
        ax.grid(axis="y", color="0.88", zorder=0)
        ax.spines[["top", "right"]].set_visible(False)
    folds = max(m.fold_count for m in methods)
    if folds > 1:
        fig.suptitle("mean ± std over folds; dots: single folds", fontsize=9, y=0.995)
    fig.tight_layout()
    return png_bytes(fig)


def sequence_dots(labels: Sequence[str], per_sequence: Sequence[dict[str, dict[str, Any]]],
                  keys: Sequence[str] = SEQUENCE_KEYS) -> bytes:
    """A dot plot per metric: sequences (cells) down the y axis, one marker and colour per method."""
    plt = _pyplot()
    rows: list[str] = []
    for cells in per_sequence:
        rows.extend(k for k in cells if k not in rows)
    prefixes = {r.split("/")[0] for r in rows if "/" in r}
    shown = [r.split("/", 1)[1] for r in rows] if len(prefixes) == 1 and all("/" in r for r in rows) else rows
    note = f" — {next(iter(prefixes)).replace('fold', 'fold ')}" if shown is not rows else ""
    height = 1.5 + 0.3 * len(rows)
    fig, axes = plt.subplots(1, len(keys), figsize=(max(10.0, 3.0 * len(keys)), height), sharey=True, squeeze=False)
    n = len(labels)
    dodge = np.linspace(-0.18, 0.18, n) if n > 1 else np.zeros(1)
    y = np.arange(len(rows), dtype=float)
    for ax, key in zip(axes[0], keys):
        low, high = 0.0, 1.0
        for i, (label, cells) in enumerate(zip(labels, per_sequence)):
            scale = 1.0 if key in COUNTS else 100.0
            values = np.array([scale * cells[r][key] if r in cells and cells[r].get(key) is not None else np.nan
                               for r in rows])
            ax.scatter(values, y + dodge[i], s=34, color=colour(i), marker=MARKERS[i % len(MARKERS)],
                       label=label, zorder=3, edgecolors="white", linewidths=0.5)
            if np.isfinite(values).any():
                low = min(low, float(np.nanmin(values)))
                high = max(high, float(np.nanmax(values)))
        if key in COUNTS:
            ax.set_xlim(-0.03 * max(high, 1.0), 1.08 * max(high, 1.0))
            ax.set_xlabel(f"{key} (count, lower is better)")
        else:
            ax.set_xlim(min(0.0, 10 * np.floor(low / 10) - 2), 102)
            _percent_axis(ax.xaxis)
            ax.set_xlabel(key)
        ax.set_title(f"{key} per sequence{note}", fontsize=10)
        for row in y:
            ax.axhline(row, color="0.92", linewidth=0.8, zorder=0)
        ax.grid(axis="x", color="0.88", zorder=0)
        ax.spines[["top", "right"]].set_visible(False)
        if len(rows) > 25:  # a long plot: scale on top too
            ax.tick_params(axis="x", labeltop=True)
    axes[0][0].set_yticks(y, shown, fontsize=8)
    axes[0][0].set_ylim(len(rows) - 0.5, -0.5)
    handles, names = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=min(n, 5), frameon=False, fontsize=9,
               bbox_to_anchor=(0.5, -0.02 - 0.25 / height))
    fig.tight_layout()
    return png_bytes(fig)


def cmc_curves(labels: Sequence[str], cmcs: Sequence[Sequence[Sequence[float]]], max_rank: int = 20) -> bytes:
    """Cumulative match curves, rank 1..``max_rank``: mean over folds, shaded ± std band."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.4))
    low = 100.0
    for i, (label, folds) in enumerate(zip(labels, cmcs)):
        if not folds:
            continue
        k = min(max_rank, min(len(c) for c in folds))
        curves = 100 * np.array([c[:k] for c in folds], dtype=float)
        mean, std = curves.mean(axis=0), curves.std(axis=0, ddof=1) if len(curves) > 1 else np.zeros(k)
        ranks = np.arange(1, k + 1)
        name = f"{label}: Rank-1 {mean[0]:.1f}%" + (f", Rank-{k} {mean[-1]:.1f}%" if k > 1 else "")
        ax.plot(ranks, mean, marker="o", markersize=3.5, color=colour(i), label=name)
        if len(curves) > 1:
            ax.fill_between(ranks, mean - std, np.minimum(mean + std, 100), color=colour(i), alpha=0.15, linewidth=0)
        low = min(low, float((mean - std).min()))
    ax.set_xlim(0.5, max_rank + 0.5)
    ax.set_xticks([1, 5, 10, 15, 20] if max_rank == 20 else np.arange(1, max_rank + 1))
    ax.set_ylim(max(0.0, 10 * np.floor(low / 10) - 5), 101)
    _percent_axis(ax.yaxis)
    ax.set_xlabel("rank")
    ax.set_ylabel("identification rate (CMC)")
    ax.set_title("Re-identification: cumulative match characteristic", fontsize=11)
    ax.grid(color="0.9")
    ax.spines[["top", "right"]].set_visible(False)
    ax.legend(loc="lower right", fontsize=9)
    return png_bytes(fig)


@dataclass
class PRFold:
    recall: list[float]
    precision: list[float]
    auc: float | None = None


def pr_curves(labels: Sequence[str], folds: Sequence[Sequence[PRFold]], chance: float | None = None) -> bytes:
    """Precision / recall curves (in-distribution positive), one thin line per fold, AUC-PR in the legend."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    for i, (label, entries) in enumerate(zip(labels, folds)):
        aucs = [f.auc for f in entries if f.auc is not None]
        name = label
        if aucs:
            name += f": AUC-PR {100 * np.mean(aucs):.1f}%"
            if len(aucs) > 1:
                name += f" ± {100 * np.std(aucs, ddof=1):.1f}"
        for j, f in enumerate(entries):
            ax.plot(100 * np.asarray(f.recall), 100 * np.asarray(f.precision), color=colour(i),
                    linewidth=1.6 if len(entries) == 1 else 1.0, alpha=1.0 if len(entries) == 1 else 0.6,
                    label=name if j == 0 else None)
    if chance is not None:
        ax.axhline(100 * chance, color="0.5", linestyle="--", linewidth=1,
                   label=f"chance (ID share {100 * chance:.0f}%)")
    ax.set_xlim(0, 101)
    ax.set_ylim(0, 101)
    _percent_axis(ax.xaxis)
    _percent_axis(ax.yaxis)
    ax.set_xlabel("recall (in-distribution = positive)")
    ax.set_ylabel("precision")
    ax.set_title("OOD detection: precision / recall", fontsize=11)
    ax.grid(color="0.9")
    ax.spines[["top", "right"]].set_visible(False)
    ax.legend(loc="lower left", fontsize=9)
    return png_bytes(fig)


def confusion_matrices(labels: Sequence[str], matrices: Sequence[np.ndarray], notes: Sequence[str] = ()) -> bytes:
    """ID/OOD confusion matrices ``[[tn, fp], [fn, tp]]`` (rows: truth), counts and row percentages."""
    plt = _pyplot()
    n = len(labels)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.4 * rows), squeeze=False)
    names = ("OOD", "ID")
    for idx, ax in enumerate(axes.flat):
        if idx >= n:
            ax.set_visible(False)
            continue
        m = np.asarray(matrices[idx], dtype=float)
        share = m / np.maximum(m.sum(axis=1, keepdims=True), 1e-12)
        ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
        for r in range(2):
            for c in range(2):
                ax.text(c, r, f"{m[r, c]:.0f}\n({100 * share[r, c]:.1f}%)", ha="center", va="center", fontsize=9,
                        color="white" if share[r, c] > 0.55 else "black")
        ax.set_xticks([0, 1], names)
        ax.set_yticks([0, 1], names)
        ax.set_xlabel("predicted")
        ax.set_ylabel("true")
        title = labels[idx] + (f"\n{notes[idx]}" if idx < len(notes) and notes[idx] else "")
        ax.set_title(title, fontsize=10)
    fig.suptitle("OOD detection: confusion (rows sum to 100%)", fontsize=11)
    fig.tight_layout()
    return png_bytes(fig)


def pr_curve_png(label: str, folds: Mapping[str, Mapping[str, Any]]) -> bytes:
    """One line per fold (recall on x, precision on y, in percent), the mean AP in the legend."""
    fig, ax = _pyplot().subplots(figsize=(6.4, 5.0))
    aps = [f["AP"] for f in folds.values()]
    name = f"{label}: AP@0.5 {100 * np.mean(aps):.1f}%" + (f" ± {100 * np.std(aps, ddof=1):.1f}" if len(aps) > 1 else "")
    for j, f in enumerate(folds.values()):
        curve = f["curve"]
        ax.plot(100 * np.asarray(curve["recall"]), 100 * np.asarray(curve["precision"]), color="C0",
                linewidth=1.6 if len(folds) == 1 else 1.0, alpha=1.0 if len(folds) == 1 else 0.6,
                label=name if j == 0 else None)
    ax.set_xlim(0, 101)
    ax.set_ylim(0, 101)
    ax.set_xlabel("recall (%)")
    ax.set_ylabel("precision (%)")
    ax.set_title("pedestrian detection: precision / recall at IoU 0.5", fontsize=11)
    ax.grid(color="0.9")
    ax.legend(loc="lower left", fontsize=9)
    return png_bytes(fig)
