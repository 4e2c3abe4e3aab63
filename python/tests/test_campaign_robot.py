"""`uam.Campaign` on robot files: the robot's own metric names (per joint by name), the same
runs and summary as `uam campaign` on the same file, bad input located in the file."""

import csv
import json
import math
import re
import subprocess

import numpy as np
import pytest

import uam

BINARY = "target/release/uam"


def _few_cases(repo, tmp_path, name, runs):
    """`campaigns/<name>.toml` with `runs` cases, its `base` and `robot` by absolute path."""
    text = (repo / "campaigns" / f"{name}.toml").read_text()
    text = re.sub(r"(?m)^runs = \d+", f"runs = {runs}", text)
    for key in ("base", "robot"):
        text = re.sub(
            rf'(?m)^{key} = "([^"]+)"',
            lambda m: f'{key} = "{(repo / "campaigns" / m.group(1)).resolve()}"',
            text,
        )
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _same(a, b):
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


@pytest.mark.parametrize(
    "name, robot",
    [
        ("hextilt-vs-parallel-hextilt", "hextilt-arm5"),
        ("hextilt-vs-parallel-parallel", "hex-arm5-parallel"),
        ("quad-arm3-robustness", "quad-arm3"),
    ],
)
def test_robot_campaign_names_its_metrics_by_the_robots_joints_and_matches_the_cli(repo, tmp_path, name, robot):
    path = _few_cases(repo, tmp_path, name, 3)
    c = uam.Campaign.load(path)
    joints = uam.Robot.load(repo / "robots" / f"{robot}.toml").joint_names
    assert c.channels == ["x", "y", "z", "phi", "theta", "psi", *joints]
    # The robot's metrics: per window, then per channel by name; none of [P]'s arm metrics.
    for j in joints:
        assert f"{j}_rmse" in c.metrics and f"{j}_max" in c.metrics
        assert c.units[f"{j}_rmse"] == "rad"
    assert {"pos_rmse", "pos_max", "tilt_max", "time_at_limit", "x_rmse", "pos_rmse_payload"} <= set(c.metrics)
    assert "joint_rmse" not in c.metrics and "hf_share" not in c.metrics
    assert c.units["pos_rmse"] == "m" and c.units["rotor_tv"] == "N/s"

    r = c.run(threads=2, progress=False)
    assert r.metrics == c.metrics
    runs = r.runs
    assert len(runs) == 3 * len(c.controllers)
    assert all(set(c.metrics) <= set(run) for run in runs)
    assert all(run["status"] in ("completed", "diverged") for run in runs)
    # The joints' errors are the runs' own: finite, and not all alike.
    elbow = [run[f"{joints[-1]}_rmse"] for run in runs if run["status"] == "completed"]
    assert elbow and all(np.isfinite(elbow)) and len(set(elbow)) > 1

    # Columns as numpy arrays, in the order of the runs.
    arrays = r.arrays
    assert arrays["run"].dtype == np.int64 and list(arrays["run"]) == [run["run"] for run in runs]
    assert arrays["controller"] == [run["controller"] for run in runs]
    for m in c.metrics:
        assert arrays[m].dtype == np.float64 and arrays[m].shape == (len(runs),)
        assert all(_same(float(a), run[m]) for a, run in zip(arrays[m], runs)), m

    # The summary: the success rate and every metric's median and 95th percentile.
    summary = r.summary
    assert [s["controller"] for s in summary] == c.controllers
    for s in summary:
        for j in joints:
            assert f"{j}_rmse_median" in s and f"{j}_max_p95" in s

    # The same numbers as `uam campaign` on the same file: its summary.json and runs.csv.
    binary = repo / BINARY
    if not binary.exists():
        pytest.skip("no target/release/uam (scripts/test builds it first)")
    done = subprocess.run(
        [binary, "campaign", path, "--out", tmp_path / "cli", "--quiet", "--no-figures", "--threads", "1"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    cli = json.loads((tmp_path / "cli" / name / "summary.json").read_text())["controllers"]
    assert len(cli) == len(summary)
    for s, js in zip(summary, cli):
        assert s["controller"] == js["controller"]
        assert (s["runs"], s["completed"], s["success_rate"]) == (js["runs"], js["completed"], js["success_rate"])
        assert set(js["metrics"]) == set(c.metrics)
        for m, st in js["metrics"].items():
            for q in ("median", "p95"):
                want = float("nan") if st[q] is None else st[q]
                assert _same(s[f"{m}_{q}"], want), (s["controller"], m, q, s[f"{m}_{q}"], want)
    with open(tmp_path / "cli" / name / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(runs)
    for row, run in zip(rows, runs):
        for m in c.metrics:
            assert _same(float(row[m]), run[m]), m
    # The folder Python writes is the command's, byte for byte.
    r.write(tmp_path / "py", figures=False)
    for f in ("runs.csv", "envelope.csv", "campaign.json", "summary.md", "summary.json"):
        assert (tmp_path / "py" / name / f).read_bytes() == (tmp_path / "cli" / name / f).read_bytes(), f


def test_paper_campaign_keeps_its_metric_names(repo):
    c = uam.Campaign.load(repo / "campaigns" / "smoke.toml")
    assert c.channels is None
    assert c.metrics == [
        "pos_rmse",
        "pos_max_steady",
        "pos_rmse_payload",
        "pos_max_payload",
        "joint_rmse",
        "joint_rmse_payload",
        "rotor_tv",
        "hf_share",
        "effort_rotors",
        "time_at_limit",
    ]
    r = c.run(threads=2, progress=False, cases=(0, 1))
    assert r.metrics == c.metrics and list(r.arrays) == ["run", "controller", "status", *c.metrics]


def test_a_robot_campaign_varying_a_missing_link_is_an_input_error(repo, tmp_path):
    path = _few_cases(repo, tmp_path, "quad-arm3-robustness", 2)
    text = path.read_text().replace('"robot.links.forearm.mass"', '"robot.links.wing.mass"')
    path.write_text(text)
    line = 1 + next(i for i, l in enumerate(text.splitlines()) if "robot.links.wing.mass" in l)
    with pytest.raises(uam.InputError, match=rf"quad-arm3-robustness.toml:{line}:\d+: .*wing") as e:
        uam.Campaign.load(path)
    # The message lists the robot's links.
    assert "forearm" in str(e.value)


def test_a_robot_campaign_with_a_bad_distribution_is_an_input_error(repo, tmp_path):
    path = _few_cases(repo, tmp_path, "hextilt-vs-parallel-hextilt", 2)
    text = path.read_text().replace("low = 0.064, high = 0.096", "low = 0.096, high = 0.064")
    path.write_text(text)
    line = 1 + next(i for i, l in enumerate(text.splitlines()) if "low = 0.096, high = 0.064" in l)
    with pytest.raises(uam.InputError, match=rf"hextilt-vs-parallel-hextilt.toml:{line}:\d+"):
        uam.Campaign.load(path)


def test_convergence_statistics_of_a_robot_campaign_are_its_summary_at_the_reference(repo, tmp_path):
    # Two cases of the hextilt's campaign (20 s runs, three controllers) at the rule's settings.
    path = _few_cases(repo, tmp_path, "hextilt-vs-parallel-hextilt", 2)
    study = uam.convergence([path], cases=2, threads=2, statistics=True)
    stats = study.statistics
    assert {r["setting"] for r in stats} >= {"RK4 1 ms", "RK4 0.5 ms", "RK4 2 ms", "DP45 tol 1e-8"}
    at_reference = {r["statistic"]: r["value"] for r in stats if r["kind"] == "reference"}
    summary = uam.Campaign.load(path).run(threads=2, progress=False).summary
    compared = 0
    for s in summary:
        assert at_reference[f"{s['controller']} success"] == s["success_rate"]
        for key, v in s.items():
            for q in ("median", "p95"):
                if key.endswith(f"_{q}"):
                    name = f"{s['controller']} {key[: -len(q) - 1]} {q}"
                    assert _same(at_reference[name], v), name
                    compared += 1
    assert compared == len(at_reference) - len(summary)
    assert any(r["statistic"] == "PD arm_wrist_pitch_max p95" for r in stats)
    assert {v["setting"] for v in study.verdicts} == {"RK4 2 ms", "RK4 2.5 ms", "RK4 5 ms", "DP45 tol 1e-6", "DP45 tol 1e-8"}


def test_robot_campaign_pages_show_the_worst_cases_as_the_command_does(repo, tmp_path):
    """`write()` with figures: each controller's worst case on the robot (`worst/*.json`,
    format uam-view-2, in the page), the very files `uam campaign` writes."""
    name = "quad-arm3-robustness"
    path = _few_cases(repo, tmp_path, name, 2)
    r = uam.Campaign.load(path).run(threads=2, progress=False)
    folder = r.write(tmp_path / "py")
    worst = {f.name: json.loads(f.read_text()) for f in sorted((folder / "worst").iterdir())}
    assert sorted(worst) == ["ntstw.json", "pd.json"]
    for w in worst.values():
        assert w["format"] == "uam-view-2" and w["robot"]["name"] == "quad-arm3"
        # The worst case of runs.csv: the largest pos_rmse of the controller's cases.
        mine = [run for run in r.runs if run["controller"] == w["controller"]]
        assert w["case"] == max(mine, key=lambda run: run["pos_rmse"])["run"]
    page = (folder / "index.html").read_text()
    assert "Worst cases in 3-D" in page and '"format":"uam-view-2"' in page
    binary = repo / BINARY
    if not binary.exists():
        pytest.skip("no target/release/uam (scripts/test builds it first)")
    done = subprocess.run(
        [binary, "campaign", path, "--out", tmp_path / "cli", "--quiet"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    for f in ("worst/ntstw.json", "worst/pd.json", "index.html", "runs.csv"):
        assert (folder / f).read_bytes() == (tmp_path / "cli" / name / f).read_bytes(), f
