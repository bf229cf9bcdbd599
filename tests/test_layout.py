"""The package layout keeps its concerns apart (docs/api.md, "Layout").

The imports are read from the sources with :mod:`ast`, module-level and function-level
alike (a lazy import is still a dependency), so these tests hold without importing anything.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "pneumo_fmu"


def _module_name(path):
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path):
    """Absolute names of every module ``path`` imports (relative imports resolved)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            found.add(mod)
            # "from . import x" and "from .pkg import mod" may name submodules
            found.update(f"{mod}.{a.name}" for a in node.names)
    return found


def _graph():
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        graph[name] = {m for m in _imports(path) if m in modules and m != name}
    return graph, modules


def _cycle(graph):
    """One import cycle as a list of modules, or None."""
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
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


@pytest.mark.slow
def test_every_import_of_the_package_names_a_module_or_a_name_of_one():
    """A relative import that counts its dots wrong (a module moved into a package) resolves
    to a module that does not exist; the graph above would silently leave it out."""
    _, modules = _graph()
    wrong = []
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
                if target not in modules:
                    wrong.append(f"{name}: from {'.' * node.level}{node.module or ''}")
    assert not wrong, f"imports of modules that do not exist: {wrong}"


@pytest.mark.slow
def test_no_import_cycle_between_modules():
    graph, _ = _graph()
    cycle = _cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


@pytest.mark.slow
def test_subpackages_exist_and_cli_is_on_top():
    _, modules = _graph()
    for sub in ("model", "fmi", "engines", "studies"):
        assert f"pneumo_fmu.{sub}" in modules
    graph, _ = _graph()
    # only the docs generator, which documents the CLI, and ``python -m pneumo_fmu``, which
    # runs it, sit above it
    importers = {m for m, deps in graph.items() if "pneumo_fmu.cli" in deps}
    assert importers <= {"pneumo_fmu.docgen", "pneumo_fmu.__main__"}, \
        f"{sorted(importers)} import the CLI"


def _external(path):
    return {m.split(".")[0] for m in _imports(path) if not m.startswith("pneumo_fmu")}


@pytest.mark.slow
@pytest.mark.parametrize("path", sorted((PACKAGE / "model").glob("*.py")), ids=lambda p: p.name)
def test_the_model_imports_neither_fmpy_nor_pythonfmu(path):
    assert not _external(path) & {"fmpy", "pythonfmu", "libcosimpy", "pyssp_standard"}
    graph, _ = _graph()
    outside = {m for m in graph[_module_name(path)] if not m.startswith("pneumo_fmu.model")}
    assert outside <= {"pneumo_fmu"}, f"the model imports {sorted(outside)}"


@pytest.mark.parametrize("path", sorted((ROOT / "fmu_src").glob("*.py")), ids=lambda p: p.name)
def test_fmu_sources_import_only_pythonfmu_and_the_package(path):
    allowed = {"pythonfmu", "pneumo_fmu", "__future__"}
    assert _external(path) | {m.split(".")[0] for m in _imports(path)} <= allowed


#: the co-simulation engines: the fmpy master (a package, every module of it), libcosim, ecos
CO_SIMULATION_ENGINES = sorted(
    [_module_name(p) for p in (PACKAGE / "engines" / "master").glob("*.py")]
    + ["pneumo_fmu.engines.libcosim", "pneumo_fmu.engines.ecos"])


def test_the_master_is_a_package_of_one_module_per_concept():
    names = {p.stem for p in (PACKAGE / "engines" / "master").glob("*.py")}
    assert names == {"__init__", "errors", "loading", "instance", "bindings", "coupled"}


@pytest.mark.slow
@pytest.mark.parametrize("module", CO_SIMULATION_ENGINES)
def test_co_simulation_engines_know_variable_names_not_control_laws(module):
    graph, _ = _graph()
    laws = {"pneumo_fmu.model.control", "pneumo_fmu.model.plant", "pneumo_fmu.model.valve",
            "pneumo_fmu.model.reference"}
    found = {m for m in graph[module] if any(m == n or m.startswith(n + ".") for n in laws)}
    assert not found, f"{module} imports {sorted(found)}"
