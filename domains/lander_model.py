"""A simplified Lunar Lander for warm starts: a per-frame model fitted to the simulator,
and a CasADi/IPOPT planner on it.

Model, in the observation's units (z = x, y, vx, vy, angle, angular velocity),
one frame of the simulator at a time (semi-implicit Euler like Box2D):

    v_{t+1} = v_t + B f(z_t, u_t),    f = [m sin a, m cos a, s sin a, s cos a, m, s, 1]
    p_{t+1} = p_t + C v_{t+1}         (C diagonal: x <- vx, y <- vy, angle <- angular velocity)

with the engines' throttle laws of the simulator: main ``m = (min(u0, 1) + 1) / 2``
when ``u0 > 0`` (else 0), lateral ``s = sign(u1) min(|u1|, 1)`` when
``|u1| > 0.5`` (else 0).  ``B`` (3 x 7) and ``C`` are least-squares fits to
frames of random rollouts in flight (no leg contact), so the model knows
gravity, thrust and torque as the simulator has them, but not the ground,
the legs or the dispersion noise.

The planner maximises the lander's features (the same formulas as the
domain's, with smoothed absolute values and norms) over the model's frames,
with piecewise-constant controls (multiple shooting at the segment
boundaries), ``y >= 0`` at every frame (the pad's height; the model has no
ground), and smoothed throttle laws (sigmoids of sharpness 40).  It is built
once and reused with the start state and weights as parameters.  Its plans
are only *starts* for the cross-entropy method on the real simulator; a plan
that fails is dropped (``stats``).
"""

from __future__ import annotations

from collections import Counter

import numpy as np

import inquire_opt.solvers.trajectory as trajopt
from inquire_opt.solvers.trajectory import IPOPT_OK, ipopt_options

__all__ = ["SimplifiedLander"]


def _throttle(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = np.where(u[..., 0] > 0, (np.minimum(u[..., 0], 1.0) + 1.0) / 2.0, 0.0)
    s = np.where(np.abs(u[..., 1]) > 0.5, np.sign(u[..., 1]) * np.minimum(np.abs(u[..., 1]), 1.0), 0.0)
    return m, s


def _regressors(m, s, a):
    return np.stack([m * np.sin(a), m * np.cos(a), s * np.sin(a), s * np.cos(a), m, s, np.ones_like(a)], axis=-1)


class SimplifiedLander:
    """A fitted per-frame model (``B`` (3, 7), ``C`` (3,)) and its planner."""

    def __init__(self, B: np.ndarray, C: np.ndarray, n_segments: int, frames_per_segment: int, residual: float) -> None:
        self.B, self.C = np.asarray(B, dtype=float), np.asarray(C, dtype=float)
        self.n_segments, self.frames_per_segment = int(n_segments), int(frames_per_segment)
        self.horizon = self.n_segments * self.frames_per_segment
        self.residual = float(residual)  # RMS one-frame velocity error of the fit
        self._solver = None
        self.stats: Counter = Counter()

    @classmethod
    def fit(cls, domain, rng: np.random.Generator, rollouts: int = 40) -> SimplifiedLander:
        """Least squares on the in-flight frames of ``rollouts`` random episodes of ``domain``."""
        xs, ys, ps, vs = [], [], [], []
        for _ in range(rollouts):
            state = domain.random_state(rng)
            u = rng.uniform(-1.0, 1.0, (domain.n_segments, domain.n_u))
            _, obs, _ = domain.rollout(state, u)
            n = len(obs) - 1
            frames = np.arange(n)
            flying = (obs[1:, 6] == 0) & (obs[1:, 7] == 0) & (obs[:-1, 6] == 0) & (obs[:-1, 7] == 0)
            flying[-1:] = False  # the terminal frame may hold a contact impulse
            ut = u[frames // domain.frames_per_segment]
            m, s = _throttle(ut)
            xs.append(_regressors(m, s, obs[:-1, 4])[flying])
            ys.append((obs[1:, [2, 3, 5]] - obs[:-1, [2, 3, 5]])[flying])
            ps.append((obs[1:, [0, 1, 4]] - obs[:-1, [0, 1, 4]])[flying])
            vs.append(obs[1:, [2, 3, 5]][flying])
        X, Y, P, V = (np.concatenate(a) for a in (xs, ys, ps, vs))
        B = np.linalg.lstsq(X, Y, rcond=None)[0].T  # (3, 7)
        C = np.sum(P * V, axis=0) / np.sum(V * V, axis=0)
        residual = float(np.sqrt(np.mean((X @ B.T - Y) ** 2)))
        return cls(B, C, domain.n_segments, domain.frames_per_segment, residual)

    def simulate(self, z0: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """Model states (T + 1, 6) from z0 (6,) under controls (S, 2) (for checks and plots)."""
        z = np.array(z0[:6], dtype=float)
        out = [z.copy()]
        for t in range(self.horizon):
            m, s = _throttle(controls[t // self.frames_per_segment])
            v = z[[2, 3, 5]] + self.B @ _regressors(m, s, z[4])
            z[[2, 3, 5]] = v
            z[[0, 1, 4]] = z[[0, 1, 4]] + self.C * v
            out.append(z.copy())
        return np.array(out)

    def _build(self):
        import casadi as ca

        S, F = self.n_segments, self.frames_per_segment
        U = ca.SX.sym("U", 2, S)
        Z = ca.SX.sym("Z", 6, S)
        p = ca.SX.sym("p", 6 + 4)
        z0, w = p[:6], p[6:]
        k, eps = 40.0, 1e-3
        B, C = ca.DM(self.B), ca.DM(self.C)

        def sig(x):
            return 1.0 / (1.0 + ca.exp(-k * x))

        sums = [0, 0, 0]
        cons, heights = [], []
        z = z0
        for seg in range(S):
            u0, u1 = U[0, seg], U[1, seg]
            m = (u0 + 1.0) / 2.0 * sig(u0)
            s = u1 * (sig(u1 - 0.5) + sig(-u1 - 0.5))
            for _ in range(F):
                a = z[4]
                f = ca.vertcat(m * ca.sin(a), m * ca.cos(a), s * ca.sin(a), s * ca.cos(a), m, s, 1.0)
                v = ca.vertcat(z[2], z[3], z[5]) + ca.mtimes(B, f)
                pos = ca.vertcat(z[0], z[1], z[4]) + C * v
                z = ca.vertcat(pos[0], pos[1], v[0], v[1], pos[2], v[2])
                sums[0] += ca.sqrt(z[4] ** 2 + eps)
                sums[1] += ca.sqrt(z[2] ** 2 + z[3] ** 2 + eps)
                sums[2] += ca.sqrt(z[0] ** 2 + z[1] ** 2 + eps)
                heights.append(z[1])
            cons.append(Z[:, seg] - z)
            z = Z[:, seg]
        T = S * F
        phi = ca.exp(-ca.vertcat(sums[0] / T, sums[1] / T, sums[2] / T, ca.sqrt(z[0] ** 2 + z[1] ** 2 + eps)))
        nlp = {"x": ca.vertcat(ca.vec(U), ca.vec(Z)), "p": p, "f": -ca.dot(w, phi), "g": ca.vertcat(*cons, *heights)}
        self._solver = ca.nlpsol("lander_plan", "ipopt", nlp, ipopt_options(1e-6, 200, max_wall_time=5.0))
        self._n_cons = 6 * S
        self._n_heights = len(heights)
        self.stats["solver_builds"] += 1
        return self._solver

    def plans(self, z0: np.ndarray, w: np.ndarray) -> np.ndarray:
        """IPOPT plans (k, S, 2), k <= 2 (starts: engines off, hovering throttle), maximising
        the model's ``phi . w`` from the observation ``z0``; failed solves are dropped."""
        solver = self._solver or self._build()
        S = self.n_segments
        lbx = np.concatenate([-np.ones(2 * S), -np.inf * np.ones(6 * S)])
        lbg = np.concatenate([np.zeros(self._n_cons), np.zeros(self._n_heights)])
        ubg = np.concatenate([np.zeros(self._n_cons), np.inf * np.ones(self._n_heights)])
        params = np.concatenate([np.asarray(z0, dtype=float)[:6], np.asarray(w, dtype=float)])
        out = []
        for level in (0.0, 0.3):
            u = np.tile([level, 0.0], (S, 1))
            zs = self.simulate(z0, u)[self.frames_per_segment :: self.frames_per_segment]
            x0 = np.concatenate([u.ravel(), zs.ravel()])
            # an interrupt raises KeyboardInterrupt here instead of dropping this plan
            sol, status = trajopt.solve_ipopt(solver, x0=x0, p=params, lbx=lbx, ubx=-lbx, lbg=lbg, ubg=ubg)
            self.stats[f"plan_{status}"] += 1
            if status in IPOPT_OK:
                x = np.asarray(sol["x"], dtype=float).ravel()
                out.append(np.clip(x[: 2 * S].reshape(S, 2), -1.0, 1.0))
        return np.array(out).reshape(-1, S, 2)
