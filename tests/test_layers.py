"""The layers of the toolbox, enforced on every import the source contains.

Layers (bottom to top):

* **core**: ``omni_toolbox`` itself and its modules ``_startup`` (the program's first
  signal handlers, standard library only), ``conventions, exceptions, params, gains,
  certificate_seal, uncertainty, tomlio, model, trajectories, scenarios, layout, signals,
  controllers`` (the registry of controllers), ``csvtext`` (the number rule of the CSV
  files); it imports only core;
* **derivation**, **design** and the **runtime** (every other ``omni_toolbox``
  module below the application): three siblings that import core and
  themselves, never each other;
* **app**: ``omni_toolbox.app`` and everything under it, ``omni_toolbox.__main__``
  and the alias ``omni_toolbox.cli``; it may import anything, and nothing
  imports it.

The runtime is split into ordered sub-layers (bottom to top; a module imports core,
its own sub-layer and the sub-layers of lower rank, never one of its rank beside it
nor one above it):

0. **base**: ``compile_cache`` (the C compiler and its cache), ``integrate`` (RK4),
   ``disturbances``, ``sensing``, ``metrics``;
1. **model**: ``plant`` (eq. (9) in CasADi), ``laws`` (the control laws),
   ``compiled`` (their C steps), ``control``;
2. **simulation** (``simulate``) and, beside it, **identification** (``identify``:
   parameters from logs, with the plant and the sensors, not the closed loop);
3. **analysis**: ``robustness`` (the campaign) and ``plotting``;
4. **codegen**: ``codegen`` (the float and the fixed-point C exports and their checks
   on the host);
5. **firmware** (``firmware``: the exports on emulated Cortex-M, float and fixed
   point) and, beside it, **proof** (``prove``: Frama-C on an exported folder).

So code generation imports nothing of firmware (firmware is above it), and every
runtime module must be named in a sub-layer (a new one fails the test until it is).

Every ``import`` and ``from ... import`` in the three packages counts: at
module level, inside functions (lazy imports hide an edge, they do not remove
it) and under ``if TYPE_CHECKING:``. The last count too because an annotation
naming a class of a higher layer is a dependency on that layer all the same
(the type checker imports it, and the code's meaning depends on it); a
function that needs such a type takes it from a layer it may import. On the
same graph, the test finds import cycles: a cycle is a tangle even where
lazy imports keep it from failing at run time.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("omni_toolbox", "derivation", "design")

CORE = frozenset(
    f"omni_toolbox.{name}"
    for name in (
        "_startup",
        "conventions",
        "exceptions",
        "params",
        "gains",
        "certificate_seal",
        "uncertainty",
        "tomlio",
        "model",
        "trajectories",
        "scenarios",
        "layout",
        "signals",
        "controllers",
        "csvtext",
    )
)
APP_ROOTS = ("omni_toolbox.app", "omni_toolbox.__main__", "omni_toolbox.cli")

RANK = {"core": 0, "derivation": 1, "design": 1, "runtime": 1, "app": 2}
ALLOWED = {
    "core": {"core"},
    "derivation": {"core", "derivation"},
    "design": {"core", "design"},
    "runtime": {"core", "runtime"},
    "app": {"core", "derivation", "design", "runtime", "app"},
}

RUNTIME_SUBLAYERS: dict[str, tuple[int, tuple[str, ...]]] = {
    "base": (0, ("compile_cache", "integrate", "disturbances", "sensing", "metrics")),
    "model": (1, ("plant", "laws", "compiled", "control")),
    "simulation": (2, ("simulate",)),
    "identification": (2, ("identify",)),
    "analysis": (3, ("robustness", "plotting")),
    "codegen": (4, ("codegen",)),
    "firmware": (5, ("firmware",)),
    "proof": (5, ("prove",)),
}
"""Runtime sub-layer -> (rank, ``omni_toolbox`` packages and modules in it)."""


def _under(module: str, root: str) -> bool:
    return module == root or module.startswith(root + ".")


def layer_of(module: str) -> str:
    """The layer of a dotted module name of the three packages (module docstring)."""
    if module.startswith("derivation"):
        return "derivation"
    if module.startswith("design"):
        return "design"
    if module == "omni_toolbox" or any(_under(module, core) for core in CORE):
        return "core"
    if any(_under(module, root) for root in APP_ROOTS):
        return "app"
    return "runtime"


def sublayer_of(module: str) -> str | None:
    """The runtime sub-layer of a runtime module (module docstring), None if unnamed."""
    for name, (_, members) in RUNTIME_SUBLAYERS.items():
        if any(_under(module, f"omni_toolbox.{member}") for member in members):
            return name
    return None


@dataclass(frozen=True)
class Edge:
    """``importer`` imports ``imported`` at ``line``; ``how`` is module, lazy or type-checking."""

    importer: str
    imported: str
    line: int
    how: str


def module_files(root: Path, packages: Iterable[str]) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of ``packages`` under ``root``."""
    found: dict[str, Path] = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.Module) -> list[tuple[ast.Import | ast.ImportFrom, str]]:
    """Every import node with how it is reached: ``module``, ``lazy`` or ``type-checking``."""
    found: list[tuple[ast.Import | ast.ImportFrom, str]] = []

    def visit(node: ast.AST, how: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import | ast.ImportFrom):
                found.append((child, how))
            elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                visit(child, "type-checking" if how == "type-checking" else "lazy")
            elif isinstance(child, ast.If) and _is_type_checking(child.test):
                for item in child.body:
                    visit_one(item, "type-checking")
                for item in child.orelse:
                    visit_one(item, how)
            else:
                visit(child, how)

    def visit_one(node: ast.AST, how: str) -> None:
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.append((node, how))
        else:
            visit(node, how)

    visit(tree, "module")
    return found


def import_graph(root: Path, packages: Iterable[str] = PACKAGES) -> list[Edge]:
    """Every edge between modules of ``packages`` under ``root`` (module docstring)."""
    packages = tuple(packages)
    files = module_files(root, packages)
    edges: list[Edge] = []
    for module, path in files.items():
        is_package = path.name == "__init__.py"
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node, how in _imports(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                base = node.module or ""
                if node.level:
                    anchor = module.split(".")
                    anchor = anchor if is_package else anchor[:-1]
                    anchor = anchor[: len(anchor) - (node.level - 1)]
                    base = ".".join([*anchor, base] if base else anchor)
                for alias in node.names:
                    candidate = f"{base}.{alias.name}"
                    targets.append(candidate if candidate in files else base)
            for target in targets:
                if target.split(".")[0] not in packages:
                    continue
                # ``import a.b.c`` of a module not in the tree: its nearest existing parent.
                while target not in files and "." in target:
                    target = target.rsplit(".", 1)[0]
                if target != module:
                    edges.append(Edge(module, target, node.lineno, how))
    return edges


def layer_violations(edges: Iterable[Edge]) -> list[str]:
    """One message per edge that breaks the layers: ``a.b imports c.d (layer X above Y)``."""
    messages = []
    for edge in edges:
        where = f"line {edge.line}, {edge.how} import"
        low, high = layer_of(edge.importer), layer_of(edge.imported)
        if high not in ALLOWED[low]:
            relation = "above" if RANK[high] > RANK[low] else "beside"
            messages.append(
                f"{edge.importer} imports {edge.imported} (layer {high} {relation} layer "
                f"{low}; {where})"
            )
            continue
        if low != "runtime" or high != "runtime":
            continue
        sub_low, sub_high = sublayer_of(edge.importer), sublayer_of(edge.imported)
        unnamed = [m for m, s in ((edge.importer, sub_low), (edge.imported, sub_high)) if not s]
        if sub_low is None or sub_high is None:
            messages.append(
                f"{edge.importer} imports {edge.imported} ({', '.join(unnamed)} in no runtime "
                f"sub-layer: name it in RUNTIME_SUBLAYERS; {where})"
            )
            continue
        rank_low, rank_high = RUNTIME_SUBLAYERS[sub_low][0], RUNTIME_SUBLAYERS[sub_high][0]
        if sub_low == sub_high or rank_high < rank_low:
            continue
        relation = "above" if rank_high > rank_low else "beside"
        messages.append(
            f"{edge.importer} imports {edge.imported} (runtime sub-layer {sub_high} "
            f"{relation} sub-layer {sub_low}; {where})"
        )
    return sorted(set(messages))


def import_cycles(edges: Iterable[Edge]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    graph: dict[str, set[str]] = {}
    for edge in edges:
        graph.setdefault(edge.importer, set()).add(edge.imported)
        graph.setdefault(edge.imported, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = 0

    def connect(node: str) -> None:
        nonlocal counter
        index[node] = low[node] = counter
        counter += 1
        stack.append(node)
        on_stack.add(node)
        for successor in sorted(graph[node]):
            if successor not in index:
                connect(successor)
                low[node] = min(low[node], low[successor])
            elif successor in on_stack:
                low[node] = min(low[node], index[successor])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            connect(node)
    return sorted(components)


def _cycle_message(component: list[str], edges: Iterable[Edge]) -> str:
    members = set(component)
    inside = sorted(
        {
            f"{e.importer} -> {e.imported} ({e.how})"
            for e in edges
            if {e.importer, e.imported} <= members
        }
    )
    return "import cycle among " + ", ".join(component) + ": " + "; ".join(inside)


# -- the real tree -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def edges() -> list[Edge]:
    return import_graph(REPO)


def test_every_package_is_parsed(edges: list[Edge]) -> None:
    files = module_files(REPO, PACKAGES)
    assert {
        "omni_toolbox.app.cli",
        "omni_toolbox.simulate",
        "design.tune",
        "derivation.model",
    } <= set(files)
    importers = {edge.importer for edge in edges}
    assert {"omni_toolbox.app.pipeline", "design.tune", "derivation.checks"} <= importers


def test_no_module_imports_a_layer_above_or_beside_it(edges: list[Edge]) -> None:
    problems = layer_violations(edges)
    assert not problems, "\n".join(problems)


def test_every_runtime_module_is_in_a_sublayer() -> None:
    runtime = [m for m in module_files(REPO, ("omni_toolbox",)) if layer_of(m) == "runtime"]
    assert {"omni_toolbox.codegen.fixed", "omni_toolbox.firmware.fixed_pil"} <= set(runtime)
    unnamed = [m for m in runtime if sublayer_of(m) is None]
    assert not unnamed, "in no runtime sub-layer (name them in RUNTIME_SUBLAYERS): " + ", ".join(
        unnamed
    )


def test_codegen_imports_nothing_of_firmware(edges: list[Edge]) -> None:
    found = [
        f"{e.importer} -> {e.imported} (line {e.line}, {e.how})"
        for e in edges
        if _under(e.importer, "omni_toolbox.codegen")
        and _under(e.imported, "omni_toolbox.firmware")
    ]
    assert not found, "\n".join(found)
    # ... while firmware does build on code generation (the order is real, not vacuous).
    assert any(
        _under(e.importer, "omni_toolbox.firmware") and _under(e.imported, "omni_toolbox.codegen")
        for e in edges
    )


def test_no_import_cycles(edges: list[Edge]) -> None:
    cycles = import_cycles(edges)
    assert not cycles, "\n".join(_cycle_message(c, edges) for c in cycles)


# -- the checker itself, on inputs made to fail ---------------------------------------------


def _edges(graph: Mapping[str, Iterable[str]]) -> list[Edge]:
    return [Edge(a, b, 1, "lazy") for a, targets in graph.items() for b in targets]


def test_checker_names_each_offending_edge() -> None:
    graph = {
        "omni_toolbox.params": ["omni_toolbox.simulate"],  # core importing the runtime
        "omni_toolbox.simulate": ["design.tune", "omni_toolbox.model"],  # a sibling, and core
        "design.tune": ["omni_toolbox.app.pipeline"],  # the app
        "omni_toolbox.app.pipeline": ["design.tune", "derivation.checks"],  # allowed
    }
    assert layer_violations(_edges(graph)) == [
        "design.tune imports omni_toolbox.app.pipeline (layer app above layer design; "
        "line 1, lazy import)",
        "omni_toolbox.params imports omni_toolbox.simulate (layer runtime above layer core; "
        "line 1, lazy import)",
        "omni_toolbox.simulate imports design.tune (layer design beside layer runtime; "
        "line 1, lazy import)",
    ]


def test_checker_rejects_edges_against_the_runtime_sublayers() -> None:
    graph = {
        # lazy and type-checking imports count as much as module-level ones
        "omni_toolbox.codegen.export": ["omni_toolbox.firmware.toolchain"],
        "omni_toolbox.simulate.batch": ["omni_toolbox.identify.box"],  # beside it
        "omni_toolbox.plant": ["omni_toolbox.new_module"],  # in no sub-layer
        # allowed: down the order, within one sub-layer, to core
        "omni_toolbox.firmware.fixed_pil": [
            "omni_toolbox.codegen.fixed.lowering.law",
            "omni_toolbox.plant",
        ],
        "omni_toolbox.laws.expressions": ["omni_toolbox.plant", "omni_toolbox.controllers"],
        "omni_toolbox.robustness.campaign": ["omni_toolbox.plotting", "omni_toolbox.metrics"],
        "omni_toolbox.prove.run": ["omni_toolbox.codegen"],
    }
    edges = [
        *_edges(graph),
        Edge("omni_toolbox.codegen.fixed.export", "omni_toolbox.firmware", 7, "type-checking"),
    ]
    assert layer_violations(edges) == [
        "omni_toolbox.codegen.export imports omni_toolbox.firmware.toolchain (runtime "
        "sub-layer firmware above sub-layer codegen; line 1, lazy import)",
        "omni_toolbox.codegen.fixed.export imports omni_toolbox.firmware (runtime "
        "sub-layer firmware above sub-layer codegen; line 7, type-checking import)",
        "omni_toolbox.plant imports omni_toolbox.new_module (omni_toolbox.new_module in no "
        "runtime sub-layer: name it in RUNTIME_SUBLAYERS; line 1, lazy import)",
        "omni_toolbox.simulate.batch imports omni_toolbox.identify.box (runtime sub-layer "
        "identification beside sub-layer simulation; line 1, lazy import)",
    ]


def test_checker_finds_cycles() -> None:
    graph = {
        "omni_toolbox.app.pipeline": ["omni_toolbox.app.report"],
        "omni_toolbox.app.report": ["omni_toolbox.app.results", "omni_toolbox.app.pipeline"],
        "omni_toolbox.app.results": ["omni_toolbox.gains"],
        "design.a": ["design.b"],
        "design.b": ["design.c"],
        "design.c": ["design.a"],
    }
    assert import_cycles(_edges(graph)) == [
        ["design.a", "design.b", "design.c"],
        ["omni_toolbox.app.pipeline", "omni_toolbox.app.report"],
    ]
    assert import_cycles(_edges({"a.x": ["a.y"], "a.y": ["a.z"]})) == []


def test_layers_of_names() -> None:
    assert layer_of("omni_toolbox") == "core"
    assert layer_of("omni_toolbox.uncertainty") == "core"
    assert layer_of("omni_toolbox.signals.layouts") == "core"
    assert layer_of("omni_toolbox.simulate") == "runtime"
    assert layer_of("omni_toolbox.robustness.campaign") == "runtime"
    assert layer_of("omni_toolbox.application") == "runtime"  # a prefix is not a package
    assert layer_of("omni_toolbox.app.cli.tune") == "app"
    assert layer_of("omni_toolbox.__main__") == "app"
    assert layer_of("design.uncertainty") == "design"
    assert layer_of("omni_toolbox.controllers") == "core"
    assert sublayer_of("omni_toolbox.codegen.fixed.lowering.law") == "codegen"
    assert sublayer_of("omni_toolbox.firmware.fixed_pil_loop") == "firmware"
    assert sublayer_of("omni_toolbox.compiled") == "model"
    assert sublayer_of("omni_toolbox.compile_cache") == "base"
    assert sublayer_of("omni_toolbox.identify.play") == "identification"
    assert sublayer_of("omni_toolbox.codegenerator") is None  # a prefix is not a package


def test_parser_sees_lazy_relative_and_type_checking_imports(tmp_path: Path) -> None:
    package = tmp_path / "omni_toolbox"
    (package / "app").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "app" / "__init__.py").write_text("")
    (package / "app" / "pipeline.py").write_text("")
    (package / "params.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "import numpy\n"
        "if TYPE_CHECKING:\n"
        "    from omni_toolbox.app.pipeline import run\n"
        "def f():\n"
        "    from . import simulate\n"
        "    import design.tune\n"
        "    return simulate, design\n"
    )
    (package / "simulate.py").write_text("from .params import x\n")
    found = import_graph(tmp_path)
    assert {(e.importer, e.imported, e.how) for e in found} == {
        ("omni_toolbox.params", "omni_toolbox.app.pipeline", "type-checking"),
        ("omni_toolbox.params", "omni_toolbox.simulate", "lazy"),
        ("omni_toolbox.params", "design", "lazy"),
        ("omni_toolbox.simulate", "omni_toolbox.params", "module"),
    }
    problems = layer_violations(found)
    assert len(problems) == 3
    assert problems[0].startswith(
        "omni_toolbox.params imports design (layer design above layer core"
    )
    assert import_cycles(found) == [["omni_toolbox.params", "omni_toolbox.simulate"]]
