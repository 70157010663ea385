"""Physics execution end to end: outputs, a replay that recounts the contacts, planted faults.

These plan with IPOPT and simulate several seconds each: marked slow (CI runs them).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from aros_sim import model as aros_model
from aros_sim.execute import STAND_PLACE_M

pytestmark = pytest.mark.slow

NUT_RUN = """
name = "nut_run"
[settings]
duration_s = 2.0
squeeze_deg = {squeeze}

[[objects]]
name = "nut1"
kind = "nut"
pos = [-0.650, 0.555, 0.920]

[[movements]]
type = "reach_to_grasp"
arm = "right"
object = "nut1"
panels = ["A grasp nut"]

[[movements]]
type = "transport"
arm = "right"
object = "nut1"
pos = [-0.56, 0.45, 0.924]
panels = ["B place nut"]

[[movements]]
type = "return_home"
arm = "right"
"""


def aros(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aros_sim.cli", *args], capture_output=True,
                          text=True, timeout=1200, check=False)


def _run(tmp_path: Path, text: str, name: str) -> tuple[subprocess.CompletedProcess, Path]:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    out = tmp_path / name
    return aros("run", str(path), "--out", str(out), "--no-render"), out


def _robot_contacts(model: mujoco.MjModel, qpos: np.ndarray) -> set[frozenset[str]]:
    """Robot/non-robot geom pairs in contact (penetrating) at each recorded qpos."""
    data = mujoco.MjData(model)
    robot = set(aros_model.robot_body_ids(model).tolist())
    pairs = set()
    for q in qpos:
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        for c in data.contact[: data.ncon]:
            r1 = model.geom_bodyid[c.geom1] in robot
            r2 = model.geom_bodyid[c.geom2] in robot
            if (r1 or r2) and c.dist < 0:
                pairs.add(frozenset((model.geom(c.geom1).name, model.geom(c.geom2).name)))
    return pairs


def test_run_outputs_and_a_replay_that_finds_the_reported_contacts(tmp_path: Path) -> None:
    r, out = _run(tmp_path, NUT_RUN.format(squeeze=9.0), "nut")
    assert r.returncode in (0, 1), r.stderr
    doc = json.loads((out / "result.json").read_text())
    assert set(doc) >= {"success", "movements"}
    for m in doc["movements"]:
        assert set(m) >= {"name", "type", "arm", "object", "t_start", "t_end", "subproblems",
                          "min_clearance_m", "collisions", "grasp_success",
                          "placement_error_m", "max_tracking_error_deg"}
        for s in m["subproblems"]:
            assert set(s) >= {"name", "N", "N_T", "M_eq", "M_ineq", "n_eq", "n_ineq", "obj",
                              "cpu_s", "iterations", "status", "success"}
    grasp = doc["movements"][0]
    assert grasp["grasp_success"] is True and grasp["collisions"] == []
    assert grasp["max_tracking_error_deg"] < 1.0
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    traj = np.load(out / "trajectory.npz")
    n = len(traj["time"])
    assert traj["qpos"].shape == (n, model.nq) and traj["qvel"].shape == (n, model.nv)
    assert traj["ctrl"].shape == (n, model.nu)
    assert np.allclose(np.diff(traj["time"]), model.opt.timestep)
    # Replay every 5th state: each robot contact found is a reported collision or the hand
    # on the object it grasps or carries; each reported collision shows up again.
    replayed = _robot_contacts(model, traj["qpos"][::5])
    reported = {frozenset((c["geom1"], c["geom2"])) for c in doc["collisions"]}
    hand = {model.geom(g).name for g in range(model.ngeom)
            if model.body(model.geom_bodyid[g]).name.startswith("right_f")
            or model.body(model.geom_bodyid[g]).name == "right_hand"}
    for pair in replayed - reported:
        a, b = sorted(pair)
        assert (a in hand and b.startswith("nut1")) or (b in hand and a.startswith("nut1")), pair
    assert reported <= replayed | _robot_contacts(model, traj["qpos"])


POST_RUN = """
[settings]
bounce = {bounce}
[[objects]]
name = "nut1"
kind = "nut"
pos = [-0.650, 0.555, 0.920]
[[obstacles]]
name = "post"
kind = "box"
pos = [-0.44, 0.48, 1.0]
size = [0.08, 0.08, 0.2]
[[movements]]
type = "reach_to_grasp"
arm = "right"
object = "nut1"
"""


def _post_hits(doc: dict) -> list[dict]:
    return [c for c in doc["collisions"] if "post_g0" in (c["geom1"], c["geom2"])]


def test_an_obstacle_on_the_direct_path_is_a_collision_without_the_bounce(
        tmp_path: Path) -> None:
    """Fault injection: a post between the hand and the nut; with the bounce switched off the
    direct movement hits it and physics reports it; with the bounce the hand goes over it."""
    r, out = _run(tmp_path, POST_RUN.format(bounce="false"), "direct")
    assert r.returncode == 1, r.stderr
    direct = json.loads((out / "result.json").read_text())
    hits = _post_hits(direct)
    assert hits and hits[0]["depth_m"] > 0 and hits[0]["movement"]
    r, out = _run(tmp_path, POST_RUN.format(bounce="true"), "bounce")
    bounced = json.loads((out / "result.json").read_text())
    assert _post_hits(bounced) == []
    assert bounced["movements"][0]["min_clearance_m"] >= 0


def test_a_grip_without_squeeze_is_reported(tmp_path: Path) -> None:
    r, out = _run(tmp_path, NUT_RUN.format(squeeze=0.0), "slack")
    doc = json.loads((out / "result.json").read_text())
    grasp, carry = doc["movements"][0], doc["movements"][1]
    assert r.returncode == 1
    assert grasp["grasp_success"] is False or carry["grasp_success"] is False \
        or carry["success"] is False
    failed = next(m for m in doc["movements"] if not m["success"] and not m["skipped"])
    # the result says why, against the limit it broke
    assert any(w in failed["message"] for w in ("contacts", "in the hand", "placed", "grip",
                                                "collision", "planning")), failed["message"]


def test_the_embedded_sequence_completes(tmp_path: Path) -> None:
    """`aros demo`: panels A-L in one simulation, every plan, grasp and placement successful,
    no collision, within the issue's tolerances."""
    out = tmp_path / "demo"
    r = aros("demo", "--out", str(out), "--no-render")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    res = json.loads((out / "result.json").read_text())
    assert res["success"]
    moves = res["movements"]
    assert [m["type"] for m in moves if not m["regrasp"]].count("transport") == 3
    # A piece stood up and taken again (a regrasp) is judged as the executor judges it (it
    # need only stand near where it was to rest; its slip in the pinch is reported). The nut
    # comes from the table, as in the paper's Figure 1: lying, no grasp can put it on the
    # axle, so it is stood up on its rim and taken again across two flats.
    assert not any(m["type"] == "request" and m["object"] == "nut1" for m in moves)
    stand = [m for m in moves if m["regrasp"] and m["object"] == "nut1"]
    assert [m["type"] for m in stand][:2] == ["reach_to_grasp", "transport"]
    nut_grasp = next(m for m in moves if m["name"] == "grasp nut")
    assert nut_grasp["grasp_choice"]["chosen"].startswith("flat pinch")
    for m in moves:
        assert m["success"] and m["plan_success"] and not m["collisions"], m["name"]
        stand_up = m["regrasp"] and m["type"] == "transport"
        if m["type"] in ("reach_to_grasp", "transport"):
            assert m["grasp_success"] and m["grasp_contacts"] >= 3, m["name"]
            if not stand_up:
                assert m["grasp_drift_m"] <= 0.005 and m["grasp_drift_deg"] <= 3.0, m["name"]
        if m["type"] == "transport":
            limit = STAND_PLACE_M if stand_up else 0.01
            assert m["placement_error_m"] <= limit and m["placement_error_deg"] <= 10.0
        assert m["max_tracking_error_deg"] <= 1.0, m["name"]
    assert sorted(p["letter"] for p in res["panels"]) == list("ABCDEFGHIJKL")
    rec = np.load(out / "trajectory.npz")
    _check_handover(moves[:2], rec)
    for m in moves:
        if m["type"] == "transport":
            _check_insertion(m, rec)
    _check_replay(moves, rec, np.load(out / "plan.npz"))


HOLDS = ("close", "squeeze", "hold grip", "release", "settle", "fingers")


def _check_replay(moves: list[dict], rec, plan) -> None:
    """Issue 18: each phase in result.json is the one that ran. The recorded arm joints, held
    against the plan of every tracked phase (plan.npz) at its own sample times, agree within
    the moving tracking bound (1 deg), and every phase of the motion has its plan there."""
    t = rec["time"]
    checked = 0
    for m in moves:
        for ph in m["phases"]:
            if "plan" not in ph:  # holds: the arm keeps its last posture
                assert ph["name"] in HOLDS or ph["name"].startswith("partner"), ph
                continue
            k = ph["plan"]
            times = plan[f"{k}_time"]
            assert abs(times[0] - ph["t_start"]) < 1e-9, (m["name"], ph)
            assert abs(times[-1] - ph["t_end"]) < 0.003, (m["name"], ph)
            rows = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
            recorded = rec["qpos"][rows][:, plan[f"{k}_qposadr"]]
            worst = np.degrees(np.abs(recorded - plan[f"{k}_qpos"]).max())
            assert worst <= 1.0, (m["name"], ph["name"], worst)
            checked += 1
    assert checked >= len(moves)


def _check_insertion(move: dict, rec) -> None:
    """Issue 18: the insertion is one phase, in which the palm stays within 2 mm of its
    straight line (the phases' times are the ones that ran)."""
    inserts = [p for p in move["phases"] if "insert" in p["name"]]
    assert len(inserts) == 1, move["phases"]
    t = rec["time"]
    during = (t >= inserts[0]["t_start"]) & (t <= inserts[0]["t_end"])
    palm = rec["palm"][during, 0 if move["arm"] == "right" else 1]
    a, b = palm[0], palm[-1]
    u = (b - a) / np.linalg.norm(b - a)
    d = palm - a
    assert np.linalg.norm(d - np.outer(d @ u, u), axis=1).max() < 0.002, move["name"]
    # one bell-shaped palm-speed profile, measured on the recording (aros_sim.metrics)
    assert inserts[0]["human_likeness"]["movement_units"] == 1, inserts[0]


def _check_handover(moves: list[dict], rec) -> None:
    """The paper's hand-over: the request ends with the open hand grasp-ready where the
    partner has brought the wheel (the partner's hand moved during the request), and P2 is a
    small movement onto it (issue 14: Pa objective <= 1.0, palm path <= 0.3 m)."""
    request, grasp = moves
    assert request["type"] == "request" and grasp["type"] == "reach_to_grasp"
    pa = next(s for s in grasp["subproblems"] if s["name"] == "Pa")
    assert pa["success"] and pa["obj"] <= 1.0, pa
    t = rec["time"]
    during = (t >= grasp["t_start"]) & (t <= grasp["t_motion_end"])
    palm = rec["palm"][during, 0]
    path = float(np.linalg.norm(np.diff(palm, axis=0), axis=1).sum())
    assert 0.02 < path <= 0.3, path
    before = t < request["t_start"] + 0.01
    after = (t > request["t_end"] - 0.01) & (t <= request["t_end"])
    moved = np.linalg.norm(rec["mocap_pos"][after][0] - rec["mocap_pos"][before][0], axis=-1)
    assert moved.max() > 0.2, moved  # the partner brought the wheel across the table


def test_a_failed_transport_leaves_the_arm_holding_and_skips_the_rest(tmp_path: Path) -> None:
    """Planted: a placement out of the arm's reach (issue 18), the grasp taken blind to it.
    The transport cannot be planned, so nothing moves after the grasp: the return home is
    skipped (not run with the nut still in the hand), exit code 1, no collision, and the nut
    is still held."""
    # Grasp choice off: with it on, the grasp sees the placement ahead and is refused.
    text = NUT_RUN.format(squeeze=7.0).replace("pos = [-0.56, 0.45, 0.924]",
                                               "pos = [-1.00, -0.90, 0.924]")
    text = text.replace("[settings]\n", "[settings]\ngrasp_choice = false\n")
    r, out = _run(tmp_path, text, "unreachable")
    assert r.returncode == 1, r.stdout[-2000:] + r.stderr[-2000:]
    res = json.loads((out / "result.json").read_text())
    grasp, carry, home = res["movements"]
    assert grasp["success"] and not carry["plan_success"] and not carry["success"]
    assert home["skipped"] and "skipped" in home["message"] and not home["phases"]
    assert not res["collisions"]
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    data = mujoco.MjData(model)
    data.qpos[:] = np.load(out / "trajectory.npz")["qpos"][-1]
    mujoco.mj_forward(model, data)
    nut = model.body("nut1").id
    hand = {b for b in range(model.nbody) if model.body(b).name.startswith("right_f")}
    touching = {int(model.geom_bodyid[c.geom2 if model.geom_bodyid[c.geom1] == nut else c.geom1])
                for c in data.contact[: data.ncon]
                if nut in (model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2])}
    assert len(touching & hand) >= 3, touching  # still in the hand, by friction
    # The transport is planned whole (its lift too) before anything moves: it failed, so the
    # nut is still where the grasp took it, in the hand, not dropped or carried off.
    assert abs(data.xpos[nut][2] - 0.92) < 0.005, data.xpos[nut]
    assert carry["t_end"] == carry["t_start"] and not carry["phases"]


LYING_WHEEL = """
name = "lying_wheel"
[settings]
grasp_choice = {choice}

[[objects]]
name = "wheel1"
kind = "wheel"
pos = [-0.62, 0.50, 0.92]

[[movements]]
type = "reach_to_grasp"
arm = "right"
object = "wheel1"

[[movements]]
type = "transport"
arm = "right"
object = "wheel1"
slot = "wheel1_slot"
duration_s = 3.0
"""


def test_a_lying_wheel_goes_on_its_axle_only_with_grasp_choice(tmp_path: Path) -> None:
    """Planted (issue 18): a wheel lying on the table onto the far axle. With grasp choice off
    (the first feasible top pinch, the palm on the wheel's axis) the transport has no plan;
    with it on, the plan stands the wheel up at an edge and takes it again by its rim, and
    the wheel ends on its axle. The carry's seated posture can pass the base plate 0.5 mm
    close in MuJoCo's check (a finger link's spheres only approximate it; measured
    2026-12-22): the plan is then made again with the plate grown by the shortfall. (From
    (-0.60, 0.40) it does not go on today: after the stand-up and a move home no grasp
    serves; measured 2026-12-16.)"""
    r, out = _run(tmp_path, LYING_WHEEL.format(choice="false"), "blind")
    assert r.returncode == 1, r.stdout[-2000:]
    grasp, carry = json.loads((out / "result.json").read_text())["movements"]
    assert grasp["success"] and not carry["plan_success"]
    r, out = _run(tmp_path, LYING_WHEEL.format(choice="true"), "chosen")
    assert r.returncode == 0, r.stdout[-3000:]
    res = json.loads((out / "result.json").read_text())
    moves = res["movements"]
    assert [m["regrasp"] for m in moves] == [True, True, False, False]
    assert moves[1]["type"] == "transport" and moves[1]["slot"] is None  # stood up
    assert "rim pinch" in moves[-2]["grasp_choice"]["chosen"]
    assert moves[-1]["slot"] == "wheel1_slot" and moves[-1]["placement_error_m"] <= 0.01
    assert all(p["verified"] for m in moves for p in m["phases"])
    assert not res["collisions"]
