"""Write the README's table of the staged folds from their config.json and test.json (never by hand)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
COMMITTED = HERE.parents[1] / "mot_bench" / "models" / "detector" / "centernet"
START, END = "<!-- table -->", "<!-- /table -->"


def table() -> str:
    rows = ["| fold | validation AP@0.5 (best epoch) | committed 24-epoch checkpoint's validation AP@0.5 | test AP@0.5 "
            "| training time |", "|---|---|---|---|---|"]
    for folder in sorted(HERE.glob("fold*"), key=lambda p: int(p.name[4:])):
        config = json.loads((folder / "config.json").read_text())
        test = folder / "test.json"
        test_ap = f"{100 * json.loads(test.read_text())['AP']:.2f}%" if test.is_file() else "not measured yet"
        committed = json.loads((COMMITTED / folder.name / "config.json").read_text())["validation"]["AP"]
        rows.append(f"| {config['fold']} | {100 * config['validation']['AP']:.2f}% ({config['best_epoch']}) "
                    f"| {100 * committed:.2f}% | {test_ap} "
                    f"| {config['train_seconds'] / 60:.0f} min |")
    return "\n".join(rows)


def render(readme: str) -> str:
    head, rest = readme.split(START, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{START}\n{table()}\n{END}{tail}"


if __name__ == "__main__":
    path = HERE / "README.md"
    text = render(path.read_text())
    if "--check" in sys.argv:
        sys.exit(0 if text == path.read_text() else "experiments/detector-48-epochs/README.md: table is out of date")
    path.write_text(text)
