"""The package's shape (docs/ARCHITECTURE.md): short modules and functions, a short controller, imports that
point down the layers and never in a circle. Imports inside functions and under ``TYPE_CHECKING`` count."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "sumo_hov"

MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 50
MAX_CONTROLLER_LINES = 250

LAYERS = ("files", "model", "control", "sumo", "plugin", "scenario", "analysis", "experiments", "cli", "__main__")
"""Bottom to top: a module imports from its own layer or the ones below it (``sumo_hov`` itself: its version)."""


def modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def imported(path: Path, name: str) -> set[str]:
    """The package's modules that module ``name`` imports, anywhere in its body."""
    known = modules()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name and not (known[target].name == "__init__.py" and name.startswith(target)):
                found.add(target)
    return found


def layer(name: str) -> str:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def graph() -> dict[str, set[str]]:
    return {name: imported(path, name) for name, path in modules().items()}


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
                on_stack.discard(component[-1])
            if len(component) > 1:
                out.append(sorted(component))

    for v in edges:
        if v not in index:
            visit(v)
    return out


def test_no_module_is_longer_than_400_lines():
    long = {name: n for name, path in modules().items() if (n := path.read_text().count("\n")) > MAX_MODULE_LINES}
    assert not long, f"split these modules: {long}"


def test_no_function_is_longer_than_50_lines():
    long = []
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{name}.{node.name}: {n}")
    assert not long, f"split these functions: {long}"


def test_the_controller_class_is_at_most_250_lines():
    long = []
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and node.name.endswith("Controller"):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_CONTROLLER_LINES:
                    long.append(f"{name}.{node.name}: {n}")
    assert not long


def test_no_import_cycle_between_the_packages_modules():
    assert cycles(graph()) == []


def test_imports_point_down_the_layers():
    rank = {name: i for i, name in enumerate(LAYERS)}
    upward = []
    for name, targets in graph().items():
        if name == "sumo_hov":
            continue
        here = layer(name)
        for target in targets:
            if target == "sumo_hov":
                continue
            there = layer(target)
            assert here in rank and there in rank, f"{name} or {target} is in no layer: add it to LAYERS"
            if rank[there] > rank[here]:
                upward.append(f"{name} -> {target}")
    assert not upward, f"imports that point up the layers: {upward}"


def test_only_the_sumo_package_imports_sumo():
    outside = []
    for name, path in modules().items():
        if layer(name) == "sumo":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            if any(n.split(".")[0] in ("libsumo", "traci", "sumolib") for n in names):
                outside.append(name)
    assert not outside, f"these modules import SUMO outside sumo_hov.sumo: {sorted(set(outside))}"


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize(
    "source, expected",
    [
        ("from sumo_hov.model import acc\n", {"sumo_hov.model", "sumo_hov.model.acc"}),
        ("def f():\n    import sumo_hov.files\n", {"sumo_hov.files"}),
    ],
)
def test_imports_inside_functions_and_of_submodules_count(tmp_path, source, expected):
    path = tmp_path / "probe.py"
    path.write_text(source)
    assert imported(path, "sumo_hov.probe") == expected
