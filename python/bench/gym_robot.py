#!/usr/bin/env python3
"""Throughput of the vector environments of `uam.gym`: steps per second (one step: one
environment advanced by one control period of 10 ms) of `AerialManipulatorVectorEnv` on
`robots/hextilt-arm5.toml` (11 coordinates, 6 rotors) at RK4 with 1 ms, 2.5 ms and 5 ms steps,
alternating with [P]'s environment (its default: RK4 at 1 ms) as the baseline measured in the
same run, with 64 and 256 environments.

Each measurement resets the environments (seeded), steps them STEPS times at the hover
action plus small noise (drawn before the clock starts) and divides the environment-steps by
the wall time of the stepping, and by the CPU time of the process (all threads: steps per
CPU-second of one core, the figure a busy machine moves least). The load average (`uptime`) is printed before each; the table
gives the median of the repeats per case with the load averages seen. The episodes hold the
initial pose for 10 s (1000 steps; no episode ends within a measurement).

    target/venv/bin/python python/bench/gym_robot.py [--repeat N] [--steps K] [--envs 64,256]
    target/venv/bin/python python/bench/gym_robot.py --callgrind CASE ENVS STEPS   (one case, for
        valgrind --tool=callgrind: no timing, no uptime)

CASE is `paper`, `hextilt-1ms`, `hextilt-2.5ms`, `hextilt-5ms`, `hextilt-calm` (a scenario
file that names the robot, RK4 1 ms, no effects) or `hextilt-effects` (the same with gusts, a
blow, a rotor lag and noise on every channel). Needs the package installed
with Gymnasium (`pip install "./python[gym]"`).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import uam
from uam.gym import AerialManipulatorVectorEnv

REPO = Path(__file__).resolve().parents[2]
assert (REPO / "robots").is_dir(), REPO
HEXTILT = REPO / "robots" / "hextilt-arm5.toml"

SCENARIO = """
name = "bench-gym"
duration = 10.0
[timing]
control_period = 0.01
integrator = {{ kind = "rk4", step = {step} }}
[reference]
kind = "setpoint"
position = [0.0, 0.0, 1.0]
[initial]
xi = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[[controllers]]
name = "unused"
law = "pd"
[metrics]
windows = []
"""

# A scenario file that names the robot: the same 10 s hover at RK4 1 ms, without effects
# (`hextilt-calm`) or with those of scenarios/hextilt-arm5-gusts.toml (`hextilt-effects`:
# gusts, a blow, a 20 ms rotor lag, noise on every channel).
ROBOT_SCENARIO = """
name = "bench-gym-robot"
robot = "../robots/hextilt-arm5.toml"
duration = 10.0
[timing]
control_period = 0.01
integrator = {{ kind = "rk4", step = 0.001 }}
[initial]
xi = {{ z = 1.0 }}
[reference]
base = {{ kind = "setpoint", position = [0.0, 0.0, 1.0] }}
{effects}
[[controllers]]
name = "unused"
law = "pd"
[metrics]
windows = []
"""

EFFECTS = """
[effects]
seed = 11
rotor_lag = 0.02
wind = [
  { kind = "gust", sigma = [0.3, 0.3, 0.15], correlation_time = 1.0 },
  { kind = "impulse", time = 3.0, impulse = [0.0, 0.5, 0.0], duration = 0.1 },
]
[effects.noise]
xi_std = 0.002
xi_dot_std = 0.005
"""

CASES = {
    "paper": None,
    "hextilt-1ms": 0.001,
    "hextilt-2.5ms": 0.0025,
    "hextilt-5ms": 0.005,
    "hextilt-calm": "",
    "hextilt-effects": EFFECTS,
}


def make(case: str, n: int) -> AerialManipulatorVectorEnv:
    step = CASES[case]
    if step is None:
        # [P]'s robot on the same 10 s hover, RK4 at 1 ms.
        return AerialManipulatorVectorEnv(n, uam.Scenario.from_toml(SCENARIO.format(step=0.001)))
    if isinstance(step, str):
        sc = uam.Scenario.from_toml(ROBOT_SCENARIO.format(effects=step),
                                    path=REPO / "scenarios" / "bench-gym-robot.toml")
        return AerialManipulatorVectorEnv(n, sc)
    sc = uam.Scenario.from_toml(SCENARIO.format(step=step))
    return AerialManipulatorVectorEnv(n, sc, robot=HEXTILT, follow=False)


def actions(env: AerialManipulatorVectorEnv, n: int, steps: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    if env.robot is None:
        p = env.scenario.plant_params
        u = p.total_mass * p.gravity / 4
        lo, hi = p.rotors.thrust_min, p.rotors.thrust_max
        hover = np.r_[np.full(4, 2 * (u - lo) / (hi - lo) - 1), 0.0, 0.0]
    else:
        hover = env.hover_action()
    a = hover + rng.uniform(-0.01, 0.01, (steps, n, hover.size))
    return np.clip(a, -1, 1)


def measure(case: str, n: int, steps: int):
    """Steps per second of wall time and per CPU-second."""
    env = make(case, n)
    a = actions(env, n, steps)
    env.reset(seed=0)
    c0, t0 = time.process_time(), time.perf_counter()
    for k in range(steps):
        env.step(a[k])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return n * steps / wall, n * steps / cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--envs", default="64,256")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--callgrind", nargs=3, metavar=("CASE", "ENVS", "STEPS"))
    args = ap.parse_args()
    if args.callgrind:
        case, n, steps = args.callgrind[0], int(args.callgrind[1]), int(args.callgrind[2])
        env = make(case, n)
        a = actions(env, n, max(steps, 1))
        env.reset(seed=0)
        for k in range(steps):
            env.step(a[k])
        return
    sizes = [int(s) for s in args.envs.split(",")]
    cases = args.cases.split(",")
    rows: dict = {}
    for r in range(args.repeat):
        for n in sizes:
            for case in cases:
                up = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
                load = up.split("load average:")[-1].split(",")[0].strip()
                sps, cps = measure(case, n, args.steps)
                rows.setdefault((case, n), []).append((sps, load, cps))
                print(f"repeat {r + 1}, {case:14s} {n:4d} envs: {sps:10.0f} steps/s, "
                      f"{cps:10.0f} per CPU-s  ({up})", flush=True)
    print()
    print("| case | envs | median steps/s | x [P] | median steps per CPU-s | runs (steps/s @ load) |")
    print("|---|---:|---:|---:|---:|---|")
    nan = [(float("nan"), "", float("nan"))]
    for n in sizes:
        base = statistics.median(s for s, _, _ in rows.get(("paper", n), nan))
        for case in cases:
            runs = rows[(case, n)]
            med = statistics.median(s for s, _, _ in runs)
            cpu = statistics.median(c for _, _, c in runs)
            each = ", ".join(f"{s:.0f} @ {l}" for s, l, _ in runs)
            print(f"| {case} | {n} | {med:.0f} | {med / base:.2f} | {cpu:.0f} | {each} |")


if __name__ == "__main__":
    sys.exit(main())
