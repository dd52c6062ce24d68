"""Imports only go down (STYLE 17): bilateral_env <- controllers <- engine <- agents <- benchmarks.

Every module's imports are read from its source (ast: top-level and function-level ``import``/``from``,
relative imports resolved), so a lazy import inside a function counts as much as one at the top.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAYERS = ("bilateral_env", "controllers", "engine", "agents", "benchmarks")   # lowest first
RANK = {package: rank for rank, package in enumerate(LAYERS)}


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path, root: Path = ROOT) -> set[str]:
    """The absolute names of the modules a source file imports."""
    name = module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module
            found.add(target)
            for alias in node.names:   # from package import module
                sub = root.joinpath(*target.split("."), alias.name)
                if sub.is_dir() or sub.with_suffix(".py").is_file():
                    found.add(f"{target}.{alias.name}")
    return found


def package_imports(root: Path = ROOT) -> dict[str, set[tuple[str, str]]]:
    """For each layer's package, the (module, imported module) pairs that reach another layer's package."""
    edges: dict[str, set[tuple[str, str]]] = {p: set() for p in LAYERS}
    for package in LAYERS:
        for path in sorted((root / package).rglob("*.py")):
            for target in imported_modules(path, root):
                top = target.split(".")[0]
                if top in RANK and top != package:
                    edges[package].add((module_name(path, root), target))
    return edges


def upward_imports(root: Path = ROOT) -> list[str]:
    return sorted(f"{module} imports {target}" for package, pairs in package_imports(root).items()
                  for module, target in pairs if RANK[target.split(".")[0]] > RANK[package])


def subpackage_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """package -> the packages it imports from (every subpackage of the layers; not its own parents or
    children, which a package's __init__ and its modules reach by design)."""
    graph: dict[str, set[str]] = {}
    for package in LAYERS:
        for path in (root / package).rglob("*.py"):
            name = module_name(path, root)
            mine = name if path.name == "__init__.py" else name.rpartition(".")[0]
            for target in imported_modules(path, root):
                if target.split(".")[0] not in RANK:
                    continue
                other = target if (root / target.replace(".", "/")).is_dir() else target.rpartition(".")[0]
                if other and other != mine and not mine.startswith(other + ".") and not other.startswith(mine + "."):
                    graph.setdefault(mine, set()).add(other)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the directed graph as a path that returns to its start, or None (depth-first)."""
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> list[str] | None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt):], nxt]
            if nxt not in state and (cycle := visit(nxt, [*path, nxt])):
                return cycle
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node, [node])):
            return cycle
    return None


def _write(root: Path, name: str, text: str) -> Path:
    path = root / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_the_walk_sees_lazy_and_relative_imports(tmp_path):
    source = _write(tmp_path, "agents/sub/mod.py",
                    "from . import sibling\nfrom ..config import X\n\ndef f():\n    import benchmarks.runner\n")
    _write(tmp_path, "agents/sub/sibling.py", "")
    found = imported_modules(source, tmp_path)
    assert {"agents.sub.sibling", "agents.config", "benchmarks.runner"} <= found
    assert "agents.config.X" not in found          # a name, not a module


def test_an_upward_import_and_a_cycle_are_found(tmp_path):
    for package in LAYERS:
        _write(tmp_path, f"{package}/__init__.py", "")
    _write(tmp_path, "engine/rollout.py", "def f():\n    from agents.policy import load_agent\n")
    assert upward_imports(tmp_path) == ["engine.rollout imports agents.policy"]
    _write(tmp_path, "agents/x.py", "from engine import rollout\n")
    assert find_cycle(subpackage_graph(tmp_path)) in (["agents", "engine", "agents"], ["engine", "agents", "engine"])
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_every_layer_package_exists_and_imports_something_below():
    edges = package_imports()
    assert all((ROOT / p / "__init__.py").is_file() for p in LAYERS)
    for package in LAYERS[1:]:   # each layer above the env uses a lower one: the walk is not vacuous
        assert any(RANK[t.split(".")[0]] < RANK[package] for _, t in edges[package]), package
    used = {package: {t.split(".")[0] for _, t in edges[package]} for package in LAYERS}
    assert "controllers" in used["engine"] and "engine" in used["agents"] and "engine" in used["benchmarks"]


def test_no_import_climbs_to_a_higher_layer():
    upward = upward_imports()
    assert not upward, f"the layers, lowest first, are {LAYERS}:\n" + "\n".join(upward)


def test_no_package_cycle():
    graph = subpackage_graph()
    assert {"controllers", "engine", "agents", "benchmarks"} <= set(graph)
    cycle = find_cycle(graph)
    assert cycle is None, "package cycle: " + " -> ".join(cycle)
