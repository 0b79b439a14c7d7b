"""The package's layout: imports go one way (no circle, counting imports inside functions too), and every
module opens with a docstring whose first paragraph states its role in one or two lines.

Both are read from the source with the standard library's ast; nothing of granpois is imported.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "granpois"


def module_name(path: Path) -> str:
    parts = ("granpois",) + path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports_of(name: str, path: Path) -> set:
    """The granpois modules that `name` imports anywhere in its source (top level or in functions)."""
    is_package = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[:len(base) - node.level + (1 if is_package else 0)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            # `from pkg import mod` imports the module pkg.mod; `from mod import name` imports mod
            targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in MODULES else module for a in node.names]
        else:
            continue
        out |= {t for t in targets if t in MODULES and t != name}
    return out


def find_cycle(graph: dict) -> list | None:
    """One import circle of the graph as a list of modules, or None if it is acyclic."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        state[node] = "done"
        stack.pop()
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_cycle_finder_finds_a_circle_and_accepts_a_tree():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_relative_imports_resolve_to_modules():
    graph = {name: imports_of(name, path) for name, path in MODULES.items()}
    assert "granpois.cli.common" in graph["granpois.cli.analyses"]  # from .common import ...
    assert "granpois.analysis.registry" in graph["granpois.cli.analyses"]  # from ..analysis import registry
    assert "granpois.engine.loop" in graph["granpois.validation.core"]  # inside a function
    assert "granpois.cli" not in graph["granpois.cli.common"]


def test_imports_form_no_circle():
    graph = {name: imports_of(name, path) for name, path in MODULES.items()}
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


@pytest.mark.parametrize("name", sorted(MODULES))
def test_every_module_states_its_role_first(name):
    doc = ast.get_docstring(ast.parse(MODULES[name].read_text()))
    assert doc, f"{MODULES[name]}: no module docstring"
    first = doc.strip().split("\n\n")[0].splitlines()
    assert 1 <= len(first) <= 2 and len(" ".join(first)) >= 20, (
        f"{MODULES[name]}: the docstring's first paragraph should state the module's role in one or two "
        f"lines; it has {len(first)}: {first[:3]}")
