"""Gymnasium environments of aros-sim, registered under the ``ARoS`` namespace.

- ``ARoS/ReachGrasp-v0`` (:class:`aros_sim.envs.reach_grasp.ReachGraspEnv`): joint-level reach,
  grasp and lift of one object with the right arm.
- ``ARoS/ToyVehicle-v0`` (:mod:`aros_sim.envs.toy_vehicle`): the task-level toy-vehicle
  construction, one planned and executed movement per step.

Gymnasium 1.x conventions: ``import aros_sim`` registers the ids (this module's
:func:`register_envs`), and the module-qualified id ``"aros_sim:ARoS/ReachGrasp-v0"`` makes
Gymnasium import aros_sim itself, so it works in a fresh interpreter. The ids use string
entry points: the environment modules, and MuJoCo, are imported only by ``gymnasium.make``.

Usage::

    import gymnasium
    import aros_sim

    gymnasium.register_envs(aros_sim)  # optional: keeps linters from calling the import unused
    env = gymnasium.make("ARoS/ReachGrasp-v0", render_mode="rgb_array")
    # or, without the import: gymnasium.make("aros_sim:ARoS/ReachGrasp-v0")
    obs, info = env.reset(seed=0)
    demo = env.unwrapped.expert_demo()  # the planner's demonstration for this episode
    for action in demo.actions:
        obs, reward, terminated, truncated, info = env.step(action)

Datasets of demonstrations: ``scripts/make_demos.py``; steps per second:
``scripts/bench_env.py``.
"""

from __future__ import annotations

REACH_GRASP_ID = "ARoS/ReachGrasp-v0"
TOY_VEHICLE_ID = "ARoS/ToyVehicle-v0"

#: id -> (entry point, max_episode_steps)
_ENVS: dict[str, tuple[str, int]] = {
    REACH_GRASP_ID: ("aros_sim.envs.reach_grasp:ReachGraspEnv", 300),
    TOY_VEHICLE_ID: ("aros_sim.envs.toy_vehicle:ToyVehicleEnv", 40),
}


def register_envs() -> None:
    """Make the ids known to Gymnasium; ids already registered are left alone.

    Imports Gymnasium's registry (a few tenths of a second), not the environments.
    """
    from gymnasium.envs.registration import register, registry

    for env_id, (entry_point, max_steps) in _ENVS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps)


register_envs()

__all__ = ["REACH_GRASP_ID", "TOY_VEHICLE_ID", "register_envs"]
