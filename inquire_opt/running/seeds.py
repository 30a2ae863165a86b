"""Seeds: every random draw of a campaign comes from one root seed.

Generators are derived by ``numpy.random.SeedSequence(seed, spawn_key=key)``
with keys that name what they are for: the first element of every key is a
:class:`SeedKey` (see :mod:`inquire_opt.running.experiment` for the learning
runs' keys), so the records do not depend on the order units run in, nor on
the worker.
"""

from __future__ import annotations

import zlib
from enum import IntEnum

import numpy as np

__all__ = ["SeedKey", "rng_for", "seed_sequence", "agent_key"]


class SeedKey(IntEnum):
    """The first element of a seed key: what the generator is for.

    The values are part of the records (a value changed would change every draw it seeds),
    so they never change; ``running`` uses 0-8 and ``teach`` 11, 13 and 14 (9, 10 and 12 are
    unused).  A new purpose takes a new value, with one exception kept from before the keys had
    names: the study app drew its alternatives with a bare 7, so :attr:`ALTERNATIVES` is 7, as
    :attr:`CANDIDATE_STATES` is (changing it would change the study app's pictures and records).
    Its keys have three elements and ``CANDIDATE_STATES``'s four, so the two never make the same
    generator.  Being an alias, ``SeedKey.ALTERNATIVES is SeedKey.CANDIDATE_STATES`` and iterating
    the enum lists the value once, as ``CANDIDATE_STATES``."""

    #: ``(TASK, task)``: a task's ground truth ``w*`` and its test states
    TASK = 0
    #: ``(QUERY_STATES, task, run)``: the K query states of a run
    QUERY_STATES = 1
    #: ``(AGENT, task, run, crc32(agent))``: an agent's own draws, its teacher's and its evaluation's
    AGENT = 2
    #: ``(QUERY_SAMPLES, task, run, k)``: the N trajectories sampled from query state k, shared by every agent
    QUERY_SAMPLES = 3
    #: ``(TEST_SAMPLES, task, x)``: the N trajectories of test state x (``performance="samples"``)
    TEST_SAMPLES = 4
    #: ``(INITIAL_BELIEF, task, run)``: the uniform belief every agent of a run starts from
    INITIAL_BELIEF = 5
    #: ``(ORACLE_SAMPLES, task, run, k, purpose, round)``: the oracle's common sample sets T'
    ORACLE_SAMPLES = 6
    #: ``(CANDIDATE_STATES, task, run, k)``: the extra candidate query states of a state-choosing agent
    CANDIDATE_STATES = 7
    #: ``(CANDIDATE_SAMPLES, task, run, k, j)``: the N trajectories of candidate state j >= 1
    CANDIDATE_SAMPLES = 8
    #: ``(ALTERNATIVES, run, k)``: the alternatives a participant picks among for query k
    #: (``inquire_opt.teach.view_base``); an alias of ``CANDIDATE_STATES`` (see above)
    ALTERNATIVES = 7
    #: ``(ASSIGNMENT, block)``: a study's balanced assignment of agents to runs (``inquire_opt.teach.study``)
    ASSIGNMENT = 11
    #: ``(PRACTICE, run)``: a participant's practice question (``inquire_opt.teach.practice``)
    PRACTICE = 13
    #: ``(EXAMPLE,)``: the instructions' example question (``inquire_opt.teach.texts``)
    EXAMPLE = 14


def seed_sequence(seed: int, *key: int) -> np.random.SeedSequence:
    """The seed sequence of ``key`` (a :class:`SeedKey`, then integers) under the root ``seed``;
    its ``spawn_key`` holds plain integers, the same as before the keys had names."""
    return np.random.SeedSequence(seed, spawn_key=tuple(int(k) for k in key))


def rng_for(seed: int, *key: int) -> np.random.Generator:
    """The generator of ``key`` (a :class:`SeedKey`, then integers) under the root ``seed``."""
    return np.random.Generator(np.random.PCG64(seed_sequence(seed, *key)))


def agent_key(name: str) -> int:
    """A stable integer for an agent's name (its key in the seed tree)."""
    return zlib.crc32(name.encode("utf-8"))
