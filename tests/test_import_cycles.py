"""No import cycles inside ``mot_bench/`` (issue #16, item 5), found statically with :mod:`ast`.

What counts as an edge ``a -> b`` (module ``a`` imports module ``b``):

- every ``import x.y`` and ``from x import y`` naming a ``mot_bench`` module, **wherever it stands**: at module
  level and inside functions alike. A function-level ("lazy") import is still a dependency: it only moves the
  cycle from import time to call time, and hides which module builds on which (``reid/simclr.py`` importing
  ``reid/train.py`` inside functions while ``checkpoint.py`` imports ``simclr`` was such a cycle);
- ``from pkg import name`` is an edge to ``pkg.name`` when that is a module, else to ``pkg`` itself;
- not counted: imports under ``if TYPE_CHECKING:`` (never executed), and the implicit import of a module's
  parent packages (importing ``mot_bench.reid.embed`` runs ``mot_bench/reid/__init__.py`` first, but a
  package's ``__init__`` that re-exports its submodules is the usual layout, not a dependency knot). Name
  strings passed to ``importlib.import_module`` (the lazy ``__getattr__`` of ``mot_bench.metrics``) are not
  seen; those only ever point from a package to its own submodules.

The test fails listing every cycle (one per strongly connected component, as a path of modules).
"""
from __future__ import annotations

import ast
from pathlib import Path
from paths import REPO

PACKAGE = "mot_bench"
ROOT = REPO / PACKAGE


def module_names(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` under ``root`` (packages by their ``__init__``)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement in ``tree`` except those under ``if TYPE_CHECKING:``."""
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Module -> the ``mot_bench`` modules it imports (see the module docstring for what counts)."""
    modules = module_names(root)
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        for node in _imports(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                base = node.module or ""
                if node.level:  # relative import: resolve against this module's package
                    package = name.split(".") if is_package else name.split(".")[:-1]
                    package = package[: len(package) - (node.level - 1)]
                    base = ".".join(package + ([base] if base else []))
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    targets.append(sub if sub in modules else base)
            for target in targets:
                while target and target not in modules:  # `import mot_bench.x.Y` style: nearest module
                    target = target.rpartition(".")[0]
                if target and target != name and target.split(".")[0] == PACKAGE:
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (a closed path of modules) per strongly connected component of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = [0]

    def strongconnect(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                components.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    return [_cycle_in(graph, comp) for comp in components]


def _cycle_in(graph: dict[str, set[str]], component: list[str]) -> list[str]:
    """A shortest closed path through the component's first module (breadth-first within the component)."""
    members = set(component)
    start = component[0]
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & members):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return [start, *reversed(path[:-1]), start] if len(path) > 1 else [start, v, start]
                if w not in parent:
                    parent[w] = v
                    nxt.append(w)
        frontier = nxt
    return component


def test_no_import_cycles_in_mot_bench() -> None:
    graph = import_graph()
    found = cycles(graph)
    assert not found, "import cycles in mot_bench/:\n" + "\n".join(
        f"{' -> '.join(c)}  (modules in this knot: {', '.join(sorted(_component(graph, c[0])))})" for c in found)


def _component(graph: dict[str, set[str]], start: str) -> set[str]:
    """The modules that both reach ``start`` and are reached from it."""
    def reach(edges: dict[str, set[str]]) -> set[str]:
        seen, todo = {start}, [start]
        while todo:
            for w in edges[todo.pop()]:
                if w not in seen:
                    seen.add(w)
                    todo.append(w)
        return seen

    reverse: dict[str, set[str]] = {v: set() for v in graph}
    for v, deps in graph.items():
        for w in deps:
            reverse[w].add(v)
    return reach(graph) & reach(reverse)


def test_library_code_never_imports_the_cli() -> None:
    graph = import_graph()
    cli = f"{PACKAGE}.cli"
    entry_point = f"{PACKAGE}.__main__"  # ``python -m mot_bench`` is the CLI itself
    offenders = sorted(f"{a} -> {b}" for a, deps in graph.items() if a != entry_point and a.split(".")[:2] != cli.split(".")
                       for b in deps if b.split(".")[:2] == cli.split("."))
    assert not offenders, "library modules importing the CLI:\n" + "\n".join(offenders)


# --- the checker itself, on small packages written here -------------------------------------------------------

def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / PACKAGE
    for rel, text in {"__init__.py": "", **files}.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root


def test_checker_finds_a_cycle_through_a_lazy_import(tmp_path: Path) -> None:
    root = _package(tmp_path, {
        "a.py": "from mot_bench.b import f\n",
        "b.py": "def f():\n    from mot_bench import a\n    return a\n",
        "c.py": "import mot_bench.a\n",
    })
    assert cycles(import_graph(root)) == [["mot_bench.a", "mot_bench.b", "mot_bench.a"]]


def test_checker_resolves_relative_imports_and_skips_type_checking(tmp_path: Path) -> None:
    root = _package(tmp_path, {
        "p/__init__.py": "",
        "p/x.py": "from . import y\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from mot_bench.z import T\n",
        "p/y.py": "from ..z import g\n",
        "z.py": "from mot_bench.p.x import h\n",
    })
    graph = import_graph(root)
    assert graph["mot_bench.p.x"] == {"mot_bench.p.y"} and graph["mot_bench.p.y"] == {"mot_bench.z"}
    assert cycles(graph) == [["mot_bench.p.x", "mot_bench.p.y", "mot_bench.z", "mot_bench.p.x"]]
    (root / "z.py").write_text("def h():\n    pass\n", encoding="utf-8")
    assert cycles(import_graph(root)) == []
