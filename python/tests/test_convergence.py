"""`uam.convergence`: the rows, the conclusion and the campaign statistics of `uam
convergence` on a small study (a 2 s scenario and a few cases of a short campaign), compared
with the command's files."""

import csv
import math
import subprocess

import pytest

import uam

SCENARIO = """
name = "short"
duration = 2.0
[reference]
kind = "paper"
[metrics]
windows = [{ name = "late", start = 1.0, end = 2.0 }]
[[controllers]]
name = "NTSTW"
law = "ntstw"
[[controllers]]
name = "PD"
law = "pd"
"""

BASE = """
name = "short-base"
duration = 2.0
[reference]
kind = "paper"
[[events]]
kind = "payload"
time = 1.0
mass = 0.025
[effects]
seed = 1
wind = [{ kind = "gust", sigma = [0.3, 0.3, 0.15], correlation_time = 1.0 }]
[effects.noise]
xi_std = [0.005, 0.005, 0.005, 0.00175, 0.00175, 0.00175, 0.00175, 0.00175]
[metrics]
windows = []
[[controllers]]
name = "NTSTW"
law = "ntstw"
"""

CAMPAIGN = """
name = "few"
base = "base.toml"
runs = 5
seed = 3
steady_from = 0.5
payload_window = 0.5
[[vary]]
target = "events[0].mass"
dist = { kind = "uniform", low = 0.0, high = 0.05 }
"""


def _files(d):
    (d / "short.toml").write_text(SCENARIO)
    (d / "base.toml").write_text(BASE)
    (d / "few.toml").write_text(CAMPAIGN)
    return [d / "short.toml", d / "few.toml"]


def _same(text, value):
    """A field of convergence.csv against the value of a row."""
    if isinstance(value, bool):
        return text == str(value).lower()
    if value is None:
        return text == "none"
    if isinstance(value, str):
        return text == value
    if math.isnan(value):
        return text == "NaN"
    return float(text) == value


def test_rows_are_the_commands_convergence_csv(repo, tmp_path):
    files = _files(tmp_path)
    result = uam.convergence(files, cases=2, threads=2)
    rows = result.rows
    # 13 settings at a 10 ms control period, 2 runs of the scenario, 2 of the campaign.
    assert {r["integrator"] for r in rows} >= {"RK4 1 ms", "RK4 0.5 ms", "DP45 tol 1e-8"}
    assert {r["source"] for r in rows} == {"short", "few (cases 0-1)"}
    reference = [r for r in rows if r["integrator"] == "RK4 1 ms"]
    assert reference and all(r["within"] and r["abs_diff"] == 0.0 for r in reference)
    conclusion = result.conclusion
    assert conclusion["reference"] == "RK4 1 ms"
    assert conclusion["text"].startswith("Within 0.1 % (relative")
    ratios = [c["ratio"] for c in conclusion["cheaper"]]
    assert ratios == sorted(ratios) and all(r < 1.0 for r in ratios)
    assert result.markdown.startswith("# Convergence of the integrator settings")

    binary = repo / "target" / "release" / "uam"
    if not binary.exists():
        pytest.skip("no target/release/uam (scripts/test builds it first)")
    done = subprocess.run(
        [binary, "convergence", *files, "--cases", "2", "--out", tmp_path / "conv"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    # (The terminal's lines are wrapped at 100 columns.)
    assert " ".join(conclusion["text"].split()) in " ".join(done.stdout.split())
    with open(tmp_path / "conv" / "convergence.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(rows)
    for line, row in zip(table, rows):
        assert list(line) == list(row)
        for key, text in line.items():
            if key == "seconds":  # wall time
                assert row[key] >= 0.0
            else:
                assert _same(text, row[key]), (key, text, row)
    # The study's text is the command's, but for the wall times in its tables.
    md = (tmp_path / "conv" / "convergence.md").read_text()
    assert md.splitlines()[:3] == result.markdown.splitlines()[:3]
    # The conclusion, then the campaign's statistics section.
    head, stats_section = md.split("\n## few (cases 0-1): statistics\n")
    assert head.endswith(conclusion["text"] + "\n")
    assert "Passes: " in stats_section


def test_statistics_are_the_commands_statistics_csv(repo, tmp_path):
    files = _files(tmp_path)
    result = uam.convergence(files[1:], cases=3, threads=2, statistics=True)
    stats = result.statistics
    # The campaign's rule: the reference, its two checks and five candidates at a 10 ms
    # control period, per statistic (NTSTW's success, and a median and a p95 per metric).
    settings = {r["setting"] for r in stats}
    assert {"RK4 1 ms", "RK4 0.5 ms", "RK4 2 ms", "RK4 5 ms", "DP45 tol 1e-6"} <= settings
    assert len(settings) == 8
    kinds = {r["setting"]: r["kind"] for r in stats}
    assert kinds["RK4 1 ms"] == "reference" and kinds["RK4 0.5 ms"] == "check"
    assert kinds["RK4 2.5 ms"] == "candidate"
    success = [r for r in stats if r["statistic"] == "NTSTW success"]
    assert len(success) == 8 and all(r["value"] == 1.0 for r in success)
    assert all((r["within"] is None) == (r["kind"] != "candidate") for r in stats)
    assert any(r["statistic"] == "NTSTW pos_rmse p95" for r in stats)
    # A candidate within the move allowed on every statistic is reported so.
    for r in stats:
        if r["kind"] == "candidate" and not math.isnan(r["value"]):
            reference = next(
                x["value"]
                for x in stats
                if x["statistic"] == r["statistic"] and x["kind"] == "reference"
            )
            assert r["within"] == (abs(r["value"] - reference) <= r["allowed"]), r
    verdicts = result.verdicts
    assert [v["setting"] for v in verdicts] == [
        "RK4 2 ms",
        "RK4 2.5 ms",
        "RK4 5 ms",
        "DP45 tol 1e-6",
        "DP45 tol 1e-8",
    ]
    for v in verdicts:
        outside = [
            r for r in stats if r["setting"] == v["setting"] and r["within"] is False
        ]
        assert v["statistics_outside"] == len(outside)
        limit = 2 * v["checks_beyond"]
        assert v["passes"] == (not outside and v["runs_beyond"] <= limit)

    binary = repo / "target" / "release" / "uam"
    if not binary.exists():
        pytest.skip("no target/release/uam (scripts/test builds it first)")
    done = subprocess.run(
        [binary, "convergence", files[1], "--cases", "3", "--statistics", "--out", tmp_path / "conv"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "conv" / "statistics.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(stats)
    for line, row in zip(table, stats):
        assert list(line) == list(row)
        for key, text in line.items():
            if key == "within" and row[key] is None:
                assert text == ""
            else:
                assert _same(text, row[key]), (key, text, row)


def test_to_pandas_has_the_rows(tmp_path):
    pd = pytest.importorskip("pandas")
    files = _files(tmp_path)
    result = uam.convergence(files[:1], cases=1, threads=1)
    frame = result.to_pandas()
    assert isinstance(frame, pd.DataFrame)
    assert len(frame) == len(result.rows)
    assert list(frame.columns)[:3] == ["source", "integrator", "run"]
    frame = uam.convergence(files[1:], cases=1, threads=1, statistics=True).to_pandas(
        "statistics"
    )
    assert list(frame.columns) == [
        "source", "statistic", "setting", "kind", "value", "allowed", "within"
    ]
    with pytest.raises(ValueError, match="table"):
        result.to_pandas("nothing")


def test_bad_files_raise_input_error(tmp_path):
    (tmp_path / "bad.toml").write_text('name = "x"\nduration = -1.0\n')
    with pytest.raises(uam.InputError, match="bad.toml"):
        uam.convergence([tmp_path / "bad.toml"])
    with pytest.raises(ValueError, match="cases"):
        uam.convergence([tmp_path / "bad.toml"], cases=0)


def test_ctrl_c_stops_a_study(tmp_path):
    import _thread
    import threading
    import time

    # 26 runs of 300 s of flight on one thread: about 5 s of CPU time, far more than the
    # 0.3 s before the signal.
    (tmp_path / "long.toml").write_text(SCENARIO.replace("duration = 2.0", "duration = 300.0"))
    timer = threading.Timer(0.3, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        uam.convergence([tmp_path / "long.toml"], threads=1)
    timer.join()
    # Stopped once the run in flight ended (a run of 300 s is about 0.2 s), not at the end of
    # the study.
    assert time.monotonic() - start < 2.5
