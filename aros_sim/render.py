"""Off-screen rendering of a MuJoCo model: GL backend selection, quality presets, one reusable
renderer per output, and the timeline types (movements, panels) that the outputs consume.

Backend. ``ensure_gl_backend()`` must run before anything imports ``mujoco`` (MuJoCo reads
``MUJOCO_GL`` once, when its GL layer is imported, and an unusable value makes ``import mujoco``
itself fail). It keeps a user's own ``MUJOCO_GL`` and checks that it works; otherwise it tries
``egl`` (Mesa's software EGL on CPU machines, NVIDIA's EGL on GPUs), then ``osmesa``. Each backend
is probed in a subprocess, once per process, so a broken one cannot crash the caller. This module
imports ``mujoco`` only inside functions, so importing it is always safe.

Rendering. ``SceneRenderer`` wraps one ``mujoco.Renderer`` for a camera, an image size and a
preset; create it once per output (the panel sheet, the video) and reuse it for every frame.
``STILLS`` turns shadows, reflections and 8x multisampling on; ``FAST`` turns them off for video
and tessellates round primitives more coarsely (multisampling is the largest cost on a software
rasteriser, then shadows, then the vertex count). ``FAST`` also draws the scene's fixed part (the
sky, the floor, the table, the robot's fixed base) once, and per frame only what moves, kept
where it is nearer than the fixed part: on llvmpipe the sky and the textured floor are most of a
frame's fill, and without shadows or reflections the joined image is the one a full render gives.

Sizes larger than the model's ``<visual><global offwidth offheight>`` are allowed: the off-screen
buffer is raised for that renderer only (the model is restored right after the GL context is made).
"""

from __future__ import annotations

import functools
import importlib
import logging
import os
import subprocess
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from aros_sim.errors import RenderError

if TYPE_CHECKING:
    import mujoco

log = logging.getLogger(__name__)

#: Backends tried, in order, when the user has not set ``MUJOCO_GL``.
CANDIDATE_BACKENDS: tuple[str, ...] = ("egl", "osmesa")
_DISABLED = ("disable", "disabled", "off", "false", "0")
_INSTALL_HINT = (
    "Install an off-screen OpenGL: Mesa's EGL (Debian/Ubuntu: apt-get install libegl1 "
    "libgl1-mesa-dri; Fedora: dnf install mesa-libEGL mesa-dri-drivers), or OSMesa "
    "(apt-get install libosmesa6), or on an NVIDIA machine the driver's libEGL_nvidia; "
    "or run without rendering (--no-render)."
)
#: Largest image side accepted, in pixels (a GL renderbuffer limit on common drivers is 8192+).
MAX_SIDE = 8192

# Creates a GL context and a MuJoCo render context on a tiny model, then reports the GL renderer.
_PROBE_SCRIPT = """
import mujoco
ctx = mujoco.GLContext(16, 16)
ctx.make_current()
model = mujoco.MjModel.from_xml_string("<mujoco/>")
mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
try:
    from OpenGL import GL
    print(GL.glGetString(GL.GL_RENDERER).decode(), end="")
except Exception:
    print("unknown renderer", end="")
mjr.free()
ctx.free()
"""


# ----------------------------------------------------------------------------- GL backend


@functools.cache
def probe_gl_backend(backend: str, timeout_s: float = 60.0) -> tuple[bool, str]:
    """Try ``MUJOCO_GL=backend`` in a subprocess.

    Returns:
        ``(True, GL renderer string)`` if a context could be created and made current, else
        ``(False, the last line of the subprocess's error)``. Cached per process.
    """
    env = dict(os.environ, MUJOCO_GL=backend)
    env.pop("PYOPENGL_PLATFORM", None)  # let the probed backend choose its own platform
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE_SCRIPT],
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return False, f"probe timed out after {timeout_s:.0f} s"
    if proc.returncode == 0:
        return True, proc.stdout.strip()
    lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
    return False, lines[-1].strip() if lines else f"exit status {proc.returncode}"


def ensure_gl_backend(required: bool = True) -> str:
    """Select a working off-screen OpenGL backend and export it as ``MUJOCO_GL``.

    Call this before anything imports ``mujoco``. A user's own ``MUJOCO_GL`` wins; it is checked,
    not replaced.

    Args:
        required: If False and no backend works, set ``MUJOCO_GL=disable`` (so that physics can
            still import mujoco) and return ``"disable"`` instead of raising.

    Returns:
        The backend in use, e.g. ``"egl"``.

    Raises:
        RenderError: The user's ``MUJOCO_GL`` does not work, or (``required``) no backend works.
            The message says what was tried and what to install.
    """
    user = os.environ.get("MUJOCO_GL", "").strip()
    if user:
        value = user.lower()
        if value in _DISABLED:
            if required:
                raise RenderError(
                    f"MUJOCO_GL={user!r} disables rendering; unset it or set it to one of "
                    f"{', '.join(CANDIDATE_BACKENDS)}, or run without rendering (--no-render)."
                )
            return value
        ok, detail = probe_gl_backend(value)
        if not ok:
            raise RenderError(
                f"MUJOCO_GL={user!r} does not work here ({detail}). Unset MUJOCO_GL to let "
                f"aros-sim pick one of {', '.join(CANDIDATE_BACKENDS)}, or fix it. {_INSTALL_HINT}"
            )
        _sync_loaded_gl_layer(value)
        log.debug("MUJOCO_GL=%s (set by the user) renders with %s", value, detail)
        return value

    failures = []
    for backend in CANDIDATE_BACKENDS:
        ok, detail = probe_gl_backend(backend)
        if ok:
            os.environ["MUJOCO_GL"] = backend
            _sync_loaded_gl_layer(backend)
            log.info("off-screen rendering: MUJOCO_GL=%s (%s)", backend, detail)
            return backend
        failures.append(f"{backend}: {detail}")
    if not required:
        os.environ["MUJOCO_GL"] = "disable"
        log.warning(
            "no off-screen OpenGL backend works (%s); rendering disabled", "; ".join(failures)
        )
        return "disable"
    raise RenderError(
        f"no off-screen OpenGL backend works (tried {'; '.join(failures)}). {_INSTALL_HINT}"
    )


def _sync_loaded_gl_layer(backend: str) -> None:
    """If mujoco's GL layer was already imported with another backend, reload it with this one."""
    module = sys.modules.get("mujoco.rendering.classic.gl_context")
    if module is None or getattr(module, "_MUJOCO_GL", backend) == backend:
        return
    try:
        importlib.reload(module)
    except Exception as err:  # the platform of an already imported PyOpenGL cannot change
        raise RenderError(
            f"mujoco's GL layer was loaded with MUJOCO_GL={module._MUJOCO_GL!r} before "
            f"ensure_gl_backend() chose {backend!r} and cannot be switched ({err}); call "
            "ensure_gl_backend() before importing mujoco."
        ) from err
    log.debug("reloaded mujoco's GL layer with MUJOCO_GL=%s", backend)


# ----------------------------------------------------------------------------- timeline


class Segment(NamedTuple):
    """One movement of a run, shown in the video overlay and shaded in the plots."""

    t_start: float  #: [s]
    t_end: float  #: [s]
    label: str  #: e.g. "reach-to-grasp wheel"


class Panel(NamedTuple):
    """One snapshot of the panel sheet."""

    time: float  #: [s]
    letter: str  #: "A" ... "L"
    caption: str  #: e.g. "grasp wheel"; drawn as "B grasp wheel"


def as_segments(segments: Iterable[Sequence]) -> list[Segment]:
    """Accept ``Segment``s or plain ``(t_start, t_end, label)`` tuples."""
    out = [Segment(float(s[0]), float(s[1]), str(s[2])) for s in segments]
    for s in out:
        if not s.t_end >= s.t_start:
            raise RenderError(f"segment {s.label!r} ends before it starts: {s}")
    return out


def as_panels(panels: Iterable[Sequence]) -> list[Panel]:
    """Accept ``Panel``s or plain ``(time, letter, caption)`` tuples."""
    return [Panel(float(p[0]), str(p[1]), str(p[2])) for p in panels]


def active_segment(segments: Sequence[Segment], t: float) -> Segment | None:
    """The movement under way at time ``t`` [s] (the later one where two touch), else None."""
    for s in reversed(segments):
        if s.t_start <= t <= s.t_end:
            return s
    return None


def frame_times(t_start: float, t_end: float, fps: float) -> np.ndarray:
    """Sample times [s] of a video of ``t_end - t_start`` seconds at ``fps``.

    ``round(duration * fps)`` frames (at least one), the k-th at ``t_start + k / fps``.
    """
    if fps <= 0:
        raise RenderError(f"fps must be positive, got {fps}")
    n = max(1, round((t_end - t_start) * fps))
    return t_start + np.arange(n) / fps


class QposTrajectory:
    """A recorded ``qpos`` trajectory (and optionally the mocap bodies' poses), at any time.

    Hinge and slide coordinates and positions are interpolated linearly; the quaternions of free
    and ball joints and of mocap bodies by normalised linear interpolation along the shorter
    arc. Times outside the record are clamped to its ends.

    Args:
        time: Recorded times [s], ``(n,)``, non-decreasing.
        qpos: ``(n, nq)``.
        mocap_pos: ``(n, nmocap, 3)`` [m], if mocap bodies move during the run (else the model's
            defaults are shown).
        mocap_quat: ``(n, nmocap, 4)``.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        time: np.ndarray,
        qpos: np.ndarray,
        mocap_pos: np.ndarray | None = None,
        mocap_quat: np.ndarray | None = None,
    ) -> None:
        import mujoco

        time = np.asarray(time, dtype=float)
        if time.ndim != 1 or len(time) == 0:
            raise RenderError(f"time must be a non-empty 1-D array, got shape {time.shape}")
        if np.any(np.diff(time) < 0):
            raise RenderError("time must be non-decreasing")
        n = len(time)
        self.time = time
        self.qpos = _checked("qpos", qpos, (n, model.nq), "(len(time), nq)")
        self.mocap_pos = None if mocap_pos is None else _checked(
            "mocap_pos", mocap_pos, (n, model.nmocap, 3), "(len(time), nmocap, 3)"
        )  # fmt: skip
        self.mocap_quat = None if mocap_quat is None else _checked(
            "mocap_quat", mocap_quat, (n, model.nmocap, 4), "(len(time), nmocap, 4)"
        )  # fmt: skip
        quat = []
        for j in range(model.njnt):
            adr = int(model.jnt_qposadr[j])
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:  # position, then quaternion
                quat.append(adr + 3)
            elif model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
                quat.append(adr)
        self._quat_adr = np.array(quat, dtype=int)

    @property
    def t_start(self) -> float:
        return float(self.time[0])

    @property
    def t_end(self) -> float:
        return float(self.time[-1])

    def _bracket(self, t: float) -> tuple[int, int, float]:
        """Sample indices around ``t`` and the interpolation weight of the second."""
        time = self.time
        if t <= time[0]:
            return 0, 0, 0.0
        if t >= time[-1]:
            return len(time) - 1, len(time) - 1, 0.0
        i = int(np.searchsorted(time, t, side="right"))  # time[i-1] <= t < time[i]
        t0, t1 = time[i - 1], time[i]
        return i - 1, i, 0.0 if t1 == t0 else float((t - t0) / (t1 - t0))

    def __call__(self, t: float) -> np.ndarray:
        """``qpos`` at time ``t`` [s]."""
        i, k, a = self._bracket(t)
        q0, q1 = self.qpos[i], self.qpos[k]
        q = (1.0 - a) * q0 + a * q1
        for adr in self._quat_adr:
            q[adr : adr + 4] = _nlerp(q0[adr : adr + 4], q1[adr : adr + 4], a)
        return q

    def mocap(self, t: float) -> tuple[np.ndarray | None, np.ndarray | None]:
        """``(mocap_pos, mocap_quat)`` at time ``t`` [s]; None where not recorded."""
        i, k, a = self._bracket(t)
        pos = quat = None
        if self.mocap_pos is not None:
            pos = (1.0 - a) * self.mocap_pos[i] + a * self.mocap_pos[k]
        if self.mocap_quat is not None:
            quat = np.array(
                [
                    _nlerp(p, r, a)
                    for p, r in zip(self.mocap_quat[i], self.mocap_quat[k], strict=True)
                ]
            ).reshape(-1, 4)
        return pos, quat


def _checked(name: str, array: np.ndarray, shape: tuple[int, ...], meaning: str) -> np.ndarray:
    array = np.asarray(array, dtype=float)
    if array.shape != shape:
        raise RenderError(f"{name} must have shape {meaning} = {shape}, got {array.shape}")
    return array


def _nlerp(p: np.ndarray, r: np.ndarray, a: float) -> np.ndarray:
    """Normalised linear interpolation of unit quaternions, along the shorter arc."""
    if np.dot(p, r) < 0:  # q and -q are the same rotation
        r = -r
    v = (1.0 - a) * p + a * r
    return v / np.linalg.norm(v)


# ----------------------------------------------------------------------------- cameras and sizes


def camera_names(model: mujoco.MjModel) -> list[str]:
    """Names of the model's cameras, in id order."""
    return [model.camera(i).name for i in range(model.ncam)]


def resolve_camera(model: mujoco.MjModel, camera: str) -> int:
    """Id of the camera named ``camera``.

    Raises:
        RenderError: No such camera; the message lists the model's cameras.
    """
    names = camera_names(model)
    if camera not in names:
        available = (
            ", ".join(repr(n) for n in names) if names else "none (the model has no cameras)"
        )
        raise RenderError(f"camera {camera!r} does not exist. Available: {available}")
    return names.index(camera)


def parse_size(text: str) -> tuple[int, int]:
    """Parse ``"WxH"`` (e.g. ``"1280x720"``) into ``(width, height)`` [px]."""
    try:
        w, h = (int(part) for part in text.lower().replace(" ", "").split("x"))
    except ValueError:
        raise RenderError(f"size must look like WIDTHxHEIGHT, e.g. 640x480; got {text!r}") from None
    return validate_size((w, h))


def validate_size(size: Sequence[int], *, even: bool = False) -> tuple[int, int]:
    """Check an image size ``(width, height)`` [px] and return it as ints.

    Args:
        even: Require even sides (H.264 in yuv420p needs them).
    """
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise RenderError(f"size must be (width, height) in pixels, got {size!r}") from None
    if not (0 < w <= MAX_SIDE and 0 < h <= MAX_SIDE):
        raise RenderError(f"size {w}x{h} out of range: each side must be in 1..{MAX_SIDE} px")
    if even and (w % 2 or h % 2):
        raise RenderError(f"video size {w}x{h} must have even width and height (H.264 yuv420p)")
    return w, h


# ----------------------------------------------------------------------------- presets


@dataclass(frozen=True)
class RenderPreset:
    """Rendering quality settings.

    ``multisamples`` and the tessellation counts are read when the GL context is made (they
    override the model's ``<visual><quality>`` for that renderer only); the flags per frame.
    """

    name: str
    shadows: bool
    reflections: bool
    skybox: bool
    multisamples: int  #: MSAA samples of the off-screen buffer (0 = no anti-aliasing)
    #: Slices, stacks of round primitives and quads of planes; None keeps the model's values.
    #: Fewer vertices help llvmpipe, whose vertex stage runs on one thread.
    tessellation: tuple[int, int, int] | None = None
    #: Draw what cannot move (the sky, the floor, the table, the robot's fixed base) once and,
    #: per frame, only what moves, joined by depth: the same pixels in a third of the time on
    #: llvmpipe. Used where it gives the same image (see :func:`static_split`), else ignored.
    static_background: bool = False


#: Paper figures: shadows, reflections, 8x anti-aliasing, the model's tessellation.
STILLS = RenderPreset("stills", shadows=True, reflections=True, skybox=True, multisamples=8)
#: Video: no shadows, no reflections, no anti-aliasing, coarser (still smooth-shaded) primitives,
#: the scene's fixed part drawn once.
FAST = RenderPreset(
    "fast", shadows=False, reflections=False, skybox=True, multisamples=0,
    tessellation=(16, 8, 1), static_background=True,
)  # fmt: skip
PRESETS: dict[str, RenderPreset] = {p.name: p for p in (STILLS, FAST)}


def get_preset(preset: str | RenderPreset) -> RenderPreset:
    """A preset by name (``"stills"``, ``"fast"``) or the preset itself."""
    if isinstance(preset, RenderPreset):
        return preset
    if preset not in PRESETS:
        raise RenderError(f"preset {preset!r} does not exist. Available: {', '.join(PRESETS)}")
    return PRESETS[preset]


# ----------------------------------------------------------------------------- fixed layer

#: The group (of geoms and of sites) that holds a renderer's fixed layer in its model copy, and
#: the hidden group that takes the model's own elements of that group there.
_FIXED_GROUP, _SPARE_GROUP = 5, 4


def fixed_bodies(model: mujoco.MjModel) -> np.ndarray:
    """``(nbody,)`` bool: the world and the bodies welded to it (no joint, no mocap body on
    the way), which no ``qpos`` or mocap pose moves."""
    fixed = np.zeros(model.nbody, dtype=bool)
    fixed[0] = True
    for b in range(1, model.nbody):  # a parent's id is smaller than its children's
        fixed[b] = (fixed[model.body_parentid[b]] and model.body_jntnum[b] == 0
                    and model.body_mocapid[b] < 0)  # fmt: skip
    return fixed


def _fixed_layer(
    model: mujoco.MjModel, camera_id: int, preset: RenderPreset
) -> tuple[np.ndarray, np.ndarray] | None:
    """The visible geoms and sites (two bool masks) a renderer may draw once, as a fixed layer
    under what moves, or None where that would change the image.

    Drawing them once and what moves per frame, then keeping per pixel the nearer of the two,
    gives the image of drawing all together when a pixel's colour depends only on the nearest
    surface there, its pose and the camera's and lights' poses: so no shadows, no reflections,
    nothing see-through, and a fixed camera and fixed lights (the headlight follows the camera).
    """
    import mujoco

    if not preset.static_background or preset.shadows or preset.reflections:
        return None
    option = mujoco.MjvOption()
    fixed = fixed_bodies(model)
    still = mujoco.mjtCamLight.mjCAMLIGHT_FIXED
    reasons = []
    if model.cam_mode[camera_id] != still or not fixed[model.cam_bodyid[camera_id]]:
        reasons.append("the camera moves")
    if np.any((model.light_mode != still) | ~fixed[model.light_bodyid]):
        reasons.append("a light moves")
    if option.geomgroup[_FIXED_GROUP] or option.geomgroup[_SPARE_GROUP]:
        reasons.append(f"groups {_SPARE_GROUP} and {_FIXED_GROUP} are shown by default")
    geoms = option.geomgroup[np.clip(model.geom_group, 0, 5)].astype(bool)
    sites = option.sitegroup[np.clip(model.site_group, 0, 5)].astype(bool)
    alpha = [model.geom_rgba[geoms, 3], model.site_rgba[sites, 3],
             model.mat_rgba[model.geom_matid[geoms & (model.geom_matid >= 0)], 3],
             model.mat_rgba[model.site_matid[sites & (model.site_matid >= 0)], 3],
             model.tendon_rgba[:, 3], model.skin_rgba[:, 3], model.flex_rgba[:, 3]]
    if any(np.any(a < 1) for a in alpha):
        reasons.append("a visible element is see-through")
    if reasons:
        log.debug("no fixed layer: %s", "; ".join(reasons))
        return None
    return geoms & fixed[model.geom_bodyid], sites & fixed[model.site_bodyid]


def _regrouped(model: mujoco.MjModel, geoms: np.ndarray, sites: np.ndarray) -> mujoco.MjModel:
    """A copy of ``model`` with the fixed layer's geoms and sites in ``_FIXED_GROUP``."""
    import copy

    model = copy.copy(model)  # MjModel's copy is a deep one
    for group, layer in ((model.geom_group, geoms), (model.site_group, sites)):
        group[group == _FIXED_GROUP] = _SPARE_GROUP
        group[layer] = _FIXED_GROUP
    return model


def _layer_options(option: mujoco.MjvOption) -> tuple[mujoco.MjvOption, mujoco.MjvOption]:
    """Options that show the fixed layer alone, and every visible element but it."""
    import copy

    fixed, moving = copy.copy(option), copy.copy(option)
    for name in ("geomgroup", "sitegroup", "jointgroup", "tendongroup", "actuatorgroup",
                 "flexgroup", "skingroup"):
        getattr(fixed, name)[:] = 0
    fixed.geomgroup[_FIXED_GROUP] = fixed.sitegroup[_FIXED_GROUP] = 1
    return fixed, moving


# ----------------------------------------------------------------------------- renderer


class SceneRenderer:
    """One off-screen renderer for a model, a camera, a size and a preset.

    Create it once per output and reuse it for every frame; close it (or use ``with``). With a
    fixed layer (:attr:`draws_fixed_layer_once`) it draws from a copy of the model made here,
    and the fixed part as it was at the first frame: edit a model before, not during, its use.

    Example:
        >>> with SceneRenderer(model, "front", (640, 480), "fast") as r:
        ...     rgb = r.render_qpos(qpos)  # (480, 640, 3) uint8
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        camera: str,
        size: Sequence[int] = (640, 480),
        preset: str | RenderPreset = "fast",
    ) -> None:
        import mujoco

        self._mujoco = mujoco
        self.model = model
        self.width, self.height = validate_size(size)
        self.preset = get_preset(preset)
        self.camera = camera
        self._camera_id = resolve_camera(model, camera)
        self._data = mujoco.MjData(model)
        fixed = _fixed_layer(model, self._camera_id, self.preset)
        # One option draws every visible element; with a fixed layer, two more draw its
        # elements alone and the others alone (the renderer's model copy puts the fixed ones
        # into a group of their own, hidden by default).
        self._option = mujoco.MjvOption()
        self._layers: tuple[mujoco.MjvOption, mujoco.MjvOption] | None = None
        render_model = model
        if fixed is not None:
            render_model = _regrouped(model, *fixed)
            self._layers = _layer_options(self._option)
            self._option.geomgroup[_FIXED_GROUP] = self._option.sitegroup[_FIXED_GROUP] = 1
        self._background: tuple[np.ndarray, np.ndarray] | None = None  # (rgb, depth), GL rows
        self._renderer = self._make_renderer(render_model)
        self._rgb = np.empty((self.height, self.width, 3), np.uint8)
        self._depth = np.empty((self.height, self.width), np.float32)
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.preset.shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self.preset.reflections
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = self.preset.skybox
        log.debug(
            "renderer %dx%d, camera %r, preset %s, fixed layer %s",
            self.width, self.height, camera, self.preset, self._layers is not None,
        )  # fmt: skip

    def _make_renderer(self, model: mujoco.MjModel) -> mujoco.Renderer:
        glob, quality = model.vis.global_, model.vis.quality
        fields = [(glob, "offwidth"), (glob, "offheight"), (quality, "offsamples")]
        fields += [(quality, "numslices"), (quality, "numstacks"), (quality, "numquads")]
        saved = [getattr(obj, name) for obj, name in fields]
        wanted = [max(saved[0], self.width), max(saved[1], self.height), self.preset.multisamples]
        wanted += list(self.preset.tessellation or saved[3:])
        if self.width > saved[0] or self.height > saved[1]:
            log.info(
                "raising the off-screen buffer from %dx%d to %dx%d for this renderer",
                saved[0], saved[1], wanted[0], wanted[1],
            )  # fmt: skip
        try:
            for (obj, name), value in zip(fields, wanted, strict=True):
                setattr(obj, name, value)
            renderer = self._mujoco.Renderer(model, self.height, self.width)
        except Exception as err:
            raise RenderError(
                f"could not create an off-screen renderer with MUJOCO_GL="
                f"{os.environ.get('MUJOCO_GL', '')!r} ({type(err).__name__}: {err}); call "
                "aros_sim.render.ensure_gl_backend() before importing mujoco."
            ) from err
        finally:
            for (obj, name), value in zip(fields, saved, strict=True):
                setattr(obj, name, value)
        # read depth as 0 at the far plane, larger nearer (what _draw_layer compares)
        renderer._mjr_context.readDepthMap = self._mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        return renderer

    @property
    def draws_fixed_layer_once(self) -> bool:
        """Whether the scene's fixed part is drawn once under each frame's moving part
        (``RenderPreset.static_background``, where it gives the same image)."""
        return self._layers is not None

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` [px]."""
        return self.width, self.height

    @property
    def data(self) -> mujoco.MjData:
        """The renderer's own ``MjData``, which ``render_qpos`` poses."""
        return self._data

    def render(self, data: mujoco.MjData, camera: str | None = None) -> np.ndarray:
        """Render ``data`` (already forwarded) as an ``(height, width, 3)`` uint8 RGB image."""
        if self._renderer is None:
            raise RenderError("render() called after close()")
        cam = self._camera_id if camera is None else resolve_camera(self.model, camera)
        if self._layers is not None and cam == self._camera_id:
            return self._render_over_background(data)
        self._renderer.update_scene(data, cam, self._option)
        return self._renderer.render()

    def _render_over_background(self, data: mujoco.MjData) -> np.ndarray:
        """What moves, drawn over the fixed layer (drawn at the first frame) where it is nearer."""
        import cv2

        fixed, moving = self._layers
        if self._background is None:
            # a context's first frame differs from its later ones by a shade on a few sky
            # pixels (measured on llvmpipe): keep the second, as every later frame shows it
            for _ in range(2):
                rgb, depth = self._draw_layer(data, fixed, self.preset.skybox)
            self._background = rgb.copy(), depth.copy()
        rgb, depth = self._draw_layer(data, moving, False)
        out = self._background[0].copy()
        cv2.copyTo(rgb, np.greater(depth, self._background[1]).view(np.uint8), out)
        return cv2.flip(out, 0) if self._renderer._gl_context else out  # GL rows run upwards

    def _draw_layer(
        self, data: mujoco.MjData, option: mujoco.MjvOption, skybox: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Colour and depth of the elements ``option`` shows, in GL row order (bottom first).

        ``mujoco.Renderer`` reads either colour or depth per render (and converts depth to
        metres), so this renders and reads both through its context itself.
        """
        mujoco, renderer = self._mujoco, self._renderer
        renderer.update_scene(data, self._camera_id, option)
        flags = renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = skybox
        try:
            if renderer._gl_context:
                renderer._gl_context.make_current()
            mujoco.mjr_render(renderer._rect, renderer.scene, renderer._mjr_context)
            mujoco.mjr_readPixels(self._rgb, self._depth, renderer._rect, renderer._mjr_context)
        finally:
            flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = self.preset.skybox
        return self._rgb, self._depth

    def render_qpos(
        self,
        qpos: np.ndarray,
        camera: str | None = None,
        mocap_pos: np.ndarray | None = None,
        mocap_quat: np.ndarray | None = None,
    ) -> np.ndarray:
        """Pose the model at ``qpos`` (and the mocap bodies, if given) and render it.

        Only kinematics is computed (no dynamics): cheap next to the rendering itself.
        """
        mujoco = self._mujoco
        self._data.qpos[:] = qpos
        if mocap_pos is not None:
            self._data.mocap_pos[:] = mocap_pos
        if mocap_quat is not None:
            self._data.mocap_quat[:] = mocap_quat
        mujoco.mj_kinematics(self.model, self._data)
        mujoco.mj_comPos(self.model, self._data)  # cameras and lights that track a subtree's COM
        mujoco.mj_camlight(self.model, self._data)
        mujoco.mj_tendon(self.model, self._data)
        return self.render(self._data, camera)

    def render_at(
        self, trajectory: QposTrajectory, t: float, camera: str | None = None
    ) -> np.ndarray:
        """Render a recorded run at time ``t`` [s]."""
        mocap_pos, mocap_quat = trajectory.mocap(t)
        return self.render_qpos(trajectory(t), camera, mocap_pos, mocap_quat)

    def close(self) -> None:
        """Free the GL context. Safe to call twice."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        if getattr(self, "_renderer", None) is not None:
            self.close()


def render_still(
    model: mujoco.MjModel,
    qpos: np.ndarray | None = None,
    camera: str = "front",
    size: Sequence[int] = (1280, 720),
    preset: str | RenderPreset = "stills",
) -> np.ndarray:
    """One image of the model at ``qpos`` (default: the model's ``qpos0``), e.g. for docs."""
    with SceneRenderer(model, camera, size, preset) as renderer:
        return renderer.render_qpos(model.qpos0 if qpos is None else qpos)


def make_folder(path: str | os.PathLike) -> Path:
    """Create a folder (and its parents) for outputs, or raise ``RenderError`` saying why not."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RenderError(f"cannot create the output folder {os.fspath(path)!r}: {err}") from err
    return path


def save_png(path: str | os.PathLike, rgb: np.ndarray) -> None:
    """Write an RGB uint8 image as PNG (OpenCV)."""
    import cv2

    if not cv2.imwrite(os.fspath(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise RenderError(f"could not write {os.fspath(path)!r}")


def draw_text_box(
    rgb: np.ndarray,
    lines: Sequence[str],
    corner: str = "top-left",
    scale: float = 1.0,
) -> np.ndarray:
    """Draw lines of white text on a translucent dark box in a corner of ``rgb`` (in place).

    Args:
        corner: ``"top-left"``, ``"top-right"``, ``"bottom-left"`` or ``"bottom-right"``.
        scale: Text size relative to an image 480 px high.
    """
    import cv2

    h, w = rgb.shape[:2]
    font = cv2.FONT_HERSHEY_DUPLEX
    font_scale = 0.7 * scale * h / 480
    thick = max(1, round(font_scale * 1.6))
    pad = max(3, round(8 * font_scale))
    sizes = [cv2.getTextSize(t, font, font_scale, thick)[0] for t in lines]
    line_h = max(s[1] for s in sizes) + pad
    box_w = max(s[0] for s in sizes) + 2 * pad
    box_h = line_h * len(lines) + pad
    x0 = pad if corner.endswith("left") else w - box_w - pad
    y0 = pad if corner.startswith("top") else h - box_h - pad
    x0, y0 = max(0, x0), max(0, y0)
    x1, y1 = min(w, x0 + box_w), min(h, y0 + box_h)
    region = rgb[y0:y1, x0:x1]
    region[:] = (0.45 * region).astype(np.uint8)  # darken: legible on any background
    for k, text in enumerate(lines):
        org = (x0 + pad, y0 + (k + 1) * line_h)
        cv2.putText(rgb, text, org, font, font_scale, (255, 255, 255), thick, cv2.LINE_AA)
    return rgb
