"""Grasp families of a standing nut: the flat pinch from above (fingers on two flats, both
faces free, for an axle behind a seated wheel); none for a lying one."""

import math

import numpy as np
import pytest

from aros_sim.planning import FLAT_PINCH_RISE, UP, grasp_frames


def _standing(axis: np.ndarray, roll_deg: float) -> np.ndarray:
    """A nut's rotation with its axis ``axis`` (level) and its first flat's normal (local x)
    ``roll_deg`` from straight down, turned about the axis."""
    down = -UP
    side = np.cross(axis, down)
    a = math.radians(roll_deg)
    x = math.cos(a) * down + math.sin(a) * side
    return np.column_stack([x, np.cross(axis, x), axis])


@pytest.mark.parametrize(("roll", "tilts", "pairs"), [(0.0, {30.0}, 2), (30.0, {0.0, 60.0}, 3)])
def test_a_standing_nut_is_pinched_across_two_flats_from_above(roll, tilts, pairs):
    # On a flat (roll 0): the flat pairs at 60 deg from its support, the palm 30 deg from
    # vertical; on a corner (roll 30): the side flats from straight above, and the others
    # 60 deg from it. Never the pair across its top and bottom (a finger under the nut).
    axis = np.array([math.cos(0.7), math.sin(0.7), 0.0])
    pos = np.array([-0.6, 0.4, 0.95])
    rot = _standing(axis, roll)
    flats = [f for f in grasp_frames("nut", pos, rot) if f.name.startswith("flat pinch")]
    normals = [rot @ np.array([math.cos(a), math.sin(a), 0.0]) for a in np.radians([0, 60, 120])]
    seen = set()
    for f in flats:
        assert abs(f.closing @ axis) < 1e-12 and abs(f.closing @ f.approach) < 1e-12
        assert max(abs(f.closing @ n) for n in normals) == pytest.approx(1.0, abs=1e-12)
        assert abs(f.approach @ axis) < 1e-12 and f.approach @ UP < 0  # from above
        tilt = math.degrees(math.acos(-f.approach @ UP))
        seen.add(round(tilt))
        # the fingers' line FLAT_PINCH_RISE up the flats from their middles
        np.testing.assert_allclose(f.centre, pos - FLAT_PINCH_RISE * f.approach, atol=1e-12)
        assert f.radius == pytest.approx(0.05 * math.cos(math.pi / 6))  # across flats
        assert f.grips == ("precision",)
    assert seen == tilts
    assert len(flats) == 2 * pairs  # each pair either way round


def test_a_lying_nut_has_no_flat_pinch():
    frames = grasp_frames("nut", np.array([-0.6, 0.4, 0.92]), np.eye(3))
    assert frames and not any(f.name.startswith("flat pinch") for f in frames)
    assert all(np.allclose(f.approach, -UP) for f in frames)
