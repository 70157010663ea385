"""The ``aros`` command line: ``aros info``, ``demo``, ``run``, ``sweep``, ``bench``, ``view``.

Errors are one line on stderr and an exit code (2: invalid input), never a traceback; so is
Ctrl-C ("aros: interrupted", 130), which leaves no partial output files behind.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import math
import sys
import time
from collections.abc import Sequence

from aros_sim import __version__
from aros_sim.errors import ArosError
from aros_sim.interrupt import sticky_interrupts

log = logging.getLogger(__name__)

EXIT_OK, EXIT_FAILED, EXIT_INVALID = 0, 1, 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report Ctrl-C


def _info(args: argparse.Namespace) -> int:
    import mujoco

    from aros_sim import model as aros_model
    from aros_sim import names
    from aros_sim.render import CANDIDATE_BACKENDS, probe_gl_backend

    m = aros_model.load_scene()
    out = [f"aros-sim {__version__}  (mujoco {mujoco.__version__})",
           f"scene: {aros_model.scene_xml()}",
           f"nq={m.nq} nv={m.nv} nu={m.nu} nbody={m.nbody} ngeom={m.ngeom} "
           f"timestep={m.opt.timestep} s", "", "joints (range in deg):"]
    for side in names.SIDES:
        for j in (*names.arm_joints(side), *names.hand_joints(side)):
            lo, hi = (math.degrees(v) for v in m.joint(j).range)
            out.append(f"  {j:<18} [{lo:8.2f}, {hi:8.2f}]")
    out += ["", "actuators:"]
    for i in range(m.nu):
        a = m.actuator(i)
        kind = "motor (N m)" if a.biastype == 0 else "position servo (rad)"
        lo, hi = a.ctrlrange
        out.append(f"  {a.name:<14} {kind:<21} ctrl [{lo:8.3f}, {hi:8.3f}]")
    out += ["", "cameras: " + ", ".join(m.camera(i).name for i in range(m.ncam)),
            "slots: " + ", ".join(names.SLOTS), "", "rendering backends (MUJOCO_GL):"]
    for backend in CANDIDATE_BACKENDS:
        ok, detail = probe_gl_backend(backend)
        out.append(f"  {backend:<7} {'works' if ok else 'unavailable'}: {detail}")
    print("\n".join(out))
    return EXIT_OK


def _format_tables(result) -> str:
    """Tables 2 and 3 of the paper (final and bounce postures) for the run's subproblems."""
    head = (
        f"{'movement':<18} {'sub':<5} {'N':>3} {'N_T':>4} {'M_eq':>5} {'M_ineq':>7} "
        f"{'n_eq':>5} {'n_ineq':>7} {'Obj':>10} {'CPU ms':>8} {'it':>4}  status"
    )
    rows = [head, "-" * len(head)]
    for m in result.movements:
        for s in m.subproblems:
            rows.append(
                f"{m.name[:18]:<18} {s['name']:<5} {s['N']:>3} {s['N_T']:>4} {s['M_eq']:>5} "
                f"{s['M_ineq']:>7} {s['n_eq']:>5} {s['n_ineq']:>7} {s['obj']:>10.4g} "
                f"{1000 * s['cpu_s']:>8.2f} {s['iterations']:>4}  {s['status']}"
            )
    return "\n".join(rows)


def _format_summary(result) -> str:
    head = (
        f"{'movement':<18} {'type':<15} {'t [s]':>13} {'ok':>3} {'clear mm':>9} "
        f"{'coll':>4} {'grasp':>5} {'place mm':>8} {'trk max':>7} {'trk end':>7}"
    )
    rows = [head, "-" * len(head)]
    for m in result.movements:
        clear = "-" if m.min_clearance_m is None else f"{1000 * m.min_clearance_m:.1f}"
        grasp = "-" if m.grasp_success is None else ("yes" if m.grasp_success else "NO")
        place = "-" if m.placement_error_m is None else f"{1000 * m.placement_error_m:.1f}"
        rows.append(
            f"{m.name[:18]:<18} {m.type:<15} {m.t_start:>6.2f}-{m.t_end:<6.2f} "
            f"{'yes' if m.success else 'skip' if m.skipped else 'NO':>3} {clear:>9} "
            f"{len(m.collisions):>4} {grasp:>5} "
            f"{place:>8} {m.max_tracking_error_deg:>7.3f} {m.settled_tracking_error_deg:>7.3f}"
        )
        if m.message:
            rows.append(f"    {m.message}")
        for c in m.collisions[:5]:
            rows.append(
                f"    collision at {c['time']:.3f} s: {c['geom1']} - {c['geom2']} "
                f"({1000 * c['depth_m']:.1f} mm)"
            )
    rows.append(
        f"planning {1000 * result.plan_cpu_s:.0f} ms CPU; simulated "
        f"{result.sim_time_s:.2f} s in {result.sim_wall_s:.2f} s of physics "
        f"({result.sim_time_s / max(result.sim_wall_s, 1e-9):.0f}x real time); "
        f"{'SUCCESS' if result.success else 'FAILED'}"
    )
    return "\n".join(rows)


def _parse_size(text: str) -> tuple[int, int]:
    """``--size WxH``: the renderer's parser, with even sides (H.264)."""
    from aros_sim.render import parse_size, validate_size

    try:
        return validate_size(parse_size(text), even=True)
    except ArosError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _show_progress(args: argparse.Namespace) -> bool:
    """Progress bars go to a terminal only, and not under ``--quiet``."""
    return sys.stderr.isatty() and not getattr(args, "quiet", False)


def _movement_bar(scenario, show: bool):
    """A tqdm bar over the scenario's movements (each planned, then simulated), showing the
    one in progress, and the ``Executor.run`` callback that advances it."""
    from tqdm import tqdm

    todo = [m.name for m in scenario.movements]
    failed = 0
    bar = tqdm(total=len(todo), desc="plan + simulate", unit="movement", disable=not show,
               postfix=todo[0] if todo else None)

    def movement_done(result) -> None:
        nonlocal failed
        failed += not result.success and not getattr(result, "skipped", False)
        bar.update(1)
        now = todo[bar.n] if bar.n < len(todo) else "done"
        bar.set_postfix_str(f"{now}, {failed} failed" if failed else now)

    return bar, movement_done


@contextlib.contextmanager
def _video_during_run(executor, render: bool, args: argparse.Namespace):
    """With rendering on and a second core, a :class:`aros_sim.video.LiveVideo` that renders
    the video's frames while the run goes on (None otherwise); stopped if the run fails."""
    from aros_sim.video import LiveVideo, default_workers

    if not render or default_workers() < 2:
        yield None
        return
    with LiveVideo(executor.model, args.camera, args.size) as video:
        yield video


def _also(movement_done, video, recording):
    """The ``Executor.run`` callback: the progress bar's, then the video's frames so far
    from the executor's ``recording`` (a failed video worker does not stop the run: writing
    the video reports it)."""
    if video is None:
        return movement_done

    def done(result) -> None:
        from aros_sim.errors import RenderError

        movement_done(result)
        try:
            video.extend(recording.time, recording.qpos, recording.mocap_pos,
                         recording.mocap_quat)
        except RenderError as err:
            log.debug("the video's worker failed during the run: %s", err)

    return done


def _run_scenario(scenario, args: argparse.Namespace) -> int:
    from pathlib import Path

    render = not args.no_render
    if render:
        from aros_sim.render import ensure_gl_backend

        ensure_gl_backend()

        from aros_sim.render import resolve_camera
        from aros_sim.world import compile_world

        resolve_camera(compile_world(scenario)[1], args.camera)  # fail before the run
    from aros_sim.execute import Executor
    from aros_sim.outputs import write_run

    out = Path(args.out) if args.out else Path("out") / scenario.name
    from aros_sim.parallel import default_workers

    executor = Executor(scenario, workers=args.plan_workers or default_workers())
    bar, movement_done = _movement_bar(scenario, _show_progress(args))
    with _video_during_run(executor, render, args) as video:
        t0 = time.perf_counter()
        with bar:
            result = executor.run(progress=_also(movement_done, video, executor.recording),
                                  keep_going=args.keep_going)
        run_s = time.perf_counter() - t0
        print(_format_tables(result))
        print()
        print(_format_summary(result))
        write_run(
            out,
            executor,
            result,
            render=render,
            camera=args.camera,
            size=args.size,
            progress=_show_progress(args),
            # Wall seconds: planning (all but the movements' execution; plan_cpu, its
            # solves' CPU seconds in every process), the stepping loops, and the rest of the
            # execution (the grasp and placement checks between phases, the phases planned
            # again at run time).
            timings={"plan": max(0.0, run_s - result.exec_wall_s),
                     "plan_cpu": result.plan_cpu_s, "simulate": result.loop_wall_s,
                     "other": max(0.0, result.exec_wall_s - result.loop_wall_s)},
            video=video,
        )
    print(f"wrote {out}/")
    return EXIT_OK if result.success else EXIT_FAILED


def _demo(args: argparse.Namespace) -> int:
    from aros_sim.scenario import embedded_names, embedded_scenario

    if args.list:
        for name, about in embedded_names().items():
            print(f"{name:14s} {about}")
        return EXIT_OK
    return _run_scenario(embedded_scenario(args.name), args)


def _run(args: argparse.Namespace) -> int:
    from aros_sim.scenario import load_scenario

    return _run_scenario(load_scenario(args.scenario), args)


def _sweep(args: argparse.Namespace) -> int:
    from pathlib import Path

    from aros_sim.sweep import run_sweep, write_sweep

    use_ray = args.ray is not None
    doc = run_sweep(args.n, seed=args.seed, workers=args.workers,
                    ray_address=args.ray or None, use_ray=use_ray,
                    progress=_show_progress(args), family=args.family)
    out = Path(args.out) if args.out else Path("out") / "sweep"
    write_sweep(out, doc)
    s = doc["summary"]
    print(json.dumps(s, indent=2))
    print(f"wrote {out}/sweep.json and {out}/sweep.png")
    ok = (s["reachable_success_rate_pct"] or 0.0) >= 95.0 and s["verified_free_but_collided"] == 0
    return EXIT_OK if ok else EXIT_FAILED


def _bench(args: argparse.Namespace) -> int:
    from pathlib import Path

    from aros_sim.bench import run_bench
    from aros_sim.paper_tables import format_comparison

    def progress(step: str) -> None:
        print(f"... {step}", file=sys.stderr, flush=True)

    doc = run_bench(repeats=args.repeats, with_sequence=not args.quick,
                    render=not args.no_render, progress=None if args.quiet else progress)
    rows = [f"{'problem':8s} {'ours ms':>9s} {'p90':>8s} {'paper ms':>9s} {'p90':>8s} "
            f"{'ratio':>6s}  status ours / paper"]
    for key, e in doc["planner"].items():
        o, p = e.get("ours_stats", {}), e.get("paper_stats", {})
        rows.append(f"{key:8s} {e.get('ours_ms', float('nan')):9.1f} "
                    f"{e.get('ours_p90_ms', float('nan')):8.1f} "
                    f"{e.get('paper_ms', float('nan')):9.1f} "
                    f"{e.get('paper_p90_ms', float('nan')):8.1f} "
                    f"{e.get('ratio', float('nan')):6.2f}  {o.get('status', '-')} / "
                    f"{p.get('status', '-')}")
    print("\n".join(rows))
    print()
    print(format_comparison(doc["paper_comparison"]))
    print()
    summ, goal = doc["planner_summary"], doc["targets"]
    if summ["min_ratio"] is not None:
        print(f"Pa median {summ['pa_median_ms']:.1f} ms (target <= {goal['pa_median_ms']:g}), "
              f"Pb median {summ['pb_median_ms']:.1f} ms (target <= {goal['pb_median_ms']:g}), "
              f"smallest ratio {summ['min_ratio']:.1f}x, {summ['min_ratio_problem']} "
              f"(target >= {goal['min_ratio']:g}x, aim {goal['aim_ratio']:g}x)")
    if doc["sequence_s"] is not None:
        seq = doc["sequence"]
        print(f"sequence: {doc['sequence_s']:.1f} s wall (plan {seq['plan_cpu_s']:.2f} s CPU), "
              f"{seq['movements_ok']}/{seq['movements']} movements ok "
              f"(target <= {goal['sequence_s']:g} s)")
    print(f"realtime factor: {doc['realtime_factor']:.1f}x (physics with PD control "
          f"{doc['physics_realtime_factor']:.1f}x; target >= {goal['realtime_factor']:g}x)")
    phys = doc["physics"]
    print(f"physics loop with control: {phys['loop_cpu_s']:.2f} s CPU, bare mj_step of the same "
          f"states {phys['bare_cpu_s']:.2f} s: {doc['physics_loop_vs_bare']:.2f}x bare speed "
          f"(target >= {goal['physics_loop_vs_bare']:g}x)")
    if doc["sequence_vs_bare"] is not None:
        seq = doc["sequence"]
        print(f"sequence plan + simulate: {doc['sequence_s']:.1f} s, bare mj_step "
              f"{seq['sim_wall_s']:.1f} s: {doc['sequence_vs_bare']:.2f}x bare time "
              f"(target <= {goal['sequence_vs_bare']:g}x)")
    if doc.get("sequence_handover"):
        hand = doc["sequence_handover"]
        print(f"  the nut handed over (no regrasp): {hand['sequence_s']:.1f} s, plan "
              f"{hand['plan_cpu_s']:.2f} s CPU, bare mj_step {hand['sim_wall_s']:.1f} s: "
              f"{hand['vs_bare']:.2f}x bare time")
    if doc["render_fps"]:
        print("render fps 640x480: " + ", ".join(f"{k} {v:.1f}"
                                                 for k, v in doc["render_fps"].items()))
    env = doc["env"]
    bare = doc["env_bare_steps_per_s"]
    print(f"ReachGrasp env steps/s: {doc['env_steps_per_s']:.0f} (target >= "
          f"{goal['env_steps_per_s']:g}); bare physics of its scene {bare:.0f} steps/s = "
          f"{bare / env['frame_skip']:.0f} env steps/s at frame_skip {env['frame_skip']} "
          f"({env['vs_bare']:.2f}x bare)")
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=2, default=float))
        print(f"wrote {args.json}")
    return EXIT_OK


def _view(args: argparse.Namespace) -> int:
    from aros_sim.view import serve

    serve(args.run_dir, host=args.host, port=args.port, open_browser=args.open)
    return EXIT_OK


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a TCP port 0-65535, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _add_quiet(p: argparse.ArgumentParser) -> None:
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bars (they are shown on a terminal only anyway)")


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR",
                   help="output folder (default: ./out/<scenario name>/; replaced as a whole)")
    p.add_argument("--no-render", action="store_true",
                   help="skip the panel sheet, the video and the plots (default: render them)")
    p.add_argument("--camera", default="front",
                   help="camera of the panels and the video (default: %(default)s; "
                        "the scene's cameras: aros info)")
    p.add_argument("--size", type=_parse_size, default=(640, 480), metavar="WxH",
                   help="frame size of the panels and the video in pixels, even sides "
                        "(default: 640x480)")
    p.add_argument("--keep-going", action="store_true",
                   help="after a failed movement, run the rest anyway, each planned from the "
                        "state then (default: stop there and report the rest as skipped)")
    p.add_argument("--plan-workers", type=_positive_int, default=None, metavar="N",
                   help="processes a grasp choice scores its candidates in; the plans are the "
                        "same with any N (default: the cores this process may use, at most 4)")
    _add_quiet(p)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2) instead of usage plus error."""

    def error(self, message: str):  # noqa: D401
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_INVALID)


SWEEP_FAMILIES = ("single", "bimanual")  # aros_sim.sweep.FAMILIES (checked in a test)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="aros",
        description="ARoS in MuJoCo: human-like movements planned with IPOPT, checked in physics.",
        epilog="Run 'aros COMMAND --help' for a command's options. Exit codes: 0 success, "
               "1 a movement or the sweep failed, 2 invalid input, 130 interrupted (Ctrl-C).",
    )
    parser.add_argument("--version", action="version", version=f"aros-sim {__version__}",
                        help="print the version and exit")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more log output: -v info, -vv debug (default: warnings only)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser,
                                help="what to do (each has its own --help)")
    p = sub.add_parser("info", help="print the model's joints, actuators, limits, cameras and "
                                    "which rendering backends work",
                       description="Print the model's joints, actuators, limits, cameras and "
                                   "which off-screen rendering backends work.")
    p.set_defaults(func=_info)
    p = sub.add_parser("demo", help="plan, simulate and judge an embedded scenario (default: the "
                                    "toy-vehicle sequence)",
                       description="Plan, simulate and judge an embedded scenario: by default "
                                   "the toy-vehicle sequence of the paper's Figure 1, or "
                                   "'assembly', the whole toy vehicle; write its output "
                                   "folder.")
    p.add_argument("name", nargs="?", default="toy_vehicle", metavar="NAME",
                   help="the embedded scenario (default: toy_vehicle; --list names them)")
    p.add_argument("--list", action="store_true",
                   help="name the embedded scenarios and stop (default: off)")
    _add_run_options(p)
    p.set_defaults(func=_demo)
    p = sub.add_parser("run", help="plan, simulate and judge a scenario file (TOML)",
                       description="Plan, simulate and judge a scenario file; write its output "
                                   "folder (result.json, trajectory.npz, scene.xml, panels, "
                                   "video, plots).")
    p.add_argument("scenario", metavar="SCENARIO.toml",
                   help="the scenario file (the format: README, 'Scenarios')")
    _add_run_options(p)
    p.set_defaults(func=_run)
    p = sub.add_parser("sweep", help="randomised scenes planned, executed and judged in "
                                     "parallel",
                       description="Randomised scenes planned, executed and judged; write "
                                   "sweep.json and sweep.png. Exit code 0 when at least 95 % "
                                   "of the reachable scenes succeed and none collided after a "
                                   "verified plan.")
    p.add_argument("--n", type=_positive_int, required=True, help="number of scenes (required)")
    p.add_argument("--seed", type=int, default=0,
                   help="sweep seed: the same seed gives the same scenes (default: %(default)s)")
    p.add_argument("--workers", type=_positive_int, default=1,
                   help="local worker processes (default: %(default)s)")
    p.add_argument("--family", choices=SWEEP_FAMILIES, default="single",
                   help="which scenes: single (one arm: pick-and-place, hand-over from the "
                        "partner, slot insertions) or bimanual (a pick-and-place for each arm "
                        "at once, and columns passed from hand to hand across the table) "
                        "(default: %(default)s)")
    p.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                   help="run the scenes as Ray tasks: on a local Ray instance, or on the "
                        "cluster at ADDRESS (default: local processes, see --workers)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: ./out/sweep/)")
    _add_quiet(p)
    p.set_defaults(func=_sweep)
    p = sub.add_parser("bench", help="planner (ours vs paper), sequence, physics, rendering and "
                                     "environment speed, side by side",
                       description="Measure the planner (our settings vs the paper's) on "
                                   "P1-P4, the whole sequence, the physics, rendering and the "
                                   "ReachGrasp environment; print them against the targets.")
    p.add_argument("--json", metavar="FILE",
                   help="also write the numbers as JSON (docs/results.md is made from it by "
                        "scripts/make_results.py; default: print only)")
    p.add_argument("--repeats", type=_positive_int, default=3,
                   help="planner solves per problem and setting (default: %(default)s)")
    p.add_argument("--quick", action="store_true",
                   help="skip the whole-sequence run (default: include it)")
    p.add_argument("--no-render", action="store_true",
                   help="skip the rendering benchmark (default: include it)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no '... step' progress lines on stderr")
    p.set_defaults(func=_bench)
    p = sub.add_parser("view", help="replay a run folder in the browser (MuJoCo Studio's web "
                                    "viewer)",
                       description="Replay RUN_DIR's scene.xml + trajectory.npz in the browser "
                                   "through MuJoCo Studio's web viewer: run / pause, speed, "
                                   "the timeline scrubber, cameras. The viewer has no "
                                   "authentication: it listens on the loopback interface "
                                   "unless --host says otherwise. Ctrl-C stops it.")
    p.add_argument("run_dir", metavar="RUN_DIR",
                   help="an output folder of aros demo / aros run (scene.xml + trajectory.npz)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on; 0.0.0.0 or :: for every interface "
                        "(default: %(default)s)")
    p.add_argument("--port", type=_port, default=8080,
                   help="TCP port; 0 takes the first free one from 8080 (default: %(default)s)")
    p.add_argument("--open", action="store_true",
                   help="open a browser tab on the viewer (default: print its address only)")
    p.set_defaults(func=_view)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=[logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)],
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_INVALID
    ctrl_c = None
    try:
        with sticky_interrupts() as ctrl_c:  # CasADi's IPOPT solves swallow KeyboardInterrupt
            # Before anything imports mujoco: pick (or check the user's) off-screen GL backend.
            from aros_sim.render import ensure_gl_backend

            renders = args.command in ("demo", "run", "bench") and not args.no_render
            ensure_gl_backend(required=renders)
            return args.func(args)
    except BaseException as exc:
        # After Ctrl-C, whatever error follows is its doing (an extension interrupted half-way
        # raises its own error): report the interrupt.
        if isinstance(exc, KeyboardInterrupt) or (ctrl_c is not None and ctrl_c.received):
            print("aros: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        if isinstance(exc, ArosError):
            print(f"aros: error: {exc}", file=sys.stderr)
            return EXIT_INVALID
        raise


if __name__ == "__main__":
    sys.exit(main())
