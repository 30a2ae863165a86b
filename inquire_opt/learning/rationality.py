"""Per-type rationality: the learner's beta for each interaction type.

The paper's learner models every answer at one rationality ``beta`` (Eq. 2-8).  A teacher
may be more reliable at one kind of question than another; :class:`TypeBetas` gives each
type ``k`` its own ``beta_k``, used in the likelihood (Eq. 11) and in the gain (Eq. 9), so
the type choice of Eq. 10 accounts for how reliable each type is.  Both stay exact without
touching the kernels or the solvers:

- the gain of type k is computed from ``R_k = beta_k * Phi @ Omega.T = R * (beta_k / beta)``;
- a feedback item of type k enters the likelihood with its feature rows scaled by
  ``beta_k / beta`` (the likelihood only sees ``beta * phi . w``).

A type at ``beta_k = beta`` takes exactly the paper's path, so ``betas`` equal to ``beta``
everywhere reproduces the single-beta learner bit for bit.

``betas="estimate"`` estimates each ``beta_k`` from the feedback: after every answer, a
coordinate ascent over the types (two sweeps) picks for each type with at least
``min_items`` answers the grid value that maximises the Monte Carlo marginal likelihood of
all feedback,

    p(F | beta_1..beta_T) ~ (1/S) sum_s prod_k L_k(u_s; beta_k),

over a point set ``u_s``: ``n_points`` weight vectors uniform on the sphere (the prior),
drawn once per learning run from a child of the agent's generator's seed (so the agent's
own draws are those of the single-beta agent), joined by the belief's current M samples.
Uniform points alone miss a concentrated posterior (on pizza, whose rewards span tens of
units, no uniform point of 1000 agrees with a handful of perfect preferences at beta = 20,
and the estimate then wrongly falls to the grid's bottom); the belief's samples lie where
the likelihood is, so the average is no longer an unbiased marginal but sits between the
marginal and the profile likelihood over the points -- which still prefers a lower beta
exactly for a type whose answers conflict with the rest.  The grid is
``beta * 2^-j``, j = 0..3 (``beta`` down to ``beta / 8``).  Why a grid and not a
continuous 1-D maximisation: the Monte Carlo marginal likelihood is a noisy, piecewise
smooth function of beta, on which a continuous optimiser is not better than a grid; the
grid is deterministic, costs four likelihood evaluations of the new type's items per
answer (cached per type), and is bounded below as well: a grid down to ``beta / 64``
(measured in a 3-run pilot of the robustness study, seed 0, without the evidence rule below)
often fell to its bottom after a single conflicting answer, where a type barely counts and
its gain vanishes, and was worse than the single-beta learner under uniform noise (mean
distance AUC 3.81 against 3.67); down to ``beta / 8`` it was better (3.52).

A lower beta must also beat the learner's own by ``evidence`` = 2 nats of log marginal
likelihood (a Bayes factor of e^2 ~ 7): a prior preference for the paper's beta.  Without
it, two or three perfectly consistent answers sometimes lowered a type's beta (the
learner's model is not the oracle's: a demonstration is the best of T', a correction is
compared with q alone), and the per-type learner fell behind the single-beta one under the
perfect teacher.  The grid's range and the 2 nats were chosen on a tuning run of the
robustness study with seed 1 (6 runs; mean distance AUC over the three domains, single
beta / per type: perfect 2.015 / 2.015, mild 2.374 / 2.349, strong 3.447 / 3.335,
preference-strong 2.336 / 2.316, correction-strong 2.692 / 2.619; with 0 nats: 2.072,
2.497, 3.403, 2.175, 2.629); the study in docs/explanation/robustness.rst uses seed 0 (10 runs).  Its top is the learner's ``beta`` (the value
for a perfect teacher): a type's beta can only be lowered, when its answers conflict with
each other or with the other types', never raised above the paper's value, where
consistent answers would make the estimate run away towards infinity (a uniform prior
over ``w`` does not stop it).  Ties go to the larger beta, so a type stays at ``beta``
until its answers say otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from inquire_opt._arrays import unit_rows
from inquire_opt._validate import positive_int
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import Belief, Feedback
from inquire_opt.errors import ConfigurationError

__all__ = ["TypeBetas", "ESTIMATE", "GRID_STEPS"]

#: ``betas`` value that estimates every type's beta from the feedback
ESTIMATE = "estimate"
#: the estimation grid: ``beta * 2^-j`` for j = 0 .. GRID_STEPS - 1
GRID_STEPS = 4
#: answers of a type before its beta is estimated
MIN_ITEMS = 2
#: log-evidence (nats) by which a lower beta must beat the learner's beta to be chosen
EVIDENCE = 2.0


def _logsumexp(a: np.ndarray, axis: int) -> np.ndarray:
    top = a.max(axis=axis, keepdims=True)
    lse: np.ndarray = (top + np.log(np.exp(a - top).sum(axis=axis, keepdims=True))).squeeze(axis)
    return lse


class TypeBetas:
    """The learner's rationality per interaction type (see the module docstring).

    ``betas``: None (every type at ``beta``), a mapping type -> beta (unnamed types keep
    ``beta``), or ``"estimate"``.  ``types``: the agent's interaction types."""

    def __init__(
        self,
        beta: float,
        betas: Mapping[str, float] | str | None,
        types: Sequence[str],
        *,
        n_points: int = 1000,
        min_items: int | None = None,
        evidence: float | None = None,
    ) -> None:
        self.beta = float(beta)
        self.types = tuple(types)
        self.estimating = betas == ESTIMATE
        self.n_points = positive_int("n_points", n_points, 1)
        self.min_items = positive_int("min_items", MIN_ITEMS if min_items is None else min_items, 1)
        self.evidence = float(EVIDENCE if evidence is None else evidence)
        fixed: dict[str, float] = {}
        if isinstance(betas, Mapping):
            unknown = sorted(set(betas) - set(self.types))
            if unknown:
                raise ConfigurationError(
                    f"betas names {unknown}, which the agent does not ask; it asks {list(self.types)}"
                )
            for name, value in betas.items():
                if (
                    isinstance(value, bool)
                    or not isinstance(value, (int, float))
                    or not (math.isfinite(value) and value >= 0)
                ):
                    raise ConfigurationError(f"betas[{name!r}] must be a finite number >= 0, got {value!r}")
                fixed[name] = float(value)
        elif betas is not None and not self.estimating:
            raise ConfigurationError(f"betas must be a mapping type -> beta, {ESTIMATE!r} or None, got {betas!r}")
        if (fixed or self.estimating) and self.beta <= 0:
            raise ConfigurationError(f"per-type betas need the learner's beta > 0, got {self.beta}")
        self.fixed = fixed
        self.grid = self.beta * 2.0 ** -np.arange(GRID_STEPS)
        self.reset(None)

    @property
    def varies(self) -> bool:
        """Whether any type may differ from ``beta``."""
        return self.estimating or any(v != self.beta for v in self.fixed.values())

    def reset(self, rng: np.random.Generator | None, dim: int | None = None) -> None:
        """Forget the estimates; with ``rng`` (estimation only) draw the Monte Carlo points."""
        self.current = {t: self.fixed.get(t, self.beta) for t in self.types}
        self._cache: dict[str, tuple[int, np.ndarray]] = {}
        self._points: np.ndarray | None = None
        self._omega: np.ndarray | None = None
        if self.estimating and rng is not None:
            if dim is None:
                raise ConfigurationError("estimating the betas needs the weights' dimension: reset(rng, dim)")
            # from a child of the generator's seed: its own stream stays as without estimation
            seed = getattr(rng.bit_generator, "seed_seq", None)
            own = np.random.default_rng(seed.spawn(1)[0]) if isinstance(seed, np.random.SeedSequence) else rng
            self._points = unit_rows(own.standard_normal((self.n_points, int(dim))))

    def of(self, interaction: str) -> float:
        return self.current.get(interaction, self.beta)

    def rewards(self, interaction: str, r: np.ndarray) -> np.ndarray:
        """The reward matrix of ``interaction``: ``r`` (at ``beta``) rescaled to its beta."""
        b = self.of(interaction)
        return r if b == self.beta else r * (b / self.beta)

    def _item(self, f: Feedback) -> FeedbackSet:
        scale = self.of(f.interaction) / self.beta if self.beta > 0 else 1.0
        if scale == 1.0:
            return FeedbackSet.from_feedback([f], self.beta)
        return FeedbackSet.from_sets(
            [(f.c_plus * scale, f.c_minus * scale, f.log_weights)], self.beta, (f.interaction,)
        )

    def pack(self, feedback: Sequence[Feedback], packed: FeedbackSet) -> FeedbackSet:
        """The likelihood's packed feedback after ``feedback[-1]`` was added to ``feedback``
        (``packed``: the items before it); re-estimates the betas first when estimating."""
        if self.estimating and self._points is not None and self._estimate(feedback):
            out = FeedbackSet.from_sets([], self.beta)
            for f in feedback:
                out = out.extend(self._item(f))
            return out
        return packed.extend(self._item(feedback[-1]))

    def annotate(self, belief: Belief) -> Belief:
        """``belief`` with the current betas in its info (when they may differ from ``beta``);
        its samples join the points of the next estimate."""
        self._omega = belief.omega if self.estimating else None
        if self.varies:
            belief.info["betas"] = dict(self.current)
        return belief

    # ------------------------------------------------------------------ estimation
    def _table(self, interaction: str, items: list[Feedback]) -> np.ndarray:
        """(grid, S + M): the log-likelihood of a type's items at every grid beta and point (the
        uniform points, cached per type, then the belief's samples)."""
        if self._points is None:
            raise ConfigurationError("the betas are estimated after reset(rng, dim) drew the points")
        unit = FeedbackSet.from_feedback(items, 1.0)
        cached = self._cache.get(interaction)
        if cached is None or cached[0] != len(items):
            cached = (
                len(items),
                np.stack([replace(unit, beta=float(b)).log_likelihood(self._points) for b in self.grid]),
            )
            self._cache[interaction] = cached
        if self._omega is None:
            return cached[1]
        own = np.stack([replace(unit, beta=float(b)).log_likelihood(self._omega) for b in self.grid])
        return np.concatenate([cached[1], own], axis=1)

    def _estimate(self, feedback: Sequence[Feedback]) -> bool:
        """Coordinate ascent of the marginal likelihood over the grid; whether a beta changed."""
        if self._points is None:
            raise ConfigurationError("the betas are estimated after reset(rng, dim) drew the points")
        by_type: dict[str, list[Feedback]] = {}
        for f in feedback:
            by_type.setdefault(f.interaction, []).append(f)
        free = [t for t in self.types if t not in self.fixed and len(by_type.get(t, ())) >= self.min_items]
        if not free:
            return False
        tables = {t: self._table(t, by_type[t]) for t in free}
        index = {t: int(np.argmin(np.abs(self.grid - self.current[t]))) for t in free}
        points = self._points if self._omega is None else np.vstack([self._points, self._omega])
        fixed_part = np.zeros(len(points))
        for t, items in by_type.items():
            if t not in free:  # at its fixed (or not yet estimated) beta
                fixed_part += FeedbackSet.from_feedback(items, self.of(t)).log_likelihood(points)
        total = fixed_part + sum(tables[t][index[t]] for t in free)
        for _ in range(2):
            for t in free:
                base = total - tables[t][index[t]]
                score = _logsumexp(base[None, :] + tables[t], axis=1)
                score[0] += self.evidence  # the learner's own beta, unless the data say otherwise
                index[t] = int(np.argmax(score))  # ties: the first, the largest beta
                total = base + tables[t][index[t]]
        before = dict(self.current)
        self.current.update({t: float(self.grid[index[t]]) for t in free})
        return self.current != before

    def __repr__(self) -> str:
        mode = ESTIMATE if self.estimating else (self.fixed or None)
        return f"TypeBetas(beta={self.beta:g}, betas={mode!r})"
