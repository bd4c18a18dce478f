"""The package reads as layers: no import cycles between modules or between packages, and every
package imports only from the layers below it, along the data flow card -> spec -> scene ->
simulation -> env.

Imports are read from the sources (nothing is imported), wherever they are: at the top of a
module, inside functions and under ``if TYPE_CHECKING:`` (a type-only import is a dependency of
the code's meaning too, and skipping them would hide a cycle a refactor could make real). What a
module imports is what its code names: ``from wallbench.engine import predicates`` imports the
module ``wallbench.engine.predicates``. The implicit import of parent packages (Python runs
``wallbench/__init__.py`` before any ``wallbench.*`` module) is not counted, or every module
would depend on the top package.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import wallbench

ROOT = Path(wallbench.__file__).parent

LAYERS: list[set[str]] = [
    {"errors", "geometry", "seeding", "video"},
    {"assets"},  # catalogues a card may name: object kinds, textures and looks, pictograms
    {"engine"},  # cards, specs, variants, episodes, predicates, rubric, first touch
    {"embodiment"},  # robots (MJCF ones are read with the card reader)
    {"sim"},  # scene compiler, simulation, rendering
    {"control"},
    {"skills"},
    {"tasks"},  # hooks: samplers and experts
    {"env"},
    {"registry"},
    {""},  # the top package: ``import wallbench`` registers the tasks
    {"baselines"},  # baseline cards, models, training; their checkpoints are policies of evaluation
    {"dm_env", "evaluation"},
    {"export"},
    {"vqa"},  # embodied VQA: questions from expert frames, truth from the simulator, models, scorer, server
    {"leaderboard"},  # entries of scored submissions, their table, significance, the static site
    {"scoring"},  # blind rounds: sealed seeds, submissions, sandboxes; their entries go to the leaderboard
    {"tools"},
    {"cli"},
]
"""Bottom to top, by package under ``wallbench`` ("" is ``wallbench/__init__.py``). A package may
import its own modules and the packages of lower layers, never those of its own layer or above."""


def _modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = ("wallbench", *path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _targets(node: ast.AST, module: str) -> list[str]:
    """The wallbench modules an import statement imports."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    elif isinstance(node, ast.ImportFrom):
        base = node.module or ""
        if node.level:  # relative: from the module's own package
            package = module.split(".") if MODULES[module].name == "__init__.py" else module.split(".")[:-1]
            base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
        names = [base] if base in MODULES else []
        names += [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES]
        if not names:
            names = [base]
    else:
        return []
    out = []
    for name in names:
        if name.split(".")[0] != "wallbench":
            continue
        while name not in MODULES:  # ``import wallbench.engine.spec.TaskSpec``-like spellings
            name = name.rpartition(".")[0]
        out.append(name)
    return out


def _module_graph() -> dict[str, dict[str, str]]:
    """module -> {imported module: where ("path:line")}."""
    graph: dict[str, dict[str, str]] = {m: {} for m in MODULES}
    for module, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            for target in _targets(node, module):
                if target != module:
                    graph[module].setdefault(target, f"{path.relative_to(ROOT.parent)}:{node.lineno}")
    return graph


def package(module: str) -> str:
    """``wallbench.sim.scene`` -> ``sim``, ``wallbench.env`` -> ``env``, ``wallbench`` -> ``""``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _package_graph(graph: dict[str, dict[str, str]]) -> dict[str, dict[str, str]]:
    """package -> {imported package: one import that makes the edge ("module -> module (path:line)")}."""
    out: dict[str, dict[str, str]] = defaultdict(dict)
    for module, targets in graph.items():
        out[package(module)]
        for target, where in sorted(targets.items()):
            if package(target) != package(module):
                out[package(module)].setdefault(package(target), f"{module} -> {target} ({where})")
    return dict(out)


def _cycles(graph: dict[str, dict[str, str]]) -> list[list[str]]:
    """One cycle (a path back to its start) per strongly connected component of more than one node."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[set[str]] = []

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, {})):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(component)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    cycles = []
    for component in components:
        start = min(component)
        paths, seen = {start: [start]}, {start}
        frontier = [start]
        while frontier:  # breadth first, within the component, back to the start
            v = frontier.pop(0)
            for w in sorted(graph[v]):
                if w == start:
                    cycles.append(paths[v] + [start])
                    frontier = []
                    break
                if w in component and w not in seen:
                    seen.add(w)
                    paths[w] = paths[v] + [w]
                    frontier.append(w)
    return cycles


def _explain(cycle: list[str], graph: dict[str, dict[str, str]]) -> str:
    return "\n".join(f"  {a or 'wallbench'} -> {b or 'wallbench'}: {graph[a][b]}" for a, b in zip(cycle, cycle[1:]))


GRAPH = _module_graph()
PACKAGES = _package_graph(GRAPH)


def test_the_analysis_sees_imports_inside_functions_and_type_only_ones():
    assert "wallbench.evaluation.capture" in GRAPH["wallbench.evaluation.recording"]  # inside a function
    assert "wallbench.sim.simulation" in GRAPH["wallbench.skills.context"]  # under TYPE_CHECKING
    assert "wallbench.engine.predicates" in GRAPH["wallbench.engine.spec"]  # inside a function
    assert "wallbench.registry" in GRAPH["wallbench"]


def test_the_module_graph_has_no_cycle():
    cycles = _cycles(GRAPH)
    assert not cycles, "import cycles between modules:\n" + "\n\n".join(_explain(c, GRAPH) for c in cycles)


def test_the_package_graph_has_no_cycle():
    cycles = _cycles(PACKAGES)
    assert not cycles, "import cycles between packages:\n" + "\n\n".join(_explain(c, PACKAGES) for c in cycles)


def test_every_package_imports_only_from_the_layers_below():
    layer_of = {name: i for i, layer in enumerate(LAYERS) for name in layer}
    unplaced = sorted(p or "wallbench" for p in PACKAGES if p not in layer_of)
    assert not unplaced, f"packages in no layer (add them to LAYERS): {unplaced}"
    upward = [
        f"  {a or 'wallbench'} (layer {layer_of[a]}) -> {b or 'wallbench'} (layer {layer_of[b]}): {where}"
        for a, targets in sorted(PACKAGES.items())
        for b, where in sorted(targets.items())
        if layer_of[b] >= layer_of[a]
    ]
    assert not upward, "imports that do not point down the layers:\n" + "\n".join(upward)


def _imports_of(prefix: str, forbidden: str) -> list[str]:
    return [
        f"  {module} -> {target} ({where})"
        for module, targets in sorted(GRAPH.items())
        if module == prefix or module.startswith(prefix + ".")
        for target, where in sorted(targets.items())
        if target == forbidden or target.startswith(forbidden + ".")
    ]


def test_the_simulation_never_imports_the_tasks():
    found = _imports_of("wallbench.sim", "wallbench.tasks")
    assert not found, "wallbench.sim imports wallbench.tasks (pass what the scene needs in):\n" + "\n".join(found)


def test_the_engine_never_imports_the_simulation():
    found = _imports_of("wallbench.engine", "wallbench.sim")
    assert not found, "wallbench.engine imports wallbench.sim (use wallbench.engine.sim_view):\n" + "\n".join(found)


def test_nothing_below_the_top_package_imports_it():
    below = {name for layer in LAYERS[: LAYERS.index({""})] for name in layer}
    found = [
        f"  {module} ({where})"
        for module, targets in sorted(GRAPH.items())
        if package(module) in below and "wallbench" in targets
        for where in [targets["wallbench"]]
    ]
    assert not found, "modules below the top package import wallbench itself:\n" + "\n".join(found)


def test_the_asset_catalogues_import_nothing_of_wallbench_but_themselves():
    found = [
        f"  {module} -> {target} ({where})"
        for module, targets in sorted(GRAPH.items())
        if package(module) == "assets"
        for target, where in sorted(targets.items())
        if package(target) != "assets"
    ]
    assert not found, "wallbench.assets imports other packages:\n" + "\n".join(found)
