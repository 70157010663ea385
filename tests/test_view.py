"""``aros view``: a run folder replayed through MuJoCo Studio's web viewer.

The playback plugin is driven through a real Studio ``ViewerHandle`` with a fake clock (fast);
the whole command is served in a subprocess and loaded in headless Chromium (slow): the check
is on the browser's own rendering. Chromium's software WebGL 2 (SwiftShader, through ANGLE:
``--use-angle=swiftshader --enable-unsafe-swiftshader``) draws Studio's scene here, so the test
looks at screenshots: the web client logs that the model loaded, the 3D view is not blank,
it changes between two times while the replay plays, and it stands still after Space (Studio's
Run / Pause key) was pressed in the page.
"""

from __future__ import annotations

import base64
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import mujoco
import numpy as np
import pytest

from aros_sim import cli
from aros_sim.model import reset_home
from aros_sim.outputs import save_npz
from aros_sim.scenario import default_scenario
from aros_sim.view import Recording, TrajectoryReplay, load_run
from aros_sim.world import compile_world

LENGTH_S = 60.0  # the fixture run's length [s]
RATE_HZ = 50.0
TEETH = {"right_j1": 6, "right_j4": 7}  # sawtooth sweeps per run, each 1.2 rad up from home


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A run folder as ``aros run`` writes it (``scene.xml`` from the scenario's spec), with a
    synthetic trajectory at 50 Hz: the right shoulder and elbow sweep from home in sawtooth
    waves of 6 and 7 teeth, so no two times less than the run's length apart (the replay
    loops) show the same posture, and the arm is never still."""
    spec, model = compile_world(default_scenario())
    out = tmp_path_factory.mktemp("run")
    (out / "scene.xml").write_text(spec.to_xml())
    data = mujoco.MjData(model)
    reset_home(model, data)
    t = np.arange(0.0, LENGTH_S, 1.0 / RATE_HZ)
    qpos = np.tile(data.qpos, (len(t), 1))
    for joint, teeth in TEETH.items():
        qpos[:, model.joint(joint).qposadr[0]] += 1.2 * ((t * teeth / LENGTH_S) % 1.0)
    save_npz(out / "trajectory.npz", {"time": t, "qpos": qpos})
    return out


# ------------------------------------------------------------------ bad input


def _bad_run(tmp_path: Path, run_dir: Path, case: str) -> Path:
    bad = tmp_path / case
    if case == "missing":
        return bad
    bad.mkdir()
    if case != "no_scene":
        shutil.copy(run_dir / "scene.xml", bad)
    if case == "no_scene":
        shutil.copy(run_dir / "trajectory.npz", bad)
    if case == "wrong_width":
        np.savez(bad / "trajectory.npz", time=np.arange(3.0), qpos=np.zeros((3, 5)))
    if case == "no_qpos":
        np.savez(bad / "trajectory.npz", time=np.arange(3.0))
    if case == "nan_qpos":
        with np.load(run_dir / "trajectory.npz") as npz:
            qpos = npz["qpos"][:3].copy()
        qpos[1, 0] = np.nan
        np.savez(bad / "trajectory.npz", time=np.arange(3.0), qpos=qpos)
    return bad


@pytest.mark.parametrize("case, words", [
    ("missing", "is not a folder"),
    ("no_scene", "has no scene.xml"),
    ("no_trajectory", "has no trajectory.npz"),
    ("wrong_width", "qpos has shape (3, 5), expected (3,"),
    ("no_qpos", "no qpos array"),
    ("nan_qpos", "qpos has NaN or infinite values"),
])
def test_bad_run_dir_is_one_line_and_exit_2(tmp_path, run_dir, capsys, case, words):
    assert cli.main(["view", str(_bad_run(tmp_path, run_dir, case)), "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("aros: error: ") and words in err


def test_load_run_takes_the_optional_arrays_that_fit(run_dir, tmp_path):
    """qvel and the mocap poses (the partner's hand) are replayed when their shapes fit the
    scene, and left out (not an error) when they do not."""
    model, rec = load_run(run_dir)
    assert rec.qvel is None and rec.mocap_pos is None and rec.frames == LENGTH_S * RATE_HZ
    shutil.copy(run_dir / "scene.xml", tmp_path)
    n = 4
    with np.load(run_dir / "trajectory.npz") as npz:
        qpos = npz["qpos"][:n]
    np.savez(tmp_path / "trajectory.npz", time=np.arange(n) * 0.1, qpos=qpos,
             qvel=np.zeros((n, model.nv)), mocap_pos=np.ones((n, model.nmocap, 3)),
             mocap_quat=np.ones((n, model.nmocap + 1, 4)))
    _, rec = load_run(tmp_path)
    assert model.nmocap >= 1 and rec.qvel.shape == (n, model.nv)
    assert rec.mocap_pos.shape == (n, model.nmocap, 3) and rec.mocap_quat is None


def test_bad_port_is_one_line_and_exit_2(run_dir, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["view", str(run_dir), "--port", "70000"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


# ------------------------------------------------------------------ playback logic


class _Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def replay():
    """A TrajectoryReplay inside a real Studio ViewerHandle (no viewer thread: the viewer's
    side of the endpoints is driven by the test)."""
    from mujoco.studio import launch_thread, viewer_handle

    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint name='j' type='hinge'/><geom size='0.1'/></body>"
        "<body name='hand' mocap='true'><geom size='0.05' contype='0' conaffinity='0'/>"
        "</body></worldbody></mujoco>")
    t = np.arange(200) / 100.0  # 200 frames at 100 Hz, qpos = 10 * t, the hand at x = t
    hand = np.zeros((200, 1, 3))
    hand[:, 0, 0] = t
    clock = _Clock()
    plugin = TrajectoryReplay(Recording(Path("scene.xml"), t, 10 * t[:, None], mocap_pos=hand),
                              clock=clock, frame_s=0.0)
    viewer_end, sim_end = launch_thread.make_thread_endpoints()
    handle = viewer_handle.ViewerHandle(sim_end, sim_plugins=[plugin])
    handle.set_model(model)
    handle.sync()  # the first step starts the playback clock
    yield plugin, handle, viewer_end, clock
    handle.close()


def test_replay_plays_at_real_time_times_the_speed(replay):
    from mujoco.studio import messages

    plugin, handle, viewer_end, clock = replay
    clock.now += 0.505  # the clock falls between frames: no rounding question
    handle.sync()
    assert plugin.frame == 50 and handle.data.qpos[0] == pytest.approx(5.0)
    assert handle.data.time == pytest.approx(0.5) and handle.data.mocap_pos[0, 0] == 0.5
    # The App's speed control (Studio's: 100 % of real time down to 0.1 %).
    viewer_end.send_to_sim(messages.StepControlSnapshot(speed=50.0))
    handle.sync()
    clock.now += 0.5
    handle.sync()
    assert plugin.frame == 75  # 0.505 s, then 0.5 s at half speed
    clock.now += 3.0  # 1.5 s more: past the end (1.99 s), it starts over
    handle.sync()
    assert plugin.frame == 0


def test_replay_pauses_steps_and_seeks(replay):
    from mujoco.studio import messages, sim, sim_history

    plugin, handle, viewer_end, clock = replay
    paused = messages.StepControlSnapshot(pause_state=sim.PauseState.NORMAL_PAUSED)
    viewer_end.send_to_sim(paused)
    handle.sync()
    clock.now += 1.0
    handle.sync()
    assert plugin.frame == 0  # paused: the clock runs, the replay does not
    viewer_end.send_to_sim(messages.SingleStepEvent())
    handle.sync()
    assert plugin.frame == 1
    viewer_end.send_to_sim(sim_history.SimHistorySnapshot(index=-49))  # the scrubber
    handle.sync()
    assert plugin.frame == 150 and handle.data.qpos[0] == pytest.approx(15.0)
    sent = [s for s in viewer_end.get_sim_snapshots()
            if isinstance(s, sim_history.SimHistorySnapshot)]
    assert sent and sent[-1].size == 200 and sent[-1].index == -49
    assert plugin.paused


# ------------------------------------------------------------------ in the browser


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        if path := shutil.which(name):
            return path
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _DevTools:
    """Headless Chromium driven over the DevTools protocol (through the ``websockets``
    client that MuJoCo Studio itself depends on); a context manager that stops it."""

    def __init__(self, exe: str, profile: Path) -> None:
        self.exe, self.profile = exe, profile
        self.console: list[str] = []
        self._id = 0

    def __enter__(self) -> _DevTools:
        from websockets.sync.client import connect

        self.proc = subprocess.Popen(
            [self.exe, "--headless=new", "--no-sandbox", "--remote-debugging-port=0",
             f"--user-data-dir={self.profile}", "--window-size=1200,800",
             "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-first-run",
             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            active = self.profile / "DevToolsActivePort"
            deadline = time.monotonic() + 30
            while not (active.exists() and active.read_text().strip()):
                assert time.monotonic() < deadline and self.proc.poll() is None, "no DevTools"
                time.sleep(0.1)
            port = int(active.read_text().split()[0])
            tabs = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json").read())
            page = next(t for t in tabs if t["type"] == "page")
            self.ws = connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=30)
            self.ws.__enter__()
        except BaseException:
            self._stop()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.ws.__exit__(*exc)
        self._stop()

    def _stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=10)

    def call(self, method: str, timeout: float = 120.0, **params) -> dict:
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv(timeout=timeout))
            if msg.get("id") == self._id:
                assert "error" not in msg, msg
                return msg["result"]
            if msg.get("method") == "Runtime.consoleAPICalled":
                self.console += [str(a.get("value")) for a in msg["params"]["args"]]

    def wait_for_console(self, text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not any(text in line for line in self.console):
            assert time.monotonic() < deadline, f"no {text!r} in {self.console[-10:]}"
            time.sleep(0.5)
            self.call("Runtime.evaluate", expression="1")  # collects the console so far

    def press(self, key: str, code: str, key_code: int) -> None:
        for kind in ("keyDown", "keyUp"):
            self.call("Input.dispatchKeyEvent", type=kind, key=key, code=code,
                      windowsVirtualKeyCode=key_code, nativeVirtualKeyCode=key_code)

    def screenshot(self) -> np.ndarray:
        import imageio.v3 as iio

        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return iio.imread(io.BytesIO(png))[..., :3].astype(float)


def _viewport(rgb: np.ndarray) -> np.ndarray:
    """The middle of the 3D view (Studio's panels sit at the sides, the bars at the top and
    the bottom, the axes gizmo top right)."""
    h, w = rgb.shape[:2]
    return rgb[int(0.15 * h):int(0.8 * h), int(0.3 * w):int(0.7 * w)]


@pytest.mark.slow
def test_view_replays_in_headless_chromium(run_dir, tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("no Chromium found (Debian: apt-get install -y chromium)")
    port = _free_port()
    env = dict(os.environ, HOME=str(tmp_path))  # Studio saves its settings in ~/.mujoco.ini
    server = subprocess.Popen([sys.executable, "-m", "aros_sim.cli", "view", str(run_dir),
                               "--port", str(port)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env)
    try:
        for line in server.stdout:
            if f"http://localhost:{port}/" in line:
                break
        assert server.poll() is None, server.stderr.read()
        with _DevTools(exe, tmp_path / "chromium") as browser:
            browser.call("Runtime.enable")
            browser.call("Page.enable")
            browser.call("Page.navigate", url=f"http://127.0.0.1:{port}/")
            # The web client's own log: the model bundle arrived and was parsed, then the
            # first frame of Studio's UI was drawn.
            browser.wait_for_console("Model loaded", timeout=120)
            browser.wait_for_console("First remote draw frame", timeout=60)
            first = _viewport(browser.screenshot())
            time.sleep(2.0)
            second = _viewport(browser.screenshot())
            # Space is Studio's Run / Pause key: the browser sends it to the App, the App a
            # StepControlSnapshot to the replay, which stops.
            browser.press(" ", "Space", 32)
            time.sleep(1.0)
            paused = [_viewport(browser.screenshot())]
            time.sleep(2.0)
            paused.append(_viewport(browser.screenshot()))
        # Not blank: the floor, the table and the robot give a wide spread of colours (the
        # empty page is one colour, std 0; Studio's UI alone leaves the view's middle empty).
        assert first.std() > 20 and second.std() > 20, (first.std(), second.std())
        # The replay advances: the arm moved between the two screenshots (> 2 s apart, at
        # 1x; PNG is lossless, so a still view differs by 0). At least 0.5 % of the pixels.
        changed = (np.abs(first - second).sum(axis=-1) > 30).mean()
        assert changed > 0.005, changed
        # Paused, it stands still (what differs by then is rasteriser noise, ~1e-4).
        still = (np.abs(paused[0] - paused[1]).sum(axis=-1) > 30).mean()
        assert still < 0.001, still
    finally:
        if server.poll() is None:
            server.send_signal(signal.SIGINT)  # Ctrl-C, as a user stops it
        try:
            _, err = server.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()  # not left running behind the test
            server.communicate()
            raise
    assert server.returncode == 130 and err == "aros: interrupted\n", (server.returncode, err)
