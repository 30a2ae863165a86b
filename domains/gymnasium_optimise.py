"""Trajectory optimisation for :class:`~inquire_opt.domains.gymnasium.GymnasiumDomain`: the
cross-entropy method over the control segments, on the real environment.

- ``Box`` actions: :func:`inquire_opt.solvers.trajectory.cross_entropy` (Gaussians over the
  normalised controls ``U in [-1, 1]^(S x k)``, clipped to the box);
- ``Discrete``/``MultiDiscrete`` actions: :func:`categorical_cross_entropy` below, a
  categorical distribution per segment and action dimension, refit to the elites'
  frequencies.

Both start from the best ``n_starts`` members (under ``w``) of a per-state pool (``pool_size``
random control sequences and the constant ones), then polish the best point found by
:func:`polish`, small local steps the CEM's broad Gaussians (initial spread 0.5) rarely take
(seen on Pendulum-v1 with the default features: from a constant plan the CEM found nothing
better in 6 x 48 rollouts, while one of 2000 random sequences was better by 0.0003), and return the best rollout evaluated, so the result is never worse than the
pool's best.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from inquire_opt.errors import ConfigurationError
from inquire_opt.solvers.trajectory import CemResult, cross_entropy

__all__ = ["categorical_cross_entropy", "optimise_controls", "polish"]


def categorical_cross_entropy(
    score: Callable[[np.ndarray], np.ndarray],
    starts: np.ndarray,
    n_values: np.ndarray,
    *,
    rng: np.random.Generator,
    iterations: int = 4,
    population: int = 32,
    elites: int = 6,
    start_weight: float = 0.5,
    smoothing: float = 0.2,
    min_prob: float = 0.02,
    incumbent: tuple[np.ndarray, float] | None = None,
) -> CemResult:
    """Maximise ``score`` over integer controls ``U[s, j] in {0, .., n_values[j] - 1}``.

    ``starts`` (B, S, k) are B starts; each gets its own categorical distribution
    ``P (S, k, max n)``, initially ``start_weight`` on the start's value and the rest uniform
    over the valid values; the population is split evenly over the starts (at least 2 each),
    and every distribution is refit to its own elites' frequencies
    (``new = smoothing * old + (1 - smoothing) * frequencies``, floored at ``min_prob``).
    Returns the best point evaluated (the starts and ``incumbent`` included).
    Budget: ``iterations * population`` evaluations plus the starts."""
    starts = np.asarray(starts, dtype=float)
    n_values = np.asarray(n_values, dtype=int)
    if starts.ndim != 3 or starts.shape[2] != n_values.size:
        raise ConfigurationError(f"categorical_cross_entropy needs starts (B, S, {n_values.size}), got {starts.shape}")
    if min(iterations, population, elites) < 1 or elites > population:
        raise ConfigurationError(f"bad CEM budget: {iterations=} {population=} {elites=}")
    b, s, k = starts.shape
    width = int(n_values.max())
    valid = np.arange(width)[None, :] < n_values[:, None]  # (k, width)
    uniform = valid / valid.sum(axis=1, keepdims=True)
    onehot = (np.arange(width)[None, None, None, :] == starts[..., None]).astype(float)
    probs = start_weight * onehot + (1 - start_weight) * uniform[None, None]  # (B, S, k, width)
    start_scores = np.asarray(score(starts), dtype=float)
    best_i = int(np.argmax(start_scores))
    best_u, best_s = starts[best_i].copy(), float(start_scores[best_i])
    if incumbent is not None and incumbent[1] > best_s:
        best_u, best_s = np.asarray(incumbent[0], dtype=float), float(incumbent[1])
    evals = b
    per = max(2, population // b)
    top = max(1, min(elites, per // 2))
    for _ in range(iterations):
        cdf = np.cumsum(probs, axis=-1)
        draw = rng.random((b, per, s, k, 1))
        cand = np.minimum((draw > cdf[:, None]).sum(axis=-1), n_values - 1).astype(float)  # (B, per, S, k)
        sc = np.asarray(score(cand.reshape(b * per, s, k)), dtype=float).reshape(b, per)
        evals += b * per
        i = np.unravel_index(int(np.argmax(sc)), sc.shape)
        if sc[i] > best_s:
            best_u, best_s = cand[i].copy(), float(sc[i])
        order = np.argsort(-sc, axis=1)[:, :top]
        elite = np.take_along_axis(cand, order[:, :, None, None], axis=1)  # (B, top, S, k)
        freq = (np.arange(width) == elite[..., None]).mean(axis=1)  # (B, S, k, width)
        probs = smoothing * probs + (1 - smoothing) * freq
        probs = np.where(valid[None, None], np.maximum(probs, min_prob), 0.0)
        probs /= probs.sum(axis=-1, keepdims=True)
    return CemResult(best_u, best_s, evals)


def polish(
    score: Callable[[np.ndarray], np.ndarray],
    controls,
    best: CemResult,
    *,
    rng: np.random.Generator,
    rounds: int,
    population: int,
) -> CemResult:
    """``rounds`` rounds of ``population`` candidates near the best point so far, keeping any that
    scores higher.  Box controls: Gaussian steps of 0.2, 0.1, 0.05 and 0.02 (a quarter of the
    round each), clipped; discrete controls: one entry (segment, action dimension) changed to
    another value, chosen at random without repeating within a round."""
    u, value, evals = np.asarray(best.controls, dtype=float), float(best.score), best.evaluations
    for _ in range(rounds):
        if controls.discrete:
            flat = u.reshape(-1)
            n = np.tile(controls.n, u.shape[0])
            options = [(i, v) for i in range(flat.size) for v in range(int(n[i])) if v != flat[i]]
            if not options:
                break
            picks = rng.permutation(len(options))[:population]
            cand = np.repeat(flat[None], len(picks), axis=0)
            for row, j in enumerate(picks):
                cand[row, options[j][0]] = options[j][1]
            cand = cand.reshape((len(picks),) + u.shape)
        else:
            scales = np.repeat([0.2, 0.1, 0.05, 0.02], -(-population // 4))[:population]
            noise = rng.standard_normal((population,) + u.shape) * scales[:, None, None]
            cand = np.clip(u[None] + noise, -1.0, 1.0)
        sc = np.asarray(score(cand), dtype=float)
        evals += len(cand)
        i = int(np.argmax(sc))
        if sc[i] > value:
            u, value = cand[i].copy(), float(sc[i])
    return CemResult(u, value, evals)


def optimise_controls(
    score: Callable[[np.ndarray], np.ndarray],
    controls,
    pool: np.ndarray,
    pool_scores: np.ndarray,
    *,
    rng: np.random.Generator,
    n_starts: int,
    iterations: int,
    population: int,
    elites: int,
    polish_rounds: int = 2,
) -> CemResult:
    """The CEM for ``controls`` (a Box or discrete adapter), started from the pool's best
    ``n_starts`` (``pool`` (P, S, k) with scores (P,) already evaluated), then :func:`polish`."""
    order = np.argsort(-pool_scores, kind="stable")[: max(1, n_starts)]
    incumbent = (pool[order[0]], float(pool_scores[order[0]]))
    if iterations == 0:
        return CemResult(pool[order[0]].copy(), incumbent[1], 0)
    if controls.discrete:
        found = categorical_cross_entropy(
            score,
            pool[order],
            controls.n,
            rng=rng,
            iterations=iterations,
            population=population,
            elites=elites,
            incumbent=incumbent,
        )
    else:
        found = cross_entropy(
            score,
            pool[order],
            lower=-1.0,
            upper=1.0,
            rng=rng,
            iterations=iterations,
            population=population,
            elites=elites,
            incumbent=incumbent,
        )
    return polish(score, controls, found, rng=rng, rounds=polish_rounds, population=population)
