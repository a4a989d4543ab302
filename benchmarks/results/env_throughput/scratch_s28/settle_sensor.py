"""Scratch (session 28, not a project command; PYTHONPATH=.): the 0.5 s settle with MuJoCo's sensors disabled for
all but its last substep, against the plain settle: whether the physics state, warm start, sensor readings and
warnings are bitwise equal (40 drops per terrain), and the median time of each. Not adopted: 1-2 % of the
settle."""

import time

import mujoco
import numpy as np

from offroad_sim.env import OffroadNavEnv

SENSOR = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def settle_plain(m, d, n):
    mujoco.mj_step(m, d, nstep=n)


def settle_skip(m, d, n):
    m.opt.disableflags |= SENSOR
    mujoco.mj_step(m, d, nstep=n - 1)
    m.opt.disableflags &= ~SENSOR
    mujoco.mj_step(m, d, nstep=1)


def main():
    for terrain in ["grass", "rock"]:
        env = OffroadNavEnv(terrain)
        m = env.model
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS | mujoco.mjtState.mjSTATE_WARMSTART
        n = round(env.config.settle_time / m.opt.timestep)
        times = {"plain": [], "skip": []}
        equal = 0
        for seed in range(40):
            env.reset(seed=seed)
            # the pre-settle state: redo the drop by hand from a stored reset state
            d0 = mujoco.MjData(m)
            mujoco.mj_resetData(m, d0)
            d0.qpos[:] = env.data.qpos
            d0.qvel[:] = 0  # any state near the ground
            d0.qpos[env._root_z] += 0.07
            outs = {}
            for name, fn in (
                (("plain", settle_plain), ("skip", settle_skip))
                if seed % 2
                else (("skip", settle_skip), ("plain", settle_plain))
            ):
                d = mujoco.MjData(m)
                mujoco.mj_resetData(m, d)
                d.qpos[:] = d0.qpos
                mujoco.mj_forward(m, d)
                a = time.perf_counter()
                fn(m, d, n)
                times[name].append(time.perf_counter() - a)
                st = np.empty(mujoco.mj_stateSize(m, spec))
                mujoco.mj_getState(m, d, st, spec)
                outs[name] = (st, d.sensordata.copy(), d.warning.number.copy())
            same = all(np.array_equal(a, b) for a, b in zip(outs["plain"], outs["skip"], strict=True))
            equal += same
        print(
            terrain,
            "bitwise equal",
            equal,
            "/ 40",
            {k: round(np.median(v) * 1e3, 3) for k, v in times.items()},
            "ms median",
        )


if __name__ == "__main__":
    main()
