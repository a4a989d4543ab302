"""Import boundaries (docs/architecture.md): runkit is the bottom layer (stdlib only, imports nothing of the
project); terrains imports neither offroad_sim nor carol; carol is env-agnostic (never imports offroad_sim,
terrains, experiments or benchmarks); an experiment (experiments/) builds on carol and runkit only (never
offroad_sim, terrains or benchmarks); and no package imports another package's private modules or names."""

import ast
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PROJECT = ("runkit", "terrains", "carol", "offroad_sim", "benchmarks", "experiments")


def imports(package: str):
    """(file, imported module, imported names) for every import statement in `package`."""
    for path in sorted((ROOT / package).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    yield path, alias.name, []
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                yield path, node.module or "", [a.name for a in node.names]


def top(module: str) -> str:
    return module.split(".")[0]


def test_carol_source_never_imports_offroad_sim_terrains_or_experiments():
    banned = ("offroad_sim", "terrains", "experiments", "benchmarks")
    offenders = [f"{p.name}: {m}" for p, m, _ in imports("carol") if top(m) in banned]
    assert not offenders, offenders


def test_experiments_source_never_imports_offroad_sim_or_terrains():
    banned = ("offroad_sim", "terrains", "benchmarks")
    offenders = [f"{p.relative_to(ROOT)}: {m}" for p, m, _ in imports("experiments") if top(m) in banned]
    assert not offenders, offenders


def test_terrains_source_never_imports_offroad_sim_or_carol():
    banned = ("offroad_sim", "carol", "benchmarks", "experiments")
    offenders = [f"{p.name}: {m}" for p, m, _ in imports("terrains") if top(m) in banned]
    assert not offenders, offenders


def test_runkit_imports_only_the_standard_library():
    """Except ray in runkit/ray_backend.py (runkit.sweep's Ray backend), and there only inside its functions:
    every runkit module imports without ray installed."""
    allowed = set(sys.stdlib_module_names) | {"__future__", "runkit"}
    offenders = [f"{p.name}: {m}" for p, m, _ in imports("runkit")
                 if top(m) not in allowed and (p.name, top(m)) != ("ray_backend.py", "ray")]  # fmt: skip
    assert not offenders, offenders
    tree = ast.parse((ROOT / "runkit" / "ray_backend.py").read_text())
    todo, eager = list(tree.body), []
    while todo:  # the statements that run on import: everything outside function bodies
        node = todo.pop()
        if isinstance(node, ast.Import):
            eager += [a.name for a in node.names if top(a.name) == "ray"]
        elif isinstance(node, ast.ImportFrom):
            eager += [node.module] if top(node.module or "") == "ray" else []
        elif not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            todo.extend(ast.iter_child_nodes(node))
    assert not eager, f"runkit/ray_backend.py imports ray on import: {eager}"


def test_no_private_imports_across_packages():
    offenders = []
    for package in PROJECT:
        for path, module, names in imports(package):
            if top(module) not in PROJECT or top(module) == package:
                continue
            private = [part for part in module.split(".")[1:] if part.startswith("_") and part != "__init__"]
            private += [n for n in names if n.startswith("_")]
            if private:
                offenders.append(f"{path.relative_to(ROOT)}: {module} {private}")
    assert not offenders, offenders


def test_importing_carol_loads_neither_package():
    code = (
        "import sys, carol; bad = [m for m in sys.modules if m.split('.')[0] in "
        "('offroad_sim', 'terrains', 'experiments')]; assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_importing_the_experiments_loads_neither_offroad_sim_nor_terrains():
    pytest.importorskip("Box2D", reason="the LunarLander env needs the box2d extra")
    modules = sorted(
        f"experiments.{'.'.join(p.relative_to(ROOT / 'experiments').with_suffix('').parts)}"
        for p in (ROOT / "experiments").rglob("*.py")
        if p.name != "__init__.py"
    )
    code = (
        f"import sys, importlib; [importlib.import_module(m) for m in {modules!r}]; "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('offroad_sim', 'terrains')]; assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_importing_runkit_loads_nothing_of_the_project():
    code = (
        "import sys, runkit, runkit.cli, runkit.errors, runkit.atomic, runkit.sweep, runkit.ray_backend; "
        f"bad = [m for m in sys.modules if m.split('.')[0] in {PROJECT[1:]!r} + ('ray',)]; assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
