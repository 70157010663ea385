"""The wheel carries the assets, scenarios and type markers inside the package, and both a
wheel and an editable install register the Gymnasium ids without ``import aros_sim``."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PTH = "aros_sim-gymnasium.pth"

# Run in a fresh interpreter: Gymnasium alone must find the ids, and only when it is imported.
MAKE_WITHOUT_IMPORT = textwrap.dedent("""
    import sys
    loaded = sorted(m for m in ("aros_sim", "gymnasium", "mujoco") if m in sys.modules)
    assert not loaded, f"imported at interpreter start: {loaded}"
    import gymnasium
    assert "mujoco" not in sys.modules, "import gymnasium pulled in MuJoCo"
    env = gymnasium.make("ARoS/ReachGrasp-v0")
    env.reset(seed=0)
    assert type(env.unwrapped).__name__ == "ReachGraspEnv"
    import _aros_sim_gymnasium
    print(_aros_sim_gymnasium.__file__)
""")


def _run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
    """Run ``cmd`` without the caller's PYTHONPATH: a source tree on it (a worktree under
    test, say) would stand in for the installs these tests check (pip then reports the
    package as already there and installs nothing)."""
    env = kwargs.pop("env", None) or {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False,
                          env=env, **kwargs)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    r = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)])
    assert r.returncode == 0, r.stderr
    (path,) = out.glob("aros_sim-*.whl")
    return path


def _venv(path: Path) -> tuple[Path, Path]:
    """A virtual environment that sees this interpreter's packages; its python and purelib."""
    r = _run([sys.executable, "-m", "venv", "--system-site-packages", str(path)])
    assert r.returncode == 0, r.stderr
    python = path / "bin" / "python"
    purelib = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
    return python, Path(purelib.stdout.strip())


@pytest.mark.slow
def test_wheel_contains_assets(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for required in ("aros_sim/assets/aros.xml", "aros_sim/assets/scene.xml",
                     "aros_sim/assets/objects/wheel.xml", "aros_sim/assets/objects/nut.xml",
                     "aros_sim/assets/objects/column.xml",
                     "aros_sim/scenarios/toy_vehicle.toml", "aros_sim/py.typed",
                     "planners/py.typed", "aros_sim/envs/__init__.py",
                     PTH, "_aros_sim_gymnasium.py"):
        assert required in names, required
    entry = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(entry).decode()
    assert "aros = aros_sim.cli:main" in text and "gymnasium.envs" in text


def test_pth_hook_registers_on_gymnasium_import(tmp_path: Path) -> None:
    """The .pth file and its hook, run the way site.py runs them, without any install."""
    site_dir = tmp_path / "site"
    site_dir.mkdir()
    (site_dir / PTH).write_bytes((ROOT / PTH).read_bytes())
    # -S: this interpreter's own .pth files (an installed copy of ours) must not run.
    prelude = textwrap.dedent(f"""
        import site, sys
        sys.path[:0] = [{str(ROOT)!r}]
        sys.path += [{sysconfig.get_paths()['purelib']!r}]
        site.addsitedir({str(site_dir)!r})
    """)
    r = _run([sys.executable, "-S", "-c", prelude + MAKE_WITHOUT_IMPORT])
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(ROOT / "_aros_sim_gymnasium.py")
    # Without the .pth file, Gymnasium does not know the ids: the check above can fail.
    r = _run([sys.executable, "-S", "-c", prelude.replace("site.addsitedir", "print")
              + MAKE_WITHOUT_IMPORT])
    assert r.returncode != 0 and "Namespace ARoS not found" in r.stderr, r.stderr
    # aros_sim gone (half uninstalled), the hook still there: Gymnasium imports as usual.
    gone = prelude + textwrap.dedent("""
        sys.modules["aros_sim"] = None
        import gymnasium
        assert "ARoS/ReachGrasp-v0" not in gymnasium.registry
        print(gymnasium.make("CartPole-v1").spec.id)
    """)
    r = _run([sys.executable, "-S", "-W", "error", "-c", gone])
    assert r.returncode == 0 and r.stdout.strip() == "CartPole-v1", r.stderr
    # The hook module gone (an editable install whose source tree was removed): no noise.
    (site_dir / PTH).write_text((ROOT / PTH).read_text().replace("_aros_sim_gymnasium",
                                                                   "_aros_sim_missing"))
    r = _run([sys.executable, "-S", "-c", prelude + "import gymnasium"])
    assert r.returncode == 0 and r.stderr == "", r.stderr


@pytest.mark.slow
def test_wheel_install_makes_envs_without_import(wheel: Path, tmp_path: Path) -> None:
    python, purelib = _venv(tmp_path / "venv")
    r = _run([str(python), "-m", "pip", "install", "--no-deps", "-q", str(wheel)])
    assert r.returncode == 0, r.stderr
    assert (purelib / PTH).is_file()
    r = _run([str(python), "-c", MAKE_WITHOUT_IMPORT], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert Path(r.stdout.strip()) == purelib / "_aros_sim_gymnasium.py"


@pytest.mark.slow
def test_editable_install_makes_envs_without_import(tmp_path: Path) -> None:
    """``pip install -e .``, as the README says, in a throwaway environment."""
    python, purelib = _venv(tmp_path / "venv")
    r = _run([str(python), "-m", "pip", "install", "--no-deps", "-q", "-e", str(ROOT)])
    assert r.returncode == 0, r.stderr
    assert (purelib / PTH).is_file()
    r = _run([str(python), "-c", MAKE_WITHOUT_IMPORT], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert Path(r.stdout.strip()) == ROOT / "_aros_sim_gymnasium.py"


def test_import_aros_sim_defers_registration_to_gymnasium_import() -> None:
    """``import aros_sim`` (every ``aros`` command, every sweep worker) skips Gymnasium's import."""
    code = textwrap.dedent("""
        import sys
        import aros_sim
        assert "gymnasium" not in sys.modules, "import aros_sim imported gymnasium"
        import gymnasium
        assert "ARoS/ReachGrasp-v0" in gymnasium.registry
        assert "ARoS/ToyVehicle-v0" in gymnasium.registry
    """)
    r = _run([sys.executable, "-c", code], cwd=ROOT)
    assert r.returncode == 0, r.stderr
