"""Build steps that pyproject.toml cannot express: ship ``aros_sim-gymnasium.pth``.

Everything else is declared in pyproject.toml. The .pth file must sit at the root of
site-packages (next to the ``_aros_sim_gymnasium`` module it imports) for
``gymnasium.make("ARoS/ReachGrasp-v0")`` to work without ``import aros_sim``: Gymnasium 1.x
no longer reads the ``gymnasium.envs`` entry point. setuptools installs no such file by
itself, so it is added to a regular wheel by ``build_py`` and to the wheel of an editable
install (``pip install -e .``) by ``editable_wheel``. ``tests/test_packaging.py`` checks both.
"""

from __future__ import annotations

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.command.editable_wheel import editable_wheel

PTH = "aros_sim-gymnasium.pth"
PTH_SOURCE = Path(__file__).resolve().parent / PTH


class BuildPyWithPth(build_py):
    """``build_py`` that also puts the .pth file at the root of the wheel."""

    def run(self) -> None:
        super().run()
        if not self.editable_mode:  # an editable wheel gets it from EditableWheelWithPth
            self.copy_file(str(PTH_SOURCE), str(Path(self.build_lib, PTH)), preserve_mode=False)


class _StrategyWithPth:
    """Wraps setuptools' editable strategy (a .pth file or a finder) to add our .pth file."""

    def __init__(self, strategy) -> None:
        self._strategy = strategy

    def __enter__(self):
        self._strategy.__enter__()
        return self

    def __exit__(self, *exc_info):
        return self._strategy.__exit__(*exc_info)

    def __call__(self, wheel, files, mapping) -> None:
        self._strategy(wheel, files, mapping)
        wheel.writestr(PTH, PTH_SOURCE.read_bytes())


class EditableWheelWithPth(editable_wheel):
    """``editable_wheel`` whose wheel also holds the .pth file (setuptools >= 64)."""

    def _select_strategy(self, *args, **kwargs):
        return _StrategyWithPth(super()._select_strategy(*args, **kwargs))


setup(cmdclass={"build_py": BuildPyWithPth, "editable_wheel": EditableWheelWithPth})
