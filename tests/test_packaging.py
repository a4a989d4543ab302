"""The wheel carries what an installed user needs (every package, the vehicle model and the shipped artifacts)
and builds without a warning."""

import json
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
from setuptools import find_packages

from offroad_sim.constants import shipped_policies_dir

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = {
    "concrete": ("model.zip", "transition.pt", "source.json", "model_card.json"),
    "grass": ("model.zip", "transition.pt", "source.json", "model_card.json"),
    "swae": ("swae.npz", "model_card.json"),
}


def test_the_package_list_is_every_package_on_disk_plus_the_policies():
    listed = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    found = find_packages(str(ROOT), include=["offroad_sim*", "carol*", "terrains*", "runkit*"])
    assert sorted(listed) == sorted([*found, "offroad_sim.policies"])


BUILD = """
import contextlib, io, json, sys, warnings
import setuptools.build_meta as backend
with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(io.StringIO()):
    warnings.simplefilter("always")
    with contextlib.redirect_stderr(io.StringIO()):
        backend.build_wheel(sys.argv[1])
print(json.dumps([f"{w.category.__name__}: {str(w.message).splitlines()[0]}" for w in caught]))
"""
"""Build the wheel into argv[1] with the build backend pip uses; print the warnings it gave (JSON)."""


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, list[str]]:
    """(the wheel built from the checkout, the build's warnings)."""
    out = tmp_path_factory.mktemp("wheel")
    run = subprocess.run([sys.executable, "-c", BUILD, str(out)], cwd=ROOT, check=True, capture_output=True,
                         text=True)  # fmt: skip
    (wheel,) = out.glob("*.whl")
    return wheel, json.loads(run.stdout)


def test_building_the_wheel_gives_no_warning(built):
    assert built[1] == []


def test_the_wheel_holds_the_modules_the_vehicle_and_the_shipped_artifacts(built):
    names = set(zipfile.ZipFile(built[0]).namelist())
    for folder, files in SHIPPED.items():
        for name in files:
            assert f"offroad_sim/policies/{folder}/{name}" in names, (folder, name)
    assert "offroad_sim/assets/vehicle.xml" in names
    for package in ("offroad_sim/training/loop.py", "offroad_sim/cli/train.py", "runkit/cli.py", "carol/similarity.py"):
        assert package in names, package


def test_installed_package_data_wins_over_a_checkout(tmp_path):
    package = tmp_path / "site" / "offroad_sim"
    (package / "policies").mkdir(parents=True)
    assert shipped_policies_dir(package) == package / "policies"
    checkout = tmp_path / "repo" / "offroad_sim"
    checkout.mkdir(parents=True)
    assert shipped_policies_dir(checkout) == tmp_path / "repo" / "policies"
