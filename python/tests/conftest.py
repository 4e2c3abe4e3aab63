"""Shared fixtures of the tests of the Python package `uam`."""

import signal
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]

# The tests of Ctrl-C send SIGINT to this process and expect KeyboardInterrupt. A shell
# that starts a command in the background without job control (`command &` in a script)
# starts it with SIGINT ignored, and Python then leaves it ignored: those tests would see
# nothing. Python's own handler is installed whatever the start.
signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def repo() -> Path:
    """The root of the source tree (scenarios/, params/, campaigns/)."""
    return REPO


def random_states(n: int, seed: int = 0):
    """`n` random states `(xi, xi_dot)` away from the Euler singularity."""
    rng = np.random.default_rng(seed)
    xi = rng.uniform(-1.0, 1.0, (n, 8))
    xi[:, 3:5] *= 1.2  # roll, pitch up to 1.2 rad
    xi[:, 5] *= 3.0  # yaw
    xi[:, 6:] *= 3.0  # joints
    xi_dot = rng.uniform(-2.0, 2.0, (n, 8))
    return xi, xi_dot
