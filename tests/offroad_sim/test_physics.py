"""Vehicle, scene and heightfield behaviour below the task level."""

import math
from xml.etree import ElementTree

import mujoco
import numpy as np
import pytest

from offroad_sim import constants as C
from offroad_sim.footprint import FOOTPRINT, HeightmapSampler
from offroad_sim.scene import build_model, set_friction, set_terrain
from offroad_sim.vehicle import Vehicle
from terrains import TerrainSpec


def slope_heightmap(spec: TerrainSpec, degrees: float, start_x: float) -> np.ndarray:
    """Flat ground that turns into a planar incline rising along +x from x = start_x (metres)."""
    ny, nx = spec.shape
    x = np.linspace(-spec.size_x / 2, spec.size_x / 2, nx)
    return np.tile(np.clip(x - start_x, 0, None) * math.tan(math.radians(degrees)), (ny, 1)).astype(np.float32)


def _settled(spec, heights, x=0.0, y=0.0, heading=0.0):
    model = build_model(spec, heights)
    data = mujoco.MjData(model)
    car = Vehicle(model, data)
    ground = HeightmapSampler(heights, spec.cell_size).height(np.array(x), np.array(y))
    car.place(x, y, float(ground) + 0.12, heading)
    car.apply(0.0, 0.0)
    mujoco.mj_step(model, data, nstep=200)
    return model, data, car


def _drive_up(spec, heights, friction, seconds=4.0):
    spec = spec.replace(friction=friction)
    model, data, car = _settled(spec, heights, x=-2.8)
    start = car.position
    car.apply(0.0, 1.5)
    mujoco.mj_step(model, data, nstep=round(seconds / model.opt.timestep))
    drive = [model.joint(name).dofadr[0] for name in C.DRIVE_JOINTS]
    wheel_surface_speed = float(np.mean(np.abs(data.qvel[drive]))) * C.WHEEL_RADIUS
    return car.position - start, car.speed, wheel_surface_speed


def test_wheel_contacts_carry_the_terrain_friction(slope_spec):
    heights = np.zeros(slope_spec.shape, dtype=np.float32)
    for mu in (0.4, 0.9):
        model, data, _ = _settled(slope_spec.replace(friction=mu), heights)
        wheel_geoms = {model.geom(g).id for g in C.WHEEL_GEOMS}
        wheel_contacts = [c for c in data.contact[: data.ncon] if {c.geom1, c.geom2} & wheel_geoms]
        assert wheel_contacts, "the settled car must rest on its wheels"
        # The wheels own tire friction by priority; set_terrain gives them the terrain's.
        assert all(math.isclose(c.friction[0], mu) for c in wheel_contacts)


def test_friction_decides_whether_the_car_climbs_a_25_degree_slope(slope_spec):
    heights = slope_heightmap(slope_spec, degrees=25.0, start_x=-2.0)
    moved_low, speed_low, wheel_low = _drive_up(slope_spec, heights, friction=0.4)
    moved_high, speed_high, wheel_high = _drive_up(slope_spec, heights, friction=0.9)
    # Same open-loop command: at 0.9 the car climbs well up the ramp; at 0.4 it stalls and slides back
    # with its wheels spinning at the commanded speed.
    assert moved_high[2] > 1.0 and speed_high > 1.0
    assert moved_low[2] < 0.5 and speed_low < 0.3
    assert wheel_low - speed_low > 1.0  # slip: wheel surface speed far above ground speed
    assert moved_high[0] > 2 * moved_low[0]


def test_raised_cell_is_where_sampler_and_mj_ray_say(slope_spec):
    heights = np.zeros(slope_spec.shape, dtype=np.float32)
    row, col = 30, 120  # y = -2 + 30 * 0.05 = -0.5, x = -4 + 120 * 0.05 = 2.0
    heights[row - 1 : row + 2, col - 1 : col + 2] = 0.5
    model = build_model(slope_spec, heights)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    x, y = -4 + col * 0.05, -2 + row * 0.05
    geomid = np.zeros(1, dtype=np.int32)

    def ray_height(px, py):
        dist = mujoco.mj_ray(model, data, np.array([px, py, 3.0]), np.array([0, 0, -1.0]), None, 1, -1, geomid)
        return 3.0 - dist

    assert ray_height(x, y) == pytest.approx(0.5, abs=1e-4)
    assert ray_height(-x, -y) == pytest.approx(0.0, abs=1e-4)  # the mirrored point is flat
    sampler = HeightmapSampler(heights, slope_spec.cell_size)
    assert float(sampler.height(np.array(x), np.array(y))) == pytest.approx(0.5)
    # A car 1 m west of the bump facing east (+x) sees it ahead in the upper half of its footprint.
    patch = sampler.footprint(x - 1.0, y, 0.0)
    r, c = np.unravel_index(np.argmax(patch), patch.shape)
    assert FOOTPRINT.forward[r] == pytest.approx(1.0, abs=0.06)
    assert FOOTPRINT.lateral[c] == pytest.approx(0.0, abs=0.06)
    # Facing north (+y) instead, the same bump lies to the car's right (negative lateral offset).
    patch = sampler.footprint(x - 1.0, y - 1.0, math.pi / 2)
    r, c = np.unravel_index(np.argmax(patch), patch.shape)
    assert FOOTPRINT.forward[r] == pytest.approx(1.0, abs=0.06)
    assert FOOTPRINT.lateral[c] == pytest.approx(-1.0, abs=0.06)


def test_vehicle_getters_on_flat_ground(slope_spec):
    heights = np.zeros(slope_spec.shape, dtype=np.float32)
    model, data, car = _settled(slope_spec, heights, heading=0.7)
    roll, pitch, heading = car.euler()
    assert heading == pytest.approx(0.7, abs=0.01)
    assert abs(roll) < 0.01 and abs(pitch) < 0.01
    assert car.acceleration[2] == pytest.approx(9.81, abs=0.2)
    car.apply(0.3, 1.0)  # steer left while driving forward
    mujoco.mj_step(model, data, nstep=300)
    assert car.speed == pytest.approx(1.0, abs=0.15)
    assert car.yaw_rate > 0.5
    assert car.heading > 0.7 + 0.3


def test_ackermann_split_steers_the_inner_wheel_more(slope_spec):
    model, data, car = _settled(slope_spec, np.zeros(slope_spec.shape, dtype=np.float32))
    car.apply(0.4, 1.0)
    left, right = (data.ctrl[model.actuator(n).id] for n in C.STEER_ACTUATORS)
    assert left > 0.4 > right > 0  # left turn: the left wheel is the inner one
    drive = [data.ctrl[model.actuator(n).id] for n in C.DRIVE_ACTUATORS]
    assert drive[0] < drive[1] and drive[2] < drive[3]  # inner side rolls slower


def test_the_control_geometry_is_the_compiled_cars(slope_spec):
    """The wheel radius, wheelbase and track the controls use are those of the car MuJoCo simulates."""
    model = build_model(slope_spec, np.zeros(slope_spec.shape, dtype=np.float32))
    fl, fr, rl, rr = (model.body(name).pos for name in C.KNUCKLE_BODIES)
    assert C.WHEELBASE == fl[0] - rl[0] == fr[0] - rr[0] > 0
    assert C.TRACK == fl[1] - fr[1] == rl[1] - rr[1] > 0
    assert all(model.geom(name).size[0] == C.WHEEL_RADIUS for name in C.WHEEL_GEOMS)


def test_the_geometry_is_read_from_the_vehicle_mjcf(tmp_path):
    """An edited vehicle.xml gives the edited numbers: the MJCF is the one place they are written."""
    root = ElementTree.parse(C.VEHICLE_XML).getroot()
    root.find("./default/default[@class='wheel']/geom").set("size", "0.07")
    for body, pos in (("fl_knuckle", "0.2 0.15 -0.04"), ("fr_knuckle", "0.2 -0.13 -0.04"),
                      ("rl_knuckle", "-0.18 0.15 -0.04")):  # fmt: skip
        root.find(f".//body[@name='{body}']").set("pos", pos)
    edited = tmp_path / "vehicle.xml"
    ElementTree.ElementTree(root).write(edited)
    assert C.vehicle_geometry(edited) == pytest.approx((0.07, 0.38, 0.28), abs=1e-12)


def test_set_terrain_rejects_a_mismatched_heightmap(slope_spec):
    model = build_model(slope_spec, np.zeros(slope_spec.shape, dtype=np.float32))
    with pytest.raises(ValueError, match="does not match"):
        set_terrain(model, slope_spec, np.zeros((10, 10), dtype=np.float32))


def test_pyramidal_contact_stiffness_grows_as_one_over_mu_squared(slope_spec):
    """The cause of terrains.spec.MIN_FRICTION: with the pyramidal cone MuJoCo sets each pyramid edge's
    regulariser to R = 2 mu^2 (1 + mu^2) R0 / impratio, so the edge stiffness D = 1/R explodes at tiny
    friction (and the edges J_n +- mu J_t become collinear)."""
    model, data, _ = _settled(slope_spec.replace(friction=0.4), np.zeros(slope_spec.shape, dtype=np.float32))
    assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL  # revisit MIN_FRICTION if this changes
    stiffness = {}
    for mu in (0.4, 0.05, 1e-4):  # the same state, only the friction differs
        set_friction(model, mu)
        mujoco.mj_forward(model, data)
        rows = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_CONTACT_PYRAMIDAL
        assert rows.sum() >= 16  # four wheels, four pyramid edges each
        stiffness[mu] = data.efc_D[: data.nefc][rows].copy()
    for mu in (0.05, 1e-4):
        expected = (0.4**2 * (1 + 0.4**2)) / (mu**2 * (1 + mu**2))
        np.testing.assert_allclose(stiffness[mu] / stiffness[0.4], expected, rtol=1e-9)
    assert stiffness[1e-4].min() > 1e7 * stiffness[0.4].max()  # about 2e8 against 12 at mu = 0.4


def test_settling_and_driving_at_the_friction_floor_are_stable(slope_spec):
    from terrains.spec import MIN_FRICTION

    heights = slope_heightmap(slope_spec, degrees=15.0, start_x=-1.0)
    model, data, car = _settled(slope_spec.replace(friction=MIN_FRICTION), heights, x=-0.5)
    car.apply(0.3, 2.0)
    mujoco.mj_step(model, data, nstep=400)
    assert data.warning.number.sum() == 0 and np.isfinite(data.qpos).all()
    assert np.abs(data.qacc).max() < 1e4  # nowhere near MuJoCo's 1e10 divergence threshold


def test_the_climbable_slope_follows_friction_not_the_motors(slope_spec):
    """A 38-degree flank (tan 38 = 0.78) stops the car at friction 0.65 and not at 0.9: the torque limit
    (1.34 g at the rims, vehicle.xml) leaves the climb to friction."""
    heights = slope_heightmap(slope_spec, degrees=38.0, start_x=-2.0)
    moved_mid, _, _ = _drive_up(slope_spec, heights, friction=0.65)
    moved_high, _, _ = _drive_up(slope_spec, heights, friction=0.9)
    assert moved_high[2] > 1.0 and moved_mid[2] < 0.5


def test_a_full_throttle_launch_reads_friction_in_speed_and_wheel_slip(slope_spec):
    """What the context models see: from rest, full throttle for 0.2 s gains less speed and spins the wheels
    more at lower friction (acceleration is friction-limited below about 1.3)."""
    heights = np.zeros(slope_spec.shape, dtype=np.float32)
    speed, slip = {}, {}
    for mu in (0.4, 0.65, 0.9):
        model, data, car = _settled(slope_spec.replace(friction=mu), heights, x=-2.0)
        car.apply(0.0, 2.0)
        mujoco.mj_step(model, data, nstep=40)
        speed[mu], slip[mu] = car.speed, car.wheel_rim_speed - car.speed
    assert speed[0.4] < speed[0.65] < speed[0.9]
    assert slip[0.4] > slip[0.65] > slip[0.9] > 0


def _max_abs_roll_in_a_full_lock_turn(spec, friction, speed=2.0):
    """Largest |roll| (degrees) over 1.5 s straight at `speed` m/s, then 2 s at full left lock, on flat ground."""
    model, data, car = _settled(spec.replace(friction=friction), np.zeros(spec.shape, dtype=np.float32), x=-3.0)
    car.apply(0.0, speed)
    mujoco.mj_step(model, data, nstep=round(1.5 / model.opt.timestep))
    car.apply(C.MAX_STEER, speed)
    largest = 0.0
    for _ in range(round(2.0 / model.opt.timestep / 10)):
        mujoco.mj_step(model, data, nstep=10)
        largest = max(largest, abs(math.degrees(car.euler()[0])))
    return largest


def test_grip_decides_whether_a_hard_turn_rolls_the_car(slope_spec):
    """The tall car (static stability factor 0.72, vehicle.xml): a full-lock turn at 2 m/s asks for about
    0.7 g; friction 0.9 holds it and the car tips past the env's 70-degree rollover limit, friction 0.4 does
    not and the car slides with little roll. At 1 m/s it rolls at neither."""
    assert _max_abs_roll_in_a_full_lock_turn(slope_spec, 0.9) > 70.0
    assert _max_abs_roll_in_a_full_lock_turn(slope_spec, 0.4) < 20.0
    assert _max_abs_roll_in_a_full_lock_turn(slope_spec, 0.9, speed=1.0) < 20.0


@pytest.mark.parametrize("degrees, tips", [(30.0, False), (40.0, True)])
def test_parked_across_a_flank_the_car_stands_on_30_degrees_and_tips_on_40(slope_spec, degrees, tips):
    """Why the ridge's flanks are 26-30 degrees: the car's sideways tip slope is 36 degrees (atan 0.72), so
    at friction 0.9 (which holds it against sliding up to 42 degrees) it stands across a 30-degree flank and
    rolls over on a 40-degree one."""
    heights = slope_heightmap(slope_spec, degrees=degrees, start_x=-3.0)
    ground = float(HeightmapSampler(heights, slope_spec.cell_size).height(np.array(0.0), np.array(0.0)))
    model = build_model(slope_spec.replace(friction=0.9), heights)
    data = mujoco.MjData(model)
    car = Vehicle(model, data)
    # heading +y on an incline rising along +x: the flank slopes down to the car's right
    car.place(0.0, 0.0, ground + 0.12, math.pi / 2)
    car.apply(0.0, 0.0)
    mujoco.mj_step(model, data, nstep=round(3.0 / model.opt.timestep))
    assert (abs(math.degrees(car.euler()[0])) > 70.0) == tips
