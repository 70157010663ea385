"""Benchmark off-screen rendering: frames/s of the ``fast`` and ``stills`` presets side by side,
plus the whole video pipeline (fast preset + overlay + H.264 encoding), in one process.

Rounds are interleaved and the median and best are printed with the load average, since on a
shared 2-core machine other processes move the numbers a lot.

    python scripts/bench_render.py                    # the shipped scene, 640x480, camera front
    python scripts/bench_render.py --size 1280x720 --frames 60
"""

from __future__ import annotations

import argparse
import os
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
    parser.add_argument("--frames", type=int, default=60, help="fast frames per round")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds per row")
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
    print(f"backend MUJOCO_GL={backend} ({probe_gl_backend(backend)[1]}), {os.cpu_count()} CPUs")
    print(f"model: {model.ngeom} geoms; camera {args.camera!r}; {width}x{height} px")
    load_before = os.getloadavg()[0]

    def frames_per_s(renderer: SceneRenderer, poses: np.ndarray) -> float:
        t0 = time.perf_counter()
        for q in poses:
            renderer.render_qpos(q)
        return len(poses) / (time.perf_counter() - t0)

    def video_per_s(path: Path) -> float:
        times = np.arange(len(qpos) + 1) / 30.0  # len(qpos) frames at 30 fps
        info = render_video(
            model, times, np.vstack([qpos, qpos[-1:]]), path,
            segments=[(0.0, times[-1], "benchmark")], camera=args.camera, size=(width, height),
            progress=False,
        )  # fmt: skip
        return info.render_fps

    # Both presets in one process, side by side, rounds interleaved so that any load from other
    # processes affects every row alike. Stills are ~10x slower: a fifth of the frames per round.
    samples: dict[str, list[float]] = {"fast": [], "stills": [], "video": []}
    with (
        SceneRenderer(model, args.camera, (width, height), "fast") as fast,
        SceneRenderer(model, args.camera, (width, height), "stills") as stills,
        tempfile.TemporaryDirectory() as tmp,
    ):
        for renderer in (fast, stills):  # warm up: shaders, textures, shadow map
            frames_per_s(renderer, qpos[:3])
        for _ in range(args.rounds):
            samples["fast"].append(frames_per_s(fast, qpos))
            samples["stills"].append(frames_per_s(stills, qpos[::5]))
            samples["video"].append(video_per_s(Path(tmp) / "bench.mp4"))
    load_after = os.getloadavg()[0]
    labels = {
        "fast": "fast (no shadows/refl./AA)",
        "stills": "stills (shadows, refl., 8x AA)",
        "video": "video: fast + overlay + H.264",
    }
    print(f"{'preset':<32}{'median':>10}{'best':>10}  frames/s over {args.rounds} rounds")
    for key, values in samples.items():
        print(f"{labels[key]:<32}{np.median(values):>10.1f}{max(values):>10.1f}")
    print(f"1-min load average {load_before:.2f} before, {load_after:.2f} after")


if __name__ == "__main__":
    main()
