#!/usr/bin/env python3
"""uam against MuJoCo's C stepping of the same model: cross-check, then throughput.

Builds an MJCF of the aerial manipulator from a parameter file of the project
(`params/default.toml` by default; docs/model.md, "Bodies" and "Inputs"), replays the
recorded inputs of closed-loop flights of [P]'s free-flight scenario open loop in MuJoCo
(`mujoco.rollout`, RK4 at 1 ms) and in `uam replay` (RK4 at 1 ms), compares the states,
and then times both on the same cores in the same run, alternating. See
bench/mujoco/README.md for what is compared with what.

Usage (from the repository's root, after `cargo build --release -p uam-cli`):

    bench/mujoco/run [--quick] [--flights N] [--reps R] [--threads 2] [--out DIR]

(`bench/mujoco/run` makes the virtual environment `target/mujoco-venv` from
`bench/mujoco/requirements.txt` and runs this script in it.)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path

try:
    import mujoco
    import numpy as np
    from mujoco import rollout
except ImportError as e:  # pragma: no cover - environment problem, not user input
    sys.exit(
        f"error: {e}. Install the pinned packages: "
        "python3 -m venv target/mujoco-venv && "
        "target/mujoco-venv/bin/pip install -r bench/mujoco/requirements.txt "
        "(or use bench/mujoco/run)"
    )

REPO = Path(__file__).resolve().parents[2]
DT = 1e-3  # s, RK4 step of both simulators
SCENARIO = REPO / "scenarios" / "paper-free.toml"
PARAMS = [REPO / "params" / "default.toml"]  # the parameter file in use (set by main)


class InputError(Exception):
    """Bad input: a file that does not exist or does not parse, a value that breaks a rule."""


# ---------------------------------------------------------------------------------------
# The parameter file and the MJCF
# ---------------------------------------------------------------------------------------


def _at(where: str, key: str) -> str:
    # "FILE: a.b" from "FILE: a" and "b"; "FILE: b" from "FILE" and "b".
    return f"{where}.{key}" if ": " in where else f"{where}: {key}"


def _table(table: dict, key: str, where: str) -> tuple[dict, str]:
    v = table.get(key)
    if not isinstance(v, dict):
        found = "nothing" if v is None else repr(v)
        raise InputError(f"{_at(where, key)}: expected a table, found {found}")
    return v, _at(where, key)


def _number(table: dict, key: str, where: str, positive: bool = False) -> float:
    if key not in table:
        raise InputError(f"{_at(where, key)}: missing field")
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f"{_at(where, key)}: expected a finite number, found {v!r}")
    if positive and v <= 0:
        raise InputError(f"{_at(where, key)}: must be > 0, found {v!r}")
    return float(v)


def _vector(v: object, where: str, n: int) -> list[float]:
    if (
        not isinstance(v, list)
        or len(v) != n
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        or not all(math.isfinite(x) for x in v)
    ):
        raise InputError(f"{where}: expected {n} finite numbers, found {v!r}")
    return [float(x) for x in v]


def _inertia(table: dict, where: str) -> list[list[float]]:
    rows = table.get("inertia")
    at = _at(where, "inertia")
    if not isinstance(rows, list) or len(rows) != 3:
        raise InputError(f"{at}: expected a 3x3 matrix (3 rows), found {rows!r}")
    m = [_vector(r, f"{at}[{i}]", 3) for i, r in enumerate(rows)]
    for i in range(3):
        for j in range(i):
            if abs(m[i][j] - m[j][i]) > 1e-15 * max(1.0, abs(m[i][j])):
                raise InputError(f"{at}: not symmetric at [{i}][{j}]")
    return m


def read_params(path: Path) -> dict:
    """Reads a parameter file of the project into plain numbers (SI units), with the
    file and the dotted field in every error."""
    try:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot be read: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: does not parse: {e}") from None
    w = str(path)
    p = {"gravity": _number(raw, "gravity", w)}
    base, wb = _table(raw, "base", w)
    p["base"] = {"mass": _number(base, "mass", wb, positive=True), "inertia": _inertia(base, wb)}
    arm, wa = _table(raw, "arm", w)
    p["joint_offset"] = _vector(arm.get("joint_offset"), _at(wa, "joint_offset"), 3)
    for name in ("link1", "link2"):
        t, wl = _table(arm, name, wa)
        p[name] = {
            "mass": _number(t, "mass", wl, positive=True),
            "length": _number(t, "length", wl, positive=True),
            "com": _number(t, "com", wl),
            "inertia": _inertia(t, wl),
        }
    rot, wr = _table(raw, "rotors", w)
    p["arm_length"] = _number(rot, "arm_length", wr, positive=True)
    p["yaw_moment_ratio"] = _number(rot, "yaw_moment_ratio", wr)
    return p


def _full_inertia(m: list[list[float]]) -> str:
    # MuJoCo's fullinertia: Ixx Iyy Izz Ixy Ixz Iyz.
    return " ".join(
        repr(x) for x in (m[0][0], m[1][1], m[2][2], m[0][1], m[0][2], m[1][2])
    )


def build_mjcf(p: dict) -> str:
    """The MJCF of the model of docs/model.md with the parameters `p`.

    - The base is a free body whose frame is B (origin at its centre of mass, z up); the
      free joint's position is the `x, y, z` of the generalized coordinates.
    - Link 1 hangs from the joint offset on a hinge about +y of B, link 2 from the end of
      link 1 on a hinge about +y of link 1; at zero angles both point along -z, the centre
      of mass of each at `com` along the link, inertias in the link's frame. A hinge's
      angle is the model's `eta1` / `eta2` (`R_B1 = Ry(eta1)`, `R_B2 = Ry(eta1 + eta2)`).
    - Each rotor is a site at its position in the "+" layout with a motor of gear
      `(0, 0, 1, 0, 0, +-c)`: the thrust along +z of B at the rotor, whose moment about the
      centre of mass gives `tau_x = l (u2 - u4)` and `tau_y = l (u3 - u1)`, and the yaw
      reaction `tau_z = c (-u1 + u2 - u3 + u4)`: together the body wrench of
      `U = Rbar_b N f` ([P] eq. 2 with docs/model.md's map).
    - The joint torques are motors on the hinges (gear 1): generalized forces on `eta1`,
      `eta2`, whose reaction on the parent body MuJoCo applies itself.
    - No contacts, constraints, damping, armature, friction or control limits (the open-loop
      replay applies the given inputs as they are, as `uam replay` does); RK4 at 1 ms. The
      stages this model does not use are switched off (`<flag>`), which makes MuJoCo's
      step about 4 % faster.
    """
    b, l1, l2 = p["base"], p["link1"], p["link2"]
    l, c = p["arm_length"], p["yaw_moment_ratio"]
    jo = " ".join(repr(x) for x in p["joint_offset"])
    rotors = [(l, 0.0, -c), (0.0, l, c), (-l, 0.0, -c), (0.0, -l, c)]
    sites = "\n".join(
        f'      <site name="rotor{i + 1}" pos="{x!r} {y!r} 0"/>'
        for i, (x, y, _) in enumerate(rotors)
    )
    motors = "\n".join(
        f'    <motor name="u{i + 1}" site="rotor{i + 1}" gear="0 0 1 0 0 {cz!r}"/>'
        for i, (_, _, cz) in enumerate(rotors)
    )
    return f"""<mujoco model="uam-aerial-manipulator">
  <!-- Built by bench/mujoco/compare.py from a parameter file of uam (docs/model.md). -->
  <compiler angle="radian" autolimits="false"/>
  <option timestep="{DT!r}" integrator="RK4" gravity="0 0 {-p['gravity']!r}">
    <flag contact="disable" constraint="disable" equality="disable" frictionloss="disable"
          limit="disable" spring="disable" damper="disable" warmstart="disable"
          filterparent="disable" refsafe="disable" sensor="disable" midphase="disable"
          eulerdamp="disable" island="disable"/>
  </option>
  <worldbody>
    <body name="base" pos="0 0 0">
      <freejoint name="base"/>
      <inertial pos="0 0 0" mass="{b['mass']!r}" fullinertia="{_full_inertia(b['inertia'])}"/>
{sites}
      <body name="link1" pos="{jo}">
        <joint name="eta1" type="hinge" axis="0 1 0" pos="0 0 0"/>
        <inertial pos="0 0 {-l1['com']!r}" mass="{l1['mass']!r}" fullinertia="{_full_inertia(l1['inertia'])}"/>
        <body name="link2" pos="0 0 {-l1['length']!r}">
          <joint name="eta2" type="hinge" axis="0 1 0" pos="0 0 0"/>
          <inertial pos="0 0 {-l2['com']!r}" mass="{l2['mass']!r}" fullinertia="{_full_inertia(l2['inertia'])}"/>
          <site name="end_effector" pos="0 0 {-l2['length']!r}"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
{motors}
    <motor name="tau1" joint="eta1" gear="1"/>
    <motor name="tau2" joint="eta2" gear="1"/>
  </actuator>
</mujoco>
"""


# ---------------------------------------------------------------------------------------
# States: MuJoCo's (quaternion, body angular velocity) to uam's generalized coordinates
# ---------------------------------------------------------------------------------------


def state_layout(model: "mujoco.MjModel") -> tuple[int, int, int]:
    """Offsets of time, qpos and qvel in a full-physics state vector (checked, not assumed)."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(model)
    data.time = 0.125
    data.qpos[:] = np.arange(1, model.nq + 1) * 10.0
    data.qvel[:] = np.arange(1, model.nv + 1) * 1000.0
    s = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, s, spec)
    it = int(np.flatnonzero(s == 0.125)[0])
    iq = int(np.flatnonzero(s == 10.0)[0])
    iv = int(np.flatnonzero(s == 1000.0)[0])
    assert np.array_equal(s[iq : iq + model.nq], data.qpos)
    assert np.array_equal(s[iv : iv + model.nv], data.qvel)
    return it, iq, iv


def to_generalized(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """MuJoCo's `qpos = [p, quat(w, x, y, z), eta1, eta2]`, `qvel = [v_W, w_B, deta1,
    deta2]` (rows) to uam's `[xi, xi_dot]` (16 columns): ZYX Euler angles
    `R_WB = Rz(psi) Ry(theta) Rx(phi)` and their rates `phi_b_dot = Q^-1 w_B`."""
    w, x, y, z = (qpos[:, 3 + k] for k in range(4))
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    r00 = 1 - 2 * (y * y + z * z)
    r10 = 2 * (x * y + w * z)
    r20 = 2 * (x * z - w * y)
    r21 = 2 * (y * z + w * x)
    r22 = 1 - 2 * (x * x + y * y)
    phi = np.arctan2(r21, r22)
    theta = -np.arcsin(np.clip(r20, -1.0, 1.0))
    psi = np.arctan2(r10, r00)
    wx, wy, wz = qvel[:, 3], qvel[:, 4], qvel[:, 5]
    sf, cf, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    # w_B = Q phi_dot, Q = [[1, 0, -s_t], [0, c_f, s_f c_t], [0, -s_f, c_f c_t]].
    dpsi = (sf * wy + cf * wz) / ct
    dtheta = cf * wy - sf * wz
    dphi = wx + st * dpsi
    out = np.empty((qpos.shape[0], 16))
    out[:, 0:3] = qpos[:, 0:3]
    out[:, 3], out[:, 4], out[:, 5] = phi, theta, psi
    out[:, 6:8] = qpos[:, 7:9]
    out[:, 8:11] = qvel[:, 0:3]
    out[:, 11], out[:, 12], out[:, 13] = dphi, dtheta, dpsi
    out[:, 14:16] = qvel[:, 6:8]
    return out


def unwrap_angles(xs: np.ndarray) -> np.ndarray:
    """Unwraps the Euler angles along time (uam's coordinates are continuous)."""
    xs = xs.copy()
    xs[:, 3:6] = np.unwrap(xs[:, 3:6], axis=0)
    return xs


# ---------------------------------------------------------------------------------------
# Inputs of the flights
# ---------------------------------------------------------------------------------------

INPUT_COLS = ["u1", "u2", "u3", "u4", "tau1", "tau2"]
STATE_COLS = [
    "x", "y", "z", "phi", "theta", "psi", "eta1", "eta2",
    "vx", "vy", "vz", "dphi", "dtheta", "dpsi", "deta1", "deta2",
]  # fmt: skip


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, data


def record_flights(uam: Path, out: Path, env: dict | None = None, tag: str = "") -> list[dict]:
    """Runs [P]'s free-flight scenario (NTSTW and ANTSTW, closed loop, from rest at the
    origin) and keeps each controller's inputs (held over each 10 ms period) and states.

    A replay of these inputs reproduces the flight only on the same path of the model's
    code (`env`: `UAM_NO_SIMD=1` or not): the open loop is unstable along the flight
    (from about 35 s on, see the cross-check), so the rounding of the other path makes the
    replay tumble and end at a non-finite state."""
    run_dir = out / f"closed-loop{tag}"
    if run_dir.exists():
        shutil.rmtree(run_dir)
    scen = scenario_file(out, PARAMS[0], DT, ntstw_only=False)
    sh([str(uam), "run", str(scen), "--out", str(run_dir)], quiet=True, env=env)
    flights = []
    for trace in sorted((run_dir / "paper-free").glob("*/trace.csv")):
        header, data = read_csv(trace)
        col = {h: i for i, h in enumerate(header)}
        t = data[:, col["t"]]
        f = data[:, [col[c] for c in INPUT_COLS]]
        xs = data[:, [col[c] for c in STATE_COLS]]
        path = out / f"inputs-{trace.parent.name}{tag}.csv"
        with open(path, "w") as fh:
            fh.write("t," + ",".join(INPUT_COLS) + "\n")
            for ti, fi in zip(t, f):
                fh.write(repr(float(ti)) + "," + ",".join(repr(float(v)) for v in fi) + "\n")
        flights.append(
            {"name": trace.parent.name, "inputs": path, "t": t, "f": f, "closed_loop": xs}
        )
    if not flights:
        raise InputError(f"{run_dir}: `uam run` wrote no trace.csv")
    return flights


def controls_per_step(t: np.ndarray, f: np.ndarray, nstep: int, dt: float = DT) -> np.ndarray:
    """The zero-order hold of the rows on the grid of step `dt`: step k (from k dt to
    (k+1) dt) takes the last row with t <= k dt. Rows must fall on the grid (MuJoCo does
    not split steps; `uam replay` would)."""
    k = np.rint(t / dt).astype(np.int64)
    if np.any(np.abs(k * dt - t) > 1e-9):
        raise InputError(f"input rows must fall on the {dt * 1e3:g} ms grid of the comparison")
    idx = np.searchsorted(k, np.arange(nstep), side="right") - 1
    return f[idx]


# ---------------------------------------------------------------------------------------
# Running things
# ---------------------------------------------------------------------------------------


def sh(cmd: list[str], quiet: bool = False, env: dict | None = None) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **(env or {})})
    if r.returncode != 0:
        raise RuntimeError(f"`{' '.join(cmd)}` exited {r.returncode}:\n{r.stderr}")
    if not quiet and r.stdout:
        print(r.stdout, end="")


def check_warnings(datas) -> None:
    """MuJoCo counts its warnings (a bad acceleration resets the state): none may occur."""
    for d in datas:
        for w in range(int(mujoco.mjtWarning.mjNWARNING)):
            if d.warning[w].number:
                name = mujoco.mjtWarning(w).name
                raise RuntimeError(f"MuJoCo warned {name} {d.warning[w].number} times")


def mujoco_rollout(model, datas, init, ctrl, nstep):
    """Open-loop rollout of every flight; returns the states (nbatch x nstep x nstate)."""
    return rollout.rollout(model, datas, init, ctrl, nstep=nstep)[0]


def uam_replays(
    uam: Path, inputs: list[Path], out: Path, t_end: float, every: int, threads: int,
    dt: float = DT, allow_diverged: bool = False, env: dict | None = None,
):  # fmt: skip
    """`uam replay` of every inputs file, `threads` processes at a time. With
    `allow_diverged`, a replay that stops at a non-finite state (exit 1, the states up to
    it written) is kept."""
    procs, files = [], []
    pending = list(enumerate(inputs))
    while pending or procs:
        while pending and len(procs) < threads:
            i, path = pending.pop(0)
            dst = out / f"replay-{i}.csv"
            files.append(dst)
            procs.append(
                subprocess.Popen(
                    [str(uam), "replay", "--params", str(PARAMS[0]), "--inputs", str(path),
                     "--out", str(dst),
                     "--dt", repr(dt), "--t-end", repr(t_end), "--every", str(every)],
                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                    env={**os.environ, **(env or {})},
                )  # fmt: skip
            )
        p = procs.pop(0)
        _, err = p.communicate()
        if p.returncode != 0 and not (allow_diverged and p.returncode == 1 and "non-finite" in err):
            raise RuntimeError(f"uam replay exited {p.returncode}: {err}")
    return files


def scenario_file(out: Path, params: Path, step: float, ntstw_only: bool) -> Path:
    """[P]'s free-flight scenario (`scenarios/paper-free.toml`) on the parameter file
    `params`, RK4 at `step`, both controllers or NTSTW only; returns the file written."""
    text = SCENARIO.read_text()
    head, sep, tail = text.partition("\n[[controllers]]\n")
    at = text.find("\n[metrics]\n")
    rk4 = 'integrator = { kind = "rk4", step = 0.001 }'
    plant = 'plant_params = "../params/default.toml"'
    if not sep or at < 0 or rk4 not in head or plant not in head:
        raise RuntimeError(f"{SCENARIO}: not the layout this script expects (edit scenario_file)")
    head = head.replace(plant, f"plant_params = {json.dumps(str(params.resolve()))}")
    head = head.replace(rk4, f'integrator = {{ kind = "rk4", step = {step!r} }}')
    body = sep + tail if not ntstw_only else (
        '\n[[controllers]]\nname = "NTSTW"\nlaw = "ntstw"\ngains = "swapped"\n'
        'actuation = "rotors"\n' + text[at:]
    )  # fmt: skip
    name = "paper-free" if not ntstw_only else "paper-free-ntstw"
    path = out / f"{name}-{step * 1000:g}ms.toml"
    path.write_text(head + body)
    return path


def closed_loop_campaign(out: Path, params: Path, runs: int, step: float) -> Path:
    """A campaign of `runs` identical runs of [P]'s free-flight scenario with NTSTW only
    (RK4 at `step`), the closed-loop work; returns the campaign file."""
    scen = scenario_file(out, params, step, ntstw_only=True)
    camp = out / f"campaign-ntstw-{step * 1000:g}ms.toml"
    camp.write_text(
        f'name = "mujoco-bench"\ndescription = "bench/mujoco: {runs} runs of paper-free, NTSTW"\n'
        f"base = {json.dumps(scen.name)}\nruns = {runs}\nseed = 1\n"
    )
    return camp


def run_campaign(uam: Path, camp: Path, out: Path, threads: int) -> None:
    dst = out / f"out-{camp.stem}"
    if dst.exists():
        shutil.rmtree(dst)
    sh([str(uam), "campaign", str(camp), "--out", str(dst), "--threads", str(threads)], quiet=True)


def callgrind_instructions(cmd: list[str], env: dict | None = None) -> int:
    """Instructions executed by `cmd` under callgrind (machine-independent, load-free)."""
    r = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", *cmd],
        capture_output=True, text=True, env={**os.environ, **(env or {})},
    )  # fmt: skip
    if r.returncode != 0:
        raise RuntimeError(f"callgrind of `{' '.join(cmd)}` exited {r.returncode}: {r.stderr[-2000:]}")
    for line in r.stderr.splitlines():
        if "Collected :" in line:
            return int(line.split("Collected :")[1].strip())
    raise RuntimeError(f"callgrind printed no instruction count for `{' '.join(cmd)}`")


def instructions_per_step(a, xml_path: Path, inputs: Path, portable_inputs: Path) -> dict:
    """Instructions per RK4 step of 1 ms: the difference between two flight lengths (2 s
    and 10 s), so that start-up, imports and reading the inputs drop out. MuJoCo: one
    `mujoco.rollout` on the calling thread; uam: `uam replay`, both paths of the model."""
    short, long_ = 2.0, 10.0
    steps = int(round((long_ - short) / DT))
    res = {}
    mj = [sys.executable, str(Path(__file__).resolve()), "--_rollout", str(xml_path), str(inputs)]
    res["mujoco_rollout"] = (
        callgrind_instructions([*mj, repr(long_)]) - callgrind_instructions([*mj, repr(short)])
    ) / steps
    for name, env, inp in (("uam_replay", None, inputs),
                           ("uam_replay_portable", {"UAM_NO_SIMD": "1"}, portable_inputs)):  # fmt: skip
        cmd = [str(a.uam), "replay", "--params", str(PARAMS[0]), "--inputs", str(inp),
               "--out", str(a.out / "callgrind-replay.csv"), "--every", "100000", "--t-end"]  # fmt: skip
        res[name] = (
            callgrind_instructions([*cmd, repr(long_)], env)
            - callgrind_instructions([*cmd, repr(short)], env)
        ) / steps
    return res


def rollout_only(xml_path: str, inputs: str, seconds: str) -> int:
    """`--_rollout`: one open-loop rollout on the calling thread (for callgrind)."""
    model = mujoco.MjModel.from_xml_path(xml_path)
    data = mujoco.MjData(model)
    _, rows = read_csv(Path(inputs))
    nstep = int(round(float(seconds) / DT))
    ctrl = controls_per_step(rows[:, 0], rows[:, 1:7], nstep)[None]
    init = np.empty((1, mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    mujoco.mj_getState(model, data, init[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    rollout.rollout(model, data, init, ctrl, nstep=nstep)
    return 0


def timed(fn):
    t0 = time.perf_counter()
    c0 = time.process_time()
    ch0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    fn()
    wall = time.perf_counter() - t0
    ch1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (time.process_time() - c0) + (ch1.ru_utime - ch0.ru_utime) + (ch1.ru_stime - ch0.ru_stime)
    return wall, cpu


# ---------------------------------------------------------------------------------------
# Main
# ---------------------------------------------------------------------------------------


def main(argv: list[str]) -> int:
    if argv[:1] == ["--_rollout"] and len(argv) == 4:
        return rollout_only(*argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--params", type=Path, default=REPO / "params" / "default.toml")
    ap.add_argument("--uam", type=Path, default=REPO / "target" / "release" / "uam")
    ap.add_argument("--out", type=Path, default=REPO / "target" / "mujoco-bench")
    ap.add_argument("--flights", type=int, help="flights per timed batch (default 8)")
    ap.add_argument("--reps", type=int, help="alternating repetitions (default 5)")
    ap.add_argument("--threads", type=int, default=2, help="threads / processes at once")
    ap.add_argument(
        "--seconds", type=float, default=60.0,
        help="flight length (s, 1-60; the closed loop is timed only at 60)",
    )  # fmt: skip
    ap.add_argument("--quick", action="store_true", help="2 flights, 2 repetitions unless given (< 60 s)")
    ap.add_argument("--mjcf", type=Path, help="only write the MJCF to this file")
    ap.add_argument(
        "--callgrind", action="store_true",
        help="also count instructions per RK4 step under callgrind (valgrind; about 2 min)",
    )  # fmt: skip
    a = ap.parse_args(argv)
    if a.flights is None:
        a.flights = 2 if a.quick else 8
    if a.reps is None:
        a.reps = 2 if a.quick else 5
    for name in ("flights", "reps", "threads"):
        if getattr(a, name) < 1:
            raise InputError(f"--{name} must be at least 1, not {getattr(a, name)}")
    if not (1.0 <= a.seconds <= 60.0) or abs(round(a.seconds / DT) * DT - a.seconds) > 1e-9:
        raise InputError(f"--seconds must be a multiple of 1 ms in [1, 60], not {a.seconds}")

    params = read_params(a.params)
    PARAMS[0] = a.params.resolve()
    xml = build_mjcf(params)
    if a.mjcf:
        a.mjcf.write_text(xml)
        print(f"wrote {a.mjcf}")
        return 0
    if not a.uam.is_file():
        raise InputError(f"{a.uam}: no such file (cargo build --release -p uam-cli)")
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "uam.xml").write_text(xml)
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as e:
        raise InputError(f"{a.params}: MuJoCo refuses the model built from it: {e}") from None
    total = params["base"]["mass"] + params["link1"]["mass"] + params["link2"]["mass"]
    assert abs(sum(model.body_mass) - total) < 1e-12, "MJCF masses"
    assert model.nq == 9 and model.nv == 8 and model.nu == 6
    it, iq, iv = state_layout(model)
    nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    print(f"MuJoCo {mujoco.__version__}, MJCF {a.out / 'uam.xml'}: nq {model.nq}, nv {model.nv}, "
          f"nu {model.nu}, nstate {nstate}; uam {a.uam}")  # fmt: skip

    # --- Cross-check: the same inputs, open loop, both RK4 at 1 ms, states compared -----
    flights = record_flights(a.uam, a.out)
    nstep = int(round(a.seconds / DT))
    data0 = mujoco.MjData(model)
    init = np.empty(nstate)
    mujoco.mj_getState(model, data0, init, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    ctrl = np.stack([controls_per_step(fl["t"], fl["f"], nstep) for fl in flights])
    datas = [mujoco.MjData(model) for _ in range(a.threads)]
    states = mujoco_rollout(model, datas, np.tile(init, (len(flights), 1)), ctrl, nstep)
    check_warnings(datas)
    files = uam_replays(a.uam, [fl["inputs"] for fl in flights], a.out, a.seconds, 1, a.threads)
    report = {"mujoco": mujoco.__version__, "flights": [], "seconds": a.seconds}
    marks = [t for t in (0.1, 1.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0) if t <= a.seconds + 1e-12]
    print("\nCross-check, open loop from rest (max |MuJoCo - uam| over the coordinates):")
    print(f"{'flight':8} {'t (s)':>6} {'pos (m)':>10} {'att (rad)':>10} {'joints':>10} "
          f"{'vel (m/s)':>10} {'rates':>10} {'j. rates':>10}")  # fmt: skip
    groups = [(0, 3), (3, 6), (6, 8), (8, 11), (11, 14), (14, 16)]
    for fl, st, fpath in zip(flights, states, files):
        fl["replay"] = out_copy = a.out / f"replay-{fl['name']}.csv"
        shutil.copyfile(fpath, out_copy)
        _, rep = read_csv(fpath)
        t_mj = st[:, it]
        xs_mj = unwrap_angles(to_generalized(st[:, iq : iq + 9], st[:, iv : iv + 8]))
        xs_uam = rep[1:, 1:17]
        assert np.allclose(rep[1:, 0], t_mj, atol=1e-9), "time grids differ"
        xs_uam = xs_uam.copy()
        # Same branch of the angles (uam's are continuous from 0).
        xs_mj[:, 3:6] += 2 * np.pi * np.round((xs_uam[:, 3:6] - xs_mj[:, 3:6]) / (2 * np.pi))
        entry = {"name": fl["name"], "at": {}}
        for tm in marks:
            k = int(round(tm / DT)) - 1
            d = np.abs(xs_mj[k] - xs_uam[k])
            g = [float(d[i:j].max()) for i, j in groups]
            entry["at"][f"{tm:g}"] = dict(zip(["pos", "att", "joints", "vel", "rates", "joint_rates"], g))
            print(f"{fl['name']:8} {tm:6g} " + " ".join(f"{x:10.2e}" for x in g))
        # How long the two open-loop flights stay together: the first time the largest
        # difference over the 16 coordinates passes 1e-6 and 1e-3.
        dmax = np.abs(xs_mj - xs_uam).max(axis=1)
        for tol in (1e-6, 1e-3):
            over = np.flatnonzero(dmax > tol)
            entry[f"first_t_over_{tol:g}"] = round(float(t_mj[over[0]]), 6) if over.size else None
        # Replay against the closed-loop flight (same inputs, same integrator: round-off).
        m = min(len(fl["closed_loop"]) - 1, nstep // 10)
        dcl = np.abs(xs_uam[9 : 10 * m : 10] - fl["closed_loop"][1 : m + 1]).max()
        entry["replay_vs_closed_loop_max"] = float(dcl)
        entry["scale"] = {
            "pos_max": float(np.abs(xs_uam[:, 0:3]).max()),
            "att_max": float(np.abs(xs_uam[:, 3:6]).max()),
            "joints_max": float(np.abs(xs_uam[:, 6:8]).max()),
        }
        report["flights"].append(entry)
        print(f"{fl['name']:8} uam replay vs its closed-loop flight, every 10 ms: max {dcl:.2e}")
        print(f"{fl['name']:8} first t with a difference > 1e-6: {entry['first_t_over_1e-06']} s, "
              f"> 1e-3: {entry['first_t_over_0.001']} s")  # fmt: skip

    # Is what is left the integrators' truncation error? Both at half the step over 1 s:
    # a fourth-order error shrinks about 16-fold; a mismatch of the models would not.
    half = DT / 2
    n1 = int(round(1.0 / half))
    model_h = mujoco.MjModel.from_xml_string(xml)
    model_h.opt.timestep = half
    ctrl_h = np.stack([controls_per_step(fl["t"], fl["f"], n1, half) for fl in flights])
    datas_h = [mujoco.MjData(model_h) for _ in range(a.threads)]
    st_h = rollout.rollout(model_h, datas_h, np.tile(init, (len(flights), 1)), ctrl_h, nstep=n1)[0]
    files_h = uam_replays(
        a.uam, [fl["inputs"] for fl in flights], a.out, 1.0, n1, a.threads, dt=half
    )
    print("At t = 1 s, both at 1 ms and both at 0.5 ms (max |MuJoCo - uam| over all 16):")
    for fl, st, sth, fpath in zip(flights, states, st_h, files_h):
        _, rep_h = read_csv(fpath)
        mj1 = to_generalized(st[999:1000, iq : iq + 9], st[999:1000, iv : iv + 8])[0]
        mjh = to_generalized(sth[-1:, iq : iq + 9], sth[-1:, iv : iv + 8])[0]
        entry = next(e for e in report["flights"] if e["name"] == fl["name"])
        _, rep1 = read_csv(fl["replay"])
        d1 = float(np.abs(mj1 - rep1[1000, 1:17]).max())
        dh = float(np.abs(mjh - rep_h[-1, 1:17]).max())
        entry["at_1s_dt_1ms"], entry["at_1s_dt_0.5ms"] = d1, dh
        print(f"{fl['name']:8} 1 ms: {d1:.2e}   0.5 ms: {dh:.2e}   ratio {d1 / dh:.1f}")

    # The open loop's own sensitivity: uam against itself at half the step, whole flight.
    files_u = uam_replays(
        a.uam, [fl["inputs"] for fl in flights], a.out, a.seconds, 2, a.threads, dt=half,
        allow_diverged=True,
    )  # fmt: skip
    for fl, fpath in zip(flights, files_u):
        _, rep_h = read_csv(fpath)
        _, rep1 = read_csv(fl["replay"])
        n = min(len(rep_h), len(rep1))
        dmax = np.abs(rep_h[1:n, 1:17] - rep1[1:n, 1:17]).max(axis=1)
        if n < len(rep1):  # stopped at a non-finite state: count that as apart
            dmax = np.concatenate([dmax, [np.inf] * (len(rep1) - n)])
        entry = next(e for e in report["flights"] if e["name"] == fl["name"])
        for tol in (1e-6, 1e-3):
            over = np.flatnonzero(dmax > tol)
            entry[f"uam_half_step_first_t_over_{tol:g}"] = (
                round(float(rep1[1 + over[0], 0]), 6) if over.size else None
            )
        print(f"{fl['name']:8} uam at 0.5 ms against uam at 1 ms: first t with a difference "
              f"> 1e-6: {entry['uam_half_step_first_t_over_1e-06']} s, "
              f"> 1e-3: {entry['uam_half_step_first_t_over_0.001']} s")  # fmt: skip

    # --- Throughput: alternating, same cores, same run ---------------------------------
    nfl = a.flights
    base_inputs = [fl["inputs"] for fl in flights]
    inputs = [base_inputs[i % len(base_inputs)] for i in range(nfl)]
    portable = {"UAM_NO_SIMD": "1"}
    base_portable = [fl["inputs"] for fl in record_flights(a.uam, a.out, portable, "-portable")]
    inputs_portable = [base_portable[i % len(base_portable)] for i in range(nfl)]
    ctrl_b = np.stack([ctrl[i % len(flights)] for i in range(nfl)])
    init_b = np.tile(init, (nfl, 1))
    state_buf = np.empty((nfl, nstep, nstate))
    camp1 = closed_loop_campaign(a.out, a.params, nfl, 0.001)
    camp5 = closed_loop_campaign(a.out, a.params, nfl, 0.005)
    camp10 = closed_loop_campaign(a.out, a.params, nfl, 0.01)
    every = nstep  # uam replay writes the first and the last state only
    work = {
        "mujoco_rollout": lambda: rollout.rollout(
            model, datas, init_b, ctrl_b, nstep=nstep, state=state_buf
        ),
        "uam_replay": lambda: uam_replays(a.uam, inputs, a.out, a.seconds, every, a.threads),
        # The portable copy of the model's hot path (no AVX2/FMA), as on any x86-64 CPU.
        "uam_replay_portable": lambda: uam_replays(
            a.uam, inputs_portable, a.out, a.seconds, every, a.threads, env=portable
        ),
        # The same processes over one control period: start-up and reading the inputs.
        "uam_replay_overhead": lambda: uam_replays(a.uam, inputs, a.out, 0.01, 10, a.threads),
        "uam_campaign_rk4_1ms": lambda: run_campaign(a.uam, camp1, a.out, a.threads),
        "uam_campaign_rk4_5ms": lambda: run_campaign(a.uam, camp5, a.out, a.threads),
        "uam_campaign_rk4_10ms": lambda: run_campaign(a.uam, camp10, a.out, a.threads),
    }
    if a.seconds != 60.0:
        # The campaign flies the scenario's 60 s; only the open-loop pair is timed.
        for k in ("uam_campaign_rk4_1ms", "uam_campaign_rk4_5ms", "uam_campaign_rk4_10ms"):
            del work[k]
    times = {k: [] for k in work}
    loads = [os.getloadavg()]
    for _ in range(a.reps):
        for k, fn in work.items():
            times[k].append(timed(fn))
        loads.append(os.getloadavg())
    check_warnings(datas)
    print(f"\nThroughput: {nfl} flights of {a.seconds:g} s, {a.threads} threads / processes, "
          f"{a.reps} alternating repetitions; medians (min-max)")  # fmt: skip
    print(f"load average (1 min) during the runs: {min(l[0] for l in loads):.2f}-"
          f"{max(l[0] for l in loads):.2f} on {os.cpu_count()} CPUs")  # fmt: skip
    med = {}
    for k, ts in times.items():
        walls, cpus = [t[0] for t in ts], [t[1] for t in ts]
        wall, cpu = statistics.median(walls), statistics.median(cpus)
        med[k] = {"wall_s": wall, "cpu_s": cpu, "flights_per_s": nfl / wall,
                  "flights_per_cpu_s": nfl / cpu, "all_wall_s": walls, "all_cpu_s": cpus}  # fmt: skip
        print(f"{k:22} {wall:7.3f} s wall ({min(walls):.3f}-{max(walls):.3f})  "
              f"{cpu:7.3f} s CPU  {nfl / wall:7.2f} flights/s  {nfl / cpu:7.2f} flights/CPU-s")
    # Ratios of the pairs run one after the other (each repetition), then their median.
    print("\nuam's throughput / MuJoCo's (median over the repetitions of the paired ratios):")
    mj = times["mujoco_rollout"]
    ratios = {}
    for k, ts in times.items():
        if k in ("mujoco_rollout", "uam_replay_overhead"):
            continue
        rw = statistics.median(m[0] / t[0] for m, t in zip(mj, ts))
        rc = statistics.median(m[1] / t[1] for m, t in zip(mj, ts))
        ratios[k] = {"wall": rw, "cpu": rc}
        print(f"  {k:22} {rw:7.1f}x wall   {rc:7.1f}x CPU")
    ov = times["uam_replay_overhead"]
    rw = statistics.median(
        m[0] / max(t[0] - o[0], 1e-9) for m, t, o in zip(mj, times["uam_replay"], ov)
    )
    rc = statistics.median(
        m[1] / max(t[1] - o[1], 1e-9) for m, t, o in zip(mj, times["uam_replay"], ov)
    )
    ratios["uam_replay_less_startup"] = {"wall": rw, "cpu": rc}
    print(f"  {'uam_replay_less_startup':22} {rw:7.1f}x wall   {rc:7.1f}x CPU   "
          "(less the start-up and input reading of uam_replay_overhead)")
    report["ratios"] = ratios

    # The closed loop at RK4 5 and 10 ms against RK4 1 ms: the metrics of `uam campaign`.
    if "uam_campaign_rk4_5ms" in work:
        print("\nClosed loop, NTSTW, the metrics of runs.csv (run 0) at RK4 1 ms, and the "
              "relative differences at 5 and 10 ms:")  # fmt: skip
        rows = {}
        for camp in (camp1, camp5, camp10):
            with open(a.out / f"out-{camp.stem}" / "mujoco-bench" / "runs.csv") as fh:
                names = fh.readline().strip().split(",")
                vals = fh.readline().strip().split(",")
            rows[camp] = dict(zip(names, vals))
        rel = {"5ms": {}, "10ms": {}}
        for k, v1 in rows[camp1].items():
            try:
                x1 = float(v1)
                xs = {"5ms": float(rows[camp5][k]), "10ms": float(rows[camp10][k])}
            except ValueError:
                continue
            if k == "run" or math.isnan(x1):
                continue
            for key, x in xs.items():
                rel[key][k] = abs(x - x1) / max(abs(x1), 1e-12) if x != x1 else 0.0
            print(f"  {k:18} {x1:12.6g}   5 ms: {rel['5ms'][k]:.1e}   10 ms: {rel['10ms'][k]:.1e}")
        report["closed_loop_vs_rk4_1ms_relative"] = rel
    report.update(
        {"throughput": med, "loadavg": loads, "flights_timed": nfl, "threads": a.threads,
         "reps": a.reps, "nproc": os.cpu_count()}  # fmt: skip
    )
    if a.callgrind:
        if shutil.which("valgrind") is None:
            raise InputError("--callgrind needs valgrind (apt-get install valgrind)")
        ins = instructions_per_step(a, a.out / "uam.xml", base_inputs[0], base_portable[0])
        report["instructions_per_step"] = ins
        print("\nInstructions per RK4 step of 1 ms (callgrind; a 10 s flight less a 2 s one):")
        for k, v in ins.items():
            extra = "" if k == "mujoco_rollout" else f"   MuJoCo / this: {ins['mujoco_rollout'] / v:.1f}x"
            print(f"  {k:22} {v:10.0f}{extra}")
    (a.out / "results.json").write_text(json.dumps(report, indent=1))
    print(f"\nwrote {a.out / 'results.json'}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    except RuntimeError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
