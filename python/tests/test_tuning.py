"""uam.Tuning: a small tuning run from Python, stopped by Ctrl-C and resumed, and the files
of the `uam tune` command."""

import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

import uam

REPO = Path(__file__).resolve().parents[2]

# A hover hold at 0.5 m for 3 s under the PD baseline.
HOVER = """name = "hover"
duration = 3.0

[reference]
kind = "setpoint"
position = [0.0, 0.0, 0.5]

[[controllers]]
name = "PD"
law = "pd"

[outputs]
trace = false
figures = false
html = false
"""

# The PD gains of z against the altitude error and the rotors' activity; 5 generations of 6.
TUNE = """name = "hover-pd"
base = "hover.toml"
controller = "PD"

[[free]]
gain = "kp"
channel = "z"
low = 0.5
high = 60.0

[[free]]
gain = "kd"
channel = "z"
low = 0.5
high = 20.0
scale = "linear"

[[objective]]
metric = "windows.full.z.iae"
weight = 1.0

[[objective]]
metric = ["chattering.u1.total_variation_per_s", "chattering.u2.total_variation_per_s"]
weight = 0.0001

[constraints]
rotor_tv = { max = 100.0 }

[budget]
generations = 5
population = 6
seed = 3
"""


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A folder with the scenario and the tune file, as the current folder."""
    (tmp_path / "hover.toml").write_text(HOVER)
    (tmp_path / "tune.toml").write_text(TUNE)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def same_history(a, b):
    assert list(a) == list(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_ctrl_c_stops_at_a_checkpoint_and_the_resumed_tuning_is_the_uninterrupted_one(folder):
    t = uam.Tuning.load("tune.toml")
    assert t.name == "hover-pd" and t.free == ["kp[z]", "kd[z]"] and t.stages == 1
    seen = []
    whole = t.run(threads=2, progress=lambda g: seen.append(g))
    assert [g["generation"] for g in seen] == [1, 2, 3, 4, 5]
    assert seen[-1]["evaluations"] == 30 and len(seen[-1]["scores"]) == 6
    h = whole.history
    np.testing.assert_array_equal(h["generation"], [1, 2, 3, 4, 5])
    # The best so far never rises, and is the minimum of the generations' best.
    assert np.all(np.diff(h["best"]) <= 0)
    assert h["best"][-1] == min(g["best"] for g in seen)
    start, best = whole.scores
    assert best < start, "the tuning improves on the starting gains"
    assert set(whole.best) == {"kp[z]", "kd[z]"}

    # A simulated Ctrl-C after generation 2: SIGINT to this process from the callback.
    ck = folder / "ck"
    stopped = []

    def interrupt(g):
        stopped.append(g["generation"])
        if g["generation"] == 2:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        t.run(threads=1, progress=interrupt, checkpoint=ck)
    assert stopped == [1, 2], "no generation ran after the interrupt"
    saved = (ck / "checkpoint.json").read_text()
    assert '"generation": 2' in saved

    # An exception of the callback stops it too, at the next generation's checkpoint.
    def fail(g):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        t.run(threads=2, progress=fail, checkpoint=ck)
    assert '"generation": 3' in (ck / "checkpoint.json").read_text()

    resumed_seen = []
    resumed = t.run(threads=2, progress=lambda g: resumed_seen.append(g), checkpoint=ck)
    assert [g["generation"] for g in resumed_seen] == [4, 5]
    assert resumed.best == whole.best
    assert resumed.best_toml == whole.best_toml
    assert resumed.scores == whole.scores
    same_history(resumed.history, whole.history)
    # A finished checkpoint gives the result again without a generation.
    again = t.run(progress=lambda g: pytest.fail("no generation is left"), checkpoint=ck)
    assert again.best == whole.best


def test_the_result_folder_is_the_commands(folder):
    t = uam.Tuning.from_toml(TUNE, path="tune.toml")
    r = t.run(threads=2)
    out = r.write(folder / "py")
    assert out == folder / "py" / "hover-pd"
    best = (out / "best.toml").read_text()
    assert best == r.best_toml
    assert best.endswith(r.controllers_toml)
    assert best.startswith("# `uam tune tune.toml`: PD tuned on 1 case(s) of hover.toml")
    for f in ["history.csv", "summary.md", "index.html", "checkpoint.json"]:
        assert (out / f).is_file(), f
    cmp = r.comparison
    assert cmp["held_out"] is False and cmp["campaign"] is None
    assert [s["controller"] for s in cmp["scenarios"]] == ["PD", "PD tuned"]
    rows = (out / "history.csv").read_text().splitlines()
    assert rows[0] == "stage,weight,generation,evaluations,best,median,step_size,generation_best"
    assert len(rows) == 1 + len(r.history["generation"])

    uam_bin = REPO / "target" / "release" / "uam"
    if not uam_bin.is_file():
        pytest.skip(
            f"{uam_bin} is not built (scripts/test builds it first with `cargo test "
            "--release --workspace`): the comparison with the command is skipped"
        )
    subprocess.run(
        [str(uam_bin), "tune", "tune.toml", "--out", "cli", "--threads", "1", "--quiet"],
        check=True,
        capture_output=True,
    )
    for f in ["best.toml", "history.csv", "checkpoint.json"]:
        assert (folder / "cli/hover-pd" / f).read_bytes() == (out / f).read_bytes(), f


def test_bad_tune_text_is_an_input_error_with_its_line(folder):
    with pytest.raises(uam.InputError) as e:
        uam.Tuning.from_toml(TUNE.replace("generations = 5", "generations = 0"), path="t.toml")
    assert "t.toml:" in str(e.value) and "budget.generations" in str(e.value)
    with pytest.raises(ValueError, match="threads"):
        uam.Tuning.from_toml(TUNE, path="tune.toml").run(threads=0)
