"""carol.meta_learning (Reptile, the first-order MAML baseline): the outer update, its schedule, the cost
accounting, determinism and the fine-tuning start."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import TD3

from carol.meta_learning import fine_tune, reptile


def tiny_td3(env: gym.Env, seed: int) -> TD3:
    return TD3("MlpPolicy", env, learning_starts=20, batch_size=16, train_freq=1, gradient_steps=1,
               policy_kwargs={"net_arch": [8]}, seed=seed, device="cpu", verbose=0)  # fmt: skip


def pendulum(g: float):
    return lambda: gym.make("Pendulum-v1", g=g)


TASKS = [pendulum(10.0), pendulum(4.0)]


def floats(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {k: v for k, v in state.items() if v.is_floating_point()}


def test_one_full_step_adopts_the_task_solution_and_zero_keeps_the_start():
    start = tiny_td3(TASKS[0](), 0).policy.state_dict()
    kept = reptile(tiny_td3, TASKS, iterations=1, inner_timesteps=60, meta_step=0.0, seed=0)
    for name, value in floats(start).items():
        torch.testing.assert_close(kept.state[name], value, rtol=0, atol=0)
    adopted = reptile(tiny_td3, TASKS, iterations=1, inner_timesteps=60, meta_step=1.0, seed=0)
    # the same inner run by hand: iteration 0 trains with seed 0 on the task drawn first
    learner = tiny_td3(TASKS[adopted.tasks[0]](), 0)
    learner.policy.load_state_dict(start)
    learner.learn(60)
    trained = floats(learner.policy.state_dict())
    for name, value in trained.items():
        torch.testing.assert_close(adopted.state[name], value, rtol=0, atol=1e-6)
    assert any(not torch.equal(trained[n], v) for n, v in floats(start).items())  # training moved something


def test_the_step_is_annealed_and_the_cost_is_counted():
    result = reptile(tiny_td3, TASKS, iterations=3, inner_timesteps=40, meta_step=0.5, seed=1)
    assert result.env_steps == 120 and result.wall_seconds > 0
    assert len(result.tasks) == 3 and set(result.tasks) <= {0, 1}
    assert result.tasks == tuple(int(t) for t in np.random.default_rng(1).integers(2, size=3))
    again = reptile(tiny_td3, TASKS, iterations=3, inner_timesteps=40, meta_step=0.5, seed=1)
    for name, value in floats(result.state).items():
        torch.testing.assert_close(again.state[name], value, rtol=0, atol=0)  # deterministic for a seed


def test_the_second_iteration_moves_half_way_when_the_step_starts_at_one():
    # meta_step 1 over 2 iterations: steps 1 and 1/2, so theta = phi_0 + (phi_1 - phi_0) / 2
    result = reptile(tiny_td3, TASKS, iterations=2, inner_timesteps=40, meta_step=1.0, seed=3)

    def inner(k: int, start: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:  # iteration k by hand
        learner = tiny_td3(TASKS[result.tasks[k]](), 3 + k)
        learner.policy.load_state_dict(start)
        learner.learn(40)
        return floats(learner.policy.state_dict())

    start = tiny_td3(TASKS[0](), 3).policy.state_dict()
    phi_0 = inner(0, start)
    phi_1 = inner(1, {**start, **phi_0})  # iteration 0's full step made theta = phi_0
    for name, value in phi_0.items():
        torch.testing.assert_close(result.state[name], value + 0.5 * (phi_1[name] - value), rtol=0, atol=1e-6)
    assert any(not torch.equal(phi_0[n], phi_1[n]) for n in phi_0)  # the half step means something


def test_fine_tune_starts_from_the_initialisation():
    init = reptile(tiny_td3, TASKS, iterations=2, inner_timesteps=40, meta_step=0.5, seed=2)
    model = tiny_td3(pendulum(7.0)(), 9)
    model.policy.load_state_dict(init.state)
    before = {k: v.clone() for k, v in floats(model.policy.state_dict()).items()}
    tuned = fine_tune(tiny_td3(pendulum(7.0)(), 9), init.state, 20)  # 20 steps: all before learning_starts
    for name, value in before.items():
        torch.testing.assert_close(tuned.policy.state_dict()[name], value, rtol=0, atol=0)
    assert tuned.num_timesteps == 20


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"iterations": 0}, "iterations"), ({"inner_timesteps": 0}, "inner_timesteps"), ({"meta_step": 1.5}, "meta_step")],
)
def test_bad_settings_are_refused(kwargs, message):
    settings = {"iterations": 1, "inner_timesteps": 10, "meta_step": 0.1, **kwargs}
    with pytest.raises(ValueError, match=message):
        reptile(tiny_td3, TASKS, **settings)
    with pytest.raises(ValueError, match="at least one task"):
        reptile(tiny_td3, [], iterations=1, inner_timesteps=10)
