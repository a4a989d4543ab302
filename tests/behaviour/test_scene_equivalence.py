"""The composed model (offroad_sim.scene: the arena with the vehicle MJCF attached by dm_control.mjcf) is the
single-file model it replaced: the same bodies, joints, actuators and parameters, and the same trajectories.

The reference, tests/behaviour/legacy_scene.npz, was recorded from the single-file model (scene.build_model
of commit 5784ea1: MjSpec from vehicle.xml plus the terrain) by running

    PYTHONPATH=<checkout of 5784ea1> python tests/behaviour/test_scene_equivalence.py --record

Never re-record it from a later model: the test would then compare the model with itself.

Since then the task changed on purpose (issue #15): the wheel torque limit is 0.6 N m (was 0.4), the
heightfield's vertical extent 4 m (was 2 m), the presets draw other terrains, the car is tall and narrow (a
1 kg mount 0.2 m up, track 0.20 m; was 0.26 m), and start headings spread +-120 degrees (was +-60). The test
therefore runs the composed model in the legacy configuration (`legacy_scene`, `legacy_presets`,
`LEGACY_CONFIG`: the old torque limit, car, extent, preset terrains and headings) and checks it is still the
single-file model; the deliberate changes are exactly those settings. The rock kind itself changed (it
carries the sources' ridge), so its trajectory is no longer compared.

- Every numeric array of the compiled MjModel (and its `opt` and `stat` fields) is bitwise equal, except
  those that only the visual additions change: cameras (`cam_*`), the sky texture (`tex_*`), the ground
  material (`mat_*`), the terrain geom's colour and material (`geom_rgba`, `geom_matid`, terrain row), and
  the counts of these, of the names and of the model's buffer.
- The names are equal up to attachment's prefix ("chassis" -> "car/chassis"; the chassis body and its free
  joint "chassis", "root" -> the attachment frame "car/").
- A 600-step trajectory per preset (qpos, qvel and ctrl after every control step, under the behaviour
  fingerprint's actions and resets): its sha256 is equal on the recording machine; elsewhere the first 20
  steps agree within 1e-6 (another CPU's last-bit differences, before chaos amplifies them).
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import fingerprint as fp
import numpy as np
import pytest

LEGACY = Path(__file__).resolve().parent / "legacy_scene.npz"
OBJECTS = {"body": "nbody", "joint": "njnt", "geom": "ngeom", "site": "nsite", "actuator": "nu", "sensor": "nsensor"}
"""Named element kind -> the model's count of it."""
VISUAL_PREFIXES = ("cam_", "tex_", "mat_")
VISUAL_GEOM_FIELDS = ("geom_rgba", "geom_matid")
SIZES = ("ncam", "nmat", "ntex", "ntexdata", "nnames", "nnames_map", "nbuffer")
"""Counts the visual additions change: theirs, the names' and the model's buffer size (bytes)."""
SKIP = ("name_", "names", "paths", "text_data", "signature", "hfield_data")
"""Not compared as arrays: names (compared up to the prefix), and the heightfield (rewritten every episode)."""


LEGACY_TORQUE = 0.4
"""The wheel servos' torque limit of the single-file model, N m."""
LEGACY_HEIGHT_SCALE = 2.0
"""The heightfield's vertical extent then, metres."""
LEGACY_TRACK = 0.26
"""The car's track then (knuckles at y = +-0.13 m), metres."""
LEGACY_CHASSIS_MASS = 2.5
"""The chassis box's mass then, with no raised mount, kg."""
LEGACY_PRESETS = ("concrete", "grass")
"""The presets whose kinds are still those of the single-file model's time."""


def legacy_config():
    """The task configuration of the single-file model's time: start headings within +-60 degrees."""
    import math

    from offroad_sim.config import OffroadNavConfig

    return OffroadNavConfig(start_heading_spread=math.pi / 3)


def legacy_presets() -> dict:
    """The presets of the single-file model's time whose kinds still exist: concrete and grass, 2 m extent."""
    from terrains import TRAINING_SEEDS, TerrainPreset

    return {
        p.name: p
        for p in (
            TerrainPreset("concrete", "concrete", (0.9, 0.9), TRAINING_SEEDS, "", height_scale=LEGACY_HEIGHT_SCALE),
            TerrainPreset("grass", "grass", (0.4, 0.4), TRAINING_SEEDS, "", height_scale=LEGACY_HEIGHT_SCALE),
        )
    }  # fmt: skip


def legacy_scene(spec):
    """`scene.compose` with the single-file model's car: its wheel torque limit, track and mass layout."""
    from offroad_sim.scene import compose, vehicle_model

    vehicle = vehicle_model()
    for servo in vehicle.actuator.velocity:
        servo.forcerange = [-LEGACY_TORQUE, LEGACY_TORQUE]
    vehicle.find("geom", "ballast").remove()
    vehicle.find("geom", "chassis").mass = LEGACY_CHASSIS_MASS
    for corner in ("fl", "fr", "rl", "rr"):
        knuckle = vehicle.find("body", f"{corner}_knuckle")
        knuckle.pos = [knuckle.pos[0], np.copysign(LEGACY_TRACK / 2, knuckle.pos[1]), knuckle.pos[2]]
    return compose(spec, vehicle)


@pytest.fixture(autouse=True)
def legacy_configuration(monkeypatch):
    """Every test here runs with the legacy presets and the legacy track in the Ackermann split."""
    import terrains.presets
    from offroad_sim import constants

    monkeypatch.setattr(terrains.presets, "PRESETS", legacy_presets())
    monkeypatch.setattr(constants, "TRACK", LEGACY_TRACK)


def model_arrays(model) -> dict[str, np.ndarray]:
    """Every numeric array of `model`, and its `opt` and `stat` fields ("opt.timestep"), by name."""
    arrays = {}
    for owner, prefix in ((model, ""), (model.opt, "opt."), (model.stat, "stat.")):
        for attr in dir(owner):
            if attr.startswith("_") or attr.startswith(SKIP):
                continue
            value = getattr(owner, attr)
            if isinstance(value, np.ndarray | float | int) and not isinstance(value, bool):
                arrays[prefix + attr] = np.array(value)
    return arrays


def names(model, kind: str) -> list[str]:
    """The names of every `kind` element of `model`, in id order."""
    return [getattr(model, kind)(i).name for i in range(getattr(model, OBJECTS[kind]))]


def trajectory(preset: str) -> tuple[str, np.ndarray]:
    """(sha256 of the qpos, qvel, ctrl rows after each of fp.STEPS control steps, the first fp.PREFIX_STEPS rows)."""
    from offroad_sim.env import OffroadNavEnv

    env = OffroadNavEnv(terrain=preset, config=legacy_config(), scene=legacy_scene)
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (fp.STEPS, 2)).astype(np.float32)
    digest, rows = hashlib.sha256(), []
    env.reset(seed=fp.RESET_SEED)
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        row = np.concatenate([env.data.qpos, env.data.qvel, env.data.ctrl])
        digest.update(row.tobytes())
        rows.append(row)
        if terminated or truncated:
            env.reset()
    return digest.hexdigest(), np.array(rows[: fp.PREFIX_STEPS])


def record() -> None:
    """Write LEGACY from the model this checkout builds (see the module docstring: only the single-file one)."""
    from offroad_sim.env import OffroadNavEnv

    model = OffroadNavEnv(terrain="grass").model
    data = {f"array:{k}": v for k, v in model_arrays(model).items()}
    data |= {f"names:{kind}": np.array(names(model, kind)) for kind in OBJECTS}
    for preset in LEGACY_PRESETS:
        digest, prefix = trajectory(preset)
        data[f"sha256:{preset}"], data[f"prefix:{preset}"] = np.array(digest), prefix
    data["machine"] = np.array(fp.machine_signature())
    np.savez_compressed(LEGACY, **data)


def _load(path):
    with np.load(path) as stored:
        return dict(stored)


LEGACY_DATA = _load(LEGACY) if LEGACY.is_file() else {}
SAME_MACHINE = str(LEGACY_DATA.get("machine", "")) == fp.machine_signature()


@pytest.fixture
def composed():
    from offroad_sim.env import OffroadNavEnv

    return OffroadNavEnv(terrain="grass", scene=legacy_scene).model


def test_the_compiled_model_has_the_single_file_models_arrays(composed):
    from offroad_sim import constants as C

    legacy = {k.removeprefix("array:"): v for k, v in LEGACY_DATA.items() if k.startswith("array:")}
    current = model_arrays(composed)
    assert set(current) == set(legacy)
    differ = sorted(k for k in legacy if not np.array_equal(legacy[k], current[k]))
    visual = [k for k in differ if k.startswith(VISUAL_PREFIXES) or k in VISUAL_GEOM_FIELDS + SIZES]
    assert differ == visual, f"non-visual arrays differ: {sorted(set(differ) - set(visual))}"
    terrain = composed.geom(C.TERRAIN_GEOM).id
    for field in VISUAL_GEOM_FIELDS:  # only the terrain's colour and material changed
        assert np.array_equal(np.delete(legacy[field], terrain, 0), np.delete(current[field], terrain, 0))
    assert composed.ncam == 2 and legacy["ncam"] == 0


def test_the_names_are_the_single_file_models_with_the_vehicle_prefix(composed):
    from offroad_sim import constants as C

    renamed = {("body", "chassis"): C.CHASSIS_BODY, ("joint", "root"): C.ROOT_JOINT}
    for kind in OBJECTS:
        legacy = [str(n) for n in LEGACY_DATA[f"names:{kind}"]]
        expected = [n if n in ("world", "terrain") else renamed.get((kind, n), C.vehicle_name(n)) for n in legacy]
        assert names(composed, kind) == expected, kind


@pytest.mark.parametrize("preset", LEGACY_PRESETS)
def test_a_600_step_trajectory_is_the_single_file_models(preset):
    digest, prefix = trajectory(preset)
    if SAME_MACHINE:
        assert digest == str(LEGACY_DATA[f"sha256:{preset}"])
    else:
        np.testing.assert_allclose(prefix, LEGACY_DATA[f"prefix:{preset}"], rtol=0, atol=1e-6)


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        sys.exit(__doc__)
    record()
