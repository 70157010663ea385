"""Human-likeness measures on synthetic palm paths, their place in result.json and the sweep
summary, and the paper's tables as shipped data."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from aros_sim import metrics
from aros_sim.errors import ArosError
from aros_sim.metrics import MINIMUM_JERK_NJ, path_metrics

RATE_S = 0.002  # the recording's step (500 Hz physics)
START, DIRECTION = np.array([-0.2, 0.4, 1.0]), np.array([-0.3, 0.1, -0.2])


def _minjerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _reach(T: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, T + RATE_S / 2, RATE_S)
    return t, START + np.outer(_minjerk(t / T), DIRECTION)


def _from_speed(t: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """A straight path along DIRECTION with the given speed profile [m/s]."""
    steps = 0.5 * (speed[1:] + speed[:-1]) * np.diff(t)
    s = np.concatenate([[0.0], np.cumsum(steps)])
    return START + np.outer(s, DIRECTION / np.linalg.norm(DIRECTION))


@pytest.mark.parametrize("T", [1.0, 2.0])
def test_a_minimum_jerk_reach_has_one_unit_and_its_known_measures(T: float) -> None:
    """sqrt(360) and 1.875 are exact for the minimum-jerk profile (metrics' docstring); 1 %
    leaves room for the 15 ms smoothing, which costs 0.6 % (T = 1 s) and 0.2 % (T = 2 s)."""
    t, path = _reach(T)
    qd = np.outer(np.sin(np.pi * t / T), [0.5, -1.25, 0.1])
    m = path_metrics(t, path, qd)
    assert m.movement_units == 1
    assert m.normalized_jerk == pytest.approx(MINIMUM_JERK_NJ, rel=0.01)
    assert m.normalized_jerk < MINIMUM_JERK_NJ  # the low-pass only takes jerk away
    assert m.peak_to_mean_speed == pytest.approx(1.875, rel=0.01)
    length = float(np.linalg.norm(DIRECTION))
    assert m.path_length_m == pytest.approx(length, rel=1e-9)
    assert m.straight_distance_m == pytest.approx(length, rel=1e-9)
    assert m.mean_speed_m_s == pytest.approx(length / T, rel=1e-9)
    assert m.max_joint_speed_rad_s == pytest.approx(1.25, rel=1e-4)
    assert (m.t_start, m.t_end) == (0.0, pytest.approx(T))


def test_without_smoothing_the_normalised_jerk_is_sqrt_360() -> None:
    """Central differences at 500 Hz of the exact path: within 0.1 % of the analytic value
    (measured 0.01 %), so the 1 % above is the smoothing's and the definition is right."""
    t, path = _reach(1.0)
    assert path_metrics(t, path, smoothing_s=0.0).normalized_jerk == pytest.approx(
        MINIMUM_JERK_NJ, rel=1e-3)


def test_two_reaches_with_a_stop_count_two() -> None:
    t1, p1 = _reach(1.0)
    hold = np.repeat(p1[-1:], 100, axis=0)  # 0.2 s at rest
    t = np.arange(len(p1) * 2 + len(hold)) * RATE_S
    back = p1[-1] - (p1 - p1[0]) * 0.6  # a shorter second reach, back towards the start
    path = np.concatenate([p1, hold, back])
    m = path_metrics(t, path)
    assert m.movement_units == 2
    assert m.path_length_m == pytest.approx(1.6 * np.linalg.norm(DIRECTION), rel=1e-6)
    assert m.straight_distance_m == pytest.approx(0.4 * np.linalg.norm(DIRECTION), rel=1e-6)


@pytest.mark.parametrize(("ripple", "units"), [(0.08, 1), (0.3, None)])
def test_a_tremor_below_20_percent_adds_no_unit(ripple: float, units: int | None) -> None:
    """A 5 Hz tremor modulating a 2 s minimum-jerk speed by +-8 %: its ripples stand out by
    at most 2 x 8 % of the top speed, below the 20 % rule; by +-30 % they count (the rule can
    fail)."""
    T = 2.0
    t = np.arange(0.0, T + RATE_S / 2, RATE_S)
    bell = 30 * (t / T) ** 2 * (1 - t / T) ** 2 * 0.4 / T
    path = _from_speed(t, bell * (1 + ripple * np.sin(2 * np.pi * 5.0 * t)))
    m = path_metrics(t, path)
    if units is None:
        assert m.movement_units > 3
    else:
        assert m.movement_units == units


def test_prominence_is_measured_to_the_higher_of_the_two_dips() -> None:
    idx, prom = metrics.prominences(np.array([0.0, 1.0, 0.5, 0.9, 0.0]))
    assert idx.tolist() == [1, 3]
    assert prom == pytest.approx([1.0, 0.4])
    assert metrics.movement_units(np.array([1.0, 0.5, 0.9, 0.4])) == 2  # an edge counts
    assert metrics.movement_units(np.zeros(5)) == 0


def test_a_still_window_has_no_jerk_and_no_unit() -> None:
    t = np.arange(50) * RATE_S
    m = path_metrics(t, np.tile(START, (50, 1)))
    assert m.movement_units == 0 and m.normalized_jerk is None and m.path_length_m == 0.0
    short = path_metrics(t[:3], np.tile(START, (3, 1)))
    assert short.peak_speed_m_s is None and short.peak_to_mean_speed is None
    with pytest.raises(ArosError, match=r"\(n, 3\) positions"):
        path_metrics(t, np.zeros((len(t), 2)))


def test_attach_measures_movements_and_phases_on_their_arm() -> None:
    """The movement's window runs to t_motion_end; each phase gets its own; the arm picks the
    palm column and the joint speeds."""
    t, path = _reach(1.0)
    n = len(t) + 200  # 0.4 s of settling after the reach
    time = np.arange(n) * RATE_S
    palm = np.zeros((n, 2, 3))
    palm[:, 0] = START  # the right arm stays still
    palm[: len(t), 1] = path
    palm[len(t):, 1] = path[-1]
    qvel = np.zeros((n, 6))
    qvel[: len(t), 3] = 2.0  # the left arm's (dofs 3-5) joint speed
    qvel[:, 0] = 9.0  # the right arm's, not counted for a left-arm movement
    move = {"arm": "left", "t_start": 0.0, "t_end": time[-1], "t_motion_end": 1.0,
            "phases": [{"name": "first", "t_start": 0.0, "t_end": 0.5},
                       {"name": "second", "t_start": 0.5, "t_end": 1.0}]}
    metrics.attach_human_likeness([move], {"time": time, "palm": palm, "qvel": qvel},
                                  {"right": np.arange(3), "left": np.arange(3, 6)})
    hl = move["human_likeness"]
    assert hl["t_end"] == pytest.approx(1.0) and hl["movement_units"] == 1
    assert hl["peak_to_mean_speed"] == pytest.approx(1.875, rel=0.01)
    assert hl["max_joint_speed_rad_s"] == 2.0
    first, second = (p["human_likeness"] for p in move["phases"])
    half = 0.5 * np.linalg.norm(DIRECTION)  # the minimum-jerk path is symmetric in time
    assert first["path_length_m"] == pytest.approx(half, rel=1e-3)
    assert second["path_length_m"] == pytest.approx(half, rel=1e-3)
    assert first["movement_units"] == second["movement_units"] == 1


def test_sweep_summary_gives_median_and_p90_per_type() -> None:
    from aros_sim.sweep import summarise

    def move(kind: str, nj: float | None, units: int) -> dict:
        hl = {"movement_units": units, "normalized_jerk": nj, "path_length_m": 0.5,
              "straight_distance_m": 0.4, "peak_to_mean_speed": 1.9, "peak_speed_m_s": 0.8,
              "max_joint_speed_rad_s": 1.5}
        return {"type": kind, "success": True, "plan_success": True, "reachable": True,
                "verified_free": True, "collisions": 0, "grasp_success": True,
                "placement_error_m": 0.003, "plan_cpu_s": 0.01, "normalized_jerk": nj,
                "velocity_peaks": units, "human_likeness": hl}

    moves = [move("reach_to_grasp", float(v), 1 + (v > 25)) for v in range(20, 31)]
    moves.append(move("return_home", None, 0))
    s = summarise([{"index": 0, "success": True, "reachable": True, "movements": moves}])
    reach = s["human_likeness_by_type"]["reach_to_grasp"]
    assert reach["n"] == 11
    assert reach["normalized_jerk"] == {"median": 25.0, "p90": 29.0}
    assert reach["movement_units"]["median"] == 1.0
    home = s["human_likeness_by_type"]["return_home"]
    assert home["normalized_jerk"] == {"median": None, "p90": None}
    assert home["path_length_m"]["median"] == 0.5


def test_human_likeness_png_is_drawn_from_the_profiles(tmp_path: Path) -> None:
    import matplotlib.image

    from aros_sim.errors import RenderError
    from aros_sim.plots import plot_human_likeness

    t, path = _reach(1.0)
    s, v = metrics.normalised_speed(t, path, 0.0, 1.0)
    assert v.max() == pytest.approx(1.0)
    # Against Flash and Hogan's curve: within 1 % of v_max over the whole reach.
    assert np.abs(v - metrics.minimum_jerk_speed(s)).max() < 0.01
    measures = {"1. reach": path_metrics(t, path).to_dict()}
    out = plot_human_likeness({"reach to grasp": {"1. reach": (s, v)}}, measures,
                              tmp_path / "human_likeness.png")
    image = matplotlib.image.imread(out)
    assert image.shape[0] > 300 and image[..., :3].std() > 0.05  # drawn on, not blank
    with pytest.raises(RenderError, match="no movements"):
        plot_human_likeness({"empty": {}}, {}, tmp_path / "none.png")


# ---------------------------------------------------------------------- the paper's tables


def test_the_paper_tables_file_holds_the_published_numbers() -> None:
    """Spot checks against the paper's Tables 2 and 3 (as in the project's reference notes)."""
    from aros_sim.paper_tables import PROBLEMS, published

    doc = published()
    assert "Costa e Silva" in doc["source"]["paper"]
    p = doc["problems"]
    assert set(p) == set(PROBLEMS)
    assert (p["P2a"]["M_ineq"], p["P2a"]["n_ineq"], p["P2a"]["obj"], p["P2a"]["cpu_s"]) == (
        75, 439, 0.2465, 0.156)
    assert (p["P3a1"]["obj"], p["P3a2"]["obj"], p["P4a"]["obj"]) == (0.7525, 0.0495, 0.0719)
    assert (p["P3b"]["N"], p["P3b"]["N_T"], p["P3b"]["obj"], p["P3b"]["cpu_s"]) == (
        7, 20, 1.548, 1.123)
    assert (p["P1b"]["obj"], p["P2b"]["obj"], p["P4b"]["obj"]) == (3.663e-13, 1.338e-2,
                                                                   1.271e-15)
    assert p["P2b"]["M_ineq"] == 906 and p["P4b"]["n_ineq"] == 2425


def test_comparison_sets_ours_beside_the_paper() -> None:
    from aros_sim.paper_tables import comparison, format_comparison

    stats = {"N": 7, "N_T": 0, "M_eq": 3, "M_ineq": 11, "n_eq": 21, "n_ineq": 77,
             "obj": 24.65, "iterations": 3, "status": "Solve_Succeeded", "success": True}
    table = {"P2a": {"ours_ms": 3.0, "paper_ms": 40.0, "ours_stats": dict(stats, M_ineq=2),
                     "paper_stats": stats}}
    doc = comparison(table)
    row = doc["problems"]["P2a"]
    assert row["obj_ratio"] == pytest.approx(100.0)
    assert row["ours"]["M_ineq"] == 11 and row["ours"]["cpu_ms"] == 40.0
    assert row["ours_fast"]["cpu_ms"] == 3.0 and row["published"]["cpu_ms"] == 156.0
    assert doc["problems"]["P4a"]["ours"] is None and doc["problems"]["P4a"]["obj_ratio"] is None
    text = format_comparison(doc)
    assert "11/75" in text and "Costa e Silva" in text
    assert all(k in text for k in doc["problems"])
    json.dumps(doc)  # the bench's JSON carries it


def test_the_docs_explain_each_large_objective_difference() -> None:
    """docs/paper_comparison.md has a line for every problem whose objective differs by more
    than 10x in the bench run it quotes (the numbers are its table's)."""
    text = (Path(__file__).resolve().parent.parent / "docs" / "paper_comparison.md").read_text()
    rows = [line.split("|") for line in text.splitlines() if line.startswith("| P")]
    assert rows
    for cells in rows:
        key, ratio = cells[1].strip(), cells[4].strip()
        if ratio != "-" and abs(math.log10(float(ratio))) > 1:
            assert f"**{key}**" in text, key


# ---------------------------------------------------------------------- in a real run


def test_result_json_of_a_short_run_carries_the_measures(tmp_path: Path) -> None:
    """One request gesture (a 2 s movement), planned, simulated and written without
    rendering (about 2 s here): its entry has the measures, taken on the recorded motion."""
    from aros_sim.execute import Executor
    from aros_sim.outputs import write_run
    from aros_sim.scenario import MovementSpec, Scenario, Settings

    scenario = Scenario("request_only", Settings(), (), (),
                        (MovementSpec("request", "right", name="request"),))
    executor = Executor(scenario)
    result = executor.run()
    out = write_run(tmp_path / "run", executor, result, render=False, progress=False)
    doc = json.loads((out / "result.json").read_text())
    (move,) = doc["movements"]
    hl = move["human_likeness"]
    assert set(hl) == set(metrics.HumanLikeness.__dataclass_fields__)
    assert hl["movement_units"] == 1
    assert hl["t_end"] == pytest.approx(move["t_motion_end"], abs=RATE_S)
    # Minimum jerk in joint space, not quite in the palm's path: 1.83 measured, 1.875 ideal.
    assert 1.7 < hl["peak_to_mean_speed"] < 2.0
    traj = np.load(out / "trajectory.npz")
    sel = (traj["time"] >= move["t_start"]) & (traj["time"] <= move["t_motion_end"] + 1e-9)
    steps = np.linalg.norm(np.diff(traj["palm"][sel, 0], axis=0), axis=1)
    assert hl["path_length_m"] == pytest.approx(float(steps.sum()), rel=1e-9)
    assert hl["path_length_m"] > 0.05 and hl["max_joint_speed_rad_s"] > 0.05
    assert not (out / "human_likeness.png").exists()  # plots come with rendering only
