"""A slow, direct test oracle for Eq. 2, written independently of the fast code.

Plain Python loops and ``math.exp`` in linear space, straight from the paper:
the response probability of Eq. 3 from each choice's (c+, c-) sets (Table 1),
then Eq. 2 summed over queries, choices and weights.  Only for tiny N, M and
moderate beta (no log-space tricks, so large rewards would overflow).
"""

from __future__ import annotations

import itertools
import math


def _reward(phi, w, beta):
    return beta * sum(a * b for a, b in zip(phi, w))


def boltzmann(c_plus, c_minus, w, beta):
    """Eq. 3: sum_{c+} e^{beta phi.w} / sum_{c+ u c-} e^{beta phi.w}."""
    num = sum(math.exp(_reward(p, w, beta)) for p in c_plus)
    den = num + sum(math.exp(_reward(p, w, beta)) for p in c_minus)
    return num / den


def queries(kind, n):
    """Queries in the order the library documents."""
    if kind == "demonstration":
        return [None]
    if kind == "preference":
        return list(itertools.combinations(range(n), 2))
    return list(range(n))


def choice_probabilities(kind, query, phi, w, beta):
    """[P(c | q, w) for c in the choice space], choices in the library's order."""
    n = len(phi)
    if kind == "demonstration":
        # c+ = t, c- = T \ t
        return [boltzmann([phi[c]], [phi[t] for t in range(n) if t != c], w, beta) for c in range(n)]
    if kind == "preference":
        i, j = query
        return [boltzmann([phi[i]], [phi[j]], w, beta), boltzmann([phi[j]], [phi[i]], w, beta)]
    if kind == "correction":
        # Eq. 7's ratio e(c) / (e(c) + e(q)) for every c in T, then normalised over c
        raw = [boltzmann([phi[c]], [phi[query]], w, beta) for c in range(n)]
        total = sum(raw)
        return [x / total for x in raw]
    if kind == "binary":
        # Eq. 63: p = P_demo(q | w); P(+) = p / ((1 - p) / (N - 1) + p)
        p = boltzmann([phi[query]], [phi[t] for t in range(n) if t != query], w, beta)
        alpha = (1 - p) / (n - 1) + p
        positive = p / alpha
        return [1 - positive, positive]
    raise ValueError(kind)


def gain(kind, phi, omega, beta):
    """Eq. 2 for every query (divided by M, as the library reports it)."""
    m = len(omega)
    out = []
    for q in queries(kind, len(phi)):
        table = [choice_probabilities(kind, q, phi, w, beta) for w in omega]  # [w][c]
        total = 0.0
        for c in range(len(table[0])):
            column = sum(table[k][c] for k in range(m))
            for k in range(m):
                p = table[k][c]
                if p > 0:
                    total += p * math.log(m * p / column)
        out.append(total / m)
    return out
