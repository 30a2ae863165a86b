"""The slow, direct test oracle for Eq. 2 now ships with the checkers, in
:mod:`inquire_opt.testing.enumeration`; these are its former names."""

from __future__ import annotations

from inquire_opt.testing import boltzmann, paper_choice_probabilities, paper_gain, paper_queries

choice_probabilities = paper_choice_probabilities
queries = paper_queries


def gain(kind, phi, omega, beta):
    """Eq. 2 for every query (divided by M, as the library reports it), as a list."""
    return paper_gain(kind, phi, omega, beta).tolist()


__all__ = ["boltzmann", "choice_probabilities", "queries", "gain"]
