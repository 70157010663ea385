"""Planner settings: frozen dataclasses whose defaults reproduce the paper.

Paper constants (Costa e Silva et al.): T = 1 (normalised), tb = 0.5, delta = 1e-2,
lambda_k = 1, N_T = 10. Body-model radii are HUMP's (shoulder 0.08, elbow 0.07, wrist 0.06,
hand 0.05 m; fingers: see BodyModelSettings).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from planners.errors import InvalidInputError

SolverMode = Literal["fast", "paper"]
SOLVER_MODES = ("fast", "paper")


@dataclass(frozen=True)
class SolverSettings:
    """IPOPT options.

    Attributes:
        mode: ``"fast"``: exact Hessians by automatic differentiation (the warm Pb's
            leaves out the rows' curvature, see ``pb_curvature``), warm starts, tuned
            barrier options; Pa starts IPOPT at a Newton answer of its target rows
            (:mod:`planners.pa_newton`), which IPOPT confirms at iteration 0. Pb is solved
            over screened constraints, with L-BFGS for its cold solves
            (:mod:`planners.bounce_screened`).
            ``"paper"``: the paper's setting, IPOPT defaults except
            ``hessian_approximation = limited-memory``, cold start.
        tol_final: IPOPT ``tol`` for final-posture problems (fast mode).
        tol_bounce: IPOPT ``tol`` for bounce-posture problems (fast mode; HUMP uses 1e-3).
        max_iter: Iteration limit.
        seed_tol: Where the damped-least-squares IK seed of a final posture stops (its
            weighted task error: metres, 0.3 per unit of axis error). Fast mode refines the
            seed by Newton's method, so 1e-3 will do; the paper setting walks to 1e-6 (or
            60 steps) as before. Either way the seed's CPU time counts in Pa's.
        pb_curvature: Fast mode's warm-started Pb (a nearly direct movement, see
            :mod:`planners.bounce_screened`) gets the exact Hessian of its Lagrangian,
            avoidance rows' curvature included. Off (default): the objective's Hessian only.
            The rows' multipliers are small there, IPOPT's optimality test uses exact
            gradients either way, and the embedded P1b / P4b take the same 2 iterations to
            the same optimum in half the CPU time; the rows' Hessian is also most of a
            structure build's cost (~0.8 s on 2 loaded cores).
        verbose: Let IPOPT print (``print_level 5``) instead of staying quiet.
        extra: Further IPOPT options for fast mode, as ``(name, value)`` pairs.
    """

    mode: SolverMode = "fast"
    tol_final: float = 1e-8
    tol_bounce: float = 1e-3
    max_iter: int = 300
    seed_tol: float | None = None  # None: 1e-3 in fast mode, 1e-6 in paper mode
    pb_curvature: bool = False
    verbose: bool = False
    extra: tuple[tuple[str, object], ...] = ()

    @property
    def ik_seed_tol(self) -> float:
        """The IK seed's stopping tolerance in this mode (see ``seed_tol``)."""
        if self.seed_tol is not None:
            return self.seed_tol
        return 1e-3 if self.mode == "fast" else 1e-6

    def __post_init__(self) -> None:
        if self.mode not in SOLVER_MODES:
            raise InvalidInputError(f"solver mode {self.mode!r} is unknown. "
                                    f"Available: {', '.join(SOLVER_MODES)}")


@dataclass(frozen=True)
class BodyModelSettings:
    """Spheres that stand for the arm and hand in the avoidance constraints [m].

    Attributes:
        link_points: Spheres per link between consecutive link sites (upper arm, forearm,
            wrist-to-palm); the last sphere of a link sits on its end site.
        link_radii: Sphere radius on each link [m].
        palm_inset: The last wrist-to-palm sphere sits this far behind the palm site [m].
        finger_radii: Radii of the finger spheres: middle of the proximal link, distal
            joint, middle of the distal link, fingertip [m]. HUMP uses 0.025 / 0.025 / 0.015
            / 0.005; these defaults fit finger links of 0.024 x 0.019 m section, so
            that flat objects on the table (0.04 m thick) can be pinched.
        clearance: Safety margin added to every sphere radius in Pb's avoidance
            constraints at t_i, scaled by ``sin(pi t_i / T)`` (largest mid-movement, where
            the hand moves fastest between the N_T samples) [m].
        exponent: Sharpness [1/m] of the smooth maximum over box / cylinder faces
            (conservative by at most ``ln(6) / exponent`` m).
        sharpness: The constraints of all spheres against one obstacle are aggregated
            into one by a smooth minimum of this sharpness [1/m] (conservative by at most
            ``ln(#spheres) / sharpness`` m); 0 keeps one constraint per sphere.
        fit_spacing: For arms described without link sites: spheres along a collision
            geom's long axis are at most this many cross-section radii apart.
        fit_max_per_geom: ... and at most this many per geom (their radii grow to cover
            the gaps).
    """

    link_points: tuple[int, ...] = (4, 5, 4)
    link_radii: tuple[float, ...] = (0.08, 0.07, 0.06)
    palm_inset: float = 0.03
    finger_radii: tuple[float, float, float, float] = (0.016, 0.016, 0.014, 0.008)
    clearance: float = 0.015
    exponent: float = 300.0
    sharpness: float = 300.0
    fit_spacing: float = 1.0
    fit_max_per_geom: int = 5


@dataclass(frozen=True)
class PlannerSettings:
    """Everything that shapes a plan, with the paper's defaults.

    Attributes:
        T: Movement duration used in the plans [s] (paper: 1, normalised).
        tb: Normalised bounce time.
        delta: Orientation tolerance, ``||c2||^2 <= delta``.
        lambdas: Joint weights lambda_k (None: all 1).
        n_t: Trajectory samples N_T (N_T + 1 points, interior ones constrained).
        target_clearance: Clearance eps(t) from the target object at t = 0 [m]; it shrinks
            linearly to 0 at t = T.
        open_margin: How much further open than the closure the hand is at the final
            posture of a reach, in the hand's own units (rad for a finger angle, m for a
            jaw); None: the hand's default (BarrettHand-like: 0.35 rad, jaw: 0.02 m).
        approach_distance: Distance of the approach pose behind the insertion pose [m].
        place_delta: Orientation tolerance of the insertion and approach poses (tighter
            than ``delta``: the insertion is a straight slide along the axis).
        grasp_delta: Orientation tolerance of a reach-to-grasp's final posture (the
            paper's P2a: 1e-3). A hand tilted by the 5.7 deg that ``delta`` allows meets
            a small object with its finger pads askew, and the pinch twists it.
        thetab_margin: Bounds on thetab: joint limits widened by this much [rad].
        verify_margin: A plan counts as collision-free only if its true clearance (the
            dense MuJoCo check) is at least this [m]: room for the tracking error of the
            robot that executes it (0: touching is enough).
        body: Body-model spheres.
        solver: IPOPT options.
    """

    T: float = 1.0
    tb: float = 0.5
    delta: float = 1e-2
    lambdas: tuple[float, ...] | None = None
    n_t: int = 10
    target_clearance: float = 0.05
    open_margin: float | None = None
    approach_distance: float = 0.12
    place_delta: float = 1e-4
    grasp_delta: float = 1e-3
    thetab_margin: float = 0.5
    verify_margin: float = 0.0
    body: BodyModelSettings = field(default_factory=BodyModelSettings)
    solver: SolverSettings = field(default_factory=SolverSettings)

    def __post_init__(self) -> None:
        if not (self.T > 0 and 0 < self.tb < 1 and self.delta > 0 and self.n_t >= 2):
            raise InvalidInputError(
                f"settings out of range: T = {self.T} s (> 0), tb = {self.tb} (in (0, 1)), "
                f"delta = {self.delta} (> 0), n_t = {self.n_t} (>= 2)")
