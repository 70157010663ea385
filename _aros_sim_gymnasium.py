"""Registers aros-sim's Gymnasium ids as soon as a program imports ``gymnasium``.

Gymnasium 1.x no longer loads the ``gymnasium.envs`` entry points of installed packages, so
``gymnasium.make("ARoS/ReachGrasp-v0")`` would need ``import aros_sim`` first. Instead,
``aros_sim-gymnasium.pth``, installed into site-packages beside this module, imports this
module at interpreter start. All that does is put a finder at the front of ``sys.meta_path``
that answers for ``gymnasium`` alone: nothing else is imported, and a program that never
imports Gymnasium pays only a string comparison per import. Right after ``gymnasium`` has
finished importing, :func:`aros_sim.envs.register_envs` adds the ids with string entry
points (the environment modules, and MuJoCo, are imported only by ``gymnasium.make``).

``import aros_sim`` uses the same hook (through ``register_envs``), so that importing
aros_sim does not import Gymnasium. If aros_sim is gone (half uninstalled), Gymnasium imports
as if this hook were not there.
"""

from __future__ import annotations

import sys

_TARGET = "gymnasium"


def _register() -> None:
    try:
        from aros_sim.envs import register_envs

        register_envs()
    except ModuleNotFoundError as exc:
        if (exc.name or "").partition(".")[0] != "aros_sim":
            _warn(exc)
    except Exception as exc:  # noqa: BLE001 - a bug of ours must not break `import gymnasium`
        _warn(exc)


def _warn(exc: BaseException) -> None:
    import warnings

    warnings.warn(f"aros-sim could not register its Gymnasium ids: {exc!r}", stacklevel=1)


class _RegisteringLoader:
    """Runs ``gymnasium``'s own loader, then gives the module its loader back and registers."""

    def __init__(self, loader) -> None:
        self._loader = loader

    def __getattr__(self, name: str):
        return getattr(self._loader, name)

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module) -> None:
        try:
            self._loader.exec_module(module)
        finally:
            module.__loader__ = self._loader
            if module.__spec__ is not None:
                module.__spec__.loader = self._loader
        uninstall()
        _register()


class _GymnasiumFinder:
    """A ``sys.meta_path`` finder that only wraps the loader the other finders give gymnasium."""

    def find_spec(self, fullname: str, path=None, target=None):
        if fullname != _TARGET:
            return None
        for finder in sys.meta_path:
            find = getattr(finder, "find_spec", None)
            if finder is self or find is None:
                continue
            spec = find(fullname, path, target)
            if spec is not None:
                break
        else:
            return None
        if spec.loader is not None and hasattr(spec.loader, "exec_module"):
            spec.loader = _RegisteringLoader(spec.loader)
        return spec


_FINDER = _GymnasiumFinder()


def install() -> None:
    """Register now if Gymnasium is already imported, else when it is; idempotent."""
    if _TARGET in sys.modules:
        _register()
    elif _FINDER not in sys.meta_path:
        sys.meta_path.insert(0, _FINDER)


def uninstall() -> None:
    while _FINDER in sys.meta_path:
        sys.meta_path.remove(_FINDER)


install()
