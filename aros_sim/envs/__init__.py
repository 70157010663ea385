"""Gymnasium environments of aros-sim, registered under the ``ARoS`` namespace.

- ``ARoS/ReachGrasp-v0`` (:class:`aros_sim.envs.reach_grasp.ReachGraspEnv`): joint-level reach,
  grasp and lift of one object with the right arm.
- ``ARoS/ToyVehicle-v0`` (:mod:`aros_sim.envs.toy_vehicle`): the task-level toy-vehicle
  construction, one planned and executed movement per step.

:func:`register_envs` may be called any number of times; it registers the ids once
``gymnasium`` is imported, not before. The package installs ``aros_sim-gymnasium.pth`` and the
``_aros_sim_gymnasium`` hook into site-packages, which call it when a program imports
``gymnasium`` (Gymnasium 1.x no longer reads the ``gymnasium.envs`` entry point, which
pyproject.toml still declares for older versions), so ``gymnasium.make("ARoS/ReachGrasp-v0")``
works without importing aros_sim. Where site-packages hooks do not run (``python -S``, a
source tree on ``PYTHONPATH``), ``import aros_sim`` or the module-qualified id
``"aros_sim.envs:ARoS/ReachGrasp-v0"`` registers them.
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

import sys

REACH_GRASP_ID = "ARoS/ReachGrasp-v0"
TOY_VEHICLE_ID = "ARoS/ToyVehicle-v0"

#: id -> (entry point, max_episode_steps)
_ENVS: dict[str, tuple[str, int]] = {
    REACH_GRASP_ID: ("aros_sim.envs.reach_grasp:ReachGraspEnv", 300),
    TOY_VEHICLE_ID: ("aros_sim.envs.toy_vehicle:ToyVehicleEnv", 40),
}


def register_envs() -> None:
    """Make the ids known to Gymnasium: now if it is imported, else as soon as it is.

    Importing Gymnasium takes about a second, which ``import aros_sim`` (and so every ``aros``
    command and every sweep worker) should not pay; the import hook of ``_aros_sim_gymnasium``
    defers the registration until then. Ids already registered are left alone.
    """
    if "gymnasium" in sys.modules:
        _register_now()
        return
    try:
        import _aros_sim_gymnasium
    except ImportError:  # a copy of aros_sim without the hook module beside it
        _register_now()
    else:
        _aros_sim_gymnasium.install()


def _register_now() -> None:
    # From the registration module itself: an old Gymnasium calls the entry point while
    # `gymnasium` is still importing, before it binds `gymnasium.register`.
    from gymnasium.envs.registration import register, registry

    for env_id, (entry_point, max_steps) in _ENVS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps)


register_envs()

__all__ = ["REACH_GRASP_ID", "TOY_VEHICLE_ID", "register_envs"]
