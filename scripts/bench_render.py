"""Benchmark off-screen rendering: frames/s of the ``fast`` and ``stills`` presets side by side,
plus the whole video pipeline (fast preset + overlay + H.264 encoding), in one process.

    python scripts/bench_render.py                    # the shipped scene, 640x480, camera front
    python scripts/bench_render.py --size 1280x720 --frames 60
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from aros_sim.render import ensure_gl_backend, parse_size, probe_gl_backend


def _pose_sequence(model, n: int):
    """``n`` poses: every hinge swings a little around the home pose, so frames differ."""
    import mujoco
    import numpy as np

    q0 = model.key_qpos[0].copy() if model.nkey else model.qpos0.copy()
    qpos = np.tile(q0, (n, 1))
    hinges = [
        int(model.jnt_qposadr[j])
        for j in range(model.njnt)
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    ]
    phase = np.linspace(0, 2 * np.pi, n)[:, None]
    qpos[:, hinges] += 0.2 * np.sin(phase + np.arange(len(hinges)))
    return qpos


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--xml", type=Path, help="model to render (default: the shipped scene)")
    parser.add_argument("--camera", default="front")
    parser.add_argument("--size", default="640x480", type=parse_size, help="WIDTHxHEIGHT")
    parser.add_argument("--frames", type=int, default=90, help="timed frames per preset")
    args = parser.parse_args()

    backend = ensure_gl_backend()
    import mujoco
    import numpy as np

    from aros_sim.render import SceneRenderer
    from aros_sim.video import render_video

    if args.xml is None:
        from aros_sim.model import load_scene

        model = load_scene()
    else:
        model = mujoco.MjModel.from_xml_path(str(args.xml))
    width, height = args.size
    qpos = _pose_sequence(model, args.frames)
    print(f"backend MUJOCO_GL={backend} ({probe_gl_backend(backend)[1]})")
    print(f"model: {model.ngeom} geoms; camera {args.camera!r}; {width}x{height} px")
    rows = []
    for preset in ("fast", "stills"):
        with SceneRenderer(model, args.camera, (width, height), preset) as renderer:
            for q in qpos[:5]:  # warm up: shaders, textures, shadow map
                renderer.render_qpos(q)
            t0 = time.perf_counter()
            for q in qpos:
                renderer.render_qpos(q)
            rows.append((preset, args.frames / (time.perf_counter() - t0)))
    with tempfile.TemporaryDirectory() as tmp:
        times = np.arange(args.frames) / 30.0
        info = render_video(
            model, times, qpos, Path(tmp) / "bench.mp4",
            segments=[(0.0, times[-1], "benchmark")], camera=args.camera, size=(width, height),
            progress=False,
        )  # fmt: skip
        rows.append(("video (fast + overlay + H.264)", info.render_fps))
    print(f"{'preset':<32}{'frames/s':>10}")
    for name, fps in rows:
        print(f"{name:<32}{fps:>10.1f}")


if __name__ == "__main__":
    main()
