"""Teachers answer queries.  The oracle of Appendix B.2 knows ``w*`` exactly.

How the oracle answers each interaction type is defined by that type
(:meth:`InteractionType.oracle_answer`), so a new type brings its own oracle
behaviour and this class needs no edit.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from .domain import Domain
from .errors import ConfigurationError, ShapeError
from .interactions import get_interaction
from .types import Query

__all__ = ["OracleTeacher"]


class OracleTeacher:
    """The paper's optimal oracle.

    ``n_samples`` is the size of the oracle's own sample set T' (Appendix B.2,
    resampled for each query); ``alpha`` the quantile of Eq. 72;
    ``max_rejection_rounds`` bounds the rejection sampling of corrections
    (Eq. 69) at that many batches of ``n_samples``.  ``stats`` counts the
    corrections that fell back because too few better trajectories were found.
    """

    def __init__(
        self,
        domain: Domain,
        w_star: np.ndarray,
        *,
        n_samples: int = 1000,
        alpha: float = 0.75,
        max_rejection_rounds: int = 50,
    ) -> None:
        w_star = np.asarray(w_star, dtype=float)
        if w_star.shape != (domain.dim,):
            raise ShapeError(f"w_star must have shape ({domain.dim},) for {domain.name}, got {w_star.shape=}")
        if not np.all(np.isfinite(w_star)):
            raise ConfigurationError("w_star must be finite")
        if not 0.0 < alpha < 1.0:
            raise ConfigurationError(f"alpha must lie in (0, 1), got {alpha}")
        domain.check_sample_count(n_samples)
        if max_rejection_rounds < 1:
            raise ConfigurationError(f"max_rejection_rounds must be >= 1, got {max_rejection_rounds}")
        self.domain = domain
        self.w_star = w_star
        self.n_samples = int(n_samples)
        self.alpha = float(alpha)
        self.max_rejection_rounds = int(max_rejection_rounds)
        self.stats: Counter = Counter()

    def answer(self, query: Query, rng: np.random.Generator) -> Any:
        """The oracle's answer to ``query`` (see each interaction type)."""
        self.stats[query.interaction] += 1
        return get_interaction(query.interaction).oracle_answer(query, self, rng)
