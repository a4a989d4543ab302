"""The import graph runs one way (docs/architecture.md): no circles between project modules, and inside
offroad_sim each layer imports only the layers below it:

    simulator (env, scene, vehicle, footprint, terrain_code, ...)  <  sources  <  training, adaptation,
    online, evaluation
    <  cli  <  the `python -m offroad_sim.<verb>` entry modules
"""

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("runkit", "terrains", "carol", "offroad_sim", "experiments", "benchmarks")
ENTRY_MODULES = {"offroad_sim.train", "offroad_sim.adapt", "offroad_sim.context", "offroad_sim.evaluate",
                 "offroad_sim.view", "offroad_sim.encoder", "offroad_sim.benchmark"}  # fmt: skip
LAYERS = {"sources": 1, "training": 2, "adaptation": 2, "online": 2, "evaluation": 2, "cli": 3}
"""offroad_sim's layers above the simulator (0); entry modules are layer 4."""


def module_name(path: pathlib.Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def graph() -> dict[str, set[str]]:
    """Project module -> the project modules it imports (at any depth of the file)."""
    files = {module_name(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}
    edges: dict[str, set[str]] = {}
    for name, path in files.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                targets = [f"{node.module}.{a.name}" for a in node.names] + [node.module]
            else:
                continue
            for target in targets:
                while target and target not in files:
                    target = target.rpartition(".")[0]
                if target and target != name and not files[target].name == "__init__.py":
                    found.add(target)
        edges[name] = found
    return edges


def layer(module: str) -> int | None:
    if not module.startswith("offroad_sim"):
        return None
    if module in ENTRY_MODULES:
        return 4
    parts = module.split(".")
    return LAYERS.get(parts[1], 0) if len(parts) > 1 else 0


def test_no_import_circles():
    edges, circles = graph(), []
    state: dict[str, int] = {}  # 1 = on the stack, 2 = done

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                circles.append(stack[stack.index(nxt) :] + [nxt] if nxt in stack else [node, nxt])
            elif nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = 2

    for start in sorted(edges):
        if start not in state:
            visit(start, [start])
    assert not circles, circles


def test_offroad_sim_layers_import_only_downwards():
    offenders = []
    for module, targets in graph().items():
        own = layer(module)
        if own is None:
            continue
        offenders += [f"{module} -> {t}" for t in targets if layer(t) is not None and layer(t) > own]
    assert not offenders, offenders


def test_only_the_entry_modules_and_the_cli_import_the_cli():
    offenders = [f"{m} -> {t}" for m, targets in graph().items() for t in targets
                 if t.startswith("offroad_sim.cli") and layer(m) not in (3, 4)]  # fmt: skip
    assert not offenders, offenders
