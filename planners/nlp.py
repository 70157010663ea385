"""One IPOPT problem structure, built once by ``casadi.nlpsol`` and solved many times.

:class:`NlpStructure` holds the solver and the sparsity statistics the paper reports;
:meth:`NlpStructure.solve` returns a :class:`SubproblemResult` whatever IPOPT's outcome
(never raises on non-convergence; the best iterate is kept).
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from planners.settings import SolverSettings

LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class SubproblemStats:
    """What the paper's Tables 2 and 3 report, plus IPOPT's outcome.

    Attributes:
        name: Subproblem label (e.g. ``"Pa"``, ``"Pa1"``, ``"Pb"``).
        N: Number of variables.
        N_T: Trajectory samples (0 for final-posture problems).
        M_eq: Equality constraints.
        M_ineq: Inequality constraints (variable bounds excluded).
        n_eq: Non-zeros of the equality-constraint Jacobian.
        n_ineq: Non-zeros of the inequality-constraint Jacobian.
        obj: Objective at the returned point.
        cpu_s: CPU time of the solve [s].
        wall_s: Wall time of the solve [s].
        iterations: IPOPT iterations.
        status: IPOPT's return status.
        success: Whether IPOPT reports success.
        max_violation: Largest constraint violation at the returned point.
    """

    name: str
    N: int
    N_T: int
    M_eq: int
    M_ineq: int
    n_eq: int
    n_ineq: int
    obj: float
    cpu_s: float
    wall_s: float
    iterations: int
    status: str
    success: bool
    max_violation: float


@dataclass(frozen=True)
class SubproblemResult:
    """A solved (or not) subproblem: the point, multipliers for warm starts, statistics,
    and the constraint values ``g`` at the point (for diagnosis)."""

    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    stats: SubproblemStats
    g: np.ndarray | None = None

    @property
    def success(self) -> bool:
        return self.stats.success


def summed(res: SubproblemResult, tries: list[SubproblemResult]) -> SubproblemResult:
    """``res`` with the CPU time, wall time and iterations of all ``tries``."""
    stats = replace(res.stats, cpu_s=sum(t.stats.cpu_s for t in tries),
                    wall_s=sum(t.stats.wall_s for t in tries),
                    iterations=sum(t.stats.iterations for t in tries))
    return replace(res, stats=stats)


def refused(name: str, x: np.ndarray, status: str, violation: float, cpu_s: float = 0.0,
            wall_s: float = 0.0) -> SubproblemResult:
    """A final posture's answer without a solve (e.g. ``Out_Of_Reach``, ``Hand_Blocked``,
    ``Seeds_Far_Off``): not successful, at ``x`` (the arm joints), with ``status``, the
    reason's measure as its violation and the CPU and wall seconds the check took."""
    n = len(x)
    stats = SubproblemStats(name, n, 0, 0, 0, 0, 0, 0.0, cpu_s, wall_s, 0, status, False,
                            float(violation))
    return SubproblemResult(np.asarray(x, dtype=float).copy(), np.zeros(0), np.zeros(n), stats)


class Refusal(Exception):
    """An answer decided without (more) solving, raised from inside a solve (Pa's hand-block
    check): :func:`whole_call` returns its result."""

    def __init__(self, result: SubproblemResult) -> None:
        super().__init__(result.stats.status)
        self.result = result


def whole_call(solve: Callable[..., SubproblemResult | None]
               ) -> Callable[..., SubproblemResult | None]:
    """``solve`` whose answer's CPU and wall time are those of the whole call (the solves,
    the IK seeds, the screening's numerics, a structure's first-use build), and whose
    :class:`Refusal` is its answer."""

    @functools.wraps(solve)
    def timed(*args, **kwargs) -> SubproblemResult | None:  # noqa: ANN002, ANN003
        c0, w0 = time.process_time(), time.perf_counter()
        try:
            res = solve(*args, **kwargs)
        except Refusal as refusal:
            res = refusal.result
        if res is None:
            return None
        return replace(res, stats=replace(res.stats, cpu_s=time.process_time() - c0,
                                          wall_s=time.perf_counter() - w0))

    return timed


def with_cpu(res: SubproblemResult, extra_s: float) -> SubproblemResult:
    """``res`` with ``extra_s`` more seconds of CPU (work outside the solve: an IK seed, a
    screening's numerics)."""
    return replace(res, stats=replace(res.stats, cpu_s=res.stats.cpu_s + extra_s))


def combine_tries(tries: list[SubproblemResult]) -> SubproblemResult:
    """The successful (else the least violating) try, with CPU time and iterations summed."""
    ok = [t for t in tries if t.success]
    best = min(ok, key=lambda t: t.stats.obj) if ok else min(
        tries, key=lambda t: t.stats.max_violation)
    return best if len(tries) == 1 else summed(best, tries)


#: L-BFGS pairs kept in fast mode's cold solves (IPOPT's default, which the paper setting
#: keeps, is 6). Bounce problems have 7-9 variables whose curvature changes along the way
#: (the obstacle rows switch on and off): a short memory follows it. The embedded P2b took
#: 33 iterations and 40-60 ms with 6, 15 and 22-27 ms with 2 or 3, to the same optimum.
LBFGS_HISTORY = 2


def ipopt_options(solver: SolverSettings, tol: float, warm: bool | str = False,
                  hessian: str = "exact") -> dict:
    """IPOPT options for ``solver.mode`` (see :class:`~planners.settings.SolverSettings`).

    Fast mode: exact Hessian (``hessian="limited-memory"``: L-BFGS, cheaper where the
    exact one costs more than the iterations it saves), adaptive barrier; ``warm`` (bounce
    problems, which start at the direct movement, often already optimal) also keeps the
    start point where it is (``warm_start_init_point``, small bound pushes, small initial
    barrier). ``warm="polish"``: the start is a KKT point of the problem less its inactive
    rows, with its multipliers (:mod:`planners.pa_newton`): IPOPT confirms it or polishes
    it (barrier at 1e-9, monotone barrier, no scaling). The bounds are not relaxed and the
    start is pushed inside them by only 1e-12, so that a KKT point (joints on their limits,
    the orientation row on its bound) passes IPOPT's optimality test as it stands, at
    iteration 0; with the default relaxation (1e-8) and pushes of 1e-9 IPOPT took 1-2
    iterations to move it by ~1e-8 and gain ~1e-6 in the objective (~0.5 ms a Pa)."""
    quiet = {"ipopt.print_level": 5 if solver.verbose else 0, "print_time": 0, "ipopt.sb": "yes"}
    if solver.mode == "paper":
        return {**quiet, "ipopt.hessian_approximation": "limited-memory",
                "ipopt.max_iter": 3000}
    fast = {**quiet, "ipopt.tol": tol, "ipopt.max_iter": solver.max_iter,
            "ipopt.acceptable_tol": max(tol, 1e-6), "ipopt.acceptable_iter": 5,
            "ipopt.mu_strategy": "adaptive"}
    if hessian != "exact":
        fast["ipopt.hessian_approximation"] = hessian
        if hessian == "limited-memory":
            fast["ipopt.limited_memory_max_history"] = LBFGS_HISTORY
    if warm == "polish":
        fast.update({"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-12,
                     "ipopt.warm_start_slack_bound_push": 1e-12,
                     "ipopt.warm_start_mult_bound_push": 1e-12, "ipopt.bound_relax_factor": 0.0,
                     "ipopt.mu_init": 1e-9, "ipopt.mu_strategy": "monotone",
                     "ipopt.nlp_scaling_method": "none"})
    elif warm:
        fast.update({"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-6,
                     "ipopt.warm_start_slack_bound_push": 1e-6,
                     "ipopt.warm_start_mult_bound_push": 1e-6, "ipopt.mu_init": 1e-4})
    return {**fast, **dict(solver.extra)}


class BufferedCall:
    """A function called through CasADi's buffer interface: inputs and outputs are numpy
    arrays bound once, so a call skips the per-call conversions of the Python interface
    (~0.35 ms an IPOPT call on this machine, a third of a 1-iteration Pa solve; ~60 us of
    a forward-kinematics call of ~70 us). Outputs are flat, column-major."""

    def __init__(self, solver: ca.Function) -> None:
        self.buffer, self.evaluate = solver.buffer()
        self.args = {solver.name_in(i): np.zeros(solver.numel_in(i))
                     for i in range(solver.n_in())}
        self.defaults = {solver.name_in(i): solver.default_in(i)
                         for i in range(solver.n_in())}
        self.res = {solver.name_out(i): np.zeros(solver.numel_out(i))
                    for i in range(solver.n_out())}
        for i, v in enumerate(self.args.values()):
            self.buffer.set_arg(i, memoryview(v))
        for i, v in enumerate(self.res.values()):
            self.buffer.set_res(i, memoryview(v))

    def __call__(self, **args: np.ndarray) -> tuple[dict[str, np.ndarray], dict]:
        """Outputs (copies) and statistics of one call; inputs not given take their
        defaults (bounds infinite, the rest 0)."""
        for name, v in self.args.items():
            v[:] = args.get(name, self.defaults[name])
        self.evaluate()
        return {k: v.copy() for k, v in self.res.items()}, self.buffer.stats()


class NlpStructure:
    """An NLP ``min f(x; p) s.t. lbg <= g(x; p) <= ubg, lbx <= x <= ubx`` built once.

    Args:
        name: Label for statistics.
        x, p: Decision variables and parameters (SX or MX columns).
        f, g: Objective and constraints (SX or MX).
        eq_rows: Indices of rows of ``g`` that are equalities.
        n_t: Trajectory samples (statistics only).
        solver: Solver settings.
        tol: IPOPT ``tol`` in fast mode.
        warm: Warm-start options in fast mode by default (see :func:`ipopt_options`).
        cold_hessian: Fast mode's Hessian for solves without warm-start options:
            ``"exact"`` or ``"limited-memory"`` (warm starts keep the exact one).
        curvature_rows: Fast mode's exact Hessian takes the curvature of the objective and
            of only the first ``curvature_rows`` rows of ``g`` (None: all). The others'
            second derivatives are left out of the Newton steps (IPOPT's optimality test
            uses exact gradients, so its answer is still a KKT point); worth it for rows
            whose curvature costs most of the Hessian and whose multipliers are mostly 0
            (avoidance rows at a final posture).
        jac_g, hess_lag: Fast mode's own derivative functions, ``(x, p) -> (g, jac_g_x)``
            and ``(x, p, lam_f, lam_g) -> triu_hess_gamma_x_x`` (None: generated from
            ``g`` by CasADi), for transcriptions that know a cheaper way to them.
        reverse_jacobian: Fast mode's ``jac_g`` (where ``jac_g`` is None) by reverse-mode
            AD, one sweep per row of ``g``, instead of CasADi's choice (forward, one sweep
            per variable, for problems with fewer variables than rows and about as many).
            Worth it where a few rows each reduce many terms that depend on every variable
            through a shared part (final postures: 4 target rows and an avoidance row per
            obstacle, each a smooth minimum over spheres placed by the kinematics); the
            same values to rounding, the same sparsity.
    """

    def __init__(self, name: str, x: ca.SX, p: ca.SX, f: ca.SX, g: ca.SX, eq_rows: list[int],
                 n_t: int, solver: SolverSettings, tol: float, warm: bool = False,
                 cold_hessian: str = "exact", curvature_rows: int | None = None,
                 jac_g: ca.Function | None = None,
                 hess_lag: ca.Function | None = None, reverse_jacobian: bool = False) -> None:
        self.name = name
        self.settings = solver
        t0 = time.perf_counter()
        self._nlp = {"x": x, "p": p, "f": f, "g": g}
        self._tol = tol
        self._cold_hessian = cold_hessian
        self._hess_lag = hess_lag if solver.mode == "fast" else None
        self._jac_g = jac_g if solver.mode == "fast" else None
        if reverse_jacobian and jac_g is None and solver.mode == "fast":
            jac_x = ca.jacobian(g, x, {"allow_forward": False})
            self._jac_g = ca.Function(f"{name}_jac_g", [x, p], [g, jac_x], ["x", "p"],
                                      ["g", "jac_g_x"])
        if curvature_rows is not None and solver.mode == "fast":
            sigma, lam = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
            lag = sigma * f + ca.dot(lam[:curvature_rows], g[:curvature_rows])
            self._hess_lag = ca.Function(f"{name}_hess", [x, p, sigma, lam],
                                         [ca.triu(ca.hessian(lag, x)[0])],
                                         ["x", "p", "lam_f", "lam_g"],
                                         ["triu_hess_gamma_x_x"])
        self._solvers: dict[bool | str, ca.Function] = {}
        self._calls: dict[bool | str, BufferedCall] = {}
        self._default = warm
        self.g_fun = ca.Function(f"{name}_g", [x, p], [g, f])
        jac = ca.jacobian_sparsity(g, x)  # sparsity only: no symbolic Jacobian
        rows = np.array(jac.get_triplet()[0], dtype=int)
        is_eq = np.zeros(g.shape[0], dtype=bool)
        is_eq[eq_rows] = True
        self.n = x.shape[0]
        self.n_t = n_t
        self.m_eq = int(is_eq.sum())
        self.m_ineq = int(g.shape[0] - self.m_eq)
        self.nnz_eq = int(is_eq[rows].sum())
        self.nnz_ineq = int(len(rows) - self.nnz_eq)
        self.warm = solver.mode == "fast"
        LOG.debug("built %s: N=%d M_eq=%d M_ineq=%d in %.3f s", name, self.n, self.m_eq,
                  self.m_ineq, time.perf_counter() - t0)

    @property
    def n_params(self) -> int:
        """Length of the parameter vector."""
        return int(self._nlp["p"].shape[0])

    def jac_g_function(self, x: ca.MX, p: ca.MX) -> tuple[ca.MX, ca.MX]:
        """``(g, dg/dx)`` at symbolic ``x``, ``p``: the Jacobian IPOPT gets in fast mode."""
        if self._jac_g is not None:
            return self._jac_g(x, p)
        nlp = self._nlp
        return ca.Function(f"{self.name}_jac_g", [nlp["x"], nlp["p"]],
                           [nlp["g"], ca.jacobian(nlp["g"], nlp["x"])])(x, p)

    def hess_lag_function(self, x: ca.MX, p: ca.MX, lam_f: ca.MX | float,
                          lam_g: ca.MX) -> ca.MX:
        """The upper triangle of the Lagrangian's Hessian IPOPT gets in fast mode's exact
        solves (with ``curvature_rows``, theirs and the objective's only)."""
        if self._hess_lag is not None:
            return self._hess_lag(x, p, lam_f, lam_g)
        nlp = self._nlp
        sigma, lam = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", nlp["g"].shape[0])
        lag = sigma * nlp["f"] + ca.dot(lam, nlp["g"])
        return ca.Function(f"{self.name}_hess", [nlp["x"], nlp["p"], sigma, lam],
                           [ca.triu(ca.hessian(lag, nlp["x"])[0])])(x, p, lam_f, lam_g)

    @property
    def solver(self) -> ca.Function:
        """The IPOPT instance for the default options (built on first use, like the
        others: a structure whose solves all take other options never builds it)."""
        return self._solver(self._default)

    def _solver(self, warm: bool | str) -> ca.Function:
        """The IPOPT instance for cold, warm-start or polish options, built on first use."""
        if warm not in self._solvers:
            hessian = "exact" if warm else self._cold_hessian
            opts = ipopt_options(self.settings, self._tol, warm, hessian)
            if self._jac_g is not None:
                opts["jac_g"] = self._jac_g
            if self._hess_lag is not None and "ipopt.hessian_approximation" not in opts:
                opts["hess_lag"] = self._hess_lag
            self._solvers[warm] = ca.nlpsol(self.name, "ipopt", self._nlp, opts)
            self._calls[warm] = BufferedCall(self._solvers[warm])
        return self._solvers[warm]

    def check_point(self, x: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
                    lbg: np.ndarray, ubg: np.ndarray) -> tuple[SubproblemResult | None, float]:
        """``(result, violation)`` at ``x``: a result if ``x`` is feasible and its objective
        is 0 (then it is a global minimum of a sum of squares), else None. Costs one
        evaluation of ``g``."""
        c0, w0 = time.process_time(), time.perf_counter()
        g, f = (np.array(v).ravel() for v in self.g_fun(x, p))
        viol = float(np.max(np.concatenate([[0.0], lbg - g, g - ubg, lbx - x, x - ubx])))
        if viol > 0 or f[0] > 1e-14:
            return None, viol
        stats = SubproblemStats(self.name, self.n, self.n_t, self.m_eq, self.m_ineq,
                                self.nnz_eq, self.nnz_ineq, float(f[0]),
                                time.process_time() - c0, time.perf_counter() - w0, 0,
                                "Feasible_Start_Optimal", True, viol)
        return SubproblemResult(x.copy(), np.zeros(len(g)), np.zeros(len(x)), stats, g), viol

    def solve(self, x0: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
              lbg: np.ndarray, ubg: np.ndarray, lam_g0: np.ndarray | None = None,
              lam_x0: np.ndarray | None = None, warm: bool | str | None = None
              ) -> SubproblemResult:
        """Solve from ``x0``; multipliers warm-start only in fast mode. ``warm`` picks the
        warm-start options (fast mode) for this solve: a bool, or ``"polish"`` (see
        :func:`ipopt_options`)."""
        args = {"x0": x0, "p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
        if self.warm and lam_g0 is not None:
            args["lam_g0"] = lam_g0
            args["lam_x0"] = lam_x0
        key = self._default if warm is None or not self.warm else warm
        self._solver(key)
        call = self._calls[key]
        c0, w0 = time.process_time(), time.perf_counter()  # after a first-use build
        sol, st = call(**args)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        status = str(st.get("return_status", "unknown"))
        ok = bool(st.get("success", False)) or status == "Solved_To_Acceptable_Level"
        x, g, f = sol["x"], sol["g"], sol["f"]  # IPOPT's g and f at its answer
        if not ok:  # an interrupted or failed solve: evaluate them afresh
            g, f = (np.array(v).ravel() for v in self.g_fun(x, p))
        viol = float(np.max(np.concatenate([[0.0], lbg - g, g - ubg, lbx - x, x - ubx])))
        stats = SubproblemStats(self.name, self.n, self.n_t, self.m_eq, self.m_ineq,
                                self.nnz_eq, self.nnz_ineq, float(f[0]), cpu, wall,
                                int(st.get("iter_count", -1)), status, ok, viol)
        if not ok:
            LOG.info("%s did not converge: %s (violation %.2e)", self.name, status, viol)
        return SubproblemResult(x, sol["lam_g"], sol["lam_x"], stats, g)


def scene_values(obstacles, target=None, held=None) -> dict:  # noqa: ANN001
    """Parameter values of a problem's scene, by the names the problems declare them under:
    ``obs<i>`` per obstacle, ``target`` (the target object's obstacle) and ``held`` (the
    held object's spheres), the last two only when given."""
    values = {f"obs{i}": o.params() for i, o in enumerate(obstacles)}
    if target is not None:
        values["target"] = target.params()
    if held is not None:
        values["held"] = held
    return values


class Parameters:
    """Named slices of an NLP parameter vector: symbols at build time, packing at solve time."""

    def __init__(self, sym: type = ca.SX) -> None:
        self._sym = sym
        self._syms: list = []
        self._slices: dict[str, slice] = {}
        self._n = 0

    def add(self, name: str, n: int) -> ca.SX:
        """A new parameter block of length ``n``."""
        sym = self._sym.sym(name, n)
        self._syms.append(sym)
        self._slices[name] = slice(self._n, self._n + n)
        self._n += n
        return sym

    def index(self, name: str) -> slice:
        """Where block ``name`` sits in the parameter vector."""
        return self._slices[name]

    @property
    def symbol(self) -> ca.SX | ca.MX:
        """All parameters as one column."""
        return ca.vertcat(*self._syms) if self._syms else self._sym(0, 1)

    def pack(self, **values: object) -> np.ndarray:
        """Numeric parameter vector; every block must be given."""
        p = np.zeros(self._n)
        missing = set(self._slices) - set(values)
        if missing:
            raise KeyError(f"parameters not given: {sorted(missing)}")
        for name, val in values.items():
            sl = self._slices[name]
            p[sl] = np.ravel(np.asarray(val, dtype=float))
        return p
