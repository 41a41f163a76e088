"""The package's layers: no import cycle, and no module imports a higher layer.

Every import counts, late ones inside functions too; only ``if TYPE_CHECKING:`` blocks are left
out (they never run). The layers, lowest first, are those of docs/design.md §2; a subpackage
may import its own modules, the top-level base modules and the layers below it. ``__main__``
modules are entry points: nothing imports them, and they may import anything.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "speedratio_pin"

#: Lowest first; modules of one entry are one layer. "" is the package's top folder: the base
#: modules (exceptions, tolerances, checks, registry, optional), apart from the façade.
LAYERS: list[tuple[str, ...]] = [
    ("",),
    ("maths",),
    ("model", "paths"),
    ("method",),
    ("control",),
    ("compiled",),
    ("sim",),
    ("taskfiles",),
    ("viz", "sweep"),
    ("cli",),
    ("__init__",),  # the façade: speedratio_pin/__init__.py
]


def layer_of(module: str) -> int:
    """The layer index of a module name relative to the package (``control.tracker``)."""
    if module == "__init__":
        return len(LAYERS) - 1
    head = module.split(".")[0]
    for index, names in enumerate(LAYERS):
        if head in names:
            return index
    if (PACKAGE / f"{head}.py").exists():  # a base module of the top folder
        return 0
    raise AssertionError(f"{module} is in no layer of {LAYERS}")


def _name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
    if parts == ["__init__"]:
        return "__init__"
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                skipped.update(id(n) for n in ast.walk(child))
    return skipped


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> list[str]:
    """The package modules an ImportFrom loads (relative names; a package counts as itself)."""
    if node.level:
        base = [] if module == "__init__" else module.split(".")
        base = base if is_package else base[:-1]
        base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
        target = [*base, *(node.module.split(".") if node.module else [])]
    elif node.module and node.module.split(".")[0] == PACKAGE.name:
        target = node.module.split(".")[1:]
    else:
        return []
    found = []
    for alias in node.names:
        sub = [*target, alias.name]
        if (PACKAGE.joinpath(*sub).with_suffix(".py").exists()
                or PACKAGE.joinpath(*sub, "__init__.py").exists()):  # fmt: skip
            found.append(".".join(sub))
        elif target:
            found.append(".".join(target))
    return found


def import_graph() -> dict[str, set[str]]:
    """Module → the package modules it imports (run-time imports only)."""
    graph: dict[str, set[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        module, tree = _name(path), ast.parse(path.read_text(encoding="utf-8"))
        skipped, deps = _type_checking_nodes(tree), set()
        for node in ast.walk(tree):
            if id(node) not in skipped and isinstance(node, ast.ImportFrom):
                deps.update(_resolve(module, path.name == "__init__.py", node))
            elif id(node) not in skipped and isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] == PACKAGE.name:
                        deps.add(".".join(alias.name.split(".")[1:]) or "__init__")
        deps.discard(module)
        graph[module] = deps
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph``, as a list of modules, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                return [*stack[stack.index(dep):], dep]
            if dep in graph and dep not in state and (cycle := visit(dep)):
                return cycle
        state[node] = 2
        stack.pop()
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


GRAPH = import_graph()


def all_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Cycles of ``graph``, one at a time: each found one's last edge is cut and it looks again."""
    graph = {k: set(v) for k, v in graph.items()}
    cycles = []
    while cycle := find_cycle(graph):
        cycles.append(cycle)
        graph[cycle[-2]].discard(cycle[-1])
    return cycles


def test_no_import_cycle():
    assert not all_cycles(GRAPH), [" -> ".join(c) for c in all_cycles(GRAPH)]


def test_the_cycle_check_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


@pytest.mark.parametrize("module", sorted(m for m in GRAPH if not m.endswith("__main__")))
def test_no_module_imports_a_higher_layer(module):
    mine = layer_of(module)
    higher = sorted(d for d in GRAPH[module] if layer_of(d) > mine)
    assert not higher, f"{module} (layer {LAYERS[mine]}) imports {higher}"


def test_at_most_twelve_modules_in_the_top_folder():
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert len(top) <= 12, top


def test_every_subpackage_says_what_it_holds_and_may_import():
    for init in sorted(PACKAGE.glob("*/__init__.py")):
        doc = ast.get_docstring(ast.parse(init.read_text(encoding="utf-8"))) or ""
        assert "May import" in doc, f"{init.parent.name}/__init__.py: no 'May import' line"
