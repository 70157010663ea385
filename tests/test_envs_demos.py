"""Tests of ``scripts/make_demos.py``: the dataset's layout and that it replays exactly."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from aros_sim.envs.reach_grasp import ReachGraspEnv

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "make_demos.py"


def _load_script():  # noqa: ANN202
    spec = importlib.util.spec_from_file_location("make_demos", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_parse_seeds() -> None:
    make_demos = _load_script()
    assert make_demos.parse_seeds("0-3,7, 9") == [0, 1, 2, 3, 7, 9]
    with pytest.raises(Exception, match="no seeds"):
        make_demos.parse_seeds(" , ")


@pytest.mark.slow
def test_a_dataset_of_two_seeds_replays_exactly(tmp_path: Path) -> None:
    out = tmp_path / "demos.npz"
    assert _load_script().main(["--seeds", "0,1", "--out", str(out)]) == 0
    data = np.load(out)
    n = len(data["actions"])
    assert data["observations"].shape == data["next_observations"].shape == (n, 54)
    assert data["actions"].shape == (n, 11) and data["rewards"].shape == (n,)
    assert data["episode_length"].sum() == n
    assert list(data["seeds"]) == [0, 1] and data["episode_success"].all()
    meta = json.loads(str(data["metadata"]))
    assert meta["env_id"] == "ARoS/ReachGrasp-v0" and meta["skipped_seeds"] == []
    # Replaying episode 1's actions from its seed reproduces its observations bit for bit.
    env = ReachGraspEnv()
    first = data["episode_id"] == 1
    obs, _ = env.reset(seed=1)
    np.testing.assert_array_equal(obs, data["observations"][first][0])
    replayed = [env.step(a)[0] for a in data["actions"][first]]
    np.testing.assert_array_equal(np.array(replayed), data["next_observations"][first])
    env.close()
