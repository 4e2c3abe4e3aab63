"""`uam.Campaign`: runs, summary and result folder, independent of the threads and of which
cases run together."""

import csv

import numpy as np
import pytest

import uam


def test_campaign_runs_summary_and_folder(repo, tmp_path, capsys):
    c = uam.Campaign.load(repo / "campaigns" / "smoke.toml")
    assert c.name == "smoke" and c.cases == 10 and c.controllers == ["NTSTW", "ANTSTW", "PD", "TSM"]
    one = c.run(threads=1, progress=False, cases=(0, 2))
    assert capsys.readouterr().err == ""
    two = c.run(threads=2, progress=True, cases=(0, 2))
    assert "8/8 runs" in capsys.readouterr().err
    runs = one.runs
    assert len(runs) == 8 and [r["controller"] for r in runs[:4]] == c.controllers
    for a, b in zip(runs, two.runs):
        assert a.keys() == b.keys()
        for k in a:
            assert a[k] == b[k] or (np.isnan(a[k]) and np.isnan(b[k])), k
    assert {"run", "status", "reason", "pos_rmse", "events[0].mass"} <= set(runs[0])
    assert all(r["status"] in ("completed", "diverged") for r in runs)
    # A case's runs do not depend on the other cases run with it.
    (last,) = [r for r in c.run(progress=False, cases=(1, 2)).runs if r["controller"] == "PD"]
    assert last == [r for r in runs if r["run"] == 1 and r["controller"] == "PD"][0]
    summary = one.summary
    assert [s["controller"] for s in summary] == c.controllers
    assert all(0 <= s["success_rate"] <= 1 and s["runs"] == 2 for s in summary)
    assert "pos_rmse_median" in summary[0] and "pos_rmse_p95" in summary[0]
    folder = one.write(tmp_path, figures=False)
    assert folder == tmp_path / "smoke"
    with open(folder / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8
    assert float(rows[0]["pos_rmse"]) == pytest.approx(runs[0]["pos_rmse"], rel=1e-12)
    with pytest.raises(ValueError, match="cases"):
        c.run(cases=(3, 2))


def test_bad_campaign_is_an_input_error(repo, tmp_path):
    text = (repo / "campaigns" / "smoke.toml").read_text().replace("runs = 10", "runs = 0")
    path = tmp_path / "bad.toml"
    path.write_text(text.replace('base = "robustness-base.toml"', f'base = "{repo / "campaigns" / "robustness-base.toml"}"'))
    line = 1 + text.splitlines().index("runs = 0")
    with pytest.raises(uam.InputError, match=rf"bad.toml:{line}:\d+: field `runs`"):
        uam.Campaign.load(path)


def _interrupt_after(seconds):
    """Ctrl-C in the main thread after `seconds` (as a terminal would send it)."""
    import _thread
    import threading

    t = threading.Timer(seconds, _thread.interrupt_main)
    t.start()
    return t


def test_ctrl_c_stops_a_campaign_and_its_journal_resumes_from_python_and_the_cli(repo, tmp_path):
    import subprocess
    import time

    c = uam.Campaign.load(repo / "campaigns" / "smoke.toml")
    total = c.cases * len(c.controllers)
    journal = tmp_path / "out" / "smoke" / "journal.jsonl"
    timer = _interrupt_after(0.4)
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        c.run(threads=1, progress=False, journal=tmp_path / "out")
    stopped = time.perf_counter() - t0
    timer.join()
    # Stopped midway, the finished runs journaled (a header, then one line per run).
    lines = journal.read_text().splitlines()
    kept = len(lines) - 1
    assert 0 < kept < total, (kept, stopped)
    # The interpreter goes on; the same call continues from the journal.
    resumed = c.run(threads=2, progress=False, journal=tmp_path / "out")
    whole = c.run(threads=2, progress=False)
    assert len(resumed.runs) == total
    for a, b in zip(resumed.runs, whole.runs):
        assert a.keys() == b.keys()
        for k in a:
            assert a[k] == b[k] or (np.isnan(a[k]) and np.isnan(b[k])), k
    # Writing the result folder ends the journal; the folder is the uninterrupted run's.
    resumed.write(tmp_path / "out", figures=False)
    assert not journal.exists()
    whole.write(tmp_path / "whole", figures=False)
    for f in ("runs.csv", "envelope.csv", "campaign.json", "summary.md"):
        assert (tmp_path / "out" / "smoke" / f).read_bytes() == (tmp_path / "whole" / "smoke" / f).read_bytes(), f
    # A journal left by Python is continued by `uam campaign --resume`.
    binary = repo / "target" / "release" / "uam"
    if not binary.exists():
        pytest.skip("no target/release/uam (scripts/test builds it first)")
    timer = _interrupt_after(0.4)
    with pytest.raises(KeyboardInterrupt):
        c.run(threads=1, progress=False, journal=tmp_path / "cli")
    timer.join()
    assert (tmp_path / "cli" / "smoke" / "journal.jsonl").exists()
    done = subprocess.run(
        [binary, "campaign", repo / "campaigns" / "smoke.toml", "--out", tmp_path / "cli", "--resume", "--quiet", "--no-figures"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "resuming from" in done.stderr, done.stderr
    for f in ("runs.csv", "envelope.csv", "campaign.json", "summary.md"):
        assert (tmp_path / "cli" / "smoke" / f).read_bytes() == (tmp_path / "whole" / "smoke" / f).read_bytes(), f


def test_a_journal_of_another_campaign_is_refused(repo, tmp_path):
    c = uam.Campaign.load(repo / "campaigns" / "smoke.toml")
    c.run(progress=False, cases=(0, 1), journal=tmp_path)
    # The journal of cases 0..1 is not one of cases 0..2.
    with pytest.raises(ValueError, match="journal"):
        c.run(progress=False, cases=(0, 2), journal=tmp_path)


def test_ctrl_c_while_the_last_runs_end_is_raised_all_the_same(repo, tmp_path):
    c = uam.Campaign.load(repo / "campaigns" / "smoke.toml")
    # One case: the four controllers' runs fly together, so a signal during them comes while
    # the last runs are in flight.
    timer = _interrupt_after(0.03)
    with pytest.raises(KeyboardInterrupt):
        c.run(threads=1, progress=False, cases=(0, 1), journal=tmp_path)
    timer.join()
    # The runs are kept: the next call finds them all done.
    r = c.run(threads=1, progress=False, cases=(0, 1), journal=tmp_path)
    assert len(r.runs) == 4
