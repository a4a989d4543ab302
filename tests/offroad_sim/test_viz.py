"""The Rerun recorder: what a recording holds, quaternion order, and mesh-vs-physics agreement."""

import math

import mujoco
import numpy as np
import pytest

from offroad_sim import constants as C
from offroad_sim.config import OffroadNavConfig
from offroad_sim.driver import ScriptedDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.scene import build_model
from offroad_sim.vehicle import Vehicle
from offroad_sim.viz import (
    MESH_CELL,
    EpisodeRecorder,
    EpisodeView,
    default_blueprint,
    record_episode,
    rerun_quaternion,
)
from terrains import TerrainSpec, generate, get_preset
from terrains.mesh import terrain_mesh

rr = pytest.importorskip("rerun")


@pytest.fixture(autouse=True)
def strict_rerun():
    """Logging mistakes raise instead of warning."""
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(False)


def chunks_by_entity(path):
    store = rr.chunk.RrdReader(path).store()
    found = {}
    for chunk in store.stream().to_chunks():
        found.setdefault(chunk.entity_path, []).append(chunk)
    return found


def column(chunks, name):
    return [
        v
        for c in chunks
        if name in c.to_record_batch().schema.names
        for v in c.to_record_batch().column(name).to_pylist()
    ]


def test_recording_holds_terrain_vehicle_plots_and_events(tmp_path):
    env = OffroadNavEnv(terrain="grass", config=OffroadNavConfig(time_limit=1.5))  # 15 steps, then timeout
    path = tmp_path / "episode.rrd"
    with EpisodeRecorder(path, name="test") as recorder:
        result = record_episode(env, ScriptedDriver().act, seed=4, recorder=recorder, label="seed4")
        recorder.log_weights(["grass", "concrete"], [0.7, 0.3], iteration=1)
        recorder.log_iteration(1, {"success_rate": 0.5, "mean_return": 2.0})
        recorder.log_table("| method | success |\n|---|---|\n| CARoL | 0.9 |")
    assert result.outcome == "timeout" and result.steps == 15

    found = chunks_by_entity(path)
    summary = rr.chunk.RrdReader(path).store().summary()
    terrain = [e for e in found if e.startswith("/terrain/ridge-")]  # the grass preset draws the ridge kind
    assert len(terrain) == 1
    (mesh,) = found[terrain[0]]
    assert mesh.is_static and "Mesh3D:vertex_positions" in mesh.to_record_batch().schema.names

    transforms = found["/episodes/seed4/vehicle"]
    assert not any(c.is_static for c in transforms)
    assert column(transforms, "step") == list(range(result.steps + 1))  # the reset pose, then one row per step
    assert {"Transform3D:translation", "Transform3D:quaternion"} <= set(transforms[0].to_record_batch().schema.names)
    assert {"sim_time", "step"} <= set(transforms[0].timeline_names)
    last_quaternion = np.array(column(transforms, "Transform3D:quaternion")[-1]).ravel()
    assert np.allclose(last_quaternion, rerun_quaternion(env.vehicle.quaternion), atol=1e-6)  # xyzw, final pose
    last_translation = np.array(column(transforms, "Transform3D:translation")[-1]).ravel()
    assert np.allclose(last_translation, env.vehicle.position, atol=1e-5)
    for name in ("roll", "pitch", "speed", "heading_error", "reward"):
        assert len(column(found[f"/plots/{name}/seed4"], "Scalars:scalars")) == result.steps
    assert np.allclose(np.abs(column(found["/plots/roll/seed4"], "Scalars:scalars")).mean(), result.mean_abs_roll)

    texts = column(found["/events"], "TextLog:text")
    assert any(t[0].startswith("seed4: start on ridge") for t in texts)
    assert any(t[0].startswith("seed4: timeout after 15 steps") for t in texts)
    assert all(found[f"/episodes/seed4/{e}"][0].is_static for e in ("start", "goal", "trajectory", "vehicle/body"))
    for entity in (
        "/adaptation/weights",
        "/adaptation/weight/grass",
        "/adaptation/metrics/success_rate",
        "/adaptation/table",
    ):
        assert entity in summary
    assert rr.chunk.RrdReader(path).blueprints(), "the file carries its default blueprint"


def test_terrain_is_logged_once_per_geometry(tmp_path):
    spec = TerrainSpec(kind="rock", size_x=6.0, size_y=6.0, seed=1)
    env = OffroadNavEnv(terrain=spec, config=OffroadNavConfig(time_limit=0.3, goal_distance=(1.0, 2.0)))
    path = tmp_path / "two.rrd"
    with EpisodeRecorder(path) as recorder:
        for seed in (0, 1):
            record_episode(env, ScriptedDriver().act, seed, recorder)
        record_episode(env, ScriptedDriver().act, 0, recorder)  # a repeated label gets a suffix
    found = chunks_by_entity(path)
    assert len([e for e in found if e.startswith("/terrain/")]) == 1
    assert {"/episodes/seed0/vehicle", "/episodes/seed1/vehicle", "/episodes/seed0-2/vehicle"} <= set(found)


def test_quaternion_order_on_a_known_yaw():
    env = OffroadNavEnv(terrain="concrete")
    vehicle = Vehicle(env.model, env.data)
    yaw = math.radians(90.0)
    vehicle.place(0.0, 0.0, 1.0, yaw)
    mujoco.mj_forward(env.model, env.data)
    wxyz = vehicle.quaternion
    assert np.allclose(wxyz, [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    assert np.allclose(rerun_quaternion(wxyz), [0, 0, math.sin(yaw / 2), math.cos(yaw / 2)])


@pytest.mark.parametrize("stride", [1, round(MESH_CELL / 0.05)])
def test_mesh_matches_mj_ray_on_the_heightfield(stride):
    spec = get_preset("rock").spec(seed=3).replace(size_x=6.0, size_y=4.0)
    heights = generate(spec)
    model = build_model(spec, heights)
    data = mujoco.MjData(model)
    data.qpos[:3] = (100.0, 100.0, 5.0)  # the car out of the way of the rays
    mujoco.mj_forward(model, data)
    terrain_id = model.geom(C.TERRAIN_GEOM).id
    mesh = terrain_mesh(spec, heights, stride=stride)

    def ray(x: float, y: float) -> float:
        geom = np.zeros(1, dtype=np.int32)
        distance = mujoco.mj_ray(model, data, np.array([x, y, 10.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
        assert geom[0] == terrain_id
        return 10.0 - distance

    rng = np.random.default_rng(0)
    for k in rng.choice(len(mesh.vertices), size=8, replace=False):
        x, y, z = mesh.vertices[k]
        assert ray(x, y) == pytest.approx(z, abs=1e-5)
    if stride == 1:  # inside cells too: the mesh triangulates like MuJoCo
        nx = spec.shape[1]
        for u, v in [(0.2, 0.7), (0.8, 0.3), (0.5, 0.45)]:
            i, j = 30, 47
            x = -spec.size_x / 2 + (j + u) * spec.cell_size
            y = -spec.size_y / 2 + (i + v) * spec.cell_size
            cells = (spec.shape[0] - 1) * (nx - 1)
            face = mesh.faces[i * (nx - 1) + j + (cells if v > u else 0)]
            a, b, c = mesh.vertices[face]
            w = np.linalg.solve(np.array([[a[0], b[0], c[0]], [a[1], b[1], c[1]], [1, 1, 1]]), [x, y, 1])
            assert w.min() >= -1e-9, "the point lies in this face"
            assert ray(x, y) == pytest.approx(w @ [a[2], b[2], c[2]], abs=1e-5)


def test_spawn_without_display_saves_to_default_path(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.chdir(tmp_path)
    with EpisodeRecorder("spawn", name="nodisplay") as recorder:
        pass
    assert recorder.path.parts[:2] == ("runs", "rerun") and recorder.path.suffix == ".rrd"
    assert (tmp_path / recorder.path).is_file()
    assert "no display" in capsys.readouterr().err


def test_recorder_rejects_misuse(tmp_path):
    with pytest.raises(ValueError, match=".rrd"):
        EpisodeRecorder(tmp_path / "x.txt")
    for cell in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="mesh_cell"):
            EpisodeRecorder(tmp_path / "z.rrd", mesh_cell=cell)
    with EpisodeRecorder(tmp_path / "y.rrd") as recorder:
        with pytest.raises(RuntimeError, match="no episode"):
            recorder.end_episode("success")
        with pytest.raises(ValueError, match="weights"):
            recorder.log_weights(["a"], [0.5, 0.5])


def test_blueprint_has_a_3d_tab_per_episode_then_plots_and_log():
    views = [
        EpisodeView(f"/episodes/{name}", f"/terrain/t{i}", (0.0, -2.5, 1.5), (0.0, 0.0, 0.0))
        for i, name in enumerate("ab", start=1)
    ]
    blueprint = default_blueprint(views, ["success_rate"], adaptation=True)
    tabs, side = blueprint.root_container.contents
    assert [view.name for view in tabs.contents] == ["a", "b", "adaptation"]
    assert tabs.contents[0].contents == ["/terrain/t1/**", "/episodes/a/**"]
    assert [view.origin for view in side.contents] == [
        "/plots/roll",
        "/plots/pitch",
        "/plots/speed",
        "/plots/heading_error",
        "/plots/reward",
        "/events",
    ]
