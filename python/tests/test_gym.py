"""`uam.gym`: Gymnasium's checker, reproducible rollouts, the vector environment against single
ones, randomization, termination and truncation."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uam
import uam.gym
from uam.gym import AerialManipulatorEnv, AerialManipulatorVectorEnv

SHORT = """
name = "short"
duration = 1.0
[reference]
kind = "setpoint"
position = [0.0, 0.0, 1.0]
[effects]
noise = {{ xi_std = [0.001, 0.001, 0.001, 0.0, 0.0, 0.0, 0.0, 0.0] }}
[[controllers]]
name = "unused"
law = "pd"
[metrics]
windows = []
"""


def short():
    return uam.Scenario.from_toml(SHORT.format())


def rollout(env, seed, actions, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    out = [obs]
    rewards = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), np.array(rewards)


def test_check_env_passes():
    check_env(AerialManipulatorEnv(), skip_render_check=True)
    check_env(AerialManipulatorEnv(short(), actuation="generalized", randomize={"mismatch": 0.1}),
              skip_render_check=True)


def test_registered():
    env = gym.make("uam/AerialManipulator-v0", scenario=short())
    obs, _ = env.reset(seed=0)
    assert obs.shape == (41,) and env.action_space.shape == (6,)
    assert len(uam.gym.OBSERVATION_NAMES) == 41


def test_same_seed_same_rollout():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (60, 6))
    randomize = {"payload_mass": (0.0, 0.05), "payload_time": (0.2, 0.8), "mismatch": 0.2,
                 "initial_xi_std": 0.01}
    a = AerialManipulatorEnv(short(), randomize=randomize)
    b = AerialManipulatorEnv(short(), randomize=randomize)
    oa, ra = rollout(a, 5, actions)
    ob, rb = rollout(b, 5, actions)
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(ra, rb)
    oc, _ = rollout(b, 6, actions)
    assert not np.array_equal(oa[0], oc[0])  # another seed: another initial state and noise


def test_vector_env_equals_single_envs():
    n = 5
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.2, 0.2, (150, n, 6))
    actions[:, :, :4] += 0.03  # about hover
    randomize = {"mismatch": 0.1, "initial_xi_std": 0.02}
    v = AerialManipulatorVectorEnv(n, short(), randomize=randomize)
    obs, _ = v.reset(seed=10)
    vec_obs, vec_rew, vec_done = [obs], [], []
    for a in actions:
        obs, r, term, trunc, _ = v.step(a)
        vec_obs.append(obs)
        vec_rew.append(r)
        vec_done.append(term | trunc)
    vec_obs, vec_rew, vec_done = np.array(vec_obs), np.array(vec_rew), np.array(vec_done)
    assert vec_done.any()  # the 1 s episodes end (100 steps) and restart
    for i in range(n):
        env = AerialManipulatorEnv(short(), randomize=randomize)
        o, rews = rollout(env, 10 + i, actions[:, i])
        k = len(rews)
        np.testing.assert_array_equal(vec_obs[: k + 1, i], o)
        np.testing.assert_array_equal(vec_rew[:k, i], rews)
        assert vec_done[k - 1, i] and not vec_done[: k - 1, i].any()
        # Next-step autoreset: the following step starts a new episode with reward 0.
        assert vec_rew[k, i] == 0.0 and vec_obs[k + 1, i, 40] == 0.0


def test_truncation_and_termination():
    env = AerialManipulatorEnv(short())
    env.reset(seed=0)
    p = uam.Params.default()
    hover = (p.total_mass * p.gravity / 4 - p.rotors.thrust_min) / (p.rotors.thrust_max - p.rotors.thrust_min) * 2 - 1
    steps = 0
    while True:
        obs, r, term, trunc, info = env.step(np.array([hover] * 4 + [0, 0]))
        steps += 1
        if term or trunc:
            break
    assert trunc and not term and steps == 100 and info["t"] == pytest.approx(1.0)
    assert r == pytest.approx(-1.0, abs=1e-3)  # hovering 1 m below the set-point
    assert len(env.trace()["t"]) == 100  # one row per action held, t = 0 .. 0.99 s
    # Full thrust on one side flips the vehicle: the run diverges and the episode terminates.
    env.reset(seed=0)
    for k in range(100):
        obs, r, term, trunc, info = env.step(np.array([1, 1, -1, -1, 0, 0]))
        if term:
            break
    assert term and not trunc and info["status"] == "diverged" and "attitude" in info["reason"]
    assert r == -100.0
    with pytest.raises(ValueError, match="must be reset"):
        env.step(np.zeros(6))


def test_generalized_actions_and_reward_fn():
    seen = []

    def reward_fn(obs, action, info):
        seen.append(info["t"])
        return -abs(obs[18])  # error in z

    env = AerialManipulatorEnv(short(), actuation="generalized", reward_fn=reward_fn)
    assert env.action_space.shape == (8,)
    obs, _ = env.reset(seed=0)
    p = uam.Params.default()
    a = np.zeros(8)
    a[2] = p.total_mass * p.gravity / (4 * p.rotors.thrust_max)  # U_z = weight
    obs, r, *_ = env.step(a)
    assert r == -abs(obs[18]) and seen == [pytest.approx(0.01)]
    # Hovering under noise-free gravity compensation: z stays put (the noise is in the
    # observation only).
    assert abs(env.trace()["z"][-1]) < 1e-12


def test_payload_randomization_reaches_the_plant():
    env = AerialManipulatorEnv(short(), randomize={"payload_mass": 0.05, "payload_time": 0.0})
    env.reset(seed=0)
    env.step(np.zeros(6))
    assert env.trace()["payload_mass"][-1] == 0.05
    env.reset(seed=0, options={"payload": None})
    env.step(np.zeros(6))
    assert env.trace()["payload_mass"][-1] == 0.0
    with pytest.raises(ValueError, match="unknown randomization"):
        env.reset(options={"wind": 1.0})


def test_masked_steps_leave_unreset_environments_alone():
    core = uam._uam.EnvCore(short(), 3)
    zeros = [0.0] * 8
    hover = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    for i in (0, 1):
        core.reset(i, hover, zeros)
    actions = np.zeros((3, core.action_size))
    with pytest.raises(ValueError, match="environment 2 must be reset"):
        core.step(actions)
    obs, reward, terminated, truncated = core.step(actions, [True, True, False])
    assert obs.shape == (3, core.observation_size)
    # The stepped rows moved on one period; the never reset one holds zeros.
    assert obs[0, 40] > 0.0 and obs[1, 40] > 0.0
    assert not obs[2].any() and reward[2] == 0.0 and not terminated[2] and not truncated[2]
    np.testing.assert_array_equal(obs[0], obs[1])
