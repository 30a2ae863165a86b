"""The slow reference for the gains, written from the paper with plain loops.

:func:`enumerated_gain` is Eq. 9 (divided by M) over dense probabilities (Q, C, M);
:func:`paper_gain` is Eq. 2 for the built-in types from their response model
(Eq. 3-8, Table 1) in linear space with ``math.exp``: only for tiny N, M and
moderate rewards.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from inquire_opt.errors import ConfigurationError

__all__ = ["enumerated_gain", "boltzmann", "paper_queries", "paper_choice_probabilities", "paper_gain", "PAPER_KINDS"]


def enumerated_gain(probabilities: np.ndarray) -> np.ndarray:
    """Eq. 9 divided by M, by plain loops: ``(1/M) sum_c sum_w P log(M P / sum_w' P)``
    for each query of a dense (Q, C, M) probability array."""
    p = np.asarray(probabilities, dtype=float)
    n_q, n_c, m = p.shape
    out = []
    for q in range(n_q):
        total = 0.0
        for c in range(n_c):
            column = sum(float(p[q, c, k]) for k in range(m))
            for k in range(m):
                if p[q, c, k] > 0:
                    total += float(p[q, c, k]) * math.log(m * float(p[q, c, k]) / column)
        out.append(total / m)
    return np.array(out)


def boltzmann(c_plus, c_minus, w, beta) -> float:
    """Eq. 3 in linear space: sum_{c+} e^{beta phi.w} / sum_{c+ u c-} e^{beta phi.w}."""

    def e(phi):
        return math.exp(beta * sum(a * b for a, b in zip(phi, w)))

    num = sum(e(p) for p in c_plus)
    return num / (num + sum(e(p) for p in c_minus))


def paper_queries(kind: str, n: int) -> list:
    """The queries of a built-in type in its documented order."""
    if kind == "demonstration":
        return [None]
    if kind == "preference":
        return list(itertools.combinations(range(n), 2))
    return list(range(n))


def paper_choice_probabilities(kind: str, query, phi, w, beta) -> list[float]:
    """``[P(c | q, w) for c]`` of a built-in type straight from the paper (Eq. 3-8, Table 1)."""
    n = len(phi)
    if kind == "demonstration":  # Eq. 5: c+ = t, c- = T \ t
        return [boltzmann([phi[c]], [phi[t] for t in range(n) if t != c], w, beta) for c in range(n)]
    if kind == "preference":  # Eq. 6
        i, j = query
        return [boltzmann([phi[i]], [phi[j]], w, beta), boltzmann([phi[j]], [phi[i]], w, beta)]
    if kind == "correction":  # Eq. 7's ratio for every c in T, normalised over c
        raw = [boltzmann([phi[c]], [phi[query]], w, beta) for c in range(n)]
        return [x / sum(raw) for x in raw]
    if kind == "binary":  # Eq. 63: p = P_demo(q | w); P(+) = p / ((1 - p) / (N - 1) + p)
        p = boltzmann([phi[query]], [phi[t] for t in range(n) if t != query], w, beta)
        positive = p / ((1 - p) / (n - 1) + p)
        return [1 - positive, positive]
    raise ConfigurationError(f"paper_choice_probabilities knows the built-in types only, not {kind!r}")


def _paper_probabilities(kind: str, phi, omega, beta) -> np.ndarray:
    phi, omega = np.asarray(phi, float).tolist(), np.asarray(omega, float).tolist()
    return np.array(
        [[paper_choice_probabilities(kind, q, phi, w, beta) for w in omega] for q in paper_queries(kind, len(phi))]
    ).transpose(0, 2, 1)  # (Q, C, M)


def paper_gain(kind: str, phi, omega, beta) -> np.ndarray:
    """Eq. 2 for every query of a built-in type (divided by M), from the paper's model.
    Linear space: only for tiny N, M and moderate rewards."""
    return enumerated_gain(_paper_probabilities(kind, phi, omega, beta))


PAPER_KINDS = ("demonstration", "preference", "correction", "binary")
