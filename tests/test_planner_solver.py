"""Solver settings: the paper's options, exact Hessian by default, structures built once."""

import mujoco
import numpy as np
import pytest
from test_planner_models import aros_like_xml

from aros_sim.robot import arm_description
from planners import obstacles as ob
from planners.errors import InvalidInputError
from planners.nlp import ipopt_options
from planners.planner import ArmPlanner
from planners.settings import PlannerSettings, SolverSettings

Q0 = np.radians([-137.5, -77.94, 106.59, -95.42, -43.28, -64, 47.97, 0, 70])
QF = np.radians([-60.0, -40.0, 40.0, -70.0, 0.0, -30.0, 0.0, 0, 20])


def test_paper_setting_is_lbfgs_with_defaults_and_quiet():
    opts = ipopt_options(SolverSettings(mode="paper"), 1e-8)
    assert opts["ipopt.hessian_approximation"] == "limited-memory"
    assert opts["ipopt.print_level"] == 0 and opts["print_time"] == 0
    assert not any(k.startswith("ipopt.warm_start") or k == "ipopt.tol" for k in opts)
    fast = ipopt_options(SolverSettings(), 1e-8)
    assert "ipopt.hessian_approximation" not in fast  # exact Hessian


def test_unknown_mode_lists_modes():
    with pytest.raises(InvalidInputError, match="fast, paper"):
        SolverSettings(mode="turbo")


def test_structure_built_once_and_reused_when_obstacles_move():
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    planner = ArmPlanner(model, arm_description(model, "right"), verify=False)
    table = ob.from_names(model, data, ["table_top"])[0]
    first = planner.request(Q0, QF, [table], data)
    solver = next(iter(planner._bounce_cache.values())).nlp.solver
    moved = ob.Obstacle(table.name, table.kind, table.position + [0.02, 0.0, 0.0],
                        table.rotation, table.half_sizes, table.geoms)
    second = planner.request(Q0, QF, [moved], data)
    assert first.success and second.success
    assert len(planner._bounce_cache) == 1  # the moved table is a new parameter value only
    assert next(iter(planner._bounce_cache.values())).nlp.solver is solver


def test_settings_defaults_reproduce_the_paper():
    s = PlannerSettings()
    assert (s.T, s.tb, s.delta, s.n_t, s.lambdas) == (1.0, 0.5, 1e-2, 10, None)
    assert s.solver.mode == "fast"
