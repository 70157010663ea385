"""Randomised sweeps: deterministic, valid scenes; the summary (the human-likeness measures
are tested in test_metrics.py)."""

from __future__ import annotations

import mujoco
import pytest

from aros_sim import model as aros_model
from aros_sim import sweep
from aros_sim.sweep import random_scenario, summarise
from aros_sim.world import check_placement, compile_world


def test_scenes_are_deterministic_and_valid() -> None:
    assert random_scenario(3, 7) == random_scenario(3, 7)
    assert random_scenario(3, 7) != random_scenario(3, 8)
    kinds = set()
    for i in range(20):
        s = random_scenario(1, i)
        kinds.add(s.objects[0].kind)
        _, model = compile_world(s)
        data = mujoco.MjData(model)
        aros_model.reset_home(model, data)
        check_placement(model, data, s)  # nothing starts inside anything
    assert {"wheel", "box"} <= kinds
    for n in (1, 2, 3, 10, 30):  # slot insertions: at least a third of any sweep
        scenes = [random_scenario(1, i) for i in range(n)]
        inserts = [s for s in scenes if s.movements[1].slot and not s.objects[0].held_by_human]
        assert 3 * len(inserts) >= n
    kinds = {s.objects[0].kind for s in inserts}
    assert kinds == {"wheel", "nut", "column"}, kinds  # every kind, in 30 scenes
    assert all(s.movements[0].arm == "auto" and s.movements[0].grip is None for s in inserts)


def test_summary_counts_disagreements() -> None:
    move = {"type": "reach_to_grasp", "success": False, "plan_success": True,
            "reachable": True, "verified_free": True, "collisions": 1, "grasp_success": False,
            "placement_error_m": None, "plan_cpu_s": 0.01, "normalized_jerk": 20.0,
            "velocity_peaks": 1}
    runs = [{"index": 0, "success": False, "reachable": True, "movements": [move]}]
    s = summarise(runs)
    assert s["verified_free_but_collided"] == 1 and s["collision_rate_pct"] == 100.0
    assert s["reachable_success_rate_pct"] == 0.0


def _doc() -> dict:
    runs = [{"index": 0, "success": True, "reachable": True, "movements": []}]
    summary = summarise(runs)
    summary["seed"] = 0
    return {"summary": summary, "runs": runs}


def test_interrupted_write_leaves_no_partial_files(tmp_path, monkeypatch) -> None:
    def interrupted_plot(path, doc) -> None:
        path.write_bytes(b"half a PNG")
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep, "_plot", interrupted_plot)
    with pytest.raises(KeyboardInterrupt):
        sweep.write_sweep(tmp_path / "new", _doc())
    assert not (tmp_path / "new").exists()  # the folder it made is gone again
    old = tmp_path / "old"
    old.mkdir()
    (old / "sweep.json").write_text('{"previous": true}')
    with pytest.raises(KeyboardInterrupt):
        sweep.write_sweep(old, _doc())
    assert [p.name for p in old.iterdir()] == ["sweep.json"]  # no hidden temporary files
    assert (old / "sweep.json").read_text() == '{"previous": true}'


def test_write_sweep_writes_both_files(tmp_path) -> None:
    sweep.write_sweep(tmp_path / "out", _doc())
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["sweep.json", "sweep.png"]
    assert (tmp_path / "out" / "sweep.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "index"), [(1, 37), (1, 40), (1, 11), (0, 9)])
def test_scenes_that_once_failed_now_succeed(seed: int, index: int) -> None:
    """Regressions from sweeps (their pick-and-place scenes, as numbered before slot
    insertions were drawn too), each planned, executed and judged in physics:

    - 1/40: a 5 cm box. The hand's tilt (within the orientation tolerance) about the palm
      put the fingertips 6 mm off the box, and the reach's last 8 % swept a fingertip
      1.5 mm over its top (then the verification called touching the target there
      intended); in physics the fingers landed on the box.
    - 1/37: a wheel lying flat, lifted a fraction of a millimetre by the squeeze, so it had
      no support to be lifted off and the transport started by dragging it.
    - 1/11: a wheel taken from the partner and put on the axle; backing off, the fingers
      went from where the release left each to the plan's mean, into the base plate.
    - 0/9: a wheel put down beside the base plate; the unverified withdrawal took a
      finger into the plate's edge (physics found it, the plan's check had not looked).
    """
    out = sweep.run_one(seed, index, sweep.pick_and_place_scenario(seed, index))
    assert out["reachable"], out
    assert out["success"], out["movements"]
    assert all(m["collisions"] == 0 for m in out["movements"])
