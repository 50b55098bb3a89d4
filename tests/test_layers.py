"""The house's rules, read from the code: arrows between packages go one way (docs/design.md,
the map), no module imports another in a circle, imports made inside functions included, and
every package says what it may import."""

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "seds_casadi"

MAY_IMPORT = {
    "core": set(),
    "model": {"core"},
    "data": {"core", "model"},
    "simulate": {"core", "model"},
    "nlp": {"core", "model"},
    "verification": {"core", "model", "data", "simulate"},
    "fit": {"core", "model", "data", "simulate", "nlp", "verification"},
    "io": {"core", "model", "data", "simulate", "nlp", "verification", "fit"},
    "app": {"core", "model", "data", "simulate", "nlp", "verification", "fit", "io"},
}
"""Each package and the packages it may import (the ground floor first, the top last)."""


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> set[str]:
    """The package's modules that ``path`` imports, anywhere in it (functions included)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("seds_casadi")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("seds_casadi"):
                continue
            found.add(target)
            # "from . import kernel" names a module
            found |= {f"{target}.{a.name}" for a in node.names if _is_module(f"{target}.{a.name}")}
    return {m for m in found if m != name}


def _is_module(name: str) -> bool:
    return (PACKAGE.parent / name.replace(".", "/")).with_suffix(".py").exists()


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
ENTRANCES = {"seds_casadi", "seds_casadi.__main__"}
"""The public face and ``python -m seds_casadi``: above every package, outside the map."""
GRAPH = {m: {t for t in imports_of(p) if t in MODULES} for m, p in MODULES.items()}


def package_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def test_every_module_is_in_a_package_of_the_map():
    loose = [m for m in MODULES if m not in ENTRANCES and package_of(m) not in MAY_IMPORT]
    assert not loose, f"modules outside the packages of the map: {loose}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m not in ENTRANCES))
def test_imports_go_down_the_map(module):
    here = package_of(module)
    upward = sorted(t for t in GRAPH[module]
                    if package_of(t) != here and package_of(t) not in MAY_IMPORT[here])
    assert not upward, f"{module} ({here}) may import {sorted(MAY_IMPORT[here])}, imports {upward}"


def test_no_module_imports_the_package_root():
    """The root is the public face: it imports the packages, none imports it."""
    assert not [m for m, targets in GRAPH.items() if "seds_casadi" in targets and m != "seds_casadi"]


def circles(graph: dict) -> list:
    """The strongly connected components of more than one node (Tarjan), each sorted."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = [stack.pop()]
            while component[-1] != v:
                component.append(stack.pop())
            on_stack.difference_update(component)
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_circles_are_found():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle():
    assert not circles(GRAPH), f"import circles: {circles(GRAPH)}"


def said_may_import(doc: str) -> set[str] | None:
    """The packages a docstring's ``May import: ...`` sentence names (None: no such sentence)."""
    match = re.search(r"May import:(.*?)(?:\.\s|\.?$)", doc, re.S)
    return None if match is None else set(re.findall(r"seds_casadi\.(\w+)", match.group(1)))


def test_the_sentence_is_read_as_written():
    assert said_may_import("May import: :mod:`seds_casadi.core`.  Never :mod:`seds_casadi.nlp`.") \
        == {"core"}
    assert said_may_import("Says nothing") is None


@pytest.mark.parametrize("package", sorted(MAY_IMPORT))
def test_each_package_says_what_it_may_import(package):
    doc = ast.get_docstring(ast.parse((PACKAGE / package / "__init__.py").read_text())) or ""
    said = said_may_import(doc)
    assert said is not None, f"seds_casadi/{package}/__init__.py: no 'May import:' sentence"
    assert said == MAY_IMPORT[package], (f"seds_casadi/{package}/__init__.py says it may import "
                                         f"{sorted(said)}, the map {sorted(MAY_IMPORT[package])}")


def test_every_import_of_the_package_is_resolved_to_a_module():
    """An import the walk cannot place would slip past every rule above."""
    lost = {m: sorted(t for t in imports_of(p) if t not in MODULES) for m, p in MODULES.items()}
    assert not {m: t for m, t in lost.items() if t}
    assert "seds_casadi.core.log" in GRAPH["seds_casadi.app.cli"]  # a relative import, two levels
    assert "seds_casadi.model.kernel" in GRAPH["seds_casadi.model.gmm"]  # "from . import kernel"
