#!/usr/bin/env python3
"""uam's general forward dynamics against Pinocchio's C++ ABA and MuJoCo's mj_forward.

For each robot (hextilt_flying_arm_5 of PyPI's example-robot-data with the hextilt rotor
table, and [P]'s robot from robots/paper.urdf or params/default.toml):

- Pinocchio: the model its Python URDF parser builds (free-flyer root) is written as a
  text file of joints and inertias and rebuilt joint by joint by `bench` (bench.cpp, built
  -O3 from PyPI's headers: their urdfdom headers are not shipped), which times
  `pinocchio::aba`, `crba` and `rnea`;
- MuJoCo: the same URDF through MuJoCo's importer (robots_ref.mujoco_model: free joint,
  rotor site motors, joint motors; contacts, constraints and limits off), saved as MJCF,
  `mj_forward` timed by `bench`;
- uam: the forward dynamics of the robot file (`uam_robot_bench`, an example of
  crates/config) on the same robot.

All run one after the other in the same run, alternating, REPS times; medians of the
nanoseconds per evaluation, and with --callgrind the instructions per evaluation
(valgrind: N2 evaluations less N1, divided by N2 - N1). See bench/pinocchio/README.md.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python" / "tests"))

import numpy as np  # noqa: E402
import robots_ref as rr  # noqa: E402


class InputError(Exception):
    """Bad input: a file that does not exist or does not parse."""


def write_model_file(urdf: Path, out: Path) -> dict:
    """The joints and inertias of Pinocchio's model of `urdf` (free-flyer root) in the
    format bench.cpp reads; returns a summary (nq, nv, joint types)."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    lines = [f"joints {model.njoints - 2}"]
    types = []
    for j in range(2, model.njoints):
        jm = model.joints[j]
        t = jm.shortname()
        axis = getattr(jm, "axis", np.zeros(3))
        pl = model.jointPlacements[j]
        r = " ".join(repr(float(x)) for x in pl.rotation.reshape(-1))
        p = " ".join(repr(float(x)) for x in pl.translation)
        a = " ".join(repr(float(x)) for x in np.asarray(axis).reshape(-1))
        lines.append(f"{model.names[j]} {model.parents[j]} {t} {a} {r} {p}")
        types.append(t)
    for j in range(1, model.njoints):
        ine = model.inertias[j]
        i = ine.inertia
        vals = [ine.mass, *ine.lever, i[0, 0], i[0, 1], i[1, 1], i[0, 2], i[1, 2], i[2, 2]]
        lines.append("inertia " + " ".join(repr(float(x)) for x in vals))
    out.write_text("\n".join(lines) + "\n")
    return {"nq": model.nq, "nv": model.nv, "joints": types}


def write_mjcf(urdf: Path, rotors, out_dir: Path, name: str) -> Path:
    spec, _ = rr.mujoco_spec(urdf, rotors, out_dir)
    spec.compile()
    path = out_dir / f"{name}.xml"
    path.write_text(spec.to_xml())
    return path


def robots(out: Path) -> list[dict]:
    """The robots compared: (name, URDF, rotors, uam robot file)."""
    hex_urdf = rr.erd_urdf(rr.HEXTILT)
    if hex_urdf is None:
        raise InputError("example-robot-data is not installed (bench/pinocchio/run installs it)")
    hex_rotors = rr.rotors_from_table(rr.HEXTILT_ROTORS, 0.016, (0.0854858, 10.3437818))
    hex_toml = out / "hextilt-arm5.toml"
    hex_toml.write_text(rr.robot_toml("hextilt-arm5", hex_urdf, hex_rotors,
                                      "flying_arm_5__gripper"))  # fmt: skip
    with open(REPO / "params" / "default.toml", "rb") as fh:
        params = tomllib.load(fh)
    paper_toml = REPO / "robots" / "paper.toml"
    paper_urdf = REPO / "robots" / "paper.urdf"
    if not paper_urdf.is_file():
        # Until the repository has its own: the same numbers as params/default.toml.
        paper_urdf = out / "paper.urdf"
        paper_urdf.write_text(rr.paper_urdf(params))
        paper_toml = out / "paper.toml"
        paper_toml.write_text(rr.robot_toml("paper", paper_urdf, rr.paper_rotors(params),
                                            "end_effector", params["gravity"]))  # fmt: skip
    return [
        {"name": "hextilt_flying_arm_5", "urdf": hex_urdf, "rotors": hex_rotors, "toml": hex_toml},
        {"name": "paper", "urdf": paper_urdf, "rotors": rr.paper_rotors(params), "toml": paper_toml},
    ]


def parse(text: str) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for line in text.splitlines():
        m = re.fullmatch(r"([\w-]+) ([0-9.eE+-]+)", line.strip())
        if m:
            out.setdefault(m.group(1), []).append(float(m.group(2)))
    return out


def run(cmd: list[str], env: dict | None = None) -> str:
    r = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **(env or {})})
    if r.returncode != 0:
        raise RuntimeError(f"`{' '.join(map(str, cmd))}` exited {r.returncode}:\n{r.stderr}")
    return r.stdout


def callgrind_ir(cmd: list[str]) -> int:
    """Instructions executed by `cmd` under callgrind (its `summary:` line)."""
    out = Path(os.environ.get("TMPDIR", "/tmp")) / f"cg.{os.getpid()}.out"
    run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *cmd])
    text = out.read_text()
    out.unlink()
    m = re.search(r"^summary: (\d+)", text, re.M) or re.search(r"^totals: (\d+)", text, re.M)
    if not m:
        raise RuntimeError("callgrind wrote no summary")
    return int(m.group(1))


def commands(rob: dict, bench: Path, uam_bench: Path | None, out: Path, n: int, reps: int):
    """The command of each timed thing of a robot: {label: argv}."""
    name = rob["name"]
    portable = bench.with_name("bench-x86-64")
    cmds = {
        f"{name}/pinocchio_aba": [bench, "pin", rob["model_file"], n, reps, "aba"],
        f"{name}/pinocchio_aba_world": [bench, "pin", rob["model_file"], n, reps, "aba_world"],
        f"{name}/pinocchio_crba": [bench, "pin", rob["model_file"], n, reps, "crba"],
        f"{name}/pinocchio_rnea": [bench, "pin", rob["model_file"], n, reps, "rnea"],
        f"{name}/mujoco_mj_forward": [bench, "mj", rob["mjcf"], n, reps],
    }
    if portable.is_file():
        # Pinocchio built for the baseline x86-64 (SSE2), as uam's Rust code is.
        cmds[f"{name}/pinocchio_aba_x86-64"] = [portable, "pin", rob["model_file"], n, reps, "aba"]
    if uam_bench is not None:
        cmds[f"{name}/uam_forward_dynamics"] = [uam_bench, rob["toml"], n, reps, "fd"]
        cmds[f"{name}/uam_mass_matrix"] = [uam_bench, rob["toml"], n, reps, "mass"]
        cmds[f"{name}/uam_bias"] = [uam_bench, rob["toml"], n, reps, "bias"]
    return {k: [str(x) for x in v] for k, v in cmds.items()}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bench", type=Path, default=REPO / "target" / "pinocchio-bench" / "bench")
    ap.add_argument("--uam-bench", type=Path,
                    default=REPO / "target" / "release" / "examples" / "uam_robot_bench")  # fmt: skip
    ap.add_argument("--out", type=Path, default=REPO / "target" / "pinocchio-bench")
    ap.add_argument("--reps", type=int, default=5, help="alternating repetitions")
    ap.add_argument("--evals", type=int, default=200_000, help="evaluations per repetition")
    ap.add_argument("--quick", action="store_true", help="2 repetitions of 50,000")
    ap.add_argument("--callgrind", action="store_true", help="also instructions per evaluation")
    a = ap.parse_args(argv)
    if a.quick:
        a.reps, a.evals = 2, 50_000
    if a.reps < 1 or a.evals < 1000:
        raise InputError("--reps must be >= 1 and --evals >= 1000")
    if not a.bench.is_file():
        raise InputError(f"{a.bench}: no such file (bench/pinocchio/run builds it)")
    uam_bench = a.uam_bench if a.uam_bench.is_file() else None
    if uam_bench is None:
        print(f"note: {a.uam_bench} is missing: uam is not timed "
              "(cargo build --release -p uam-config --example uam_robot_bench)")  # fmt: skip
    a.out.mkdir(parents=True, exist_ok=True)
    robs = robots(a.out)
    for rob in robs:
        rob["model_file"] = a.out / f"{rob['name']}.pinocchio.txt"
        rob["summary"] = write_model_file(rob["urdf"], rob["model_file"])
        rob["mjcf"] = write_mjcf(rob["urdf"], rob["rotors"], a.out, rob["name"])
        print(f"{rob['name']}: nv {rob['summary']['nv']}, joints {', '.join(rob['summary']['joints'])}")

    cmds = {}
    for rob in robs:
        cmds.update(commands(rob, a.bench, uam_bench, a.out, a.evals, 1))
    times: dict[str, list[float]] = {k: [] for k in cmds}
    loads = [os.getloadavg()[0]]
    for _ in range(a.reps):
        for k, cmd in cmds.items():
            res = parse(run(cmd))
            times[k] += [x for v in res.values() for x in v]
        loads.append(os.getloadavg()[0])
    report = {"reps": a.reps, "evals": a.evals, "loadavg": loads, "ns": times, "robots": {}}
    print(f"\nns per evaluation: medians of {a.reps} alternating repetitions of "
          f"{a.evals} evaluations (min-max); load average {min(loads):.1f}-{max(loads):.1f} "
          f"on {os.cpu_count()} CPUs")  # fmt: skip
    for rob in robs:
        print(f"\n{rob['name']} (nv {rob['summary']['nv']})")
        med = {}
        for k, ts in times.items():
            if not k.startswith(rob["name"] + "/"):
                continue
            med[k.split("/")[1]] = statistics.median(ts)
            print(f"  {k.split('/')[1]:22} {statistics.median(ts):9.1f} ns "
                  f"({min(ts):.1f}-{max(ts):.1f})")  # fmt: skip
        if "uam_forward_dynamics" in med:
            for other in ("pinocchio_aba", "mujoco_mj_forward"):
                print(f"  {other} / uam_forward_dynamics: {med[other] / med['uam_forward_dynamics']:.2f}x")
        report["robots"][rob["name"]] = {"median_ns": med, "nv": rob["summary"]["nv"]}

    if a.callgrind:
        if shutil.which("valgrind") is None:
            raise InputError("--callgrind needs valgrind (apt-get install valgrind)")
        n1, n2 = 2_000, 22_000
        print(f"\ninstructions per evaluation (callgrind, {n2} evaluations less {n1})")
        for rob in robs:
            c1 = commands(rob, a.bench, uam_bench, a.out, n1, 0)
            c2 = commands(rob, a.bench, uam_bench, a.out, n2, 0)
            ins = {}
            for k in c1:
                ins[k.split("/")[1]] = (callgrind_ir(c2[k]) - callgrind_ir(c1[k])) / (n2 - n1)
            report["robots"][rob["name"]]["instructions"] = ins
            print(f"{rob['name']}")
            for k, v in ins.items():
                print(f"  {k:22} {v:9.0f}")
            if "uam_forward_dynamics" in ins:
                for other in ("pinocchio_aba", "mujoco_mj_forward"):
                    print(f"  {other} / uam_forward_dynamics: {ins[other] / ins['uam_forward_dynamics']:.2f}x")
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
