"""Packaging by the book: pyproject.toml only, the wheel carries the assets inside the
packages, and the Gymnasium ids follow Gymnasium 1.x conventions (``import aros_sim``
registers them; ``"aros_sim:ARoS/..."`` makes Gymnasium import it)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# Run in a fresh interpreter, with nothing imported beforehand.
MAKE_QUALIFIED = textwrap.dedent("""
    import sys
    import gymnasium
    assert "aros_sim" not in sys.modules, "something imported aros_sim before make"
    env = gymnasium.make("aros_sim:ARoS/ReachGrasp-v0")
    env.reset(seed=0)
    assert type(env.unwrapped).__name__ == "ReachGraspEnv"
    import aros_sim
    print(aros_sim.__file__)
""")

IMPORT_REGISTERS = textwrap.dedent("""
    import sys
    import aros_sim
    assert "mujoco" not in sys.modules, "import aros_sim imported MuJoCo"
    import gymnasium
    assert "ARoS/ReachGrasp-v0" in gymnasium.registry
    assert "ARoS/ToyVehicle-v0" in gymnasium.registry
    gymnasium.register_envs(aros_sim)
    assert "mujoco" not in sys.modules, "registering imported MuJoCo"
    env = gymnasium.make("ARoS/ToyVehicle-v0")
    assert "mujoco" in sys.modules
    print(aros_sim.__file__)
""")


def _run(cmd: list[str], env_extra: dict[str, str] | None = None,
         **kwargs) -> subprocess.CompletedProcess:
    """Run ``cmd`` without the caller's PYTHONPATH (a source tree on it would stand in for
    the install under test), plus ``env_extra``."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(env_extra or {})
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False,
                          env=env, **kwargs)


def test_pyproject_is_the_only_build_file() -> None:
    for name in ("setup.py", "setup.cfg", "MANIFEST.in"):
        assert not (ROOT / name).exists(), name
    assert not list(ROOT.glob("*.pth")) and not list(ROOT.glob("*.py"))


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    r = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)])
    assert r.returncode == 0, r.stderr
    (path,) = out.glob("aros_sim-*.whl")
    return path


@pytest.mark.slow
def test_wheel_holds_the_packages_and_their_data_only(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for required in ("aros_sim/assets/aros.xml", "aros_sim/assets/scene.xml",
                     "aros_sim/assets/objects/wheel.xml", "aros_sim/assets/objects/nut.xml",
                     "aros_sim/assets/objects/column.xml",
                     "aros_sim/scenarios/toy_vehicle.toml", "aros_sim/py.typed",
                     "aros_sim/data/paper_tables.toml",
                     "planners/py.typed", "aros_sim/envs/__init__.py"):
        assert required in names, required
    top = {n.split("/")[0] for n in names}
    assert top == {"aros_sim", "planners", next(t for t in top if t.endswith(".dist-info"))}, top
    entry = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(entry).decode()
    assert "aros = aros_sim.cli:main" in text
    assert "gymnasium" not in text  # no plugin entry point: Gymnasium 1.x does not read them


@pytest.mark.slow
def test_installed_wheel_registers_and_makes_the_envs(wheel: Path, tmp_path: Path) -> None:
    """The wheel unpacked into a folder of its own, ahead of everything on sys.path: the
    packages, their assets and the ids come from the wheel, not from this source tree."""
    target = tmp_path / "site"
    r = _run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
              str(target), str(wheel)])
    assert r.returncode == 0, r.stderr
    for code in (MAKE_QUALIFIED, IMPORT_REGISTERS):
        r = _run([sys.executable, "-c", code], {"PYTHONPATH": str(target)}, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert Path(r.stdout.strip()) == target / "aros_sim" / "__init__.py"


def test_this_install_registers_and_makes_the_envs(tmp_path: Path) -> None:
    """The installed package (``pip install -e .`` in CI), from outside the source tree."""
    for code in (MAKE_QUALIFIED, IMPORT_REGISTERS):
        r = _run([sys.executable, "-c", code], cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert Path(r.stdout.strip()).name == "__init__.py"


def test_without_the_import_gymnasium_does_not_know_the_ids(tmp_path: Path) -> None:
    """No hook registers anything behind the user's back: the checks above can fail."""
    code = textwrap.dedent("""
        import sys
        import gymnasium
        assert "ARoS/ReachGrasp-v0" not in gymnasium.registry
        assert "aros_sim" not in sys.modules
        try:
            gymnasium.make("ARoS/ReachGrasp-v0")
        except gymnasium.error.NamespaceNotFound:
            print("not found")
    """)
    r = _run([sys.executable, "-c", code], cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == "not found", r.stderr
