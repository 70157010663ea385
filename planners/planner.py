"""The human-like planner of one arm: movement types built from Pa, Pb and Eq. (1).

| movement | subproblems | phases |
|---|---|---|
| :meth:`ArmPlanner.reach` | Pa + Pb (nj = arm + hand) to a palm target | reach |
| :meth:`ArmPlanner.request` | Pb (nj = arm + hand), final posture given | request |
| :meth:`ArmPlanner.reach_to_grasp` | Pa + Pb (nj = arm + hand) | reach |
| :meth:`ArmPlanner.transport` | Pa1 + Pa2 + Pb (nj = arm) | approach (bounce), insert (direct) |
| :meth:`ArmPlanner.return_home` | Pb (nj = arm + hand), final posture = home | home |

(The paper's: arm 7, hand 2.) Postures are vectors of planner variables ``[arm joints, hand
variables]`` [rad, or m for slide joints] (:attr:`ArmPlanner.variables`). One
planner is built per (model, arm, settings) and reused: every NLP structure is built once and
cached (paper mode: obstacle kinds and which spheres face which obstacle; fast mode: slot
counts per obstacle kind, see :mod:`planners.final_screened` and
:mod:`planners.bounce_screened`); poses, targets, held objects and postures are parameters.

Moving obstacles (:class:`~planners.moving.MovingSpheres`, e.g. another arm's body along its
plan; ``moving=`` on every movement, times from the movement's start): Pb keeps the arm's
spheres (and a held object's) clear of them at every interior sample t_i, as sphere
obstacles at their positions at t_i with the static obstacles' clearance; each Pa keeps
the final posture clear of them where they are when its phase ends. :meth:`ArmPlanner.sweep`
gives this arm's own plan as such spheres, for the next arm's planning.

Every movement given ``data`` is checked in MuJoCo (:mod:`planners.verification`). Where the
check finds the plan closer than ``verify_margin`` to an obstacle (the NLPs see the robot as
spheres, which only approximate its geoms), the movement is planned again with that obstacle
grown by the shortfall (:meth:`ArmPlanner._kept_clear`).
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Sequence
from dataclasses import replace

import casadi as ca
import mujoco
import numpy as np

from planners.arm_model import ArmModel
from planners.bounce_posture import BouncePostureProblem
from planners.bounce_screened import ScreenedBounceSolver, SlotBounceProblem
from planners.description import ArmDescription
from planners.errors import InvalidInputError
from planners.final_posture import FinalPostureProblem
from planners.final_screened import ScreenedFinalSolver, SlotFinalProblem
from planners.kinematics import name_to_id
from planners.moving import MovingSpheres, SphereSamples, obstacles_at
from planners.nlp import SubproblemResult, refused, summed
from planners.obstacles import Obstacle, colliding_geoms, from_geom, grown
from planners.plan import Detour, MovementPlan, Phase
from planners.settings import PlannerSettings
from planners.targets import Grasp, HeldObject, PalmTarget, Placement
from planners.trajectory import Eq1Trajectory
from planners.verification import PlanVerifier

LOG = logging.getLogger(__name__)

#: A joint moving more than this between the approach and insertion postures of a placement
#: means they are on different branches of the arm's redundancy [rad].
BRANCH_JUMP = 0.5
#: A final-posture target this much beyond the palm's reach is refused without a solve [m]
#: (IPOPT meets its position rows to ~1e-8 m; the margin keeps rounding out of the call).
REACH_MARGIN = 1e-6
#: Moving spheres overlapping this arm's by more than this between Pb's samples ask for more
#: samples [m] (less is rounding: Pa's and Pb's rows hold to IPOPT's tolerance).
OVERLAP_TOL = 1e-6
#: A plan that MuJoCo's check finds closer than the margin to an obstacle, by at most
#: GROW_MAX (what the robot's spheres can miss of its geoms, not a plan through the
#: obstacle), is planned again with that obstacle grown by the shortfall plus GROW_EXTRA
#: [m], at most GROW_ROUNDS times.
GROW_ROUNDS = 2
GROW_EXTRA = 0.001
GROW_MAX = 0.005
#: Where Pb's answer grazed an obstacle between its samples (by at most GROW_MAX) and the
#: answer with twice the samples has an objective DETOUR_RATIO times that, and at least
#: DETOUR_MIN, the movement is also planned with the sparser samples and that obstacle
#: grown by the shortfall plus GROW_EXTRA; the smaller bounce of the two verified plans is
#: kept. (Measured: a column carried from a hand-over to its socket grazed the base plate by
#: 0.8 mm at N_T = 10; at N_T = 20 Pb's objective went from 0.39 to 5.0, a palm path of
#: 3.9 m for 0.17 m, at up to 2 m/s, that shook the column 7.9 mm in the hand.)
DETOUR_RATIO = 4.0
DETOUR_MIN = 0.5


#: Built NLP structures, shared by the planners of one process with the same
#: :meth:`ArmPlanner.fingerprint` (a sweep's scenes and an environment's episodes each
#: build a planner for the same robot: its structures depend on the arm, the settings and
#: the layout only). Built once, a structure serves every later planner of that arm: over
#: ten scenes of aros sweep --n 30 --seed 1, builds were 7.5 s of 16 s of planning CPU.
_STRUCTURES: dict[bytes, tuple[dict[tuple, FinalPostureProblem | SlotFinalProblem],
                                dict[tuple, BouncePostureProblem | SlotBounceProblem]]] = {}


class ArmPlanner:
    """Plans the movements of one arm and hand of ``model``.

    Args:
        model: The MuJoCo model.
        arm: The arm's names and hand (e.g. ``ArmDescription.from_joints(model, joints,
            "palm", hand)``).
        settings: Planner settings (paper defaults).
        verify: Check every successful plan with MuJoCo geom distances (needs ``data``).
        qpos: The model posture that holds the joints of the arm's tree the planner does
            not drive (a hand without a hand interface, a passive joint), as they will be
            when the plans run, e.g. the start state's ``data.qpos``; None: ``qpos0``. The
            body spheres sit where these joints put them.
    """

    def __init__(self, model: mujoco.MjModel, arm: ArmDescription,
                 settings: PlannerSettings | None = None, verify: bool = True,
                 qpos: np.ndarray | None = None) -> None:
        self.model = model
        self.description = arm
        self.settings = settings or PlannerSettings()
        self.arm = ArmModel(model, arm, self.settings.body, qpos)
        self.closure = arm.hand.closure_solver(model, arm) if arm.hand.can_grasp else None
        self.verify = verify
        palm_body = int(model.site_bodyid[model.site(arm.palm_site).id])
        self.verifier = PlanVerifier(model, self.arm.kin.root, palm_body)
        self.variables = arm.arm_joints + (arm.hand_variables if self.arm.has_hand else ())
        self._final_cache, self._bounce_cache = _STRUCTURES.setdefault(self.fingerprint(),
                                                                       ({}, {}))
        self._screened = ScreenedBounceSolver(self.arm, self.settings, self._bounce_cache)
        self._screened_final = ScreenedFinalSolver(model, self.arm, self.settings,
                                                   self._final_cache)

    def fingerprint(self) -> bytes:
        """What this planner's NLP structures depend on: the arm's kinematics and body model
        (its sphere centres and palm frame as functions of the planner variables, the
        radii), its variables' limits and the hand's coupling, and the settings. Planners
        with the same fingerprint share their built structures (:data:`_STRUCTURES`)."""
        arm = self.arm
        q, hand = ca.SX.sym("q", arm.n_arm), ca.SX.sym("hand", arm.n_hand)
        geo = arm.geometry(q, hand)
        geometry = ca.Function("geometry", [q, hand], [geo.centres, geo.palm_pos, geo.palm_rot])
        h = hashlib.sha256(geometry.serialize().encode())
        for v in (arm.radii, arm.var_lower, arm.var_upper, arm.hand_a, arm.hand_b):
            h.update(np.ascontiguousarray(v, dtype=float).tobytes())
        h.update(f"{arm.n_arm} {arm.n_hand} {arm.has_hand} {self.settings!r}".encode())
        return h.digest()

    # ------------------------------------------------------------------ helpers

    def variables_from_qpos(self, qpos: np.ndarray) -> np.ndarray:
        """Planner variables read from a model ``qpos`` (the hand's from its joints, see
        :meth:`~planners.hands.Hand.variables_from_joints`; BarrettHand-like: finger = mean proximal
        angle)."""
        m, d = self.model, self.description
        arm = [qpos[m.joint(j).qposadr[0]] for j in d.arm_joints]
        if not self.arm.has_hand:
            return np.array(arm)
        hand = d.hand.variables_from_joints([qpos[m.joint(j).qposadr[0]]
                                             for j in d.hand_joints])
        return np.array(arm + list(hand))

    def _check_posture(self, name: str, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float).ravel()
        if q.shape != (self.arm.n_vars,) or not np.all(np.isfinite(q)):
            raise InvalidInputError(
                f"{name} = {q.tolist()} must be {self.arm.n_vars} finite values "
                f"({', '.join(self.variables)})")
        return q

    def spheres(self, x: np.ndarray, held: HeldObject | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
        """The arm's body-model spheres (those of its own avoidance constraints: links,
        fingers, then ``held``'s if given) at posture ``x`` (planner variables), world
        frame: centres (S, 3) [m] and radii (S,) [m]."""
        x = self._check_posture("x", x)
        return self._sphere_centres(x[None], held)[0], self._sphere_radii(held)

    def _sphere_radii(self, held: HeldObject | None) -> np.ndarray:
        return self.arm.radii if held is None else np.concatenate(
            [self.arm.radii, held.palm_spheres()[3::4]])

    def _sphere_centres(self, xs: np.ndarray, held: HeldObject | None) -> np.ndarray:
        """Sphere centres (m, S, 3) at postures ``xs`` (m, planner variables)."""
        held_v = np.zeros(0) if held is None else held.palm_spheres()
        n, nh = self.arm.n_arm, self.arm.n_hand
        hands = xs[:, n:n + nh] if xs.shape[1] >= n + nh else np.zeros((len(xs), nh))
        fn = self.arm.centre_function(len(held_v) // 4).map(len(xs))
        c = np.array(fn(xs[:, :n].T, hands.T, held_v))  # 3 x (m S), sample-major
        return c.reshape(3, len(xs), -1).transpose(1, 2, 0)

    def sweep(self, phases: Sequence[Phase], t0: float = 0.0, dt: float = 0.02,
              held: HeldObject | None = None, name: str = "arm") -> MovingSpheres:
        """This arm's spheres (:meth:`spheres`) along consecutive ``phases`` (phase k starts
        when phase k - 1 ends, the first at ``t0`` [s]), sampled every ``dt`` [s] or less
        and at every phase boundary (there: the end posture of the phase that ends), as
        moving spheres for the planning of another arm. ``held``: an object held throughout.
        Its ``geoms``: the arm's colliding geoms (and the held body's)."""
        if not phases:
            raise InvalidInputError("sweep needs at least one phase")
        if not (np.isfinite(dt) and dt > 0 and np.isfinite(t0)):
            raise InvalidInputError(f"sweep: dt = {dt} s must be > 0 and t0 = {t0} s finite")
        times, xs, start = [], [], float(t0)
        for k, ph in enumerate(phases):
            if tuple(ph.variables) != tuple(self.variables):
                raise InvalidInputError(
                    f"phase {ph.name!r} is over {', '.join(ph.variables)}; this planner's "
                    f"variables are {', '.join(self.variables)}")
            n = max(int(np.ceil(ph.T / dt - 1e-9)), 1)
            local = np.linspace(0.0, ph.T, n + 1)[0 if k == 0 else 1:]
            xs.append(ph.trajectory.sample(local).q)
            times.append(start + local)
            start += ph.T
        centres = self._sphere_centres(np.vstack(xs), held)
        geoms = [int(g) for g in self.verifier.robot]
        if held is not None:
            geoms += colliding_geoms(self.model, self._body_id(held.body), subtree=True)
        return MovingSpheres(name, np.concatenate(times), centres, self._sphere_radii(held),
                             geoms)

    def _moving_samples(self, moving: Sequence[MovingSpheres], times: np.ndarray
                        ) -> tuple[SphereSamples | None, tuple[int, ...]]:
        """The moving spheres at ``times`` and the arm's spheres that face every one of them:
        those the reach pruning keeps for the one that comes nearest the arm
        (:meth:`ArmModel.pairs`); (None, ()) when none can come near. One pair set for all
        keeps the NLP structures few (they depend on the count of moving spheres and this
        set, not on which of them are near)."""
        samples = SphereSamples.of(self._check_moving(moving), times)
        if samples is None:
            return None, ()
        # The pruning's bound (obstacle_distance_bound: the sphere's bounding box) for
        # every sphere and time; the nearest one's pairs hold every other one's.
        y = np.abs(samples.centres - self.arm.anchor) - samples.radii[None, :, None]
        bound = np.linalg.norm(np.maximum(y, 0.0), axis=-1)  # (t, M)
        i, m = np.unravel_index(np.argmin(bound), bound.shape)
        nearest = Obstacle("nearest", "sphere", samples.centres[i, m], np.eye(3),
                           np.full(3, samples.radii[m]))
        pairs = self.arm.pairs([nearest])[0]
        return (samples, pairs) if pairs else (None, ())

    @staticmethod
    def _check_moving(moving: Sequence[MovingSpheres]) -> tuple[MovingSpheres, ...]:
        moving = tuple(moving)
        for m in moving:
            if not isinstance(m, MovingSpheres):
                raise InvalidInputError(f"moving obstacles must be MovingSpheres; got "
                                        f"{type(m).__name__}")
        return moving

    def phase(self, name: str, theta0: np.ndarray, thetaf: np.ndarray,
              thetab: np.ndarray | None = None, T: float | None = None) -> Phase:
        """An Eq. (1) phase over the planner variables (``thetab = None``: direct; ``T``
        [s] defaults to the settings'), e.g. a retraction after an insertion."""
        theta0 = self._check_posture("theta0", theta0)
        thetaf = self._check_posture("thetaf", thetaf)
        zeros = np.zeros_like(theta0)
        traj = Eq1Trajectory(theta0, thetaf, thetab, zeros, zeros, T or self.settings.T,
                             self.settings.tb)
        return Phase(name, self.variables, self.description.driven_joints, traj,
                     self.arm.hand_a, self.arm.hand_b)

    def _pairs(self, obstacles: Sequence[Obstacle], held: int) -> tuple[tuple[int, ...], ...]:
        return tuple(self._with_held(p, held) for p in self.arm.pairs(obstacles))

    def _with_held(self, arm_pairs: tuple[int, ...], held: int) -> tuple[int, ...]:
        """``arm_pairs`` and the indices of ``held`` held-object spheres (after the arm's)."""
        n = len(self.arm.spheres)
        return tuple(arm_pairs) + tuple(range(n, n + held))

    def _final_problem(self, obstacles: Sequence[Obstacle], target: Obstacle | None,
                       held: int, name: str, moving: int = 0,
                       moving_pairs: tuple[int, ...] = ()) -> FinalPostureProblem:
        """The full Pa for ``obstacles``, the last ``moving`` of them moving spheres (all
        facing ``moving_pairs``)."""
        kinds = tuple(o.kind for o in obstacles)
        static = list(obstacles)[:len(obstacles) - moving]
        pairs = self._pairs(static, held) + (self._with_held(moving_pairs, held),) * moving
        key = (kinds, pairs, target.kind if target else None, held, name)
        if key not in self._final_cache:
            self._final_cache[key] = FinalPostureProblem(
                self.model, self.arm, kinds, pairs, key[2], held, self.settings, name)
        return self._final_cache[key]

    def _solve_final(self, name: str, q0: np.ndarray, target: PalmTarget, hand: np.ndarray,
                     obstacles: Sequence[Obstacle], target_obstacle: Obstacle | None = None,
                     held: np.ndarray | None = None, delta: float | None = None,
                     start: SubproblemResult | None = None,
                     moving: Sequence[MovingSpheres] = (), at: float = 0.0
                     ) -> SubproblemResult:
        """Pa: in fast mode by screening (:mod:`planners.final_screened`, the full
        transcription as its fallback; ``start``: warm-start from that nearby answer), in
        paper mode with all the reach-pruned pairs, cold as in the paper. ``moving``: kept
        clear of as sphere obstacles where they are at time ``at`` [s] (the phase's end)."""
        nh = 0 if held is None else len(held) // 4
        pairs = self.arm.pairs(obstacles)
        samples, mpairs = self._moving_samples(moving, np.array([at]))
        m = 0 if samples is None else samples.n
        if m:
            obstacles = list(obstacles) + obstacles_at(moving, at)
            pairs += (mpairs,) * m
        out_of_reach = self._out_of_reach(name, q0, target)
        if out_of_reach is not None:
            return out_of_reach

        def full(x0: np.ndarray | None = None) -> SubproblemResult:
            prob = self._final_problem(obstacles, target_obstacle, nh, name, m, mpairs)
            return prob.solve(q0, target, hand, obstacles, target_obstacle, held=held, x0=x0,
                              delta=delta)

        if self.settings.solver.mode == "paper":
            return full()
        return self._screened_final.solve(name, q0, target, hand, obstacles, pairs,
                                          target_obstacle, held=held, delta=delta,
                                          fallback=full, start=start)

    def _out_of_reach(self, name: str, q0: np.ndarray, target: PalmTarget
                      ) -> SubproblemResult | None:
        """Pa's answer, without a solve, when its target is provably out of the arm's reach:
        the palm would be further from the arm's anchor than any posture puts it
        (:attr:`ArmModel.palm_reach`; the target's point sits ``|point|`` from the palm).
        None when it may be in reach. An infeasible Pa otherwise costs IPOPT its iteration
        limit from several seeds (0.5-1 s); this check, microseconds."""
        gap = (np.linalg.norm(np.asarray(target.position) - self.arm.anchor)
               - np.linalg.norm(target.point) - self.arm.palm_reach)
        if not gap > REACH_MARGIN:
            return None
        return refused(name, q0[:self.arm.n_arm], "Out_Of_Reach", gap)

    def _bounce_problem(self, nj: int, obstacles: Sequence[Obstacle], target: Obstacle | None,
                        held: int, n_t: int, moving: int = 0,
                        moving_pairs: tuple[int, ...] = ()) -> BouncePostureProblem:
        kinds = tuple(o.kind for o in obstacles)
        pairs = self._pairs(obstacles, held)
        key = (nj, kinds, pairs, target.kind if target else None, held, n_t, moving,
               moving_pairs)
        if key not in self._bounce_cache:
            self._bounce_cache[key] = BouncePostureProblem(
                self.arm, nj, kinds, pairs, key[3], held, self.settings, n_t,
                moving=moving, moving_pairs=moving_pairs)
        return self._bounce_cache[key]

    def _solve_bounce(self, nj: int, obstacles: Sequence[Obstacle], target: Obstacle | None,
                      n_t: int, theta0: np.ndarray, thetaf: np.ndarray,
                      hand: np.ndarray | None = None,
                      held: np.ndarray | None = None,
                      x0: np.ndarray | None = None,
                      moving: Sequence[MovingSpheres] = (), t0: float = 0.0,
                      T: float | None = None) -> SubproblemResult:
        """Pb: in fast mode by screening (:mod:`planners.bounce_screened`, the full
        transcription as its fallback), in paper mode with all the reach-pruned pairs.
        ``x0``: start there instead of at the direct movement. ``moving``: kept clear of at
        each interior sample, the phase starting at ``t0`` [s] and lasting ``T`` [s]
        (default the settings')."""
        nh = 0 if held is None else len(held) // 4
        T = T or self.settings.T
        samples, mpairs = self._moving_samples(moving, t0 + T * np.arange(1, n_t) / n_t)
        mpairs = self._with_held(mpairs, nh) if samples is not None else ()
        m = 0 if samples is None else samples.n

        def full(start: np.ndarray | None = None) -> SubproblemResult:
            return self._bounce_problem(nj, obstacles, target, nh, n_t, m, mpairs).solve(
                theta0, thetaf, obstacles, target, hand=hand, held=held, x0=start,
                moving=samples)

        if self.settings.solver.mode == "paper":
            return full(x0)
        return self._screened.solve(nj, n_t, theta0, thetaf, obstacles,
                                    self._pairs(obstacles, nh), target, hand=hand, held=held,
                                    x0=x0, fallback=full, moving=samples, moving_pairs=mpairs)

    def _kept_clear(self, run, obstacles: Sequence[Obstacle], data: mujoco.MjData | None = None,
                    exempt: Sequence[int] = ()) -> MovementPlan:
        """``run(obstacles) -> MovementPlan``, planned again where MuJoCo's check finds it
        closer than the margin to one of ``obstacles``.

        The NLPs keep the robot's spheres off each obstacle's primitive, but the spheres only
        approximate the robot's geoms: a finger link can pass a plate a few tenths of a
        millimetre closer than the spheres do. Where the shortfall is at most
        :data:`GROW_MAX` (more is a plan through the obstacle, which growing it would only
        bend into a wild detour), the obstacle the check names is grown by the shortfall
        (plus :data:`GROW_EXTRA`) and everything is solved again, up to
        :data:`GROW_ROUNDS` times; a geom the check names that no obstacle stands for (the
        caller left it out: a table leg, far from most movements) joins them so, at its pose
        in ``data`` (not one of ``exempt``, the geoms the movement means to touch). Where
        the grown obstacle leaves no posture, the plan before
        stands, with the check that failed it. A verified plan with a ``detour``
        (:class:`~planners.plan.Detour`) is planned once more with the obstacle it grazed
        grown (:data:`DETOUR_RATIO`), and the smaller bounce stands. The returned plan's
        stats hold every round's subproblems, in the order they ran.
        """
        obstacles = list(obstacles)
        plan = run(obstacles)
        stats, unused = plan.stats, plan.unused_cpu_s
        for _ in range(GROW_ROUNDS):
            v = plan.verification
            short = self.settings.verify_margin - v.min_clearance if v is not None else 0.0
            if plan.success or not 0.0 < short <= GROW_MAX:
                break
            k = self.obstacle_at(obstacles, v.where[3])
            if k is None:
                k = self._left_out(obstacles, v.where[3], data, exempt)
            if k is None:
                break
            by = short + GROW_EXTRA
            LOG.info("%s: %.4f m from %s at %s %.2f s; planning again with it grown by "
                     "%.4f m", plan.kind, v.min_clearance, obstacles[k].name, v.where[0],
                     v.where[1], by)
            obstacles[k] = grown(obstacles[k], by)
            again = run(obstacles)
            stats, unused = stats + again.stats, unused + again.unused_cpu_s
            if not again.success and again.verification is None:
                break  # no posture keeps that far: the plan before and its check stand
            plan = again
        d = plan.detour
        k = None if d is None or not plan.success else self.obstacle_at(obstacles, d.geom)
        if k is not None:
            trial = list(obstacles)
            trial[k] = grown(trial[k], d.shortfall + GROW_EXTRA)
            LOG.info("%s: Pb's objective %.3g with twice the samples, %.3g with them grazing "
                     "%s; planning again with it grown by %.4f m", plan.kind, d.dense_obj,
                     d.sparse_obj, d.geom, d.shortfall + GROW_EXTRA)
            again = run(trial)
            stats, unused = stats + again.stats, unused + again.unused_cpu_s
            if again.success and _bounce_objective(again) < d.dense_obj:
                plan = again
        if stats is plan.stats and unused == plan.unused_cpu_s:
            return plan
        return replace(plan, stats=stats, unused_cpu_s=unused)

    def _left_out(self, obstacles: list[Obstacle], geom_name: str,
                  data: mujoco.MjData | None, exempt: Sequence[int]) -> int | None:
        """Where no obstacle stands for the scene geom ``geom_name``: one for it at its pose
        in ``data``, appended to ``obstacles``, and its index; None without ``data``, for an
        unknown name, the robot's own geoms or ``exempt`` ones."""
        g = self._geom_id(geom_name)
        if data is None or not 0 <= g < self.model.ngeom or g in exempt or \
                int(self.model.geom_bodyid[g]) in self.verifier.arm_bodies:
            return None
        obstacles.append(from_geom(self.model, data, g))
        return len(obstacles) - 1

    def _geoms_of(self, body: str | None, geoms: Sequence[int] = ()) -> tuple[int, ...]:
        """``geoms`` and those of the body named ``body`` (None: none), by id."""
        b = -1 if body is None else mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY,
                                                       body)
        own = np.flatnonzero(self.model.geom_bodyid == b) if b >= 0 else ()
        return tuple(geoms) + tuple(int(g) for g in own)

    def obstacle_at(self, obstacles: Sequence[Obstacle], geom_name: str) -> int | None:
        """The index of the obstacle standing for the geom named ``geom_name`` (or
        ``geom<id>``), None if none does."""
        g = self._geom_id(geom_name)
        return next((k for k, o in enumerate(obstacles) if g >= 0 and g in o.geoms), None)

    def _geom_id(self, geom_name: str) -> int:
        """The id of the geom named ``geom_name`` (or ``geom<id>``, the check's name for an
        unnamed one); -1 if there is none."""
        g = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, geom_name)
        if g < 0 and geom_name.startswith("geom") and geom_name[4:].isdigit():
            g = int(geom_name[4:])
        return g

    def _bounce(self, kind: str, build, data: mujoco.MjData | None, earlier: list,
                moving: Sequence[MovingSpheres] = (), held: HeldObject | None = None,
                **verify_kw) -> MovementPlan:
        """Solve Pb (``build(n_t, x0) -> (result, phases)``, its phase first) and verify;
        when the dense check finds a collision between the samples, solve again with twice
        the samples (the paper's P3b uses N_T = 20), in fast mode from the first solution.
        With ``moving`` spheres the Pb phase's spheres (``held``'s too) are also checked
        against them densely (:meth:`moving_gap`): an overlap between the samples asks for
        more samples the same way."""
        plan, x0, grazed = None, None, None
        unused = 0.0  # the CPU of the rounds whose answer is not kept
        for n_t in (self.settings.n_t, 2 * self.settings.n_t, 4 * self.settings.n_t):
            rb, phases = build(n_t, x0)
            if self.settings.solver.mode == "fast":
                x0 = rb.x
            retry = self._finish(kind, earlier + [rb], phases, data, n_t=n_t, **verify_kw)
            if plan is not None and not rb.success:
                unused += rb.stats.cpu_s
                break  # keep the first answer: its NLP converged, its check explains why not
            if plan is not None:
                unused += plan.stats[-1].cpu_s  # the round this one replaces
            plan = retry
            if rb.success and moving:
                gap = self.moving_gap(phases[:1], moving, held, samples=10 * n_t, ends=False)
                if gap < -OVERLAP_TOL:
                    LOG.info("%s: a moving sphere overlaps between samples (%.4f m) at "
                             "N_T = %d, retrying", kind, gap, n_t)
                    continue
            v = plan.verification
            if plan.success or not rb.success or v is None or v.collision_free:
                break
            LOG.info("%s: collision between samples at N_T = %d, retrying", kind, n_t)
            short = self.settings.verify_margin - v.min_clearance
            if grazed is None and 0.0 < short <= GROW_MAX:
                grazed = (v.where[3], short, rb.stats.obj)
        if grazed is not None and plan.success and plan.stats[-1].name == "Pb":
            dense = plan.stats[-1].obj
            if dense >= DETOUR_MIN and dense > DETOUR_RATIO * grazed[2]:
                plan = replace(plan, detour=Detour(grazed[0], grazed[1], grazed[2], dense))
        return replace(plan, unused_cpu_s=plan.unused_cpu_s + unused) if unused else plan

    def moving_gap(self, phases: Sequence[Phase], moving: Sequence[MovingSpheres],
                   held: HeldObject | None = None, t0: float = 0.0, samples: int = 100,
                   ends: bool = True) -> float:
        """The smallest gap between this arm's spheres (``held``'s too) along ``phases``
        (from ``t0`` [s], ``samples`` or more per phase) and the ``moving`` spheres at the
        same times [m] (negative: they overlap); inf without moving spheres. ``ends=False``
        leaves out the first and last posture (given, or Pa's)."""
        moving = self._check_moving(moving)
        if not moving or not phases:
            return float("inf")
        dt = min(p.T for p in phases) / max(int(samples), 1)
        sw = self.sweep(phases, t0=t0, dt=dt, held=held)
        if not ends:
            if len(sw.times) <= 2:
                return float("inf")
            sw = MovingSpheres(sw.name, sw.times[1:-1], sw.centres[1:-1], sw.radii)
        gaps = [np.linalg.norm(sw.centres[:, :, None] - m.at(sw.times)[:, None], axis=-1)
                - sw.radii[None, :, None] - m.radii[None, None, :] for m in moving]
        return float(min(g.min() for g in gaps))

    def _finish(self, kind: str, results: list[SubproblemResult], phases: list[Phase],
                data: mujoco.MjData | None, message: str = "", n_t: int | None = None,
                **kw) -> MovementPlan:
        stats = tuple(r.stats for r in results)
        ok = all(r.success for r in results) and not message
        if not ok and not message:
            bad = [s for s in stats if not s.success]
            message = "; ".join(f"{s.name}: {s.status}" for s in bad)
        target_body = kw.pop("target_body", None)
        held_body = kw.pop("held_body", None)
        window = kw.pop("contact_window", 0.1)
        verification = None
        if ok and self.verify and data is not None and phases:
            verification = self.verifier.verify(data, phases, n_t or self.settings.n_t,
                                                target_body=target_body, held_body=held_body,
                                                contact_window=window,
                                                margin=self.settings.verify_margin)
            if not verification.collision_free:
                ok = False
                if verification.min_clearance < self.settings.verify_margin:
                    message = (f"verification: clearance {verification.min_clearance:.4f} m "
                               f"at {verification.where}")
                else:
                    message = (f"verification: the hand touches the target early (clearance "
                               f"{verification.target_clearance:.4f} m)")
        return MovementPlan(kind, ok, tuple(phases), stats, verification=verification,
                            message=message, **kw)

    def _body_id(self, name: str | None) -> int | None:
        if name is None:
            return None
        return name_to_id(self.model, mujoco.mjtObj.mjOBJ_BODY, "body", name)

    # ------------------------------------------------------------------ movements

    def open_hand(self, closure) -> np.ndarray:
        """Hand variables at the end of a reach to the grasp ``closure``: the settings' open
        margin (else the hand's own) more open than the closure, within the limits."""
        n = self.arm.n_arm
        hand = self.description.hand
        margin = self.settings.open_margin
        margin = hand.default_open_margin if margin is None else margin
        return hand.open_for(closure, margin, self.arm.var_lower[n:], self.arm.var_upper[n:])

    def final_posture(self, q0: np.ndarray, target: PalmTarget,
                      obstacles: Sequence[Obstacle] = (), hand: np.ndarray | None = None,
                      name: str = "Pa", delta: float | None = None,
                      start: SubproblemResult | None = None,
                      held: np.ndarray | None = None,
                      target_obstacle: Obstacle | None = None,
                      moving: Sequence[MovingSpheres] = (),
                      at: float | None = None) -> SubproblemResult:
        """Pa alone: the arm posture nearest ``q0`` that puts the palm at ``target``, with the
        hand variables ``hand`` (default those of ``q0``); ``delta``
        overrides the orientation tolerance (e.g. the settings' ``place_delta``).
        ``target_obstacle``: the object a grasp closes on (the open fingers clear it, as in
        :meth:`reach_to_grasp`'s Pa; not in ``obstacles``).

        ``start``: the answer of a Pa for a nearby target and ``q0`` (e.g. the previous
        waypoint of a chain); fast mode starts IPOPT there, with its multipliers and
        warm-start options, then cold from there, and falls back to the IK seeds if both
        fail. The paper setting ignores it (cold start). ``held``: the spheres of an object
        the hand holds (:meth:`HeldObject.palm_spheres`), kept clear of the obstacles too.
        ``moving``: moving spheres, kept clear of where they are at time ``at`` [s] (default
        the settings' ``T``: the end of a movement from ``q0``)."""
        q0 = self._check_posture("q0", q0)
        hand = q0[self.arm.n_arm:] if hand is None else np.asarray(hand, dtype=float)
        obstacles = list(obstacles)
        return self._solve_final(name, q0, target, hand, obstacles, target_obstacle,
                                 delta=delta, start=start, held=held, moving=moving,
                                 at=self.settings.T if at is None else at)

    def reach(self, q0: np.ndarray, target: PalmTarget, obstacles: Sequence[Obstacle] = (),
              data: mujoco.MjData | None = None, T: float | None = None, *,
              moving: Sequence[MovingSpheres] = ()) -> MovementPlan:
        """Reach a palm target, for any arm, with or without a hand: Pa (the final posture
        nearest ``q0``, the hand as it is in ``q0``) then Pb (nj = arm + hand) around
        ``obstacles``; verified in ``data``'s scene when given. Phase ``reach``.
        ``moving``: moving spheres (times from this movement's start), kept clear of at
        the end (Pa) and at every interior sample (Pb)."""
        q0 = self._check_posture("q0", q0)
        return self._kept_clear(lambda obs: self._reach(q0, target, obs, data, T, moving),
                                obstacles, data)

    def _reach(self, q0: np.ndarray, target: PalmTarget, obstacles: list[Obstacle],
               data: mujoco.MjData | None, T: float | None,
               moving: Sequence[MovingSpheres]) -> MovementPlan:
        hand = q0[self.arm.n_arm:]
        T_end = T or self.settings.T
        res = self._solve_final("Pa", q0, target, hand, obstacles, moving=moving, at=T_end)
        if not res.success:
            return self._finish("reach", [res], [], None, palm_targets=(target,))
        qf = np.concatenate([res.x, hand])

        def build(n_t: int, x0: np.ndarray | None):  # noqa: ANN202
            rb = self._solve_bounce(self.arm.n_vars, obstacles, None, n_t, q0, qf, x0=x0,
                                    moving=moving, T=T)
            return rb, [self.phase("reach", q0, qf, rb.x, T)]

        return self._bounce("reach", build, data, [res], moving, palm_targets=(target,))

    def request(self, q0: np.ndarray, qf: np.ndarray, obstacles: Sequence[Obstacle] = (),
                data: mujoco.MjData | None = None, T: float | None = None, *,
                moving: Sequence[MovingSpheres] = ()) -> MovementPlan:
        """Request gesture (or any movement to a given posture): Pb only, nj = arm + hand.
        ``moving``: kept clear of at every interior sample (the final posture is given)."""
        return self._to_posture("request", q0, qf, obstacles, data, T, moving=moving)

    def return_home(self, q0: np.ndarray, q_home: np.ndarray,
                    obstacles: Sequence[Obstacle] = (), data: mujoco.MjData | None = None,
                    T: float | None = None, *,
                    moving: Sequence[MovingSpheres] = ()) -> MovementPlan:
        """Return to the home posture: its final posture is given, so Pb decides the path.
        ``moving``: kept clear of at every interior sample."""
        return self._to_posture("return_home", q0, q_home, obstacles, data, T, moving=moving)

    def _to_posture(self, kind: str, q0: np.ndarray, qf: np.ndarray,
                    obstacles: Sequence[Obstacle], data: mujoco.MjData | None,
                    T: float | None, *,
                    moving: Sequence[MovingSpheres] = ()) -> MovementPlan:
        q0, qf = self._check_posture("q0", q0), self._check_posture("qf", qf)
        name = "home" if kind == "return_home" else "request"

        def run(obstacles: list[Obstacle]) -> MovementPlan:
            def build(n_t: int, x0: np.ndarray | None):  # noqa: ANN202
                res = self._solve_bounce(self.arm.n_vars, obstacles, None, n_t, q0, qf,
                                         x0=x0, moving=moving, T=T)
                return res, [self.phase(name, q0, qf, res.x, T)]

            return self._bounce(kind, build, data, [], moving)

        return self._kept_clear(run, obstacles, data)

    def reach_to_grasp(self, q0: np.ndarray, grasps: Grasp | Sequence[Grasp],
                       target: Obstacle, obstacles: Sequence[Obstacle] = (),
                       data: mujoco.MjData | None = None, target_body: str | None = None,
                       T: float | None = None,
                       final: SubproblemResult | None = None, *,
                       moving: Sequence[MovingSpheres] = ()) -> MovementPlan:
        """Reach-to-grasp: Pa (final posture, hand open to the grasp) then Pb (nj = arm +
        hand).

        Args:
            q0: Initial posture (planner variables) [rad].
            grasps: Candidate grasps, tried in order; the first whose Pa succeeds is used.
            target: The object to grasp as an obstacle (the open fingers clear it at the end,
                the hand clears it by eps(t) on the way); not in ``obstacles``.
            obstacles: Everything else to avoid.
            data: Scene state for the verification (None: not verified).
            target_body: The target's body name, for the verification.
            T: Duration [s] (default from the settings).
            final: Pa's answer for the first grasp, solved already (e.g. by a grasp choice
                that scored it: :meth:`final_posture` with the same ``q0``, target,
                obstacles, ``target`` and ``moving``): taken as it is, its CPU time not
                counted again.
            moving: Moving spheres (times from this movement's start), kept clear of at
                the end (Pa) and at every interior sample (Pb).
        """
        if self.closure is None:
            raise InvalidInputError(f"arm {self.description.name!r} has no hand to grasp with")
        q0 = self._check_posture("q0", q0)
        grasps = [grasps] if isinstance(grasps, Grasp) else list(grasps)
        if not grasps:
            raise InvalidInputError("no grasp candidates given")
        first = [True]  # a Pa solved already serves the first round only

        def run(obs: list[Obstacle]) -> MovementPlan:
            given, first[0] = final if first[0] else None, False
            return self._reach_to_grasp(q0, grasps, target, obs, data, target_body, T,
                                        given, moving)

        return self._kept_clear(run, [o for o in obstacles if o.name != target.name], data,
                                self._geoms_of(target_body, target.geoms))

    def _reach_to_grasp(self, q0: np.ndarray, grasps: list[Grasp], target: Obstacle,
                        obstacles: list[Obstacle], data: mujoco.MjData | None,
                        target_body: str | None, T: float | None,
                        final: SubproblemResult | None,
                        moving: Sequence[MovingSpheres]) -> MovementPlan:
        results: list[SubproblemResult] = []
        best = None
        for g in grasps:
            closure = self.closure.solve(g.radius, g.grip)
            if not closure.converged:
                LOG.info("no finger closure for radius %.3f m (%s)", g.radius, g.grip)
                continue
            hand = self.open_hand(closure)
            # The grasp centre (on the palm axis, ``standoff`` out) goes to the object's
            # centre: the orientation tolerance then tilts the hand about the object, not
            # about the palm (a 4 deg tilt about the palm puts the fingertips' centre 6 mm
            # off a small box, and one pinching finger on its edge).
            palm = PalmTarget(g.centre, g.approach, g.x_axis,
                              point=np.array([0.0, 0.0, closure.standoff]))
            if final is not None and g is grasps[0]:
                res = replace(final, stats=replace(final.stats, cpu_s=0.0, wall_s=0.0))
            else:
                res = self._solve_final("Pa", q0, palm, hand, obstacles, target,
                                        delta=self.settings.grasp_delta, moving=moving,
                                        at=T or self.settings.T)
            results.append(res)
            if res.success:
                best = (res, hand, closure, palm)
                break
        if best is None:
            msg = "no grasp candidate has a feasible final posture" if results else \
                "no grasp candidate admits a finger closure"
            return self._finish("reach_to_grasp", results, [], None, msg)
        res, hand, closure, palm = best
        qf = np.concatenate([res.x, hand])

        def build(n_t: int, x0: np.ndarray | None):  # noqa: ANN202
            rb = self._solve_bounce(self.arm.n_vars, obstacles, target, n_t, q0, qf, x0=x0,
                                    moving=moving, T=T)
            return rb, [self.phase("reach", q0, qf, rb.x, T)]

        return self._bounce("reach_to_grasp", build, data, [res], moving, closure=closure,
                            grip_angle=self.description.hand.grip_value(closure),
                            palm_targets=(palm,),
                            target_body=self._body_id(target_body))

    def transport(self, q0: np.ndarray, placement: Placement, held: HeldObject,
                  obstacles: Sequence[Obstacle] = (), data: mujoco.MjData | None = None,
                  T: float | None = None, T_insert: float | None = None,
                  approach_distance: float | None = None, *,
                  moving: Sequence[MovingSpheres] = ()) -> MovementPlan:
        """Transport-and-place: Pa1 (insertion pose), Pa2 (approach pose behind it), Pb
        (nj = arm, hand locked) to the approach pose, then a direct movement to insert.

        The insert phase is a direct movement in joint space (as in the paper): its hand
        path is not exactly the straight insertion line, so the held object's contacts
        during it are the intended ones (reported as ``verification.intended_clearance``).

        ``approach_distance`` [m] overrides the settings' distance of the approach pose.
        ``obstacles`` should not contain the held object. Its spheres are checked against
        them on the way (Pb) and at the approach pose (Pa2), not at the insertion pose.

        ``moving``: moving spheres (times from this movement's start), kept clear of by Pb
        (arm and held object) at its samples, by Pa2 where they are when the approach ends
        and by Pa1 when the insertion ends. The insertion itself (a direct movement, no
        Pb) is not checked against them on the way.
        """
        q0 = self._check_posture("q0", q0)
        return self._kept_clear(
            lambda obs: self._transport(q0, placement, held, obs, data, T, T_insert,
                                        approach_distance, moving),
            [o for o in obstacles if o.name != held.body], data, self._geoms_of(held.body))

    def _transport(self, q0: np.ndarray, placement: Placement, held: HeldObject,
                   obstacles: list[Obstacle], data: mujoco.MjData | None, T: float | None,
                   T_insert: float | None, approach_distance: float | None,
                   moving: Sequence[MovingSpheres]) -> MovementPlan:
        n = self.arm.n_arm
        hand = self.description.hand.locked(held)
        q0 = np.concatenate([q0[:n], hand])
        rot = np.asarray(placement.rotation)
        axis_palm = held.rotation[:, 2]
        common = dict(approach=rot[:, 2], point=held.position, approach_palm=axis_palm)
        if not placement.symmetric:
            common.update(x_axis=rot[:, 0], x_axis_palm=held.rotation[:, 0])
        insert = PalmTarget(placement.position, **common)
        dist = self.settings.approach_distance if approach_distance is None else approach_distance
        back = placement.position - dist * placement.direction
        approach = PalmTarget(back, **common)
        spheres = held.palm_spheres()
        t_approach = T or self.settings.T
        t_insert = t_approach + (T_insert or self.settings.T)
        r1 = self._solve_final("Pa1", q0, insert, hand, obstacles,
                               delta=self.settings.place_delta, moving=moving, at=t_insert)
        results = [r1]
        if not r1.success:
            return self._finish("transport", results, [], None)
        # The approach pose is a few centimetres back along the insertion line: started from
        # the insertion posture (warm), Pa2 stays on its branch; from the IK seed it could
        # land on another (a 150 deg wrist swing that sweeps the hand through the base).
        r2 = self._solve_final("Pa2", r1.x, approach, hand, obstacles, held=spheres,
                               delta=self.settings.place_delta, start=r1, moving=moving,
                               at=t_approach)
        results.append(r2)
        if not r2.success:
            return self._finish("transport", results, [], None)
        if np.max(np.abs(r2.x - r1.x)) > BRANCH_JUMP:
            # Pa2 found no posture near the insertion's (the warm start failed) and took
            # another branch: the insertion posture again, from the approach's, so the short
            # insertion is not a swing of the whole arm.
            r1b = self._solve_final("Pa1", r2.x, insert, hand, obstacles,
                                    delta=self.settings.place_delta, start=r2, moving=moving,
                                    at=t_insert)
            if r1b.success and np.max(np.abs(r1b.x - r2.x)) < np.max(np.abs(r1.x - r2.x)):
                results[0] = r1 = summed(r1b, [r1, r1b])
        qa = np.concatenate([r2.x, hand])
        qi = np.concatenate([r1.x, hand])

        def build(n_t: int, x0: np.ndarray | None):  # noqa: ANN202
            rb = self._solve_bounce(n, obstacles, None, n_t, q0[:n], r2.x, hand=hand,
                                    held=spheres, x0=x0, moving=moving, T=T)
            thetab = np.concatenate([rb.x, hand])
            return rb, [self.phase("approach", q0, qa, thetab, T),
                        self.phase("insert", qa, qi, None, T_insert)]

        return self._bounce("transport", build, data, results, moving, held,
                            held_body=self._body_id(held.body), contact_window=1.0,
                            palm_targets=(insert, approach))


def _bounce_objective(plan: MovementPlan) -> float:
    """Pb's objective in ``plan`` (the last Pb solved), 0 where it has none."""
    return next((s.obj for s in reversed(plan.stats) if s.name == "Pb"), 0.0)
