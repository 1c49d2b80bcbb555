"""The code base stays readable: small modules and functions, layers that import downwards only."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("controllers", "certify", "reports")
MODULE_LINES, FUNCTION_LINES = 500, 80


def _modules() -> dict[str, Path]:
    modules = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            modules[name.removesuffix(".__init__")] = path
    return modules


def _runtime_imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The modules of the code base that ``name`` imports when it runs (anywhere in it, lazily too), outside
    ``if TYPE_CHECKING:`` blocks, which only annotate."""
    tree = ast.parse(path.read_text())
    typing_only = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            typing_only |= {id(n) for n in ast.walk(node)}
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            found.add(base)
            found |= {f"{base}.{alias.name}" for alias in node.names}
    return {m for m in found if m in modules and m != name}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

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
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_module_is_longer_than_500_lines():
    long = {name: n for name, path in _modules().items() if (n := len(path.read_text().splitlines())) > MODULE_LINES}
    assert not long, long


def test_no_function_is_longer_than_80_lines():
    long = {}
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > FUNCTION_LINES:
                    long[f"{name}.{node.name}"] = n
    assert not long, long


def test_no_call_passes_more_than_four_positional_arguments():
    many = []
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and sum(not isinstance(a, ast.Starred) for a in node.args) > 4:
                many.append(f"{name}:{node.lineno} {ast.unparse(node.func)}")
    assert not many, many


def test_no_import_cycle_even_through_lazy_imports():
    modules = _modules()
    graph = {name: _runtime_imports(name, path, modules) for name, path in modules.items()}
    assert not _cycles(graph), _cycles(graph)


def test_the_core_and_the_objects_do_not_import_the_product_or_the_report():
    """controllers/ (the paper's objects) imports nothing of certify/ or reports/; certify/core/ nothing of
    the stages above it or of the report."""
    modules = _modules()
    above = {"controllers": ("certify", "reports"), "certify.core": ("reports", "certify.cli", "certify.paper")}
    wrong = []
    for name, path in modules.items():
        for layer, forbidden in above.items():
            if name == layer or name.startswith(layer + "."):
                wrong += [(name, m) for m in _runtime_imports(name, path, modules) if m.startswith(forbidden)]
    assert not wrong, wrong


@pytest.mark.parametrize(
    "graph, expected", [({"a": {"b"}, "b": {"a"}, "c": {"a"}}, [["a", "b"]]), ({"a": {"b"}, "b": set()}, [])]
)
def test_the_cycle_finder_finds_cycles(graph, expected):
    assert _cycles(graph) == expected


# The pipeline's stages in the order a check runs them (issue 30, item 2): a stage imports only earlier ones.
STAGES = (
    "controllers",  # the paper's objects
    "certify.theorems",  # the paper's theorems: each one's conditions, constants and assembly (issue 30, item 1)
    "certify.core",  # records, formats, problems, workers
    "certify.sampled",  # sample
    "certify.synthesis",  # synthesise
    "certify.kernels",  # the compiled bounds the prover runs
    "certify.rigorous",  # prove
    "certify.simulation",  # simulate
    "reports",  # report
    "certify.pipeline",  # the driver: the steps above in order (sample, synthesise, prove, guided rounds)
    "certify.tuning",  # the tuning search, over all of the above
)
# A module of the code base in no stage is the product (api, cli*, paper, systems, ...): it comes after them all.


def _stage(name: str) -> int:
    found = [i for i, s in enumerate(STAGES) if name == s or name.startswith(s + ".")]
    return max(found) if found else len(STAGES)


def backward_edges(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    """The imports ``(module, imported)`` of ``graph`` from an earlier stage of :data:`STAGES` to a later one."""
    edges = set()
    for name, imported in graph.items():
        for m in imported:
            if _stage(m) > _stage(name):
                edges.add((name, m))
    return edges


def test_the_finder_of_backward_edges_finds_an_earlier_stage_importing_a_later_one():
    graph = {
        "certify.sampled.x": {"certify.core.y", "reports.z"},
        "reports.z": {"certify.sampled.x"},
        "certify.rigorous.w": {"certify.api"},
        "certify.api": {"certify.rigorous.w", "certify.cli"},
    }
    assert backward_edges(graph) == {("certify.sampled.x", "reports.z"), ("certify.rigorous.w", "certify.api")}


def test_the_import_finder_sees_imports_inside_functions_and_not_those_only_for_annotations(tmp_path):
    """The stage order holds for lazy imports too (issue 30, item 2): an import inside a function is an edge."""
    path = tmp_path / "m.py"
    path.write_text(
        "from typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n    import reports.a\n\n\n"
        "def f():\n    from certify.rigorous import b\n"
    )
    modules = dict.fromkeys(("certify.sampled.m", "reports.a", "certify.rigorous", "certify.rigorous.b"), path)
    assert _runtime_imports("certify.sampled.m", path, modules) == {"certify.rigorous", "certify.rigorous.b"}


def test_no_stage_imports_a_later_one():
    modules = _modules()
    graph = {name: _runtime_imports(name, path, modules) for name, path in modules.items()}
    assert backward_edges(graph) == set()
