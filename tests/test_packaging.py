"""The wheel carries the assets, scenarios and type markers inside the package."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_wheel_contains_assets(tmp_path: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                        str(tmp_path), str(ROOT)], capture_output=True, text=True, timeout=600,
                       check=False)
    assert r.returncode == 0, r.stderr
    (wheel,) = tmp_path.glob("aros_sim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for required in ("aros_sim/assets/aros.xml", "aros_sim/assets/scene.xml",
                     "aros_sim/assets/objects/wheel.xml", "aros_sim/assets/objects/nut.xml",
                     "aros_sim/assets/objects/column.xml",
                     "aros_sim/scenarios/toy_vehicle.toml", "aros_sim/py.typed",
                     "planners/py.typed", "aros_sim/envs/__init__.py"):
        assert required in names, required
    entry = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(entry).decode()
    assert "aros = aros_sim.cli:main" in text and "gymnasium.envs" in text
