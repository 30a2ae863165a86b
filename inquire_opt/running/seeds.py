"""Seeds: every random draw of a campaign comes from one root seed.

Generators are derived by ``numpy.random.SeedSequence(seed, spawn_key=key)``
with keys that name what they are for (see :mod:`inquire_opt.running.experiment`),
so the records do not depend on the order units run in, nor on the worker.
"""

from __future__ import annotations

import zlib

import numpy as np

__all__ = ["rng_for", "agent_key"]


def rng_for(seed: int, *key: int) -> np.random.Generator:
    """The generator of ``key`` under the root ``seed``."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=key)))


def agent_key(name: str) -> int:
    """A stable integer for an agent's name (its key in the seed tree)."""
    return zlib.crc32(name.encode("utf-8"))
