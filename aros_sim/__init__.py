"""aros-sim: ARoS, the anthropomorphic robot of the University of Minho, in MuJoCo.

Human-like arm and hand movements are planned by the robot-agnostic :mod:`planners` package
(Eq. 1 of Costa e Silva et al., Pa/Pb nonlinear programs solved by IPOPT) and checked in
MuJoCo physics here.
"""

from __future__ import annotations

__version__ = "0.1.0"

# Gymnasium 1.x conventions: importing the package registers the ids ARoS/ReachGrasp-v0 and
# ARoS/ToyVehicle-v0 (string entry points: MuJoCo loads on gymnasium.make).
from aros_sim.envs import register_envs as _register_envs  # noqa: E402

_register_envs()
