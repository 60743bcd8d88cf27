"""The structure a newcomer reads: no import circles, no private names across modules, short solver functions."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "linkage"
#: Viewer UI modules another change still has to move onto public names (``from .state import _drawn_stroke``,
#: ``from ..fileio import _kind``).
NOT_YET: set[str] = set()


def _modules():
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES.get(name, Path()).name == "__init__.py"


def _module_level(tree):
    """The import statements run when the module is imported (not those in functions or ``if TYPE_CHECKING``)."""
    todo = list(tree.body)
    while todo:
        node = todo.pop(0)
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, ast.If):
            test = ast.unparse(node.test)
            if "TYPE_CHECKING" not in test:
                todo[:0] = node.body + node.orelse
        elif isinstance(node, ast.Try):
            todo[:0] = node.body + [n for h in node.handlers for n in h.body] + node.orelse + node.finalbody


def _imports(name: str, *, everywhere: bool = False):
    """(target module, imported names) of each package-internal import of module ``name``."""
    tree = ast.parse(MODULES[name].read_text())
    nodes = ast.walk(tree) if everywhere else _module_level(tree)
    base = name if _is_package(name) else name.rpartition(".")[0]
    for node in nodes:
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("linkage"):
                    yield a.name, ()
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                pkg = base
                for _ in range(node.level - 1):
                    pkg = pkg.rpartition(".")[0]
                target = f"{pkg}.{node.module}" if node.module else pkg
            else:
                target = node.module or ""
            if not target.startswith("linkage"):
                continue
            names = tuple(a.name for a in node.names)
            submodules = [f"{target}.{n}" for n in names if f"{target}.{n}" in MODULES]
            if submodules:
                yield from ((m, ()) for m in submodules)
                rest = tuple(n for n in names if f"{target}.{n}" not in MODULES)
                if rest:
                    yield target, rest
            else:
                yield target, names


def _cycles(graph):
    """Every strongly connected component with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _graph(everywhere=False):
    graph = {}
    for name in MODULES:
        if "_generated" in name:
            continue
        graph[name] = {t for t, _ in _imports(name, everywhere=everywhere) if t in MODULES and t != name}
    return graph


def test_no_circle_between_modules_at_import():
    graph = _graph()
    # a package's __init__ importing its own modules is not a circle of the design
    for name in graph:
        graph[name] = {t for t in graph[name] if not (_is_package(t) and name.startswith(t + "."))}
    assert _cycles(graph) == []


@pytest.mark.parametrize("a, b", [("linkage.validate", "linkage.bike"), ("linkage.chart", "linkage.validate"),
                                  ("linkage.geometry", "linkage.curves")])
def test_the_old_circles_are_gone(a, b):
    """``validate`` builds a bike's parts without importing ``bike`` (``Bike.from_dict`` calls it);
    ``chart`` solves its probe through the builder it is given; ``geometry`` imports ``curves`` nowhere."""
    assert b not in _graph()[a]
    if a == "linkage.geometry":
        assert b not in _graph(everywhere=True)[a]  # the report that solves moved to linkage.geometry_report


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_private_name_is_imported_across_modules():
    found = []
    for name in MODULES:
        if name in NOT_YET or "_generated" in name:
            continue
        for target, names in _imports(name, everywhere=True):
            for n in names:
                if n.startswith("_") and not n.startswith("__") and f"{target}.{n}" not in MODULES:
                    found.append(f"{name}: from {target} import {n}")
    assert not found, found


def _length(fn) -> int:
    body = fn.body[1:] if ast.get_docstring(fn) else fn.body
    return body[-1].end_lineno - body[0].lineno + 1 if body else 0


@pytest.mark.parametrize("module", ["linkage.kinematics.solver", "linkage.kinematics.evaluators",
                                    "linkage.kinematics.validity"])
def test_the_solvers_functions_are_short(module):
    """No function of the solver's modules runs over 60 lines of code (docstrings aside)."""
    tree = ast.parse(MODULES[module].read_text())
    long = [f"{fn.name}: {_length(fn)}" for fn in ast.walk(tree)
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)) and _length(fn) > 60]
    assert not long, long


#: What a function may import when it runs rather than its module at the top: the heavy optional engines
#: (and tomlkit, 80 ms, for the commands that write bike files), which a command that does not need them
#: must not pay for.  A package module that imports one of them at its top counts as one of them.
LAZY_ENGINES = {"sympy", "matplotlib", "scipy", "shapely", "viser", "websockets", "numba", "dask", "distributed",
                "ezdxf", "tqdm", "PIL", "playwright", "tomlkit", "msgpack"}


@functools.cache
def _externals(name: str) -> frozenset[str]:
    """Top-level names of the packages outside ``linkage`` that module ``name`` imports when imported."""
    out = set()
    for node in _module_level(ast.parse(MODULES[name].read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names if not a.name.startswith("linkage"))
        elif not node.level and node.module and not node.module.startswith("linkage"):
            out.add(node.module.split(".")[0])
    return frozenset(out)


def _loads_an_engine(name: str, graph: dict) -> bool:
    """Whether importing package module ``name`` imports one of :data:`LAZY_ENGINES` (at any depth)."""
    seen, todo = {name}, [name]
    while todo:
        m = todo.pop()
        if _externals(m) & LAZY_ENGINES:
            return True
        parts = m.split(".")
        for w in list(graph.get(m, ())) + [".".join(parts[:i]) for i in range(2, len(parts))]:
            if w in MODULES and w not in seen:
                seen.add(w)
                todo.append(w)
    return False


def _function_imports(tree):
    """Every import statement inside a function, with whether a ``try`` around it catches ImportError."""
    out = []

    def visit(node, in_function, guarded):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                visit(child, True, False)
            elif isinstance(child, ast.Try):
                catches = any(h.type is not None and "ImportError" in ast.unparse(h.type) for h in child.handlers)
                for stmt in child.body:
                    visit(ast.Module(body=[stmt], type_ignores=[]), in_function, guarded or catches)
                for stmt in [n for h in child.handlers for n in h.body] + child.orelse + child.finalbody:
                    visit(ast.Module(body=[stmt], type_ignores=[]), in_function, guarded)
            elif isinstance(child, (ast.Import, ast.ImportFrom)):
                if in_function:
                    out.append((child, guarded))
            else:
                visit(child, in_function, guarded)

    visit(tree, False, False)
    return out


def test_imports_are_at_module_top_unless_they_load_a_heavy_engine():
    """An import inside a function loads a heavy optional engine (or a module of the package that does);
    every other import is at its module's top, where a newcomer reads the dependencies."""
    graph = _graph()
    found = []
    for name, path in MODULES.items():
        if "_generated" in name:
            continue
        base = name if _is_package(name) else name.rpartition(".")[0]
        for node, guarded in _function_imports(ast.parse(path.read_text())):
            if guarded:
                continue  # an optional dependency, its absence reported
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif node.level:
                pkg = base
                for _ in range(node.level - 1):
                    pkg = pkg.rpartition(".")[0]
                target = f"{pkg}.{node.module}" if node.module else pkg
                targets = [f"{target}.{a.name}" if f"{target}.{a.name}" in MODULES else target for a in node.names]
            else:
                targets = [node.module or ""]
            for t in targets:
                heavy = (_loads_an_engine(t, graph) if t in MODULES
                         else t.split(".")[0] in LAZY_ENGINES)
                if not heavy:
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)}")
                    break
    assert not found, "\n".join(found)


def test_the_import_rule_sees_a_light_import_in_a_function():
    tree = ast.parse("def f():\n    import json\n    try:\n        import numba\n    except ImportError:\n"
                     "        pass\n")
    assert [(ast.unparse(n), g) for n, g in _function_imports(tree)] == [("import json", False),
                                                                          ("import numba", True)]
    graph = _graph()
    assert not _loads_an_engine("linkage.errors", graph) and _loads_an_engine("linkage.kinematics._numba", graph)
