"""uam.Tuning on a tune file whose base is a robot scenario: the same library call as
`uam tune`, gains by the robot's channel names, a channel the robot lacks refused."""

from pathlib import Path

import pytest

import uam

REPO = Path(__file__).resolve().parents[2]
TUNING = REPO / "tuning" / "hextilt-arm5-hold-pd.toml"


def shortened(generations):
    text = TUNING.read_text()
    base = REPO / "scenarios" / "hextilt-arm5-hold.toml"
    text = text.replace('base = "../scenarios/hextilt-arm5-hold.toml"', f'base = "{base}"')
    return text.replace("generations = 8", f"generations = {generations}")


def test_the_robot_tuning_runs_from_python_and_does_not_get_worse(tmp_path):
    t = uam.Tuning.from_toml(shortened(1), path=str(tmp_path / "tune.toml"))
    assert t.cases == 1
    assert "kp[arm_shoulder,arm_elbow]" in t.free and "kp[x,y]" in t.free
    r = t.run(threads=2)
    start, best = r.scores
    assert best <= start
    assert "arm_wrist_pitch" in r.controllers_toml
    runs = r.comparison["scenarios"]
    assert [r["controller"] for r in runs] == ["PD", "PD tuned"]
    assert all(r["status"] == "completed" for r in runs)
    assert "arm_elbow" in runs[0]["metrics"]["windows"]["motion"]


def test_a_channel_the_robot_lacks_is_an_input_error_with_its_line(tmp_path):
    text = shortened(1).replace('"arm_shoulder", "arm_elbow"]', '"arm_shoulder", "elbow"]', 1)
    with pytest.raises(uam.InputError) as e:
        uam.Tuning.from_toml(text, path=str(tmp_path / "tune.toml"))
    assert "tune.toml:" in str(e.value) and "free[3].channel[1]" in str(e.value)
    assert "arm_wrist_pitch" in str(e.value)
