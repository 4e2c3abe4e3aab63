"""The robots of the cross-checks: robot files written to a temporary folder, pointing at
the URDFs of the installed `example-robot-data` (nothing copied into the repository), and
[P]'s robot file of the repository."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import robots_ref as rr

REPO = Path(__file__).resolve().parents[2]


@dataclass
class Case:
    """A robot: its uam robot file, its URDF, its rotors (as written in the file), the
    end-effector link, and the joint names in uam's order."""

    name: str
    toml: Path
    urdf: Path
    rotors: list
    end_effector: str
    gravity: float = 9.81


def _erd_case(tmp: Path, name: str, rel: str, table, ee: str, thrust) -> Case:
    urdf = rr.erd_urdf(rel)
    if urdf is None:
        pytest.skip("example-robot-data is not installed (pip install './python[test]')")
    rotors = rr.rotors_from_table(table, 0.016, thrust)
    toml = tmp / f"{name}.toml"
    toml.write_text(rr.robot_toml(name, urdf, rotors, ee))
    return Case(name, toml, urdf, rotors, ee)


#: The robot files of the repository among the cases: [P]'s robot and the robots of the
#: project's own design.
SHIPPED = {
    "paper": "paper.toml",
    "hextilt-arm5": "hextilt-arm5.toml",
    "hex-arm5-parallel": "hex-arm5-parallel.toml",
    "quad-arm3": "quad-arm3.toml",
}


def case(name: str, tmp: Path) -> Case:
    """The robot `name`: "hextilt" (hextilt_flying_arm_5 with the hextilt platform's rotor
    table), "borinot" (borinot_flying_arm_2 with 4 rotors of our choice), or a robot file
    of the repository's `robots/` (`SHIPPED`: "paper", "hextilt-arm5", "hex-arm5-parallel",
    "quad-arm3")."""
    if name == "hextilt":
        return _erd_case(tmp, "hextilt-arm5", rr.HEXTILT, rr.HEXTILT_ROTORS,
                         "flying_arm_5__gripper", (0.0854858, 10.3437818))  # fmt: skip
    if name == "borinot":
        return _erd_case(tmp, "borinot-arm2", rr.BORINOT, rr.BORINOT_ROTORS,
                         "flying_arm_2__ee", (0.0, 20.0))  # fmt: skip
    import tomllib

    toml = REPO / "robots" / SHIPPED[name]
    with open(toml, "rb") as fh:
        f = tomllib.load(fh)
    rotors = [
        rr.Rotor(np.array(r["position"], float), np.array(r["axis"], float) / np.linalg.norm(r["axis"]),
                 r["spin"], r["torque_ratio"], tuple(r["thrust"]))  # fmt: skip
        for r in f["rotors"]
    ]
    return Case(name, toml, toml.parent / f["urdf"], rotors, f["end_effector"], f["gravity"])


NAMES = ["hextilt", "borinot", *SHIPPED]


def random_states(n: int, dof: int, seed: int = 0):
    """`n` random states `(xi, xi_dot)`, roll and pitch within 1.2 rad."""
    rng = np.random.default_rng(seed)
    xi = rng.uniform(-1.0, 1.0, (n, dof))
    xi[:, 3:5] *= 1.2
    xi[:, 5] *= 3.0
    xi[:, 6:] *= 1.6
    xi_dot = rng.uniform(-2.0, 2.0, (n, dof))
    return xi, xi_dot
