"""carol/ is env-agnostic: it must never import offroad_sim or terrains (DESIGN.md)."""

import ast
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_carol_source_never_imports_offroad_sim_or_terrains():
    offenders = []
    for path in (ROOT / "carol").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else ([node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            )
            offenders += [f"{path.name}: {n}" for n in names if n.split(".")[0] in ("offroad_sim", "terrains")]
    assert not offenders, offenders


def test_importing_carol_loads_neither_package():
    code = (
        "import sys, carol; bad = [m for m in sys.modules if m.split('.')[0] in ('offroad_sim', 'terrains')]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
