"""Turn a pytest-benchmark JSON file into BENCHMARKS.md: timings plus the in-run ratios each benchmark records.

    python -m pytest benchmarks --benchmark-json=benchmarks/results.json
    python benchmarks/summarize.py benchmarks/results.json BENCHMARKS.md

Ratios (``*_over_*``, ``speedup``, ``*ratio*``) compare two things measured in the same run on the same
machine, which is what survives a noisy shared machine; absolute times are given for orientation only.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

RATIO_HINTS = ("ratio", "speedup", "_over_", "per_second", "fps")


def _fmt_seconds(s: float) -> str:
    return f"{s * 1e3:.2f} ms" if s < 1 else f"{s:.2f} s"


def summarize(data: dict) -> str:
    machine = data.get("machine_info", {})
    lines = [
        "# Benchmarks",
        "",
        f"Measured with pytest-benchmark on {machine.get('cpu', {}).get('brand_raw', 'this machine')} "
        f"({machine.get('cpu', {}).get('count', '?')} cores), Python {machine.get('python_version', '?')}, "
        f"{data.get('datetime', '')[:10]}. Produced by `benchmarks/summarize.py`; do not edit by hand.",
        "",
        "| benchmark | mean | median | rounds | in-run ratios and rates |",
        "|---|---|---|---|---|",
    ]
    for bench in data.get("benchmarks", []):
        stats = bench["stats"]
        extras = {k: v for k, v in bench.get("extra_info", {}).items()
                  if isinstance(v, (int, float)) and any(h in k for h in RATIO_HINTS)}
        extra_text = ", ".join(f"{k} {v:.3g}" for k, v in sorted(extras.items())) or "-"
        name = bench["fullname"].split("/")[-1]
        lines.append(f"| `{name}` | {_fmt_seconds(stats['mean'])} | {_fmt_seconds(stats['median'])} | "
                     f"{stats['rounds']} | {extra_text} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    src = Path(argv[1]) if len(argv) > 1 else Path("benchmarks/results.json")
    dst = Path(argv[2]) if len(argv) > 2 else Path("BENCHMARKS.md")
    text = summarize(json.loads(src.read_text()))
    from mot_bench.io import write_text_atomic

    write_text_atomic(dst, text)
    print(f"wrote {dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
