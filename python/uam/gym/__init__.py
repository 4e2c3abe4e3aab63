"""Gymnasium environments of the aerial manipulator (needs ``pip install "uam[gym]"``).

- :class:`AerialManipulatorEnv`, registered as ``uam/AerialManipulator-v0``: one closed-loop
  run of a scenario (its plant, reference, effects, payload event and limits), one step per
  control period ``T_s`` (10 ms in the shipped scenarios), integrated in Rust with the
  scenario's integrator.
- :class:`AerialManipulatorVectorEnv`: ``N`` such environments stepped together inside Rust,
  in parallel, with (N, ...) arrays and next-step autoreset.

**Observation** (41 float64 values, measured through the scenario's noise and bias):
``xi`` (8; m, rad: x, y, z, roll, pitch, yaw, eta1, eta2), ``xi_dot`` (8), the tracking
errors ``xi - xi_d`` (8) and ``xi_dot - xi_d_dot`` (8) against the scenario's reference,
the reference's acceleration ``xi_d_ddot`` (8), and ``t / duration`` (1). After a
termination the observation is the last one measured.

**Action** in ``[-1, 1]`` (clipped): ``actuation="rotors"`` (6): four rotor thrusts mapped
linearly onto ``[thrust_min, thrust_max]`` and two joint torques onto ``[-limit, limit]`` of
the plant; ``actuation="generalized"`` (8): a generalized force ``U`` (the idealized mode),
each entry times the largest force the rotors and joints can give on that coordinate
(``4 u_max`` for x, y, z; ``l (u_max - u_min)`` for roll and pitch; ``2 c (u_max - u_min)``
for yaw; the joint limits).

**Reward** (default): ``-(|p - p_d|^2 + 0.1 (psi - psi_d)^2 + 0.1 |eta - eta_d|^2)`` on the
true state at the end of the step (roll and pitch are left out: they are the means of moving),
``-max_position_error^2`` on termination; or ``reward_fn(obs, action, info) -> float``.

**Termination**: the run diverged (non-finite state, attitude or position error beyond the
scenario's ``[limits]``); **truncation**: the scenario's duration is reached.

**Randomization** (``randomize=`` at construction, or ``options=`` of ``reset``, which
override it for that episode), drawn from the environment's seeded generator:

- ``payload_mass``: kg, a number or ``(low, high)`` (uniform); ``payload_time``: s, likewise
  (default: the scenario's payload time, else 0); ``payload=None`` removes the payload (the scenario's or a drawn one);
- ``mismatch``: a fraction ``f`` (every factor of the plant uniform in ``[1 - f, 1 + f]``), or
  a dict of factors (``base_mass``, ``link_mass``, ``inertia``, ``link_length``,
  ``arm_offset``), each a number or ``(low, high)``; it applies to the scenario's plant (with
  the scenario's own mismatch, if any);
- ``initial_xi_std``, ``initial_xi_dot_std``: standard deviations (one number or 8) of a
  normal perturbation of the scenario's initial state; ``initial_xi``, ``initial_xi_dot``:
  the initial state itself.

Every episode also draws the seed of the scenario's random effects (noise, gusts, jitter).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional, Union

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._uam import EnvCore, Scenario

__all__ = ["AerialManipulatorEnv", "AerialManipulatorVectorEnv", "OBSERVATION_NAMES"]

_COORDS = ["x", "y", "z", "phi", "theta", "psi", "eta1", "eta2"]
#: The names of the 41 observation entries, in order.
OBSERVATION_NAMES = (
    _COORDS
    + ["d" + c for c in _COORDS]
    + ["e_" + c for c in _COORDS]
    + ["de_" + c for c in _COORDS]
    + ["dd_ref_" + c for c in _COORDS]
    + ["t_fraction"]
)

#: The environment's default scenario: [P]'s trajectory, 60 s, RK4 at 1 ms, 10 ms control
#: period, no payload, no effects (the scenario format needs a controller; it is not run).
DEFAULT_SCENARIO = """
name = "gym"
description = "[P]'s trajectory for a learned controller."
duration = 60.0
[timing]
control_period = 0.01
integrator = { kind = "rk4", step = 0.001 }
[reference]
kind = "paper"
[[controllers]]
name = "unused"
law = "pd"
"""

_MISMATCH_FACTORS = ("base_mass", "link_mass", "inertia", "link_length", "arm_offset")


def _scenario(scenario: Union[None, str, Path, Scenario]) -> Scenario:
    if scenario is None:
        return Scenario.from_toml(DEFAULT_SCENARIO)
    if isinstance(scenario, Scenario):
        return scenario
    return Scenario.load(scenario)


def _value(rng: np.random.Generator, v) -> float:
    """A number, or a draw from ``(low, high)``."""
    if isinstance(v, (tuple, list)):
        low, high = v
        return float(rng.uniform(low, high))
    return float(v)


class _Episodes:
    """Draws the values of an episode: the same code for the single and the vector env."""

    def __init__(self, core: EnvCore, randomize: Optional[dict]):
        d = core.defaults()
        self.xi = np.asarray(d["xi"], dtype=np.float64)
        self.xi_dot = np.asarray(d["xi_dot"], dtype=np.float64)
        self.payload = d["payload"]
        self.randomize = dict(randomize or {})
        self.check(self.randomize)

    @staticmethod
    def check(r: dict) -> None:
        known = {
            "payload",
            "payload_mass",
            "payload_time",
            "mismatch",
            "initial_xi",
            "initial_xi_dot",
            "initial_xi_std",
            "initial_xi_dot_std",
        }
        unknown = set(r) - known
        if unknown:
            raise ValueError(f"unknown randomization {sorted(unknown)}; known: {sorted(known)}")

    def draw(self, rng: np.random.Generator, options: Optional[dict]) -> dict:
        self.check(options or {})
        r = dict(self.randomize)
        r.update(options or {})
        seed = int(rng.integers(0, 2**63 - 1))
        payload = self.payload
        if "payload" in r and r["payload"] is None:
            payload = None
        elif "payload_mass" in r:
            mass = _value(rng, r["payload_mass"])
            default_time = payload[0] if payload else 0.0
            time = _value(rng, r.get("payload_time", default_time))
            payload = (time, mass)
        elif "payload_time" in r and payload is not None:
            payload = (_value(rng, r["payload_time"]), payload[1])
        mismatch = None
        m = r.get("mismatch")
        if m is not None:
            if isinstance(m, dict):
                mismatch = {k: _value(rng, v) for k, v in m.items()}
            else:
                f = float(m)
                mismatch = {k: float(rng.uniform(1 - f, 1 + f)) for k in _MISMATCH_FACTORS}
        xi = np.array(r.get("initial_xi", self.xi), dtype=np.float64)
        xi_dot = np.array(r.get("initial_xi_dot", self.xi_dot), dtype=np.float64)
        if "initial_xi_std" in r:
            xi = xi + rng.normal(0.0, 1.0, 8) * np.broadcast_to(r["initial_xi_std"], (8,))
        if "initial_xi_dot_std" in r:
            xi_dot = xi_dot + rng.normal(0.0, 1.0, 8) * np.broadcast_to(r["initial_xi_dot_std"], (8,))
        return {
            "xi": xi.tolist(),
            "xi_dot": xi_dot.tolist(),
            "payload": payload,
            "mismatch": mismatch,
            "seed": seed,
        }


def _spaces(core: EnvCore):
    obs = spaces.Box(-np.inf, np.inf, shape=(core.observation_size,), dtype=np.float64)
    act = spaces.Box(-1.0, 1.0, shape=(core.action_size,), dtype=np.float32)
    return obs, act


class AerialManipulatorEnv(gymnasium.Env):
    """One closed-loop run of a scenario, one step per control period (see the module's
    documentation for the observation, action, reward and randomization).

    Args:
        scenario: a :class:`uam.Scenario`, a path to a scenario file, or None for [P]'s
            trajectory (60 s, no payload, no effects).
        actuation: ``"rotors"`` (6 actions: rotor thrusts and joint torques) or
            ``"generalized"`` (8: a generalized force).
        reward_fn: ``reward_fn(obs, action, info) -> float`` instead of the default reward.
        randomize: what ``reset`` draws for every episode (module documentation).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: Union[None, str, Path, Scenario] = None,
        actuation: str = "rotors",
        reward_fn: Optional[Callable[[np.ndarray, np.ndarray, dict], float]] = None,
        randomize: Optional[dict] = None,
    ):
        self.scenario = _scenario(scenario)
        self._core = EnvCore(self.scenario, 1, actuation)
        self._episodes = _Episodes(self._core, randomize)
        self.observation_space, self.action_space = _spaces(self._core)
        self.reward_fn = reward_fn
        self.actuation = actuation
        self._duration = self.scenario.duration

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Starts a new episode (values drawn as the randomization says); returns
        ``(observation, info)``."""
        super().reset(seed=seed)
        ep = self._episodes.draw(self.np_random, options)
        obs = self._core.reset(0, **ep)
        return obs, {"t": 0.0, "payload": ep["payload"], "mismatch": ep["mismatch"]}

    def step(self, action):
        """Holds the action over one control period; returns ``(observation, reward,
        terminated, truncated, info)`` with ``info["t"]`` (s) and, on termination,
        ``info["reason"]``."""
        a = np.asarray(action, dtype=np.float64).reshape(1, -1)
        obs, reward, terminated, truncated = self._core.step(a)
        obs = obs[0]
        term, trunc = bool(terminated[0]), bool(truncated[0])
        if term:
            info = self._core.info(0)
        else:
            info = {"t": float(obs[40] * self._duration)}
        r = float(reward[0]) if self.reward_fn is None else float(self.reward_fn(obs, action, info))
        return obs, r, term, trunc, info

    def trace(self) -> dict:
        """The episode's trace so far: a dict of numpy arrays named as the columns of
        ``trace.csv``."""
        return self._core.trace(0)


class AerialManipulatorVectorEnv(VectorEnv):
    """``num_envs`` :class:`AerialManipulatorEnv` stepped together inside Rust, in parallel,
    with next-step autoreset (the step after an episode ended returns the first observation
    of a new one, reward 0, and ignores that environment's action).

    ``reset(seed=s)`` seeds environment ``i`` with ``s + i`` (as Gymnasium's vector
    environments do), so that it runs as ``AerialManipulatorEnv().reset(seed=s + i)`` does;
    a list gives one seed per environment. ``reward_fn(obs, actions, infos) -> rewards``
    takes and gives batches. The other arguments are those of :class:`AerialManipulatorEnv`.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        scenario: Union[None, str, Path, Scenario] = None,
        actuation: str = "rotors",
        reward_fn: Optional[Callable[[np.ndarray, np.ndarray, dict], np.ndarray]] = None,
        randomize: Optional[dict] = None,
    ):
        self.scenario = _scenario(scenario)
        self.num_envs = int(num_envs)
        self._core = EnvCore(self.scenario, self.num_envs, actuation)
        self._episodes = _Episodes(self._core, randomize)
        self.single_observation_space, self.single_action_space = _spaces(self._core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.reward_fn = reward_fn
        self.actuation = actuation
        self._duration = self.scenario.duration
        self._rngs: list = [None] * self.num_envs
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._options: Optional[dict] = None

    def reset(self, *, seed: Union[None, int, list] = None, options: Optional[dict] = None):
        """Starts every environment anew; returns ``(observations (N, 41), infos)``."""
        super().reset(seed=seed if isinstance(seed, int) else None)
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset: {len(seeds)} seeds for {self.num_envs} environments")
        for i, s in enumerate(seeds):
            if s is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(s)
        self._options = options
        obs = np.stack([self._reset_one(i) for i in range(self.num_envs)])
        self._needs_reset[:] = False
        return obs, {}

    def _reset_one(self, i: int) -> np.ndarray:
        return self._core.reset(i, **self._episodes.draw(self._rngs[i], self._options))

    def step(self, actions):
        """Steps every environment by one control period; returns ``(observations (N, 41),
        rewards (N,), terminations (N,), truncations (N,), infos)`` with ``infos["t"]``
        (N,) in s."""
        a = np.asarray(actions, dtype=np.float64)
        ended = np.flatnonzero(self._needs_reset)
        mask = None if ended.size == 0 else (~self._needs_reset).tolist()
        obs, rewards, terminated, truncated = self._core.step(a, mask)
        for i in ended:
            obs[i] = self._reset_one(int(i))
        infos = {"t": obs[:, 40] * self._duration}
        if self.reward_fn is not None:
            rewards = np.asarray(self.reward_fn(obs, a, infos), dtype=np.float64)
            rewards[ended] = 0.0
        self._needs_reset = terminated | truncated
        return obs, rewards, terminated, truncated, infos

    def trace(self, i: int) -> dict:
        """Environment ``i``'s trace so far (a dict of numpy arrays named as the columns of
        ``trace.csv``)."""
        return self._core.trace(i)


gymnasium.register(
    id="uam/AerialManipulator-v0",
    entry_point="uam.gym:AerialManipulatorEnv",
    vector_entry_point="uam.gym:AerialManipulatorVectorEnv",
)
