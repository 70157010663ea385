"""A box is put down by the turn of its seat frame nearest the box's own frame now (the
same footprint, the least wrist rotation): a half turn, or a quarter turn on a square
base."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from aros_sim.execute import Executor
from aros_sim.sweep import pick_and_place_scenario


def _rz(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1))))


@pytest.mark.parametrize("size,offset,expect", [
    ((0.05, 0.03, 0.06), 170.0, -10.0),  # oblong base: a half turn only
    ((0.05, 0.03, 0.06), 100.0, -80.0),  # ... not a quarter turn (that would be 10)
    ((0.05, 0.05, 0.06), 100.0, 10.0),  # square base: a quarter turn too
    ((0.05, 0.05, 0.06), 20.0, 20.0),  # already the nearest
])
def test_a_box_seat_turns_by_its_symmetry_to_the_nearest_frame(size, offset, expect):
    sc = pick_and_place_scenario(0, 0)  # a box on the table
    assert sc.objects[0].kind == "box"
    sc = replace(sc, objects=(replace(sc.objects[0], size=size),))
    ex = Executor(sc)
    obj = ex.model.body("target").id
    now = ex.data.xmat[obj].reshape(3, 3).copy()
    seat = now @ _rz(offset)
    got = ex.planner._nearest_box_yaw(ex.data, obj, seat)
    np.testing.assert_allclose(got, now @ _rz(expect), atol=1e-9)
    np.testing.assert_allclose(got[:, 2], seat[:, 2], atol=1e-12)  # the same seat axis
    assert _angle(now, got) <= _angle(now, seat) + 1e-9
