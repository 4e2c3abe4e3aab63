"""`[effects]` of a robot scenario through `uam.Scenario`: the noise by channel name is what
the controllers saw (the trace's `e_*` against the true error), a seed reproduces a run, and
a key a robot's effects do not take is an input error."""

from pathlib import Path

import numpy as np
import pytest

import uam

ROOT = Path(__file__).resolve().parents[2]
PATH = ROOT / "scenarios" / "effects-test.toml"  # never written: anchors the robot's path

SCENARIO = """
name = "effects"
robot = "../robots/quad-arm3.toml"
duration = 20.0
[initial]
xi = { z = 1.5 }
[reference]
base = { kind = "setpoint", position = [0.0, 0.0, 1.5] }
[effects]
seed = SEED
wind = [{ kind = "gust", sigma = [0.2, 0.2, 0.1], correlation_time = 1.0 }]
[effects.noise]
xi_std = { x = 0.01, shoulder_pitch = 0.004 }
xi_bias = { z = 0.02 }
[[controllers]]
name = "PD"
law = "pd"
actuation = "generalized"
[metrics]
windows = []
"""


def run(seed):
    sc = uam.Scenario.from_toml(SCENARIO.replace("SEED", str(seed)), path=PATH)
    assert isinstance(sc, uam.RobotScenario)
    (r,) = sc.run()
    assert r.status == "completed"
    return r.trace


def test_noise_by_channel_name_is_what_the_controllers_saw():
    t = run(4)
    seen = lambda ch: t["e_" + ch] - (t[ch] - t["ref_" + ch])  # noqa: E731
    n = t["t"].size
    assert n == 2001
    for ch, mean, std in [("x", 0.0, 0.01), ("shoulder_pitch", 0.0, 0.004), ("z", 0.02, 0.0)]:
        d = seen(ch)
        if std == 0.0:
            assert np.abs(d - mean).max() < 1e-12, ch
        else:
            assert abs(d.mean() - mean) < 5 * std / np.sqrt(n), ch
            assert abs(d.std(ddof=1) - std) < 5 * std / np.sqrt(2 * n), ch
    for ch in ["y", "psi", "turret_yaw", "elbow_pitch"]:
        assert np.abs(seen(ch)).max() < 1e-12, ch


def test_a_seed_reproduces_the_run_and_another_seed_does_not():
    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a["x"], b["x"]) and np.array_equal(a["e_x"], b["e_x"])
    assert np.abs(a["x"] - c["x"]).max() > 1e-5


def test_effects_a_robot_does_not_take_are_input_errors():
    bad = SCENARIO.replace("SEED", "1").replace("[effects.noise]", "mismatch = { link_mass = 1.1 }\n[effects.noise]")
    with pytest.raises(uam.InputError, match="nominal_robot"):
        uam.Scenario.from_toml(bad, path=PATH)
    bad = SCENARIO.replace("SEED", "1").replace("shoulder_pitch = 0.004", "knee = 0.004")
    with pytest.raises(uam.InputError, match="knee"):
        uam.Scenario.from_toml(bad, path=PATH)
