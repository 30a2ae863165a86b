"""Seed keys: one named enum for ``running`` and ``teach``, whose values are part of the records."""

from __future__ import annotations

import numpy as np

from inquire_opt.running.seeds import SeedKey, rng_for, seed_sequence
from inquire_opt.teach import practice, study, texts, view_base

#: the keys' values when they were bare integers: changing one would change every draw it seeds
PINNED = {
    "TASK": 0,
    "QUERY_STATES": 1,
    "AGENT": 2,
    "QUERY_SAMPLES": 3,
    "TEST_SAMPLES": 4,
    "INITIAL_BELIEF": 5,
    "ORACLE_SAMPLES": 6,
    "CANDIDATE_STATES": 7,
    "CANDIDATE_SAMPLES": 8,
    "ASSIGNMENT": 11,
    "PRACTICE": 13,
    "EXAMPLE": 14,
}


def test_seed_keys_keep_their_values_and_none_is_reused():
    assert {k.name: k.value for k in SeedKey} == PINNED
    assert len(set(PINNED.values())) == len(PINNED)  # an alias would share a generator with another purpose


def test_a_named_key_draws_what_its_integer_drew():
    for key in SeedKey:
        named, bare = (
            rng_for(7, key, 1, 2),
            np.random.Generator(np.random.PCG64(np.random.SeedSequence(7, spawn_key=(int(key), 1, 2)))),
        )
        assert np.array_equal(named.integers(0, 2**62, 4), bare.integers(0, 2**62, 4))
    assert seed_sequence(7, SeedKey.AGENT, 3).spawn_key == (2, 3)
    assert all(type(k) is int for k in seed_sequence(7, SeedKey.AGENT, 3).spawn_key)


def test_teach_streams_are_the_shared_keys():
    assert practice.PRACTICE_STREAM is SeedKey.PRACTICE
    assert texts.EXAMPLE_STREAM is SeedKey.EXAMPLE
    assert study._ASSIGN_KEY is SeedKey.ASSIGNMENT
    assert view_base.ALTERNATIVES_STREAM is SeedKey.ALTERNATIVES


def test_the_alternatives_key_is_the_bare_seven_the_study_app_drew_with():
    # an alias of CANDIDATE_STATES (its keys have three elements, CANDIDATE_STATES's four)
    assert int(SeedKey.ALTERNATIVES) == 7 and SeedKey.ALTERNATIVES is SeedKey.CANDIDATE_STATES
    assert "ALTERNATIVES" in SeedKey.__members__ and "ALTERNATIVES" not in {k.name for k in SeedKey}
