"""`uam.Scenario` from Python: the same numbers as `uam run`, controllers written in Python in
the same loop (a PD reproducing the Rust PD's trace), and how failures come out."""

import json
import shutil
import subprocess

import numpy as np
import pytest

import uam

# The default gains of the Rust PD baseline (`uam_control::config::DEFAULT_PD_KP`, `_KD`).
KP = np.array([2.25, 2.25, 2.25, 64.0, 64.0, 16.0, 16.0, 16.0])
KD = np.array([3.0, 3.0, 3.0, 16.0, 16.0, 8.0, 8.0, 8.0])

HOVER = """
name = "hover"
duration = {duration}
[reference]
kind = "setpoint"
position = [0.0, 0.0, 0.0]
[[controllers]]
name = "PD"
law = "pd"
[metrics]
windows = []
"""


def hover(duration=2.0):
    return uam.Scenario.from_toml(HOVER.format(duration=duration))


class PD:
    """The Rust PD baseline in the `generalized` actuation mode, in numpy:
    `v = xi_d_ddot - K_p e - K_d e_dot` with roll and pitch referenced to zero, and
    `U = C xi_dot + G + B v` with the nominal model."""

    def __init__(self, model):
        self.model = model
        self.resets = 0

    def reset(self):
        self.resets += 1

    def update(self, t, xi, xi_dot, reference):
        xd, vd, ad = reference.xi_d.copy(), reference.xi_d_dot.copy(), reference.xi_d_ddot.copy()
        xd[3:5] = vd[3:5] = ad[3:5] = 0.0
        v = ad - KP * (xi - xd) - KD * (xi_dot - vd)
        b, c, g = self.model.terms(xi, xi_dot)
        return c + g + b @ v


PD_PAPER = """
name = "pd-paper-payload"
description = "[P]'s trajectory and payload (scenarios/paper-payload.toml) with the PD baseline."
duration = 60.0
[timing]
control_period = 0.01
integrator = { kind = "rk4", step = 0.001 }
[reference]
kind = "paper"
[[events]]
kind = "payload"
time = 50.0
mass = 0.025
[[controllers]]
name = "PD"
law = "pd"
actuation = "generalized"
"""


def test_python_pd_reproduces_the_rust_pd(repo):
    """The same law in Python, returning `U` (8 values), gives the Rust PD's trace to 1e-9
    over the 60 s paper scenario with its payload."""
    sc = uam.Scenario.from_toml(PD_PAPER)
    pd = PD(uam.Model(sc.nominal_params))
    rust, mine = sc.run(controllers={"Python PD": pd})
    assert (rust.name, mine.name) == ("PD", "Python PD")
    assert rust.status == mine.status == "completed" and pd.resets == 1
    a, b = rust.trace, mine.trace
    assert len(a["t"]) == len(b["t"]) == 6001
    state = ["x", "y", "z", "phi", "theta", "psi", "eta1", "eta2"]
    columns = state + ["v" + c for c in "xyz"] + ["d" + c for c in state[3:]]
    columns += ["U_" + c for c in state] + ["payload_mass"]
    for c in columns:
        np.testing.assert_allclose(b[c], a[c], rtol=0, atol=1e-9, err_msg=c)
    # Not trivially equal: the vehicle flies the paper's trajectory and meets the payload.
    assert a["z"].max() > 3.5 and a["payload_mass"][-1] == 0.025
    m_rust, m_mine = rust.metrics, mine.metrics
    assert m_mine["windows"]["full"]["position"]["rmse"] == pytest.approx(
        m_rust["windows"]["full"]["position"]["rmse"], rel=1e-9
    )


def uam_binary(repo):
    subprocess.run(
        ["cargo", "build", "--release", "--locked", "-p", "uam-cli"],
        cwd=repo,
        check=True,
        capture_output=True,
    )
    return repo / "target" / "release" / "uam"


@pytest.mark.skipif(shutil.which("cargo") is None, reason="needs cargo to build the uam command")
def test_metrics_equal_those_of_uam_run(repo, tmp_path):
    results = uam.Scenario.load(repo / "scenarios" / "paper-free.toml").run()
    assert [r.name for r in results] == ["NTSTW", "ANTSTW"]
    subprocess.run(
        [uam_binary(repo), "run", repo / "scenarios" / "paper-free.toml", "--out", tmp_path],
        check=True,
        capture_output=True,
    )
    for r, folder in zip(results, ["ntstw", "antstw"]):
        written = json.loads((tmp_path / "paper-free" / folder / "metrics.json").read_text())
        assert written["controller"] == r.name
        assert r.metrics == written["metrics"]
        assert r.status == "completed" and r.reason is None and r.diverged_at is None


def test_threads_do_not_change_results(repo):
    sc = uam.Scenario.load(repo / "scenarios" / "paper-printed.toml")
    one = sc.run(threads=1)
    two = sc.run(threads=2)
    for a, b in zip(one, two):
        assert a.metrics == b.metrics
        np.testing.assert_array_equal(a.trace["x"], b.trace["x"])
    # The printed gains diverge, as the scenario expects; the swapped ones complete.
    assert [r.status for r in one] == ["completed", "completed", "diverged", "diverged"]
    assert all(r.as_expected for r in one)
    assert "position error" in one[2].reason and 15 < one[2].diverged_at < 20
    with pytest.raises(ValueError, match="threads"):
        sc.run(threads=0)


def test_actuator_commands_are_applied_and_held_to_the_limits():
    p = uam.Params.default()
    hover_thrust = p.total_mass * p.gravity / 4

    class Hover:
        def update(self, t, xi, xi_dot, reference):
            return np.array([hover_thrust] * 4 + [0.0, 0.0])

    class Max:
        def update(self, t, xi, xi_dot, reference):
            return [20.0, 20.0, 20.0, 20.0, 5.0 if t < 0.1 else 0.0, -5.0 if t < 0.1 else 0.0]

    class Up:
        def update(self, t, xi, xi_dot, reference):
            return [20.0, 20.0, 20.0, 20.0, 0.0, 0.0]

    (h,) = hover().run(controllers={"hover": Hover()}, builtin=False)
    assert h.status == "completed"
    assert np.abs(np.column_stack([h.trace[c] for c in ("x", "y", "z")])).max() < 1e-12
    np.testing.assert_allclose(h.trace["U_z"], 4 * hover_thrust, rtol=1e-15)
    assert h.trace["saturated"].max() == 0.0
    (m,) = hover(0.5).run(controllers={"max": Max()}, builtin=False)
    np.testing.assert_array_equal(m.trace["u1"], 10.0)
    np.testing.assert_array_equal(m.trace["tau1"][:10], 1.0)
    np.testing.assert_array_equal(m.trace["tau2"][:10], -1.0)
    assert m.trace["saturated"].min() == 1.0
    # 40 N of thrust against 20.6 N of weight: straight up at 9.24 m/s^2.
    (u,) = hover(0.5).run(controllers={"up": Up()}, builtin=False)
    accel = 4 * 10.0 / p.total_mass - p.gravity
    assert u.trace["z"][-1] == pytest.approx(0.5 * accel * 0.5**2, rel=1e-9)


class Boom(Exception):
    pass


def test_an_exception_in_update_comes_out_of_run():
    class Faulty:
        def update(self, t, xi, xi_dot, reference):
            if t >= 0.5:
                raise Boom("sensor lost")
            return np.zeros(8)

    with pytest.raises(Boom) as e:
        hover().run(controllers={"faulty": Faulty()})
    assert "sensor lost" in str(e.value)
    assert "t = 0.5 s" in str(e.value) and "'faulty'" in str(e.value)
    # The traceback reaches into update().
    assert any(entry.name == "update" for entry in e.traceback)


def test_a_wrong_result_is_a_value_error():
    class Seven:
        def update(self, t, xi, xi_dot, reference):
            return np.zeros(7)

    class Matrix:
        def update(self, t, xi, xi_dot, reference):
            return np.zeros((2, 4))

    class Text:
        def update(self, t, xi, xi_dot, reference):
            return "thrust"

    with pytest.raises(ValueError, match="returned 7 values; it must return 6"):
        hover().run(controllers={"seven": Seven()})
    with pytest.raises(ValueError, match=r"returned \(2, 4\)"):
        hover().run(controllers={"matrix": Matrix()})
    with pytest.raises(ValueError, match="returned str"):
        hover().run(controllers={"text": Text()})
    with pytest.raises(TypeError, match="no method update"):
        hover().run(controllers={"none": object()})
    with pytest.raises(ValueError, match="same result folder"):
        hover().run(controllers={"pd": PD(uam.Model())})


def test_a_nan_command_ends_the_run_as_diverged():
    class Nan:
        def update(self, t, xi, xi_dot, reference):
            u = np.zeros(6)
            if t >= 0.3:
                u[2] = np.nan
            return u

    rust, nan = hover().run(controllers={"nan": Nan()})
    assert rust.status == "completed"
    assert nan.status == "diverged"
    assert nan.diverged_at == pytest.approx(0.3)
    assert "non-finite command" in nan.reason and "entry 2 is NaN" in nan.reason
    # The trace so far is kept, up to the bad command.
    assert nan.trace["t"][-1] == pytest.approx(0.3) and len(nan.trace["t"]) == 31


def test_bad_toml_raises_input_error_naming_the_line(repo, tmp_path):
    bad = HOVER.format(duration=-1.0)
    with pytest.raises(uam.InputError) as e:
        uam.Scenario.from_toml(bad)
    assert isinstance(e.value, ValueError)
    assert "<scenario>:3:12: field `duration`: value -1 must be a finite number > 0" in str(e.value)
    assert e.value.problems[0]["line"] == 3
    path = tmp_path / "bad.toml"
    path.write_text(HOVER.format(duration=2.0).replace('law = "pd"', 'law = "lqr"'))
    with pytest.raises(uam.InputError, match=rf"{path}:9:7: field `controllers\[0\].law`"):
        uam.Scenario.load(path)
    with pytest.raises(uam.InputError, match="file does not exist"):
        uam.Scenario.load(tmp_path / "missing.toml")


def test_trace_and_result_folder(tmp_path):
    (r,) = hover(1.0).run()
    trace = r.trace
    assert list(trace)[:3] == ["t", "x", "y"] and "U_eta2" in trace and "payload_mass" in trace
    assert all(v.shape == (101,) for v in trace.values())
    folder = r.write(tmp_path)
    assert folder == tmp_path / "hover"
    for f in ["index.html", "summary.md", "pd/trace.csv", "pd/metrics.json", "figures/tracking.png"]:
        assert (folder / f).is_file(), f
    header = (folder / "pd" / "trace.csv").read_text().splitlines()[0].split(",")
    assert header == list(trace)
    csv = np.loadtxt(folder / "pd" / "trace.csv", delimiter=",", skiprows=1)
    for i, name in enumerate(header):
        np.testing.assert_array_equal(csv[:, i], trace[name], err_msg=name)
    written = json.loads((folder / "pd" / "metrics.json").read_text())
    assert written["metrics"] == r.metrics


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    (r,) = hover(0.5).run()
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == list(r.trace) and len(df) == 51


def test_ctrl_c_during_the_shipped_laws_raises_keyboard_interrupt_and_python_goes_on():
    import _thread
    import threading

    text = """
name = "long"
duration = 300.0
[reference]
kind = "paper"
[[controllers]]
name = "NTSTW"
law = "ntstw"
[[controllers]]
name = "ANTSTW"
law = "antstw"
[[controllers]]
name = "PD"
law = "pd"
"""
    sc = uam.Scenario.from_toml(text)
    # Each 300 s flight takes a few tenths of a second: the signal lands during the first.
    timer = threading.Timer(0.05, _thread.interrupt_main)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sc.run(threads=1)
    timer.join()
    # The interpreter goes on, and the scenario still runs.
    (r,) = uam.Scenario.from_toml(text.replace("300.0", "1.0").split("[[controllers]]\nname = \"ANTSTW\"")[0]).run()
    assert r.status == "completed"


def test_ctrl_c_in_a_python_controller_stops_the_other_controllers_too():
    import _thread
    import threading

    sc = uam.Scenario.from_toml(PD_PAPER)
    first, second = PD(uam.Model(sc.nominal_params)), PD(uam.Model(sc.nominal_params))
    calls = {"second": 0}
    plain_update = second.update

    def counted(*args):
        calls["second"] += 1
        return plain_update(*args)

    second.update = counted
    # A 60 s flight of a numpy controller takes about 0.1 s: the signal lands in the first.
    timer = threading.Timer(0.03, _thread.interrupt_main)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sc.run(controllers={"first": first, "second": second}, builtin=True)
    timer.join()
    assert calls["second"] == 0
