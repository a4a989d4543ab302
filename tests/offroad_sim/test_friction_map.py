"""A friction map under the wheels: it changes the physics where its value changes and nowhere else, a
uniform map is the scalar friction bit for bit, info reports the friction under the wheels (never the
observation), and the frames and the Rerun recording draw it."""

import mujoco
import numpy as np
import pytest

from offroad_sim import constants as C
from offroad_sim.config import OffroadNavConfig
from offroad_sim.env import OffroadNavEnv
from offroad_sim.scene import GROUND_TEXTURE, paint_friction
from terrains import PRESETS, TerrainSpec
from terrains.friction import friction_at

FLAT = TerrainSpec(kind="concrete", size_x=12.0, size_y=4.0, friction=0.9, params={"hill_std": 0.0,
                   "slabs_per_100m2": 0.0})  # fmt: skip
"""Level ground 12 m x 4 m: x from -6 to 6."""
STRAIGHT = OffroadNavConfig(start_goal_pairs=((-4.0, 0.0, 5.0, 0.0),), start_heading_spread=0.0)
"""Start at x = -4 facing the goal along +x."""
SPLIT = FLAT.replace(friction_map=[[0.9, 0.9, 0.4, 0.4]])
"""0.9 for x < 0, 0.4 beyond (3 m cells)."""


def _stream(env: OffroadNavEnv, actions: np.ndarray, seed: int = 0) -> list[tuple]:
    """(obs bytes, reward, qpos bytes, friction under the wheels) per reset and step; auto-reset at episode end."""
    obs, info = env.reset(seed=seed)
    rows = [(obs.tobytes(), 0.0, env.data.qpos.tobytes(), info["friction_under_wheels"])]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        rows.append((obs.tobytes(), reward, env.data.qpos.tobytes(), info["friction_under_wheels"]))
        if terminated or truncated:
            obs, info = env.reset()
    return rows


@pytest.mark.parametrize("preset", ["concrete", "grass", "rock"])
def test_a_uniform_map_is_the_scalar_friction_bit_for_bit(preset):
    spec = PRESETS[preset].spec(seed=PRESETS[preset].seeds[3])
    actions = np.random.default_rng(1).uniform(-1, 1, (150, 2)).astype(np.float32)
    scalar = _stream(OffroadNavEnv(terrain=spec), actions)
    for shape in ((1, 1), (3, 5)):
        mapped = _stream(OffroadNavEnv(terrain=spec.replace(friction_map=np.full(shape, spec.friction))), actions)
        assert mapped == scalar, shape


def _brake_on(spec: TerrainSpec, brake_at: int = 22, steps: int = 32) -> np.ndarray:
    """Full speed along +x from x = -4, full reverse throttle from step `brake_at` (at x = 0, the split's
    line): rows (x, speed, wheel slip obs) per step."""
    env = OffroadNavEnv(terrain=spec, config=STRAIGHT)
    env.reset(seed=0)
    rows = []
    for i in range(steps):
        obs, _, _, _, info = env.step(np.array([0.0, 1.0 if i < brake_at else -1.0], dtype=np.float32))
        rows.append((info["position"][0], info["speed"], obs[22]))
    return np.array(rows)


def test_the_car_loses_grip_where_the_map_turns_from_concrete_to_grass():
    uniform, split = _brake_on(FLAT.replace(friction_map=[[0.9]])), _brake_on(SPLIT)
    on_concrete = uniform[:, 0] < -0.5  # well before any wheel reaches the 0.4 cells
    np.testing.assert_array_equal(split[on_concrete], uniform[on_concrete])
    braking = slice(22, None)
    assert split[braking, 0].max() > uniform[braking, 0].max()  # it slides farther before it stops
    assert np.abs(split[braking, 2]).max() > np.abs(uniform[braking, 2]).max()  # with more wheel slip
    assert (split[braking, 1] > uniform[braking, 1]).sum() >= 2  # it is faster while it brakes


def _wheel_contacts(env: OffroadNavEnv) -> dict[int, float]:
    """Wheel geom id -> friction of its terrain contact (the solver's)."""
    mujoco.mj_forward(env.model, env.data)
    terrain, wheels = env.model.geom(C.TERRAIN_GEOM).id, {env.model.geom(n).id for n in C.WHEEL_GEOMS}
    found = {}
    for contact in env.data.contact[: env.data.ncon]:
        pair = {int(contact.geom1), int(contact.geom2)}
        if terrain in pair and pair & wheels:
            found[(pair & wheels).pop()] = float(contact.friction[0])
    return found


def test_each_wheel_feels_its_own_cell_and_info_reports_their_mean():
    grid = np.array([[0.3, 0.5, 0.7, 0.9], [0.35, 0.55, 0.75, 0.95]])  # 3 m x 2 m cells; row 0 at y < 0
    env = OffroadNavEnv(terrain=FLAT.replace(friction_map=grid), config=STRAIGHT)
    wheel_ids = [env.model.geom(n).id for n in C.WHEEL_GEOMS]
    _, info = env.reset(seed=0)
    seen = set()
    for _ in range(45):
        xy = env.data.geom_xpos[wheel_ids, :2]
        expected = friction_at(grid, FLAT.size_x, FLAT.size_y, xy[:, 0], xy[:, 1])
        assert info["friction_under_wheels"] == pytest.approx(expected.mean(), abs=1e-15)
        for wheel, mu in _wheel_contacts(env).items():  # a wheel on level ground may hop off it for a moment
            assert mu == expected[wheel_ids.index(wheel)]
        seen.update(expected.tolist())
        _, _, terminated, _, info = env.step(np.array([0.0, 0.8], dtype=np.float32))
        assert not terminated
    assert len(seen & set(grid[0])) >= 3 and seen & set(grid[1])  # cells along x, and on both sides of y = 0
    assert info["friction"] == FLAT.friction  # the spec's own: what the rest of the car feels


def test_the_observation_holds_no_friction():
    near = FLAT.replace(friction_map=[[0.9, 0.9, 0.9, 0.9]])
    far = FLAT.replace(friction_map=[[0.9, 0.9, 0.9, 0.2]])  # differs only at x >= 3, 7 m ahead of the start
    actions = np.tile(np.array([0.0, 0.3], dtype=np.float32), (10, 1))
    a, b = (_stream(OffroadNavEnv(terrain=spec, config=STRAIGHT), actions) for spec in (near, far))
    assert a == b
    env = OffroadNavEnv(terrain="ridge-concrete-grass")
    assert env.observation_space.shape == OffroadNavEnv(terrain="concrete").observation_space.shape


@pytest.mark.parametrize("preset", ["ridge-concrete-grass", "ridge-grass-concrete", "ridge-patches", "rock-patches"])
def test_friction_map_presets_are_seeded_and_change_friction_along_the_route(preset):
    env, again = OffroadNavEnv(terrain=preset), OffroadNavEnv(terrain=preset)
    actions = np.random.default_rng(2).uniform(-1, 1, (40, 2)).astype(np.float32)
    assert _stream(env, actions, seed=5) == _stream(again, actions, seed=5)
    seeded, kept = set(), set()
    for seed in range(6):
        env.reset(seed=seed)
        grid = env.terrain_spec.friction_grid()
        assert set(np.unique(grid)) == {0.4, 0.9}
        assert env.terrain_spec.friction == pytest.approx(grid.mean())
        seeded.add(env.terrain_spec.friction_map)
    for _ in range(6):  # unseeded resets keep the geometry and draw new maps
        env.reset()
        kept.add((env.terrain_spec.seed, env.terrain_spec.friction_map))
    assert len(seeded) >= 2 and len(kept) >= 2 and len({seed for seed, _ in kept}) == 1


def test_a_friction_override_replaces_the_map():
    env = OffroadNavEnv(terrain="ridge-patches", friction=0.6)
    _, info = env.reset(seed=0)
    assert env.terrain_spec.friction_map == () and info["friction_under_wheels"] == 0.6
    assert set(_wheel_contacts(env).values()) == {0.6}


def test_the_ground_texture_tints_low_friction_blue():
    env = OffroadNavEnv(terrain=SPLIT, config=STRAIGHT)
    env.reset(seed=0)
    texture = paint_friction(env.model, env.terrain_spec)
    assert texture == env.model.texture(GROUND_TEXTURE).id
    width, height = env.model.tex_width[texture], env.model.tex_height[texture]
    start = env.model.tex_adr[texture]
    rgb = env.model.tex_data[start : start + width * height * 3].reshape(height, width, 3).astype(int)
    concrete, grass = rgb[:, : width // 2], rgb[:, width // 2 :]  # x < 0 and x > 0
    assert (concrete == 255).all()
    assert (grass[..., 2] > grass[..., 0] + 60).all()
    paint_friction(env.model, FLAT)
    assert (env.model.tex_data[start : start + rgb.size] == 255).all()


def test_the_friction_map_is_logged_under_the_terrain(tmp_path):
    rr = pytest.importorskip("rerun")
    from offroad_sim.driver import ScriptedDriver
    from offroad_sim.viz import EpisodeRecorder, record_episode

    config = OffroadNavConfig(time_limit=0.3, start_goal_pairs=STRAIGHT.start_goal_pairs, start_heading_spread=0.0)
    path = tmp_path / "map.rrd"
    with EpisodeRecorder(path) as recorder:
        record_episode(OffroadNavEnv(terrain=SPLIT, config=config), ScriptedDriver().act, 0, recorder)
    chunks = rr.chunk.RrdReader(path).store().stream().to_chunks()
    layers = [c for c in chunks if "/friction/" in c.entity_path]
    assert len(layers) == 1 and layers[0].entity_path.startswith("/terrain/") and layers[0].is_static
    batch = layers[0].to_record_batch()
    points = np.array(batch.column("Points3D:positions").to_pylist()[0])
    rgba = np.array(batch.column("Points3D:colors").to_pylist()[0], dtype=np.uint32)
    red, blue = rgba >> 24, (rgba >> 8) & 0xFF  # packed 0xRRGGBBAA
    tint = blue.astype(int) - red.astype(int)
    assert tint[points[:, 0] > 0.1].min() > tint[points[:, 0] < -0.1].max()  # bluer on the 0.4 half
