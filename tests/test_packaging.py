"""The wheel carries what an installed user needs: every package, the vehicle model and the shipped artifacts."""

import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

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


def test_the_wheel_holds_the_modules_the_vehicle_and_the_shipped_artifacts(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(tmp_path), "."],
        cwd=ROOT, check=True, capture_output=True,
    )  # fmt: skip
    (wheel,) = tmp_path.glob("*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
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
