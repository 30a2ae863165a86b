"""Linear dynamical system (Appendix B.1, domain 2).

Dynamics ``dx/dt = A x + B u`` with a random 4 x 4 ``A`` (drawn once per
domain instance from its ``seed``) and ``B = control_gain * I``, discretised by
python-control (zero-order hold, step ``dt``):
``x_{t+1} = Ad x_t + Bd u_t``.  ``A`` is drawn as ``N(0, a_scale^2)`` entries
(default 0.02: weakly coupled) and shifted by a multiple of the identity
(``dynamics``):

- ``"marginal"`` (the default): the spectral abscissa is exactly 0, so the
  slowest mode neither decays nor grows: left alone the state does not reach
  the goal, and control matters (as in the reference's ``x_{t+1} = x_t + u_t``,
  an integrator).  Zero control then beats no random sample in closeness to the
  goal, and demonstrations carry information;
- ``"stable"``: the spectral abscissa is at most ``-stability_margin``; the
  uncontrolled system decays toward the goal by itself, and on the default
  start box zero control beats every random control sequence in every feature
  (the system of earlier versions, kept to compare).

No control sequence of bounded length makes a rollout blow up (a rollout that
does anyway raises :class:`SolverError`).

A trajectory holds ``n_segments`` piecewise-constant controls
``U in [-1, 1]^(S x 4)``, each held for ``hold`` steps (the reference
implementation: 15 controls held 6 steps, T = 90 steps).  The state is the
start ``x0``, drawn uniformly from ``[x0_low, x0_high]^4`` (default
``[0, 5]^4``; the reference: ``[0, 15]^4``); the goal is the origin.  The
input matrix is ``B = control_gain * I`` (default 0.2): with limited authority
the goal is reached only with sustained control, so the optimum trades
closeness against effort and mostly does not beat every random sample in every
feature (at the reference's ``B = I`` it does, and a true optimum against the
samples T then says little about ``w``).

The coupling decides whether the four closeness weights can be learned at all.
With strong coupling (``a_scale=0.2``, ``control_gain=0.1``, the defaults
before) the slowest mode integrates the random controls and carries the state
along one direction, so the closeness features of the random samples move
together (mean absolute pairwise correlation 0.92 over 8 states, some pairs
0.99): no answer tells their weights apart, and every agent levels off about
0.08-0.15 from ``w*``.  At the defaults the correlation is 0.21, as in the
reference's decoupled integrator ``x + u``.  Features (d = 8), bounded in (0, 1]:

    phi_i     = (1/T) sum_{t=1..T}   bump(x_t,i - goal_i)   i = 1..4   (closeness to the goal)
    phi_{4+i} = (1/T) sum_{t=0..T-1} bump(u_t,i)            i = 1..4   (small control effort)

with ``bump(z) = exp(eps - sqrt(z^2 + eps^2))``, the reference's
``exp(-|z|)`` smoothed at scale ``eps`` so that IPOPT optimises exactly the
reported features.  Optimal and least-optimal trajectories: CasADi + IPOPT,
multiple shooting at the segment boundaries (the intermediate states of a
segment are affine in its start state and control), exact Hessian, one solver
built per instance with ``x0`` and ``w`` as parameters, several deterministic
starts; the best of the IPOPT solutions and of a fixed candidate set (all
constant controls in ``{-1, 0, 1}^4`` and ``n_candidates`` random sequences)
is returned, re-simulated in NumPy.  The optimiser is a pure function of
(x0, w).  If every IPOPT start fails the best candidate is returned and the
fallback counted in ``stats["optimizer_fallbacks"]`` and logged
(``on_failure="raise"`` raises :class:`SolverError` instead).

Distance (corrections, Eq. 71): the RMS over segments of the Euclidean
distance between control vectors, ``||U - U_q||_F / sqrt(S)``, in [0, 4].
"""

from __future__ import annotations

import logging
from collections import Counter
from typing import ClassVar

import numpy as np

import inquire_opt.solvers.trajectory as trajopt
from inquire_opt._validate import positive_int
from inquire_opt.core.domain import Domain
from inquire_opt.core.types import Trajectory, TrajectorySet, unit_rows
from inquire_opt.errors import ConfigurationError, ShapeError, SolverError
from inquire_opt.solvers.trajectory import IPOPT_OK, bump, ipopt_options

__all__ = ["LinearDynamicalSystem"]

log = logging.getLogger(__name__)

_BLOWUP = 1e6  # |x| beyond this is an unstable simulation


def _check_options(options: dict) -> None:
    """The constructor's options (by name): integers, positive numbers, the start box, the two
    choices, and the horizon ``n_segments * hold`` at most ``MAX_HORIZON`` steps."""
    for key, lo in (("n_segments", 1), ("hold", 1), ("n_starts", 1), ("n_candidates", 0), ("max_iter", 1), ("seed", 0)):
        positive_int(f"lds option {key}", options[key], lo)
    for key in ("dt", "a_scale", "eps", "tol", "max_seconds", "control_gain"):
        value = options[key]
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise ConfigurationError(f"lds option {key} must be a positive number, got {value!r}")
    x0_low, x0_high = options["x0_low"], options["x0_high"]
    if not (np.isfinite(x0_low) and np.isfinite(x0_high) and x0_low < x0_high):
        raise ConfigurationError(f"lds needs finite x0_low < x0_high, got {x0_low}, {x0_high}")
    dynamics, on_failure = options["dynamics"], options["on_failure"]
    if dynamics not in LinearDynamicalSystem.DYNAMICS:
        raise ConfigurationError(
            f"lds option dynamics must be one of {', '.join(LinearDynamicalSystem.DYNAMICS)}, got {dynamics!r}"
        )
    if on_failure not in ("fallback", "raise"):
        raise ConfigurationError(f"lds option on_failure must be 'fallback' or 'raise', got {on_failure!r}")
    horizon, most = int(options["n_segments"]) * int(options["hold"]), LinearDynamicalSystem.MAX_HORIZON
    if horizon > most:
        raise ConfigurationError(
            f"lds: n_segments * hold = {horizon} steps, more than {most}; lower n_segments or hold"
        )


class LinearDynamicalSystem(Domain):
    name = "lds"
    #: the options' ranges (inquire_opt.core.options): sizes bounded before any work starts
    option_ranges: ClassVar[dict] = {
        "seed": (0, 2**63 - 1),
        "n_segments": (1, 1000),
        "hold": (1, 1000),
        "dt": (1e-6, 1e3),
        "a_scale": (1e-9, 1e3),
        "stability_margin": (0.0, 1.0),
        "dynamics": ("marginal", "stable"),
        "control_gain": (1e-9, 1e3),
        "x0_low": (-1e6, 1e6),
        "x0_high": (-1e6, 1e6),
        "eps": (1e-9, 1e3),
        "n_starts": (1, 1000),
        "n_candidates": (0, 10**5),
        "tol": (1e-15, 1.0),
        "max_iter": (1, 10**6),
        "on_failure": ("fallback", "raise"),
        "max_seconds": (1e-3, 1e6),
    }
    #: the most steps a trajectory may have (n_segments * hold)
    MAX_HORIZON = 10_000
    has_state = True
    n_x = 4
    n_u = 4
    DYNAMICS = ("marginal", "stable")

    def __init__(
        self,
        seed: int = 0,
        n_segments: int = 15,
        hold: int = 6,
        dt: float = 1.0,
        a_scale: float = 0.02,
        stability_margin: float = 0.01,
        dynamics: str = "marginal",
        control_gain: float = 0.2,
        x0_low: float = 0.0,
        x0_high: float = 5.0,
        eps: float = 0.05,
        n_starts: int = 4,
        n_candidates: int = 64,
        tol: float = 1e-8,
        max_iter: int = 300,
        on_failure: str = "fallback",
        max_seconds: float = 5.0,
    ) -> None:
        _check_options({k: v for k, v in locals().items() if k != "self"})  # the parameters, by name
        self.seed = int(seed)
        self.n_segments, self.hold = int(n_segments), int(hold)
        self.horizon = self.n_segments * self.hold
        self.dt, self.eps = float(dt), float(eps)
        self.x0_low, self.x0_high = float(x0_low), float(x0_high)
        self.n_starts, self.tol, self.max_iter, self.on_failure = int(n_starts), float(tol), int(max_iter), on_failure
        self.max_seconds = float(max_seconds)  # wall-clock cap of one IPOPT solve
        self.dim = 2 * self.n_x
        self.goal = np.zeros(self.n_x)
        # one stream, in this order: A, then the optimiser's random candidates
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0x1D5]))
        self.dynamics = dynamics
        self.A = self._draw_dynamics(rng, a_scale, stability_margin)
        self.control_gain = float(control_gain)
        self.B = self.control_gain * np.eye(self.n_x, self.n_u)
        self._discretise()
        self._candidates = self._candidate_controls(rng, int(n_candidates))
        self._solver = None
        self.stats: Counter = Counter()

    def _draw_dynamics(self, rng: np.random.Generator, a_scale: float, stability_margin: float) -> np.ndarray:
        """``A``: ``N(0, a_scale^2)`` entries shifted by a multiple of the identity, to a spectral
        abscissa of 0 (``"marginal"``) or at most ``-stability_margin`` (``"stable"``)."""
        a = rng.normal(0.0, a_scale, (self.n_x, self.n_x))
        abscissa = float(np.max(np.linalg.eigvals(a).real))
        if self.dynamics == "marginal":
            a -= abscissa * np.eye(self.n_x)
        else:
            a -= max(0.0, abscissa + stability_margin) * np.eye(self.n_x)
        return a

    def _discretise(self) -> None:
        """``Ad``, ``Bd`` by python-control (zero-order hold, step ``dt``) and the propagators within a
        segment: ``x_{k, j} = P[j] x_k + G[j] u_k`` for its j-th step (j = 0..hold)."""
        import control

        sysd = control.c2d(
            control.ss(self.A, self.B, np.eye(self.n_x), np.zeros((self.n_x, self.n_u))), self.dt, method="zoh"
        )
        self.Ad = np.asarray(sysd.A, dtype=float)
        self.Bd = np.asarray(sysd.B, dtype=float)
        self._P = [np.linalg.matrix_power(self.Ad, j) for j in range(self.hold + 1)]
        self._G = [
            sum((self._P[i] @ self.Bd for i in range(j)), np.zeros((self.n_x, self.n_u))) for j in range(self.hold + 1)
        ]

    def _candidate_controls(self, rng: np.random.Generator, n_candidates: int) -> np.ndarray:
        """The optimiser's fixed candidates (N, S, 4): every constant control in ``{-1, 0, 1}^4``,
        then ``n_candidates`` uniformly random sequences."""
        levels = np.array(np.meshgrid(*[[-1.0, 0.0, 1.0]] * self.n_u, indexing="ij")).reshape(self.n_u, -1).T
        const = np.repeat(levels[:, None, :], self.n_segments, axis=1)
        rand = rng.uniform(-1, 1, (n_candidates, self.n_segments, self.n_u))
        return np.concatenate([const, rand])

    # ----------------------------------------------------------------- states
    def random_state(self, rng: np.random.Generator) -> np.ndarray:
        x0 = rng.uniform(self.x0_low, self.x0_high, self.n_x)
        x0.setflags(write=False)
        return x0

    state_description = "distance of x0 to the goal"

    def describe_state(self, state) -> float:
        return float(np.linalg.norm(self.check_state(state) - self.goal))

    def check_state(self, state) -> np.ndarray:
        x0 = np.asarray(state, dtype=float)
        if x0.shape != (self.n_x,):
            raise ShapeError(f"an lds state is x0 with shape ({self.n_x},), got {x0.shape}")
        if not np.all(np.isfinite(x0)) or np.any(x0 < self.x0_low) or np.any(x0 > self.x0_high):
            raise ConfigurationError(
                f"lds state {x0} lies outside the domain's start box [{self.x0_low}, {self.x0_high}]^{self.n_x}"
            )
        return x0

    def random_weights(self, rng: np.random.Generator) -> np.ndarray:
        """The reference ground truth ``[1, 1, 1, 1, N(0, 0.25) x 4]`` normalised (0.25 is the std)."""
        return unit_rows(np.concatenate([np.ones(self.n_x), rng.normal(0.0, 0.25, self.n_u)])[None])[0]

    # --------------------------------------------------------------- rollouts
    def simulate(self, x0: np.ndarray, controls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised rollout: controls (N, S, 4) -> (features (N, 8), states (N, T + 1, 4))."""
        u = np.asarray(controls, dtype=float)
        if u.ndim != 3 or u.shape[1:] != (self.n_segments, self.n_u):
            raise ShapeError(f"lds controls must be (N, {self.n_segments}, {self.n_u}), got {u.shape}")
        if np.any(np.abs(u) > 1 + 1e-9):
            raise ConfigurationError("lds controls must lie in [-1, 1]")
        n = u.shape[0]
        xs = np.empty((n, self.horizon + 1, self.n_x))
        xs[:, 0] = x0
        adt, bdt = self.Ad.T, self.Bd.T
        for t in range(self.horizon):
            xs[:, t + 1] = xs[:, t] @ adt + u[:, t // self.hold] @ bdt
        if not np.all(np.isfinite(xs)) or np.max(np.abs(xs)) > _BLOWUP:
            raise SolverError(
                f"lds rollout is unstable (|x| > {_BLOWUP:g}); check the dynamics (A = {self.A.tolist()})"
            )
        phi_x = bump(xs[:, 1:] - self.goal, self.eps).mean(axis=1)
        phi_u = bump(u, self.eps).mean(axis=1)  # each segment lasts `hold` steps: the mean over steps
        return np.concatenate([phi_x, phi_u], axis=1), xs

    def trajectories(self, state, controls: np.ndarray) -> TrajectorySet:
        x0 = self.check_state(state)
        phi, xs = self.simulate(x0, controls)
        return TrajectorySet(phi=phi, state=state, controls=controls, states=xs)

    def neighbours(self, trajectory, n, rng, *, scale=0.1):
        """Controls perturbed by ``N(0, (2 scale)^2)`` (the control range is 2), clipped to [-1, 1]."""
        u = np.asarray(trajectory.controls, dtype=float)
        noisy = np.clip(u[None] + 2.0 * scale * rng.standard_normal((int(n),) + u.shape), -1.0, 1.0)
        return self.trajectories(trajectory.state, noisy)

    def sample_trajectories(self, state, n: int, rng: np.random.Generator) -> TrajectorySet:
        self.check_sample_count(n)
        x0 = self.check_state(state)
        u = rng.uniform(-1.0, 1.0, (int(n), self.n_segments, self.n_u))
        phi, xs = self.simulate(x0, u)
        return TrajectorySet(phi=phi, state=state, controls=u, states=xs)

    # ------------------------------------------------------------ optimiser
    def _build(self):
        import casadi as ca

        s, nx, nu = self.n_segments, self.n_x, self.n_u
        U = ca.SX.sym("U", nu, s)
        X = ca.SX.sym("X", nx, s)  # X[:, k] = state at the end of segment k
        p = ca.SX.sym("p", nx + self.dim)
        x0, w = p[:nx], p[nx:]
        feats_x = ca.SX.zeros(nx, 1)
        cons = []
        x = x0
        for k in range(s):
            for j in range(1, self.hold + 1):
                xj = ca.mtimes(ca.DM(self._P[j]), x) + ca.mtimes(ca.DM(self._G[j]), U[:, k])
                feats_x += bump(xj - ca.DM(self.goal), self.eps, ca.exp, ca.sqrt)
            cons.append(X[:, k] - xj)
            x = X[:, k]
        feats_u = ca.sum2(bump(U, self.eps, ca.exp, ca.sqrt))
        phi = ca.vertcat(feats_x / self.horizon, feats_u / s)
        z = ca.vertcat(ca.vec(U), ca.vec(X))
        nlp = {"x": z, "p": p, "f": -ca.dot(w, phi), "g": ca.vertcat(*cons)}
        self._solver = ca.nlpsol(
            "lds_traj", "ipopt", nlp, ipopt_options(self.tol, self.max_iter, max_wall_time=self.max_seconds)
        )
        self._lbz = np.concatenate([-np.ones(nu * s), -np.inf * np.ones(nx * s)])
        self._ubz = -self._lbz
        self.stats["solver_builds"] += 1
        return self._solver

    def _optimise(self, state, w: np.ndarray) -> Trajectory:
        x0 = self.check_state(state)
        w = self.check_weights(w)
        solver = self._solver or self._build()
        s, nu = self.n_segments, self.n_u
        cand_phi, cand_x = self.simulate(x0, self._candidates)
        cand_r = cand_phi @ w
        order = np.argsort(-cand_r)
        starts = [np.zeros((s, nu))] + [self._candidates[i] for i in order[: self.n_starts - 1]]
        params = np.concatenate([x0, w])
        sols, statuses = [], []
        for u0 in starts:
            _, xs = self.simulate(x0, u0[None])
            z0 = np.concatenate([u0.ravel(), xs[0, self.hold :: self.hold].ravel()])  # vec(U), vec(X): segment-major
            # an interrupt raises KeyboardInterrupt here instead of failing this start
            sol, status = trajopt.solve_ipopt(solver, x0=z0, p=params, lbx=self._lbz, ubx=self._ubz, lbg=0.0, ubg=0.0)
            statuses.append(status)
            if status in IPOPT_OK:
                zs = np.asarray(sol["x"], dtype=float).ravel()
                sols.append(np.clip(zs[: nu * s].reshape(s, nu), -1.0, 1.0))
        self.stats["optimizer_calls"] += 1
        if not sols:
            msg = f"lds: IPOPT failed from every start ({statuses}) at x0={x0.tolist()}, w={w.tolist()}"
            if self.on_failure == "raise":
                raise SolverError(msg + "; raise max_iter or use on_failure='fallback'")
            self.stats["optimizer_fallbacks"] += 1
            log.warning("%s; using the best of %d candidate controls", msg, len(self._candidates))
        pool = np.concatenate([np.array(sols).reshape(-1, s, nu), self._candidates[order[:1]]])
        phi, xs = self.simulate(x0, pool)
        best = int(np.argmax(phi @ w))
        if best == len(pool) - 1 and sols:
            self.stats["optimizer_candidate_won"] += 1
        return Trajectory(phi=phi[best], state=state, controls=pool[best], states=xs[best])

    def optimal_trajectory(self, state, w, rng=None) -> Trajectory:
        """The trajectory from ``state`` maximising ``phi . w`` (IPOPT, see module docstring)."""
        return self._optimise(state, self.check_weights(w))

    def least_optimal_trajectory(self, state, w, rng=None) -> Trajectory:
        """The trajectory from ``state`` minimising ``phi . w`` (maximising ``phi . -w``)."""
        return self._optimise(state, -self.check_weights(w))

    def distance(self, trajectories: TrajectorySet, reference: Trajectory) -> np.ndarray:
        """``||U - U_ref||_F / sqrt(S)`` for each trajectory, shape (N,)."""
        diff = np.asarray(trajectories.controls) - np.asarray(reference.controls)[None]
        return np.sqrt(np.sum(diff**2, axis=(1, 2)) / self.n_segments)

    # ---------------------------------------------------------------- people
    def render(self, trajectory: Trajectory, *, w=None, ax=None):
        """States (top) and piecewise-constant controls (bottom) over time; reward in the title."""
        import matplotlib.pyplot as plt

        if ax is not None:
            fig, axes = ax.figure, [ax, ax.twinx()]
        else:
            fig, axes = plt.subplots(2, 1, figsize=(6, 4.5), sharex=True)
        x0 = self.check_state(trajectory.state)
        u = np.asarray(trajectory.controls)
        xs = trajectory.states if trajectory.states is not None else self.simulate(x0, u[None])[1][0]
        t = np.arange(self.horizon + 1) * self.dt
        for i in range(self.n_x):
            axes[0].plot(t, xs[:, i], label=f"x{i + 1}")
        axes[0].axhline(0.0, color="k", lw=0.8, ls="--")
        axes[0].set_ylabel("state (goal 0)")
        axes[0].legend(fontsize=7, ncol=4)
        tu = np.arange(self.n_segments + 1) * self.hold * self.dt
        for i in range(self.n_u):
            axes[1].step(tu, np.append(u[:, i], u[-1, i]), where="post", label=f"u{i + 1}", alpha=0.8)
        axes[1].set_ylim(-1.1, 1.1)
        axes[1].set_ylabel("control")
        axes[-1].set_xlabel("time")
        title = "lds trajectory"
        if w is not None:
            title += f": reward phi.w = {trajectory.reward(self.check_weights(w)):.4f}"
        fig.suptitle(title)
        return fig

    def __repr__(self) -> str:
        return f"LinearDynamicalSystem(seed={self.seed}, n_segments={self.n_segments}, hold={self.hold})"
