"""check_domain: the contract of a Domain plugin."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from inquire_opt.core.domain import Domain, make_domain
from inquire_opt.core.interactions import INTERACTIONS
from inquire_opt.core.types import Trajectory, TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.testing._base import CheckReport, _Broken, _require, _rng, _Rules, _same, _unit

__all__ = ["check_domain"]


def check_domain(
    domain_or_name: Any,
    *,
    n: int = 8,
    seed: int = 0,
    n_states: int = 2,
    optimiser: bool = True,
    optimum_tolerance: float = 1e-6,
    **options: Any,
) -> CheckReport:
    """Check a :class:`~inquire_opt.core.domain.Domain` (an instance, or a registered
    name built with ``options``) at sample size ``n``.

    Rules: ``dim`` is a positive integer; ``interactions`` are registered types;
    ``random_state`` and ``random_weights`` are deterministic under a seed, the
    weights unit-norm of shape (d,); ``sample_trajectories`` gives a TrajectorySet of
    n rows with finite phi of dimension d that vary across the rows, deterministic under
    a seed and changing with it; a stateless domain (``has_state`` False) accepts the state None; on
    ``n_states`` states and two weight vectors (``random_weights`` and a random
    direction) ``optimal_trajectory`` scores at least the best of the samples and
    ``least_optimal_trajectory`` at most the worst (within ``optimum_tolerance``),
    both deterministic under a seed (``optimiser=False`` skips these, for optimisers
    checked elsewhere at scale); ``distance`` returns (n,) finite non-negative values
    and ~0 for a trajectory to itself; ``check_weights`` and ``optimal_trajectory``
    refuse weights of the wrong shape.

    Cost: a few optimiser calls per state.  Measured on the built-ins (one core):
    parameter estimation and pizza < 0.1 s, ``lds`` ~3 s (2 s with ``n_starts=1``),
    ``lander`` ~30 s at its defaults and ~2 s with ``pool_size=40, cem_iterations=1,
    cem_population=8`` (the sizes of ``fast_campaign``).
    """
    rules = _Rules("check_domain", domain_or_name)
    domain, d = _check_identity(rules, domain_or_name, options)
    w = _check_states_and_weights(rules, domain, d, n, seed)
    g = _rng(seed + 1)
    states = [domain.random_state(g) for _ in range(max(1, n_states))]
    samples = _check_sampling(rules, domain, states[0], n, d, seed)
    if optimiser:
        _check_optima(rules, domain, states, samples, w, seed, optimum_tolerance)
    else:
        rules.skip("optimal and least optimal trajectories", "optimiser=False")
    _check_distance(rules, domain, samples, n)
    _check_refusals(rules, domain, states[0], d, seed)
    return rules.done()


def _check_identity(rules: _Rules, domain_or_name: Any, options: dict) -> tuple[Domain, int]:
    """The domain is built; its dimension and interaction types."""
    with rules.rule("the domain can be built"):
        domain = make_domain(domain_or_name, **options)
        _require(isinstance(domain, Domain), f"{domain!r} is not a Domain")
    with rules.rule("dim is a positive integer"):
        d = domain.dim
        _require(isinstance(d, (int, np.integer)) and not isinstance(d, bool) and d >= 1, f"dim = {d!r}")
        d = int(d)
    with rules.rule("interactions are registered interaction types"):
        offered = tuple(domain.interactions)
        unknown = [name for name in offered if name not in INTERACTIONS]
        _require(not unknown, f"{unknown} are not in INTERACTIONS ({', '.join(INTERACTIONS)})")
    return domain, d


def _check_states_and_weights(rules: _Rules, domain: Domain, d: int, n: int, seed: int) -> np.ndarray:
    """Random states and weights, deterministic under a seed; a stateless domain takes None.
    Returns the random weights (the optimiser rules use them)."""
    with rules.rule("random_state is deterministic under a seed"):
        a, b = domain.random_state(_rng(seed)), domain.random_state(_rng(seed))
        _require(_same(a, b), f"two states from default_rng({seed}) differ: {a!r} vs {b!r}")
    if not domain.has_state:
        with rules.rule("a stateless domain accepts the state None"):
            t = domain.sample_trajectories(None, n, _rng(seed))
            w = domain.random_weights(_rng(seed))
            domain.optimal_trajectory(None, w, _rng(seed))
            domain.least_optimal_trajectory(None, w, _rng(seed))
            _require(isinstance(t, TrajectorySet), f"sample_trajectories(None, ...) gave {type(t).__name__}")
    with rules.rule("random_weights is a unit vector of shape (d,)"):
        w = np.asarray(domain.random_weights(_rng(seed)), dtype=float)
        _require(w.shape == (d,), f"shape {w.shape}, expected ({d},)")
        _require(np.all(np.isfinite(w)) and abs(np.linalg.norm(w) - 1.0) < 1e-9, f"norm {np.linalg.norm(w)}")
    with rules.rule("random_weights is deterministic under a seed"):
        w2 = np.asarray(domain.random_weights(_rng(seed)), dtype=float)
        _require(np.array_equal(w, w2), f"{w} vs {w2}")
    return w


def _check_sampling(rules: _Rules, domain: Domain, state: Any, n: int, d: int, seed: int) -> TrajectorySet:
    """``sample_trajectories``: its shape, finite and varying features, determinism; returns the samples."""
    with rules.rule("sample_trajectories returns a TrajectorySet of n rows with finite phi of dimension d"):
        samples = domain.sample_trajectories(state, n, _rng(seed))
        _require(isinstance(samples, TrajectorySet), f"got {type(samples).__name__}")
        _require(samples.phi.shape == (n, d), f"phi has shape {samples.phi.shape}, expected ({n}, {d})")
        _require(np.all(np.isfinite(samples.phi)), "phi has non-finite entries")
    with rules.rule("sample_trajectories gives features that vary across the samples"):
        _require(
            n < 2 or not np.all(samples.phi == samples.phi[0]),
            f"all {n} samples have the features {samples.phi[0]} (constant features: no query can tell weights apart)",
        )
    with rules.rule("sample_trajectories is deterministic under a seed"):
        again = domain.sample_trajectories(state, n, _rng(seed))
        _require(np.array_equal(samples.phi, again.phi), "two draws from the same seed differ")
    with rules.rule("sample_trajectories changes with the seed"):
        other = domain.sample_trajectories(state, n, _rng(seed + 1000))
        _require(
            not np.array_equal(samples.phi, other.phi), f"default_rng({seed}) and ({seed + 1000}) gave equal samples"
        )
    return samples


def _check_optima(
    rules: _Rules,
    domain: Domain,
    states: list,
    samples: TrajectorySet,
    w: np.ndarray,
    seed: int,
    optimum_tolerance: float,
) -> None:
    """On every state and two weight vectors, the optimiser's best and worst bound the samples'."""
    n, d = samples.phi.shape
    for k, s in enumerate(states):
        t = samples if k == 0 else domain.sample_trajectories(s, n, _rng(seed + k))
        for w_test in (w, _unit(_rng(seed + 7 + k), 1, d)[0]):
            r = t.phi @ w_test
            scale = optimum_tolerance * max(1.0, float(np.max(np.abs(r))))
            with rules.rule("optimal_trajectory scores at least the best sample"):
                best = domain.optimal_trajectory(s, w_test, _rng(seed))
                _require(isinstance(best, Trajectory) and best.phi.shape == (d,), f"got {best!r}")
                _require(
                    best.reward(w_test) >= r.max() - scale,
                    f"state {s!r}, w {np.round(w_test, 4)}: optimal reward {best.reward(w_test):.6g} "
                    f"< best of {n} samples {r.max():.6g}",
                )
            with rules.rule("least_optimal_trajectory scores at most the worst sample"):
                worst = domain.least_optimal_trajectory(s, w_test, _rng(seed))
                _require(isinstance(worst, Trajectory) and worst.phi.shape == (d,), f"got {worst!r}")
                _require(
                    worst.reward(w_test) <= r.min() + scale,
                    f"state {s!r}, w {np.round(w_test, 4)}: least optimal reward {worst.reward(w_test):.6g} "
                    f"> worst of {n} samples {r.min():.6g}",
                )
    with rules.rule("optimal_trajectory is deterministic under a seed"):
        a, b = domain.optimal_trajectory(states[0], w, _rng(seed)), domain.optimal_trajectory(states[0], w, _rng(seed))
        _require(np.array_equal(a.phi, b.phi), f"{a.phi} vs {b.phi}")


def _check_distance(rules: _Rules, domain: Domain, samples: TrajectorySet, n: int) -> None:
    with rules.rule("distance returns (n,) finite non-negative values"):
        dist = np.asarray(domain.distance(samples, samples[0]), dtype=float)
        _require(dist.shape == (n,), f"shape {dist.shape}, expected ({n},)")
        _require(np.all(np.isfinite(dist)) and np.all(dist >= 0), f"values {dist}")
    with rules.rule("distance of a trajectory to itself is 0"):
        self_dist = np.array([domain.distance(samples.take([i]), samples[i])[0] for i in range(n)])
        _require(np.all(np.abs(self_dist) <= 1e-9), f"distances to self {self_dist}")


def _check_refusals(rules: _Rules, domain: Domain, state: Any, d: int, seed: int) -> None:
    """Weights of the wrong shape are refused with a ConfigurationError."""
    with rules.rule("check_weights refuses a wrong shape"):
        for bad in (np.ones(d + 1), np.ones((1, d))):
            try:
                domain.check_weights(bad)
            except ConfigurationError:
                continue
            raise _Broken(f"check_weights accepted shape {bad.shape} (expected a ShapeError)")
    with rules.rule("optimal_trajectory refuses weights of the wrong shape"):
        try:
            domain.optimal_trajectory(state, np.ones(d + 1) / math.sqrt(d + 1), _rng(seed))
        except ConfigurationError:
            pass
        else:
            raise _Broken(f"optimal_trajectory accepted weights of shape ({d + 1},)")
