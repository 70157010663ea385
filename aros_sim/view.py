"""A run replayed in the browser: ``scene.xml`` + ``trajectory.npz`` through MuJoCo Studio's
web viewer (``mujoco.studio``, part of the ``mujoco`` package).

Studio's web viewer streams the model and every state to a WebAssembly client that renders
with WebGL; its App panel is the user interface: run / pause, playback speed, the timeline
scrubber, the model's cameras and a free camera (mouse). Studio's stock sim-side plugins
step physics (``StepControl``) and record a history for the scrubber (``SimHistory``).
:class:`TrajectoryReplay` takes both their places for a recorded run: it answers the same
messages (``StepControlSnapshot`` for pause and speed, ``SingleStepEvent``,
``SimHistorySnapshot`` for the scrubber, whose frames are the trajectory's), but shows the
recorded ``qpos`` at the playback time instead of stepping physics.
"""

from __future__ import annotations

import logging
import socket
import time
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from mujoco.studio import app as studio_app
from mujoco.studio import launch_thread, messages, plugin, sim, sim_history, viewer_protocol
from mujoco.studio import web_viewer as studio_web_viewer

from aros_sim.errors import ArosError

LOG = logging.getLogger(__name__)

DEFAULT_HOST = "127.0.0.1"  # the viewer has no authentication: loopback unless asked
DEFAULT_PORT = 8080
DEFAULT_CAMERA = "front"  # the free camera starts looking the way this one does
FRAME_S = 1.0 / 120.0  # wall seconds between shown frames (the browser draws at <= 60 Hz)


class ViewError(ArosError):
    """A run folder that cannot be replayed, or an address the viewer cannot serve on."""


@dataclass(frozen=True)
class Recording:
    """A run's recorded motion: ``qpos`` at ``time`` [s], and where recorded ``qvel`` and the
    mocap bodies' poses (the partner's hand), ``mocap_pos`` ``(n, nmocap, 3)`` and
    ``mocap_quat`` ``(n, nmocap, 4)``."""

    scene_xml: Path
    time: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray | None = None
    mocap_pos: np.ndarray | None = None
    mocap_quat: np.ndarray | None = None

    @property
    def frames(self) -> int:
        return len(self.time)

    def frame_at(self, t: float) -> int:
        """The last frame recorded at or before ``t`` [s] (the first before the start)."""
        return int(np.clip(np.searchsorted(self.time, t, side="right") - 1, 0, self.frames - 1))


def load_run(run_dir: str | Path) -> tuple[mujoco.MjModel, Recording]:
    """The compiled ``scene.xml`` of ``run_dir`` and its ``trajectory.npz``, checked against
    each other; :class:`ViewError` names what is missing or does not fit."""
    run = Path(run_dir)
    if not run.is_dir():
        raise ViewError(f"RUN_DIR {str(run)!r} is not a folder (expected the output of "
                        "aros demo / aros run: scene.xml + trajectory.npz)")
    scene, traj = run / "scene.xml", run / "trajectory.npz"
    for path in (scene, traj):
        if not path.is_file():
            raise ViewError(f"RUN_DIR {str(run)!r} has no {path.name} "
                            "(expected the output of aros demo / aros run)")
    try:
        model = mujoco.MjModel.from_xml_path(str(scene))
    except ValueError as exc:
        raise ViewError(f"{scene}: not a loadable MJCF: {str(exc).splitlines()[0]}") from None
    try:
        with np.load(traj, allow_pickle=False) as npz:
            arrays = {k: np.asarray(npz[k], dtype=float) for k in npz.files
                      if k in ("time", "qpos", "qvel", "mocap_pos", "mocap_quat")}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise ViewError(f"{traj}: not a readable .npz file ({exc})") from None
    return model, _recording(scene, traj, model, arrays)


def _recording(scene: Path, traj: Path, model: mujoco.MjModel,
               arrays: dict[str, np.ndarray]) -> Recording:
    missing = [k for k in ("time", "qpos") if k not in arrays]
    if missing:
        raise ViewError(f"{traj}: no {' or '.join(missing)} array "
                        "(expected time, qpos and optionally qvel)")
    t, qpos = arrays["time"], arrays["qpos"]
    if t.ndim != 1 or len(t) == 0:
        raise ViewError(f"{traj}: time must be a non-empty 1-D array, got shape {t.shape}")
    if qpos.shape != (len(t), model.nq):
        raise ViewError(f"{traj}: qpos has shape {qpos.shape}, expected ({len(t)}, {model.nq}): "
                        f"{len(t)} frames of scene.xml's nq = {model.nq}")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) >= 0)):
        raise ViewError(f"{traj}: time must be finite and non-decreasing")
    if not np.all(np.isfinite(qpos)):
        raise ViewError(f"{traj}: qpos has NaN or infinite values")
    optional = {"qvel": (len(t), model.nv), "mocap_pos": (len(t), model.nmocap, 3),
                "mocap_quat": (len(t), model.nmocap, 4)}
    fits = {k: arrays[k] for k, shape in optional.items()  # shown only where they fit
            if k in arrays and arrays[k].shape == shape and np.all(np.isfinite(arrays[k]))}
    return Recording(scene, t, qpos, **fits)


class TrajectoryReplay(plugin.SimPlugin):
    """Sim-side Studio plugin that plays a :class:`Recording` in real time (times the App's
    speed), pauses, steps one frame and seeks to the scrubber's frame; at the end it starts
    over."""

    def __init__(self, recording: Recording, clock: Callable[[], float] = time.monotonic,
                 frame_s: float = FRAME_S) -> None:
        self.recording = recording
        self.controls = sim.StepControl()  # pause state and speed [% of real time]
        self.frame = 0
        self._t = float(recording.time[0])  # playback time [s]
        self._clock, self._frame_s = clock, frame_s
        self._wall: float | None = None

    @property
    def paused(self) -> bool:
        return self.controls.get_pause_state() != sim.PauseState.UNPAUSED

    def _seek(self, frame: int) -> None:
        self.frame = int(np.clip(frame, 0, self.recording.frames - 1))
        self._t = float(self.recording.time[self.frame])

    def _history(self) -> sim_history.SimHistorySnapshot:
        n, t = self.recording.frames, self.recording.time
        return sim_history.SimHistorySnapshot(size=n, index=self.frame - (n - 1),
                                              head_time=float(t[-1]), tail_time=float(t[0]))

    def _controls(self) -> messages.StepControlSnapshot:
        return messages.StepControlSnapshot.from_step_control(self.controls)

    def _advance(self) -> None:
        now = self._clock()
        if self._wall is not None and not self.paused:
            self._t += (now - self._wall) * self.controls.get_speed() / 100.0
            if self._t > self.recording.time[-1]:
                self._t = float(self.recording.time[0])  # loop
            self.frame = self.recording.frame_at(self._t)
        self._wall = now

    def show(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Write the current frame into ``data`` (positions, velocities, mocap poses, time)."""
        rec, k = self.recording, self.frame
        data.qpos[:] = rec.qpos[k]
        for name in ("qvel", "mocap_pos", "mocap_quat"):
            if (values := getattr(rec, name)) is not None:
                getattr(data, name)[:] = values[k]
        data.time = rec.time[k]
        mujoco.mj_forward(model, data)

    @messages.handler
    def _on_step(self, event: messages.StepEvent) -> bool:
        with self.handle.send_if_changes(self._history, self._controls):
            self._advance()
            if event.model.nq == self.recording.qpos.shape[1]:
                self.show(event.model, event.data)
        time.sleep(self._frame_s)  # paces the sync loop, as StepControl does
        return True

    @messages.handler
    def _on_controls(self, event: messages.StepControlSnapshot) -> bool:
        self.controls.set_pause_state(event.pause_state)
        self.controls.set_speed(event.speed)
        return True

    @messages.handler
    def _on_pause(self, event: messages.RequestPauseEvent) -> bool:
        with self.handle.send_if_changes(self._controls):
            self.controls.set_pause_state(event.pause_state)
        return True

    @messages.handler
    def _on_single_step(self, _: messages.SingleStepEvent) -> bool:
        with self.handle.send_if_changes(self._history, self._controls):
            self.controls.set_pause_state(sim.PauseState.NORMAL_PAUSED)
            self._seek(self.frame + 1)
        return True

    @messages.handler
    def _on_scrub(self, event: sim_history.SimHistorySnapshot) -> bool:
        with self.handle.send_if_changes(self._history, self._controls):
            self.controls.set_pause_state(sim.PauseState.NORMAL_PAUSED)
            self._seek(self.recording.frames - 1 + event.index)
        return True

    @messages.handler
    def _on_reset(self, _: messages.ResetEvent) -> None:
        self._seek(0)  # not consumed: the handle resets its data too

    @messages.handler
    def _on_load_model(self, event: messages.LoadModelEvent) -> bool:
        """Reload keeps the run's scene; another model (dropped on the page) is refused:
        the trajectory belongs to this one."""
        if event.path and Path(event.path).resolve() != self.recording.scene_xml.resolve():
            LOG.warning("aros view replays %s only; ignoring %s",
                        self.recording.scene_xml, event.path)
            return True
        self.handle.set_model(mujoco.MjModel.from_xml_path(str(self.recording.scene_xml)),
                              path=str(self.recording.scene_xml))
        return True


class _BoundWebViewer(studio_web_viewer.WebViewer):
    """Studio's WebViewer on the address asked for. ``WebViewer.__init__`` sets its bind
    address to ``'::'`` (every interface; its own TODO says loopback should be the default)
    just before binding; this property keeps the one given instead."""

    def __init__(self, host: str, *args, **kwargs) -> None:
        self._bind_host = host
        super().__init__(*args, **kwargs)

    @property
    def _host(self) -> str:
        return self._bind_host

    @_host.setter
    def _host(self, _value: str) -> None:
        pass


def aim_free_camera(model: mujoco.MjModel, camera: str = DEFAULT_CAMERA) -> None:
    """Turn the model's default free camera (``vis.global_`` azimuth and elevation, which
    Studio's camera starts from) to look the way ``camera`` does; no-op without it."""
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cam < 0:
        return
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    forward = -data.cam_xmat[cam].reshape(3, 3)[:, 2]  # a camera looks along its -z axis
    model.vis.global_.azimuth = float(np.degrees(np.arctan2(forward[1], forward[0])))
    model.vis.global_.elevation = float(np.degrees(np.arcsin(np.clip(forward[2], -1, 1))))


def check_address(host: str, port: int) -> None:
    """Fail early, with one line, where the viewer could not bind ``host:port``."""
    try:
        infos = socket.getaddrinfo(host, port or None, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise ViewError(f"--host {host!r}: not an address of this machine ({exc})") from None
    family, _, _, _, address = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(address if port else (address[0], 0))
        except OSError as exc:
            raise ViewError(f"--host {host} --port {port}: cannot listen there ({exc.strerror}); "
                            "pick another port, or 0 for the first free one from "
                            f"{DEFAULT_PORT}") from None


def launch(recording: Recording, model: mujoco.MjModel, *, host: str = DEFAULT_HOST,
           port: int = DEFAULT_PORT, open_browser: bool = False):
    """Start the web viewer with the run's model (a daemon thread) and return Studio's
    ``ViewerHandle``; the caller drives it with ``handle.sync()`` while
    ``handle.is_running()`` and closes it (it is a context manager)."""
    check_address(host, port)
    config = viewer_protocol.ViewerConfig(title=f"aros view {recording.scene_xml.parent.name}",
                                          gfx="web", http_port=port, open_browser=open_browser)
    viewer_plugins = [studio_app.App()]

    def target(endpoint) -> None:
        viewer = _BoundWebViewer(host, config, endpoint, plugins=viewer_plugins)
        viewer_protocol.run_viewer_loop(viewer)

    replay = TrajectoryReplay(recording)
    aim_free_camera(model)
    handle = launch_thread.launch_thread(target, sim_plugins=[replay])
    handle.set_model(model, path=str(recording.scene_xml))
    return handle


def serve(run_dir: str | Path, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
          open_browser: bool = False) -> None:
    """Replay ``run_dir`` in the browser until the viewer closes (File > Quit) or Ctrl-C
    (``KeyboardInterrupt`` goes to the caller, after the viewer is shut down)."""
    model, recording = load_run(run_dir)
    LOG.info("replaying %d frames (%.2f s) of %s", recording.frames,
             recording.time[-1] - recording.time[0], recording.scene_xml)
    with launch(recording, model, host=host, port=port, open_browser=open_browser) as handle:
        while handle.is_running():
            handle.sync()
