"""Writing a run's output folder: ``result.json``, ``trajectory.npz``, ``plan.npz`` (what
each tracked phase was planned to be), ``scene.xml`` and,
unless rendering is off, ``panels.png`` (+ one PNG per panel), ``video.mp4`` and plots
(``human_likeness.png`` among them).

Everything is written into a hidden sibling folder first and moved into place at the end, so
an error or Ctrl-C never leaves a half-written output folder.
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import time
import zipfile
from pathlib import Path

import numpy as np

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim.metrics import attach_human_likeness

LOG = logging.getLogger(__name__)


def save_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """An ``.npz`` file (``np.load`` reads it) deflated at level 1: as small as
    ``np.savez_compressed``'s level 6 on a trajectory (15.7 vs 15.5 MB for the demo's) in
    about 60 % of its time (1.0 vs 1.6 s)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        for name, value in arrays.items():
            with z.open(f"{name}.npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(value), allow_pickle=False)


def json_safe(value):
    """JSON-safe values: numpy scalars to Python, NaN/inf to None."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def result_document(executor, result) -> dict:
    """``result.json``: the run's result, each movement (and phase) with its
    ``human_likeness`` measured on the recording (:mod:`aros_sim.metrics`), and the settings."""
    doc = result.to_dict()
    arm_dofs = {s: aros_model.ArmIndex.build(executor.model, s).dof for s in names.SIDES}
    attach_human_likeness(doc["movements"], result.recording.arrays(), arm_dofs, names.SIDES)
    doc["settings"] = {
        k: getattr(executor.scenario.settings, k)
        for k in executor.scenario.settings.__dataclass_fields__
    }
    return json_safe(doc)


def write_run(
    out_dir: Path,
    executor,
    result,
    *,
    render: bool = True,
    camera: str = "front",
    size: tuple[int, int] = (640, 480),
    progress: bool = True,
    timings: dict[str, float] | None = None,
    video=None,
) -> Path:
    """Write the run's files into ``out_dir`` (replaced as a whole) and return it.

    ``result.json`` gets ``timings``: seconds per stage, those of the run given by the
    caller (``plan``, ``simulate``, ``other``) and this function's own wall seconds
    (``render``: the panels and the video's frames; ``encode``: the video encoding beyond
    what overlapped the rendering; ``plots``: beyond what overlapped the video; ``write``:
    the other files).

    Args:
        video: A :class:`aros_sim.video.LiveVideo` that has rendered the run's frames while
            it went on (same camera and size): it then only finishes the video, and
            ``render`` and ``encode`` count only what it did after the run.
    """
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_dir.parent / f".{out_dir.name}.partial-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    stages = dict(timings or {})
    try:
        t0 = time.perf_counter()
        rec = result.recording.arrays()
        doc = result_document(executor, result)
        save_npz(tmp / "trajectory.npz", {k: rec[k] for k in (
            "time", "qpos", "qvel", "ctrl", "tracking_error", "palm", "mocap_pos",
            "mocap_quat")})
        save_npz(tmp / "plan.npz", executor.plan_arrays())
        (tmp / "scene.xml").write_text(executor.spec.to_xml())
        stages["write"] = time.perf_counter() - t0
        if render and len(rec["time"]):
            stages.update(_render(tmp, executor, result, rec, doc["movements"], camera, size,
                                  progress, video))
        doc["timings"] = stages
        (tmp / "result.json").write_text(json.dumps(json_safe(doc), indent=2))
        if out_dir.exists():
            shutil.rmtree(out_dir)
        tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir


def _render(tmp: Path, executor, result, rec: dict, movements: list[dict], camera: str, size,
            progress: bool, live=None) -> dict[str, float]:
    """The panels, the video and the plots; wall seconds of ``render``, ``encode`` and
    ``plots``. With two cores the plots are drawn in a worker process while the video
    renders (``plots``: then only the wait for them after the video). A ``live`` video
    (:class:`aros_sim.video.LiveVideo`) finishes in its worker while the panels render."""
    from aros_sim import jobs
    from aros_sim.panels import render_panels
    from aros_sim.video import default_workers, render_video

    model = executor.model
    both = any(m.with_movement or m.type == "handover" for m in result.movements)
    segments = [(m.t_start, m.t_end, f"{m.arm}: {m.name}" if both else m.name)
                for m in result.movements]
    poses = {"time": rec["time"], "qpos": rec["qpos"], "mocap_pos": rec.get("mocap_pos"),
             "mocap_quat": rec.get("mocap_quat")}
    plots = (tmp, model, rec, movements, segments, _plotted_arms(result),
             _drawn_obstacles(executor, rec))
    side_by_side = default_workers() > 1
    job = None
    if live is not None:
        live.finish(tmp / "video.mp4", **poses, segments=segments, panels=result.panels)
        job = jobs.start(_write_plots, *plots) if side_by_side else None
    t0 = time.perf_counter()
    if result.panels:
        render_panels(model, rec["time"], rec["qpos"], result.panels, tmp, camera=camera, size=size,
                      mocap_pos=rec.get("mocap_pos"), mocap_quat=rec.get("mocap_quat"))
    panels_s = time.perf_counter() - t0
    if live is not None:
        video = live.wait(since=time.time())  # what the video took beyond the panels
    else:
        job = jobs.start(_write_plots, *plots) if side_by_side else None
        video = render_video(model, path=tmp / "video.mp4", **poses, segments=segments,
                             panels=result.panels, camera=camera, size=size, progress=progress,
                             workers=default_workers())
    t0 = time.perf_counter()
    if job is not None:
        job.wait()
    else:
        _write_plots(*plots)
    return {"render": panels_s + video.timings["render"], "encode": video.timings["encode"],
            "plots": time.perf_counter() - t0}


def _plotted_arms(result) -> list[str]:
    return sorted({m.arm for m in result.movements if m.arm in names.SIDES}) or ["right"]


def _drawn_obstacles(executor, rec: dict) -> list:
    """The table, the base, the obstacles and the objects as the palm-path plot draws them,
    at the start of the run."""
    import mujoco

    from aros_sim.plots import obstacles_from_model

    model = executor.model
    start = mujoco.MjData(model)
    start.qpos[:] = rec["qpos"][0]
    mujoco.mj_forward(model, start)
    drawn = ["table", "base", *(o.name for o in executor.scenario.obstacles),
             *(o.name for o in executor.scenario.objects)]
    return obstacles_from_model(model, start, drawn)


def _write_plots(tmp: Path, model, rec: dict, movements: list[dict], segments: list,
                 used: list[str], obstacles: list) -> None:
    """Every plot of a run (joints, palm paths, tracking error, human-likeness) into ``tmp``
    (module-level and picklable: it may run in a worker process)."""
    from aros_sim.plots import write_plots

    write_plots(
        model,
        rec["time"],
        rec["qpos"],
        rec["qvel"],
        {s: names.arm_joints(s) for s in used},
        tmp,
        segments=segments,
        palm={side: rec["palm"][:, names.SIDES.index(side)] for side in used},
        obstacles=obstacles,
        tracking_error={side: rec["tracking_error"] for side in used[:1]},
    )
    _plot_human_likeness(tmp / "human_likeness.png", movements, rec)


def _plot_human_likeness(path: Path, movements: list[dict], rec: dict) -> None:
    """``human_likeness.png`` from the movements' windows and ``human_likeness`` entries."""
    from aros_sim.metrics import movement_windows, normalised_speed
    from aros_sim.plots import plot_human_likeness

    profiles: dict[str, dict] = {}
    measures = {}
    for k, m in enumerate(movements, start=1):
        if "human_likeness" not in m:
            continue
        label = f"{k}. {m['name']}"
        _, t0, t1 = movement_windows(m)[0]
        column = names.SIDES.index(m["arm"])
        s, v = normalised_speed(rec["time"], rec["palm"][:, column], t0, t1)
        if len(s):
            profiles.setdefault(m["type"].replace("_", " "), {})[label] = (s, v)
        measures[label] = m["human_likeness"]
    if profiles:
        plot_human_likeness(profiles, measures, path)
