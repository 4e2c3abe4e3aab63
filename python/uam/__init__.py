"""uam: a quadrotor carrying a two-joint arm, from Python.

The fast, tested Rust core of `uam` on numpy arrays:

- :class:`Params` -- the vehicle's parameter set (``Params.default()``, ``Params.load(path)``,
  attributes, ``replace(**changes)``);
- :class:`Model` -- the 8-DOF Euler-Lagrange model of Riache, Kidouche & Rezoug (2019), [P]
  eqs. (1)-(3): mass matrix, Coriolis matrix, gravity, forward dynamics, end effector and
  energy, on one state ``(8,)`` or a batch ``(N, 8)``;
- :class:`InputError` -- bad files and values (a ``ValueError`` with the ``file:line:col``
  text of the ``uam`` command).

Coordinates are ``xi = [x, y, z, phi, theta, psi, eta1, eta2]`` (m, rad). SI units
throughout.
"""

from ._uam import (
    InputError,
    Model,
    Params,
    ParamsTable,
    __version__,
    _params_from_json,
)

__all__ = [
    "InputError",
    "Model",
    "Params",
    "ParamsTable",
    "__version__",
]
