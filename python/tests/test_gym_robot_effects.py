"""`uam.gym` on a scenario file that names a robot: its `[effects]` (noise, gusts, rotor lag,
delay, jitter) flown by the environments as `uam run` flies them. A shipped law stepping the
environment through its actions gives the trace of the same law in the Rust loop of the same
scenario and seed; the observation is what that law sees (the noisy state), the reward the
true state's; seeds reproduce and differ; the vector environment's environment `k` is a
single environment of seed `s + k`; bad input is the scenario loader's error."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uam
import uam.gym
from uam.gym import AerialManipulatorEnv, AerialManipulatorVectorEnv

ROOT = Path(__file__).resolve().parents[2]
ROBOTS = ROOT / "robots"
HEXTILT = ROBOTS / "hextilt-arm5.toml"
QUAD = ROBOTS / "quad-arm3.toml"
GUSTS = ROOT / "scenarios" / "hextilt-arm5-gusts.toml"
PATH = ROOT / "scenarios" / "gym-effects-test.toml"  # never written: anchors the robot's path

# The hextilt holds 1.5 m while its shoulder and elbow move (2 s), in gusts and a blow, its
# rotors behind a lag, noise and a bias on what its controllers see. EXTRA: more effects.
SCENARIO = """
name = "gym-effects"
robot = "../robots/hextilt-arm5.toml"
duration = 2.0
[initial]
xi = { z = 1.5, x = 0.02 }
[reference]
base = { kind = "setpoint", position = [0.0, 0.0, 1.5] }
[reference.joints]
kind = "waypoints"
points = [{ t = 0.2, pose = {} }, { t = 1.5, pose = { arm_shoulder = 0.6, arm_elbow = -0.3 } }]
[effects]
seed = SEED
rotor_lag = 0.02
wind = [
  { kind = "gust", sigma = [0.4, 0.4, 0.2], correlation_time = 0.5 },
  { kind = "impulse", time = 1.0, impulse = [0.3, 0.0, 0.0], duration = 0.1 },
]
EXTRA
[effects.noise]
xi_std = { x = 0.003, z = 0.003, phi = 0.001, theta = 0.001, arm_shoulder = 0.001 }
xi_dot_std = { x = 0.01, z = 0.01, arm_elbow = 0.004 }
xi_bias = { y = 0.002 }
[[controllers]]
name = "PD"
law = "pd"
actuation = "rotors"
[metrics]
windows = []
"""


def scenario(seed=5, extra=""):
    text = SCENARIO.replace("SEED", str(seed)).replace("EXTRA", extra)
    sc = uam.Scenario.from_toml(text, path=PATH)
    assert isinstance(sc, uam.RobotScenario)
    return sc


def split(obs, d):
    """`xi, xi_dot, xi_d, xi_d_dot, xi_d_ddot` of an observation (the reference from the
    errors)."""
    xi, xi_dot = obs[:d], obs[d:2 * d]
    return xi, xi_dot, xi - obs[2 * d:3 * d], xi_dot - obs[3 * d:4 * d], obs[4 * d:5 * d]


def fly(env, controller, steps=None, **reset):
    """Steps `env` with `controller` in the loop, reading the observation as the law's
    input and giving its thrusts and torques as the action; returns the env's trace."""
    d = len(env.channels)
    period = env._core.period
    obs, _ = env.reset(**reset)
    controller.reset()
    k = 0
    while steps is None or k < steps:
        out = controller.update(k * period, *split(obs, d))
        assert out["command"] == "actuators"
        obs, _, term, trunc, info = env.step(env.action_of_actuators(out["thrusts"],
                                                                     out["torques"]))
        assert not term, info
        k += 1
        if trunc:
            break
    return env.trace()


COLUMNS = ["x", "y", "z", "phi", "theta", "psi", "arm_yaw", "arm_shoulder", "arm_elbow",
           "dx", "dz", "darm_shoulder", "e_x", "e_y", "e_arm_shoulder", "ref_arm_shoulder",
           "u1", "u4", "u6", "tau_arm_shoulder", "tau_arm_elbow"]


def assert_same_trace(mine, theirs, rows, atol=1e-11):
    assert mine["t"].size == rows
    for col in COLUMNS:
        np.testing.assert_allclose(mine[col], theirs[col][:rows], rtol=0, atol=atol,
                                   err_msg=col)


@pytest.mark.parametrize("extra", ["", "delay = true", "jitter = 0.004",
                                   "delay = true\njitter = 0.003"])
def test_pd_through_the_env_equals_the_rust_run_of_the_scenario(extra):
    """Noise, bias, gusts, a blow and the rotor lag (and the delay, the jitter): the trace
    of PD flown from Python through the environment's actions, with the scenario's own seed,
    is the Rust run's (the true states, the errors PD saw, the thrusts) to 1e-11 (1e-14
    measured); the action's map to [-1, 1] and back rounds the thrusts in their last bits,
    nothing else differs."""
    sc = scenario(5, extra)
    (rust,) = sc.run()
    assert rust.status == "completed"
    env = AerialManipulatorEnv(sc, randomize={"effects_seed": "scenario"})
    assert env.robot.name == "hextilt-arm5" and env._core.has_effects
    c = uam.RobotController(env.robot, law="pd", actuation="rotors", name="PD")
    mine = fly(env, c)
    assert_same_trace(mine, rust.trace, 200)
    # The effects act: the same actions without them give another flight, and the errors PD
    # saw are not the true ones (the noise).
    theirs = rust.trace
    seen = theirs["e_x"] - (theirs["x"] - theirs["ref_x"])
    assert 0.001 < seen.std() < 0.005
    calm = AerialManipulatorEnv(uam.Scenario.from_toml(
        SCENARIO.replace("SEED", "5").replace("EXTRA", "").split("[effects]")[0]
        + "[[controllers]]\nname = \"PD\"\nlaw = \"pd\"\n[metrics]\nwindows = []\n",
        path=PATH))
    assert not calm._core.has_effects
    quiet = fly(calm, uam.RobotController(env.robot, law="pd", name="PD"))
    assert np.abs(quiet["x"] - theirs["x"][:200]).max() > 1e-4


def test_the_shipped_gusts_scenario_for_3_s():
    """`scenarios/hextilt-arm5-gusts.toml` (seed 11) by PD, its first 3 s: the trace of
    `uam run`'s PD run, row for row, to 1e-11."""
    sc = uam.Scenario.load(GUSTS)
    rust = sc.run()[sc.controllers.index("PD")]
    env = gym.make("uam/AerialManipulator-v0", scenario=str(GUSTS),
                   randomize={"effects_seed": 11}).unwrapped
    assert env.observation_space.shape == (56,) and env.action_space.shape == (11,)
    mine = fly(env, uam.RobotController(env.robot, law="pd", name="PD"), steps=300)
    assert_same_trace(mine, rust.trace, 300)


def test_the_observation_is_measured_and_the_reward_is_the_true_states():
    """What the agent observes is the state through the noise and the bias (what the
    scenario's controllers see); the reward and `info`/`trace` are the true state's."""
    sc = scenario(3)
    env = AerialManipulatorEnv(sc)
    d = 11
    obs, info = env.reset(seed=0)
    a = env.hover_action()
    meas, true, rewards, want = [], [], [], []
    for _ in range(150):
        obs, r, term, trunc, _ = env.step(a)
        assert not term
        meas.append(obs[:d].copy())
        state = env._core.info(0)["state"]
        true.append(state[:d])
        xi_d = obs[:d] - obs[2 * d:3 * d]
        xi = state[:d]
        e = xi - xi_d
        want.append(-(e[:3] @ e[:3]) - 0.1 * e[5] ** 2 - 0.1 * (e[3] ** 2 + e[4] ** 2)
                    - 0.1 * (e[6:] @ e[6:]))
        rewards.append(r)
    meas, true = np.array(meas), np.array(true)
    diff = meas - true
    n = len(diff)
    # x: std 3 mm; y: a 2 mm bias; psi and the wrist: nothing.
    assert abs(diff[:, 0].std(ddof=1) - 0.003) < 5 * 0.003 / np.sqrt(2 * n)
    assert abs(diff[:, 0].mean()) < 5 * 0.003 / np.sqrt(n)
    assert np.abs(diff[:, 1] - 0.002).max() < 1e-12
    for i in (5, 9, 10):
        assert np.abs(diff[:, i]).max() < 1e-12, i
    np.testing.assert_allclose(rewards, want, rtol=1e-9, atol=1e-15)
    t = env.trace()
    np.testing.assert_array_equal(t["x"][1:], true[:-1, 0])
    # The trace's U: the actuators' generalized force at the true state, not the measured.
    model = uam.Model(robot=env.robot)
    thrusts, torques = env.actuators_of_action(a)
    for k in (1, 60, 149):
        u = model.generalized_force(true[k - 1], np.array(thrusts), np.array(torques))
        got = [t["U_" + c][k] for c in env.channels]
        np.testing.assert_allclose(got, u, rtol=1e-12, atol=1e-12)
        off = model.generalized_force(meas[k - 1], np.array(thrusts), np.array(torques))
        assert np.abs(np.array(got) - off).max() > 1e-6
    # Every row's U (computed when the trace is read) to the bit: the model's generalized
    # force of the row's actuators at the row's true state.
    rows = np.array([t["U_" + c] for c in env.channels]).T
    states = np.vstack([env._core.defaults()["xi"], true[:-1]])
    want_u = model.generalized_force(states, np.array(thrusts), np.array(torques))
    np.testing.assert_array_equal(rows, want_u)


def test_seeds_reproduce_and_differ_and_effects_seed_fixes_the_draws():
    sc = scenario(5)
    rng = np.random.default_rng(0)
    a = AerialManipulatorEnv(sc)
    b = AerialManipulatorEnv(sc)
    actions = a.hover_action() + rng.uniform(-0.02, 0.02, (60, 11))

    def roll(env, seed, options=None):
        obs, info = env.reset(seed=seed, options=options)
        out = [obs]
        for act in actions:
            obs, *_ = env.step(act)
            out.append(obs)
        return np.array(out), info, env._core.info(0)["state"]

    oa, ia, sa = roll(a, 3)
    ob, ib, sb = roll(b, 3)
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(sa, sb)
    assert ia["effects_seed"] == ib["effects_seed"]
    oc, ic, sc4 = roll(b, 4)
    assert ic["effects_seed"] != ia["effects_seed"]
    # The same initial state, other draws: other measurements and another flight.
    assert np.abs(oa[:, 0] - oc[:, 0]).max() > 1e-3
    assert np.abs(sa - sc4).max() > 1e-6
    # effects_seed: the draws of that seed whatever the reset's seed.
    od, idd, sd = roll(a, 3, {"effects_seed": 99})
    oe, ie, se = roll(b, 4, {"effects_seed": 99})
    assert idd["effects_seed"] == ie["effects_seed"] == 99
    np.testing.assert_array_equal(od, oe)
    np.testing.assert_array_equal(sd, se)
    # "scenario": the file's own seed; it equals effects_seed = 5.
    of, _, sf = roll(a, 0, {"effects_seed": "scenario"})
    og, _, sg = roll(b, 1, {"effects_seed": 5})
    np.testing.assert_array_equal(of, og)
    assert sc.seed == 5 and a._core.scenario_seed == 5


def test_vector_env_k_equals_a_single_env_of_seed_s_plus_k():
    sc = scenario(8, "jitter = 0.002")
    n = 4
    randomize = {"initial_xi_std": 0.005}
    v = AerialManipulatorVectorEnv(n, sc, randomize=randomize)
    hover = v.hover_action()
    rng = np.random.default_rng(2)
    # 260 steps of (at most) 200-step episodes: each environment resets (next-step autoreset).
    actions = hover + rng.uniform(-0.05, 0.05, (260, n, hover.size))
    obs, _ = v.reset(seed=20)
    got, rew, ends = [obs], [], []
    for a in actions:
        o, r, term, trunc, _ = v.step(a)
        got.append(o)
        rew.append(r)
        ends.append((term.copy(), trunc.copy()))
    got, rew = np.array(got), np.array(rew)
    assert np.abs(got[:50, 0, 0] - got[:50, 1, 0]).max() > 1e-3  # the environments differ
    for i in range(n):
        e = AerialManipulatorEnv(sc, randomize=randomize)
        o, _ = e.reset(seed=20 + i)
        np.testing.assert_array_equal(o, got[0, i])
        for step in range(200):
            o, r, term, trunc, _ = e.step(actions[step, i])
            np.testing.assert_array_equal(o, got[step + 1, i])
            assert r == rew[step, i]
            assert (term, trunc) == (ends[step][0][i], ends[step][1][i])
            if term or trunc:
                break
        assert step >= 50, step


def test_check_env_passes_with_effects():
    check_env(AerialManipulatorEnv(scenario(1, "delay = true")), skip_render_check=True)
    check_env(AerialManipulatorEnv(scenario(2), actuation="generalized"),
              skip_render_check=True)


def test_bad_input_is_the_loaders_error():
    bad = SCENARIO.replace("SEED", "1").replace("EXTRA", "").replace(
        "arm_elbow = 0.004", "knee = 0.004")
    with pytest.raises(uam.InputError) as loader:
        uam.Scenario.from_toml(bad, path=PATH)
    f = ROOT / "target" / "tmp-gym-effects-bad.toml"
    f.parent.mkdir(exist_ok=True)
    f.write_text(bad.replace("../robots/", str(ROBOTS) + "/"))
    with pytest.raises(uam.InputError) as env:
        AerialManipulatorEnv(f)
    with pytest.raises(uam.InputError) as made:
        gym.make("uam/AerialManipulator-v0", scenario=str(f))
    f.unlink()
    for e in (loader, env, made):
        assert "knee" in str(e.value) and "xi_dot_std" in str(e.value)
    assert str(env.value) == str(made.value)
    assert str(env.value).replace(str(f), "X") == str(loader.value).replace(str(PATH), "X")
    # A negative noise, a jitter of a whole period: the loader's rules.
    for extra, field in [("jitter = 0.01", "jitter"), ("rotor_lag = -1.0", "rotor_lag")]:
        text = SCENARIO.replace("SEED", "1").replace("EXTRA", extra)
        if extra.startswith("rotor_lag"):
            text = text.replace("rotor_lag = 0.02\n", "")
        with pytest.raises(uam.InputError, match=field):
            uam.Scenario.from_toml(text, path=PATH)
    sc = scenario(1)
    with pytest.raises(ValueError, match="not the robot"):
        AerialManipulatorEnv(sc, robot=QUAD)
    AerialManipulatorEnv(sc, robot=HEXTILT)  # the scenario's robot: fine
    with pytest.raises(ValueError, match="joint_reference, tilt: scenario 'gym-effects'"):
        AerialManipulatorEnv(sc, joint_reference=[0.0] * 5, tilt=(0.0, 0.0))
    with pytest.raises(ValueError, match="effects_seed"):
        AerialManipulatorEnv(sc, randomize={"effects_seed": -1})
    with pytest.raises(ValueError, match="effects_seed"):
        AerialManipulatorEnv(sc).reset(seed=0, options={"effects_seed": "mine"})
    with pytest.raises(ValueError, match=r"mismatch = 1.5: a fraction in \[0, 1\)"):
        AerialManipulatorEnv(sc, randomize={"mismatch": 1.5})
    # [P]'s format with [effects] on a robot file: refused, pointing at a robot scenario.
    paper = uam.Scenario.from_toml(
        'name = "p"\nduration = 1.0\n[reference]\nkind = "paper"\n[effects]\nrotor_lag = 0.02\n'
        '[[controllers]]\nname = "u"\nlaw = "pd"\n')
    with pytest.raises(ValueError, match="names the robot"):
        AerialManipulatorEnv(paper, robot=QUAD)


def test_effects_seed_on_the_paper_robots_env():
    """[P]'s environment takes `effects_seed` too: its noise then follows that seed, not the
    reset's."""
    sc = uam.Scenario.from_toml(
        'name = "p"\nduration = 1.0\n[reference]\nkind = "setpoint"\nposition = [0.0, 0.0, 1.0]\n'
        '[initial]\nxi = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n'
        '[effects]\nseed = 4\nnoise = { xi_std = [0.001, 0.001, 0.001, 0.0, 0.0, 0.0, 0.0, 0.0] }\n'
        '[[controllers]]\nname = "u"\nlaw = "pd"\n[metrics]\nwindows = []\n')
    assert sc.seed == 4
    env = AerialManipulatorEnv(sc)
    first = lambda seed, options=None: env.reset(seed=seed, options=options)  # noqa: E731
    a, ia = first(1, {"effects_seed": 7})
    b, ib = first(2, {"effects_seed": 7})
    c, _ = first(1, {"effects_seed": 8})
    d, id_ = first(2, {"effects_seed": "scenario"})
    e, _ = first(3, {"effects_seed": 4})
    np.testing.assert_array_equal(a, b)
    assert ia["effects_seed"] == ib["effects_seed"] == 7 and id_["effects_seed"] == 4
    assert np.abs(a[:3] - c[:3]).max() > 1e-5
    np.testing.assert_array_equal(d, e)
    # Drawn (the default): two reset seeds, two draws.
    f, i1 = first(1)
    g, i2 = first(2)
    assert i1["effects_seed"] != i2["effects_seed"] and np.abs(f[:3] - g[:3]).max() > 1e-5


@pytest.mark.parametrize("n", [3, 7, 9])
def test_vector_core_under_a_mask_equals_single_cores(n):
    """The vector core's environments, stepped together (consecutive ones in SIMD lanes, in
    groups over the threads: on two threads groups of 2 + 1, 4 + 3, 4 + 4 + 1), equal single
    cores stepped one by one, bit for bit: each row's observation (a row not stepped holds
    its current one), reward, termination and truncation, then the traces. Under a random
    mask, with the scenario's effects, other payloads (instants and masses), environments
    pushed off their reference that terminate at different instants, episodes that end, and
    each ended environment reset and stepped among the others at the next step."""
    text = SCENARIO.replace("SEED", "7").replace("duration = 2.0", "duration = 1.2")
    sc = uam.Scenario.from_toml(text.replace("EXTRA", "[limits]\nmax_position_error = 0.6"),
                                path=PATH)
    core = AerialManipulatorVectorEnv(n, sc)._core
    singles = [AerialManipulatorEnv(sc)._core for _ in range(n)]
    d = core.defaults()
    hover = np.asarray(core.hover_action())
    rng = np.random.default_rng(4)

    def reset(i, k):
        xi = np.asarray(d["xi"]) + 0.002 * (i % 3)
        payload = None if i % 4 == 3 else (0.5 + 0.1 * (i % 2) * (k > 0), 0.02 * (1 + i % 3))
        args = (i, xi.tolist(), d["xi_dot"], payload, 100 * k + i)
        got = core.reset(*args)
        np.testing.assert_array_equal(got, singles[i].reset(0, *args[1:]))

    for i in range(n):
        reset(i, 0)
    ended = np.zeros(n, dtype=bool)
    age = np.zeros(n, dtype=int)  # the steps of each episode so far
    terminations = truncations = resets_among_stepped = 0
    for k in range(400):
        for i in np.flatnonzero(ended):
            reset(int(i), k)
        age[ended] = 0
        mask = (rng.random(n) < 0.8) | ended
        resets_among_stepped += int(ended.any() and (mask & ~ended).any())
        a = hover + rng.uniform(-0.05, 0.05, (n, hover.size))
        # Some environments climb away from their reference, from instants of their own.
        a[(np.arange(n) % 3 == 1) & (age > 15 + 4 * np.arange(n))] += 0.5
        obs, rew, term, trunc = core.step(a, mask.tolist())
        for i in range(n):
            o, r, te, tr = singles[i].step(a[i:i + 1], [bool(mask[i])])
            np.testing.assert_array_equal(obs[i], o[0], err_msg=f"step {k}, env {i}")
            assert (rew[i], term[i], trunc[i]) == (r[0], te[0], tr[0]), (k, i)
        ended = (term | trunc) & mask
        age += mask
        terminations += int(term.sum())
        truncations += int(trunc.sum())
    assert terminations >= 3 and truncations >= 3 and resets_among_stepped >= 5, (
        terminations, truncations, resets_among_stepped)
    for i in range(n):
        mine, theirs = core.trace(i), singles[i].trace(0)
        assert mine.keys() == theirs.keys()
        for col in mine:
            np.testing.assert_array_equal(mine[col], theirs[col], err_msg=f"env {i}, {col}")
        assert core.info(i)["status"] == singles[i].info(0)["status"]
