"""Planning work on more cores (aros_sim.parallel): a map over forked copies of the process
gives the results of a plain map, whichever process computed them; a grasp choice scored
in two processes is the same choice, with the same report."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from aros_sim.parallel import can_fork, fork_map

pytestmark = pytest.mark.skipif(not can_fork(), reason="no os.fork here")


def test_results_come_back_in_order_and_from_more_than_one_process():
    parent = os.getpid()
    got = fork_map(lambda x: (x * x, os.getpid()), list(range(40)), workers=2)
    assert [v for v, _ in got] == [x * x for x in range(40)]

    def slow(x: int) -> int:  # items that take a while: the child starts before all are gone
        time.sleep(0.005)
        return os.getpid()

    pids = set(fork_map(slow, list(range(40)), workers=2))
    assert parent in pids and len(pids) == 2


def test_one_worker_or_one_item_runs_here():
    parent = os.getpid()
    assert fork_map(lambda x: os.getpid(), [1, 2, 3], workers=1) == [parent] * 3
    assert fork_map(lambda x: os.getpid(), [1], workers=4) == [parent]
    assert fork_map(lambda x: x, [], workers=2) == []


def test_what_a_child_changes_is_lost_and_its_failures_are_computed_again_here():
    parent = os.getpid()
    seen: list[int] = []

    def fn(x: int) -> int:
        if os.getpid() != parent and x % 2:
            raise RuntimeError("only in the child")
        seen.append(x)
        return -x

    assert fork_map(fn, list(range(20)), workers=2) == [-x for x in range(20)]
    # every item in ``seen`` was computed here: the child's appends died with it, and what
    # the child had (its results lost with its failure) was computed again here
    assert sorted(set(seen)) == sorted(seen)


def test_an_error_here_is_raised():
    def fn(x: int) -> int:
        raise ValueError(f"bad item {x}")

    with pytest.raises(ValueError, match="bad item"):
        fork_map(fn, [1, 2, 3], workers=2)


def test_a_grasp_choice_in_two_processes_is_the_same_choice(tmp_path, monkeypatch):
    """The box of a pick-and-place scene, with its placement in view: every candidate's
    grasp posture and placement solved in two processes, the same report as in one (CPU
    times aside)."""
    from aros_sim.execute import Executor
    from aros_sim.movements.choice import choose_grasp
    from aros_sim.planning import MotionPlanner
    from aros_sim.sweep import pick_and_place_scenario

    solved_in = tmp_path / "pids"  # a file: what a child writes there stays
    solve = MotionPlanner._solve_grasp_pa

    def logged(self, *args, **kwargs):  # noqa: ANN001, ANN202
        with solved_in.open("a") as f:
            f.write(f"{os.getpid()}\n")
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(MotionPlanner, "_solve_grasp_pa", logged)

    def choice(workers: int) -> tuple:
        ex = Executor(pick_and_place_scenario(0, 0), workers=workers)
        mv = next(m for m in ex.scenario.movements if m.type == "reach_to_grasp")
        grasp, doc = choose_grasp(ex, mv, mv.arm if mv.arm != "auto" else "right")
        rows = [{k: v for k, v in c.items() if k != "cpu_s"} for c in doc["candidates"]]
        return grasp, doc["chosen"], rows, doc["cpu_s"]

    one = choice(1)
    solved_in.unlink()
    two = choice(2)
    assert len(set(solved_in.read_text().split())) == 2  # both processes solved some
    assert one[1] is not None and one[1] == two[1]
    for field in ("centre", "approach", "radius", "grip"):
        np.testing.assert_array_equal(getattr(one[0], field), getattr(two[0], field))
    assert one[2] == two[2]
    assert two[3] > 0.0  # the CPU of the solves in the child counts too
