"""Gains of ranking queries: the candidates' pairs ranked by the fast preference kernel.

Building a ranking's candidates needs every pair's comparison gain (N^2 M entries); the
blocked preference kernel computes them several times faster than the row-by-row formula of
:func:`~inquire_opt.core.interactions.ranking.pair_gains`, in float64 (so that the candidates
follow exact gains), into a workspace of its own kept per thread.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

import numpy as np

from inquire_opt.acquisition.information_gain import GainWorkspace, gain_from_log_probabilities, preference_gains

if TYPE_CHECKING:
    from inquire_opt.core.interactions.ranking import Ranking

__all__ = ["ranking_kernel"]

_LOCAL = threading.local()


def ranking_kernel(interaction: Ranking, r: np.ndarray, workspace: GainWorkspace | None = None) -> np.ndarray:
    """Expected information gain of each of the ranking's candidate k-subsets (its query order)."""
    interaction.check_samples(r.shape[0])
    if getattr(_LOCAL, "workspace", None) is None:
        _LOCAL.workspace = GainWorkspace(precision="float64")
    pairs = preference_gains(r, _LOCAL.workspace)
    return gain_from_log_probabilities(interaction.log_probabilities(r, pair_gains=pairs))
