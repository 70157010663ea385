"""Gymnasium environments of aros-sim, registered under the ``ARoS`` namespace.

- ``ARoS/ReachGrasp-v0`` (:class:`aros_sim.envs.reach_grasp.ReachGraspEnv`): joint-level reach,
  grasp and lift of one object with the right arm.
- ``ARoS/ToyVehicle-v0`` (:mod:`aros_sim.envs.toy_vehicle`): the task-level toy-vehicle
  construction, one planned and executed movement per step.

:func:`register_envs` may be called any number of times. It runs when ``gymnasium`` is
imported, through the ``aros_sim-gymnasium.pth`` file and the ``_aros_sim_gymnasium`` hook that
the package installs into site-packages (Gymnasium 1.x no longer reads the ``gymnasium.envs``
entry point, which pyproject.toml still declares for older versions), so
``gymnasium.make("ARoS/ReachGrasp-v0")`` works without importing aros_sim. Where site-packages
hooks do not run (``python -S``, a source tree on ``PYTHONPATH``), ``import aros_sim`` or the
module-qualified id ``"aros_sim.envs:ARoS/ReachGrasp-v0"`` registers them.
Environment modules are imported only when an environment is made.

Usage::

    import gymnasium

    env = gymnasium.make("ARoS/ReachGrasp-v0", render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    demo = env.unwrapped.expert_demo()  # the planner's demonstration for this episode
    for action in demo.actions:
        obs, reward, terminated, truncated, info = env.step(action)

Datasets of demonstrations: ``scripts/make_demos.py``; steps per second:
``scripts/bench_env.py``.
"""

from __future__ import annotations

import gymnasium

REACH_GRASP_ID = "ARoS/ReachGrasp-v0"
TOY_VEHICLE_ID = "ARoS/ToyVehicle-v0"

#: id -> (entry point, max_episode_steps)
_ENVS: dict[str, tuple[str, int]] = {
    REACH_GRASP_ID: ("aros_sim.envs.reach_grasp:ReachGraspEnv", 300),
    TOY_VEHICLE_ID: ("aros_sim.envs.toy_vehicle:ToyVehicleEnv", 40),
}


def register_envs() -> None:
    """Register the ARoS environments with Gymnasium; a no-op for ids already registered."""
    for env_id, (entry_point, max_steps) in _ENVS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps)


register_envs()

__all__ = ["REACH_GRASP_ID", "TOY_VEHICLE_ID", "register_envs"]
