"""uam: a quadrotor carrying a two-joint arm, from Python.

The fast, tested Rust core of `uam` on numpy arrays:

- :class:`Params` -- the vehicle's parameter set (``Params.default()``, ``Params.load(path)``,
  attributes, ``replace(**changes)``);
- :class:`Model` -- the 8-DOF Euler-Lagrange model of Riache, Kidouche & Rezoug (2019), [P]
  eqs. (1)-(3): mass matrix, Coriolis matrix, gravity, forward dynamics, end effector and
  energy, on one state ``(8,)`` or a batch ``(N, 8)``;
- :class:`Robot` -- any aerial manipulator: a robot file (TOML) beside a URDF
  (``Robot.load(path)``: ``name``, ``joint_names``, ``link_names``, ``rotors``, ``n_joints``,
  ``n_rotors``); ``Model(robot=robot)`` is its general rigid-body model on states
  ``(6 + n,)`` and batches ``(N, 6 + n)``, and :class:`RobotSimulation` flies it open loop
  (RK4, rotor thrusts and joint torques or generalized forces); :class:`RobotController` is
  one of the shipped laws on its ``6 + n`` channels (``RobotController(robot, law="pd",
  kp={"x": 2.0, "arm_yaw": 9.0}, actuation="generalized")`` or ``toml=`` a controller table),
  ``update(t, xi, xi_dot, xi_d, xi_d_dot, xi_d_ddot)`` giving ``u``, ``thrusts``,
  ``torques``, ``sliding``, ...; ``uam.gym`` flies it with ``robot=``;
- :class:`Scenario` -- scenario files (``Scenario.load(path)``, ``Scenario.from_toml(text)``)
  run with the shipped laws and with controllers written in Python (any object with
  ``update(t, xi, xi_dot, reference)`` returning 6 actuator values or an 8-vector ``U``),
  giving :class:`RunResult` objects (trace, metrics, result folder); on a file that names a
  robot file (``robot = "..."``) ``Scenario.load`` gives a :class:`RobotScenario`, whose
  ``run()`` gives :class:`RobotRunResult` objects (traces named by the robot's channels);
- :class:`Campaign` -- Monte Carlo campaigns (``Campaign.load(path).run()``: the runs table,
  the summary, ``write(out_dir)``);
- :class:`Tuning` -- gain tuning by CMA-ES (``Tuning.load(path).run(progress=...,
  checkpoint=DIR)``: the best gains, the history, the before/after comparison,
  ``write(out_dir)``; Ctrl-C stops at a generation's checkpoint, which a new run resumes);
- :func:`convergence` -- a convergence study of the integrator settings on scenario and
  campaign files (``convergence(paths, cases=8)``: the rows of ``convergence.csv``, the
  conclusion, ``to_pandas()``);
- :class:`InputError` -- bad files and values (a ``ValueError`` with the ``file:line:col``
  text of the ``uam`` command).

Coordinates are ``xi = [x, y, z, phi, theta, psi, eta1, eta2]`` (m, rad). SI units
throughout.
"""

from ._uam import (
    Campaign,
    CampaignResult,
    ConvergenceResult,
    InputError,
    Model,
    Params,
    ParamsTable,
    Reference,
    Robot,
    RobotController,
    RobotRunResult,
    RobotScenario,
    RobotSimulation,
    RunResult,
    Scenario,
    Tuning,
    TuningResult,
    __version__,
    _params_from_json,
    convergence,
    write_results,
)

__all__ = [
    "Campaign",
    "CampaignResult",
    "ConvergenceResult",
    "InputError",
    "Model",
    "Params",
    "ParamsTable",
    "Reference",
    "Robot",
    "RobotController",
    "RobotRunResult",
    "RobotScenario",
    "RobotSimulation",
    "RunResult",
    "Scenario",
    "Tuning",
    "TuningResult",
    "__version__",
    "convergence",
    "write_results",
]
