"""The declared layers of ``mot_bench/`` (docs/architecture.md): no import goes up a layer, module-level or inside a
function; packages of a layer marked *independent* never import each other; every module has a layer; and nothing
outside ``mot_bench/data/`` tests a dataset's kind by name (the commands ask the dataset's traits)."""
from __future__ import annotations

import ast
import re
from pathlib import Path

from test_import_cycles import ROOT, _package, import_graph
from paths import REPO

DOC = REPO / "docs" / "architecture.md"


def declared_layers(doc: Path = DOC) -> list[tuple[str, list[str], bool]]:
    """(layer name, its top-level modules / packages, independent?) from the table between the layer markers."""
    text = doc.read_text(encoding="utf-8")
    table = text.split("<!-- layers:start -->", 1)[1].split("<!-- layers:end -->", 1)[0]
    out = []
    for line in table.strip().splitlines()[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        name, modules = cells[0], re.findall(r"`([^`]+)`", cells[1])
        out.append((name.replace(" (independent)", ""), modules, "(independent)" in name))
    return out


def _top(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def violations(graph: dict[str, set[str]], layers: list[tuple[str, list[str], bool]]) -> list[str]:
    rank = {m: i for i, (_, modules, _) in enumerate(layers) for m in modules}
    independent = {m for _, modules, flag in layers if flag for m in modules}
    found = []
    for a, deps in sorted(graph.items()):
        ta = _top(a)
        if ta is None:
            continue  # the package's own __init__ (registers the environments, imports nothing of ours)
        if ta not in rank:
            found.append(f"{a}: its package {ta!r} has no layer in docs/architecture.md")
            continue
        for b in sorted(deps):
            tb = _top(b)
            if tb is None or tb == ta or tb not in rank:
                continue
            if rank[tb] > rank[ta]:
                found.append(f"{a} ({layers[rank[ta]][0]}) imports {b} ({layers[rank[tb]][0]}): a higher layer")
            elif ta in independent and tb in independent and rank[ta] == rank[tb]:
                found.append(f"{a} imports {b}: packages of the independent layer {layers[rank[ta]][0]!r}")
    return found


def test_no_import_goes_up_a_layer() -> None:
    found = violations(import_graph(), declared_layers())
    assert not found, "imports against docs/architecture.md's layers:\n" + "\n".join(found)


def test_every_package_of_the_table_exists() -> None:
    names = {p.stem for p in ROOT.iterdir() if (p.suffix == ".py" or (p / "__init__.py").is_file())}
    declared = {m for _, modules, _ in declared_layers() for m in modules}
    assert declared <= names, f"layers name what does not exist: {sorted(declared - names)}"


def test_the_checker_fails_on_a_planted_upward_import(tmp_path: Path) -> None:
    """A data module importing the run layer inside a function, and one model package importing the other."""
    root = _package(tmp_path, {
        "data/__init__.py": "", "data/x.py": "def f():\n    from mot_bench.run import y\n    return y\n",
        "run/__init__.py": "", "run/y.py": "import mot_bench.data.x\n",
        "reid/__init__.py": "", "reid/a.py": "", "centernet/__init__.py": "", "centernet/b.py": "import mot_bench.reid.a\n",
    })
    found = violations(import_graph(root), declared_layers())
    assert found == ["mot_bench.centernet.b imports mot_bench.reid.a: packages of the independent layer 'models'",
                     "mot_bench.data.x (data) imports mot_bench.run.y (run): a higher layer"]


# --- no kind-name test outside data/ ------------------------------------------------------------------------

DATASET_KINDS = {"synthetic", "pdestre", "mot", "visdrone", "video"}


def _strings(node: ast.AST) -> set[str]:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return {node.value}
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return set().union(*(_strings(e) for e in node.elts)) if node.elts else set()
    return set()


def _names_kind(node: ast.AST) -> bool:
    return (isinstance(node, ast.Attribute) and node.attr.endswith("kind")) or (
        isinstance(node, ast.Name) and node.id.endswith("kind"))


def kind_tests(path: Path, root: Path = ROOT.parent) -> list[str]:
    """``x.kind == "mot"``, ``kind in ("synthetic", ...)`` and alike: a comparison of something named ``*kind`` with
    a dataset kind's name."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            if any(_names_kind(s) for s in sides) and any(_strings(s) & DATASET_KINDS for s in sides):
                found.append(f"{path.relative_to(root)}:{node.lineno}")
    return found


def test_no_dataset_kind_is_tested_by_name_outside_data() -> None:
    found = [hit for path in sorted(ROOT.rglob("*.py")) if "data" not in path.relative_to(ROOT).parts[:1]
             for hit in kind_tests(path)]
    assert not found, "dataset kinds tested by name (ask mot_bench.data.formats.dataset_traits instead):\n" + "\n".join(found)


def test_the_kind_check_finds_a_test_by_name(tmp_path: Path) -> None:
    planted = tmp_path / "x.py"
    planted.write_text("def f(ds):\n    return ds.kind in ('mot', 'visdrone') or ds.kind != 'video' or ds.kind == 'x'\n")
    assert kind_tests(planted, tmp_path) == ["x.py:2", "x.py:2"]  # two comparisons name dataset kinds, not the third
