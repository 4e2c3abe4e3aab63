"""Speed of the Python package: medians of repeated timings, with a Rust baseline measured in
the same run (the development machine is shared and its speed swings by 2x: compare the
ratios, and run it when the machine is quiet).

    target/venv/bin/python python/bench/bench.py [--repeat 7]

1. the 60 s paper scenario with a numpy PD controller written in Python (target <= 0.3 s),
   beside the same law in Rust (the PD baseline, generalized mode);
2. the single Gymnasium environment: steps (10 ms control periods, RK4 at 1 ms) per second
   (target >= 30,000);
3. the vector environment with 256 environments: environment steps per second (target >=
   200,000 on 2 cores);
4. ``Model.forward_dynamics`` on a batch of 100,000 states (target <= 50 ms).
"""

import argparse
import os
import statistics
import time

import numpy as np

import uam
from uam.gym import AerialManipulatorEnv, AerialManipulatorVectorEnv

KP = np.array([2.25, 2.25, 2.25, 64.0, 64.0, 16.0, 16.0, 16.0])
KD = np.array([3.0, 3.0, 3.0, 16.0, 16.0, 8.0, 8.0, 8.0])

PD_PAPER = """
name = "pd-paper"
duration = 60.0
[reference]
kind = "paper"
[[controllers]]
name = "PD"
law = "pd"
actuation = "generalized"
"""


class PD:
    """The PD baseline in numpy (generalized mode): U = C xi_dot + G + B v."""

    def __init__(self, model):
        self.model = model

    def update(self, t, xi, xi_dot, reference):
        xd, vd, ad = reference.xi_d.copy(), reference.xi_d_dot.copy(), reference.xi_d_ddot.copy()
        xd[3:5] = vd[3:5] = ad[3:5] = 0.0
        v = ad - KP * (xi - xd) - KD * (xi_dot - vd)
        b, c, g = self.model.terms(xi, xi_dot)
        return c + g + b @ v


CPU = []


def median_time(f, repeat):
    """Median, best and worst wall time (s); the median CPU time of the process (all threads)
    goes to ``CPU``: on a busy machine, wall time counts the waiting too."""
    times, cpu = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    CPU.append(statistics.median(cpu))
    return statistics.median(times), min(times), max(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    r = args.repeat
    print(f"uam {uam.__version__}, {os.cpu_count()} cores, load average before: {os.getloadavg()}")
    rows = []

    sc = uam.Scenario.from_toml(PD_PAPER)
    pd = PD(uam.Model(sc.nominal_params))
    mine = median_time(lambda: sc.run(controllers={"py": pd}, builtin=False), r)
    rust = median_time(lambda: sc.run(threads=1), r)
    rows.append(("60 s paper scenario, numpy PD in Python (s)", mine, "<= 0.3"))
    rows.append(("  the same law in Rust, same run (s)", rust, ""))

    env = AerialManipulatorEnv()
    action = np.full(6, 0.03, dtype=np.float32)
    n_single = 3000

    def single():
        env.reset(seed=0)
        for _ in range(n_single):
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:  # a constant action does not fly for long
                env.reset()

    s = median_time(single, r)
    rows.append(("single env: steps/s", tuple(n_single / v for v in s), ">= 30,000"))

    n_vec, k_vec = 256, 100
    venv = AerialManipulatorVectorEnv(n_vec)
    actions = np.full((n_vec, 6), 0.03)
    venv.reset(seed=0)

    def vector():
        for _ in range(k_vec):
            venv.step(actions)

    v = median_time(vector, r)
    rows.append(("vector env, 256 envs: env steps/s", tuple(n_vec * k_vec / x for x in v), ">= 200,000"))

    model = uam.Model()
    rng = np.random.default_rng(0)
    xi = rng.uniform(-1, 1, (100_000, 8))
    xi_dot = rng.uniform(-1, 1, (100_000, 8))
    thrusts = np.full(4, 5.0)
    fd = median_time(lambda: model.forward_dynamics(xi, xi_dot, thrusts=thrusts), r)
    rows.append(("forward_dynamics on 100,000 states (ms)", tuple(1e3 * x for x in fd), "<= 50"))

    # The CPU seconds of each measurement, in the unit of its row (per second: work per
    # CPU-second of one core; the 2-core figure of an idle machine is about twice that for
    # the parallel rows).
    work = [None, None, n_single, n_vec * k_vec, None]
    scale = [1, 1, None, None, 1e3]
    print(f"{'what':50s} {'median':>12s} {'best':>12s} {'worst':>12s} {'CPU-time':>12s}  target")
    for k, (name, (med, a, b), target) in enumerate(rows):
        lo, hi = min(a, b), max(a, b)
        cpu = work[k] / CPU[k] if work[k] else CPU[k] * scale[k]
        print(f"{name:50s} {med:12.4g} {lo:12.4g} {hi:12.4g} {cpu:12.4g}  {target}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
