"""The ``aros`` command line: ``aros info`` (and, as they land, demo, run, bench, sweep).

Errors are one line on stderr and an exit code (2: invalid input), never a traceback.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Sequence

from aros_sim import __version__
from aros_sim.errors import ArosError

EXIT_OK, EXIT_FAILED, EXIT_INVALID = 0, 1, 2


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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="aros",
        description="ARoS in MuJoCo: human-like movements planned with IPOPT, checked in physics.",
    )
    parser.add_argument("--version", action="version", version=f"aros-sim {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more log output (-v info, -vv debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("info", help="print the model's joints, actuators, limits and the "
                                    "rendering backend found")
    p.set_defaults(func=_info)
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
    try:
        return args.func(args)
    except ArosError as exc:
        print(f"aros: error: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except KeyboardInterrupt:
        print("aros: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
