"""Float32 screening, float64 decision: the error bounds and the rule that makes them exact.

A screened kernel computes every query's gain in float32 (:mod:`.float32`), then
rescores in float64 every query whose float32 gain lies within ``2 E`` of the float32
best, where ``E`` bounds ``|g32 - g64|`` for every query of the call.  It returns
an array ``v`` (float64) that holds

- the float64 gain, bit for bit what the float64 kernel returns, of every
  rescored query (the *candidates*), and
- the float32 *screening value* (exactly upcast) of every other query: not its gain,
  only a value provably below the float64 best.

Why the decision is exact.  Let ``g*`` be the largest float64 gain and ``t = max g32``.
From ``|g32 - g64| <= E``: ``g* >= g64[argmax g32] >= t - E``.  Every query whose
float64 gain equals ``g*`` has ``g32 >= g* - E >= t - 2E``, so all of them are
candidates; every other query has ``g32 < t - 2E <= g* - E < g*``.  Hence
``argmax(v)`` (the first index of the maximum) and ``v[argmax(v)]`` equal those of
the float64 gains bit for bit, ties included: an agent that uses only the argmax of
each type and that maximum (Eq. 10) makes the records of float64 selection.  The
threshold ``t - 2E`` is taken with ``E`` inflated by 1e-6 relative, which covers the
rounding of the subtraction.

The bounds (:func:`correction_bound`, :func:`preference_bound`) are first-order
forward error bounds of the float32 kernels, for any order of summation, with

- ``u = 2**-24`` (float32's unit roundoff, half its epsilon); ``gamma_k = k u / (1 - k u)``,
  the bound of a sum or dot product of ``k`` terms relative to the sum of their moduli;
- ``rho`` = the largest term of the logits: the largest per-sample spread of R
  (``|log u_t| <= rho`` for ``u_t = exp(R_t - max R)``), ``rho' = rho + log 2``;
- ``+``, ``*``, ``/`` correctly rounded (``<= u`` relative) and float32 ``log`` within
  4 ulps (``<= 8u`` relative; measured 3.4 on this build, checked by a test);
  ``u_t``, ``log u_t`` and ``u_t log u_t`` are computed in float64 and rounded once.

Correction (``N`` choices, ``sigma = u_c / (u_c + u_q)``, ``Z = sum_c sigma >= 1/2``):
``log sigma = log u_c - log(u_c + u_q)`` is off by at most ``u (10 rho' + 2)``, sigma by
``4u`` relative.  ``B = sum_c sigma log sigma`` has same-signed terms with
``|B| / Z <= log(N / Z) <= log 2N =: H`` (Jensen on ``-x log x``), so
``|dB| / Z <= (gamma_N + 4u) H + u (10 rho' + 2)``; ``Z`` is off by ``zeta = gamma_N + 4u``
relative; ``A = B / Z - log Z`` by ``2 zeta H + zeta + u (10 rho' + 2)``;
``S_c = sum_m sigma / Z`` by ``s = gamma_M + zeta + 6u`` relative, and
``(1/M) sum_c S_c |1 + log S_c| <= 2 + log(M N)``, so

    E_corr = 2 zeta H + zeta + u (10 rho' + 2) + s K,   K = 2 + log(M N).

``H`` and ``K`` are a-priori bounds; the float32 kernel also returns the largest
``|B| / Z`` and ``(1/M) sum_c S_c |1 + log S_c|`` it computed (N x M and N values
per query, no extra pass over the tensor), and those, enlarged to cover their own
rounding, replace ``H`` and ``K`` when smaller (typically 2.4 and 1.3-3.3 instead of
7.6 and 13.5 at N = 1000, M = 100: a bound 3.5x tighter).

Preference (two choices, sums over the M samples only, in the factored form
``sum_c P log P = (a_i + a_j) / s - log s`` whose pieces are up to ``rho`` large):

    E_pref = (2 gamma_M + 12u) rho' + 2u + (gamma_M + 4u) (2 + log 2M).

A bound of the same form with float64's ``u = 2**-53`` (times ``2 rho + 4``: the float64
kernels take ``exp(R - max)`` themselves, and sum ``sigma log u_c`` and ``sigma log s``
apart) covers the float64 kernels' own error, ``E64``; the margin is ``2 (E32 + E64)``.
Second-order terms are covered by a factor 1.01.

Dense formula (``gain_from_log_probabilities``: the binary type's kernel and any type
without a fast kernel; C choices): from ``log p`` rounded to float32 (``u |log p|``
relative on p, plus the exp's ``8u``) and ``sum_c p |log p| <= log C``,
``p log^2 p <= 4/e^2``, ``p <= S_c``:

    E_dense = (gamma_CM + 10u) log C + (gamma_M + 8u) (2 + log MC)
              + u (log C (1 + log M) + 2 (4/e^2) C).

At N = 1000, M = 100, rho = 40 (beta = 20, unit features): E_corr = 1.9e-3 a priori
(5.0e-4 to 5.9e-4 with the computed ``H`` and ``K``), E_pref = 5.7e-4, E_dense
(binary) = 5.7e-5, each E64 below 1.1e-9; the largest errors measured
there are about 2e-6 (correction), 7e-6 (preference) and 8e-7 (binary): the bounds are
worst cases, hundreds of times the typical error, yet the margins still leave
about one query in a thousand to rescore at the paper's size (benchmarks/bench_gain.py).

Where float32 is not safe the kernels keep float64: a spread above
:data:`FLOAT32_RANGE` (``exp(-rho)`` must stay a normal float32, > 1.2e-38 = e^-87.3;
beyond it the plain float64 kernels run: factored up to ``FACTORED_RANGE``, stable beyond),
an explicit ``kernel="stable"``, non-finite screening values, or a bound above
:data:`SCREEN_LIMIT` (nothing left to screen).  The demonstration's single query
is never screened.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from inquire_opt.acquisition.information_gain import GainWorkspace

__all__ = [
    "PRECISIONS",
    "FLOAT32_RANGE",
    "SCREEN_LIMIT",
    "Screening",
    "correction_bound",
    "preference_bound",
    "dense_bound",
    "candidates",
    "decide",
]

#: "float32-screened": float32 screening, float64 decision; "float64": the plain float64 kernels
PRECISIONS = ("float32-screened", "float64")
#: largest per-sample reward spread for the float32 kernels: e^-80 = 1.8e-35 is a normal float32
FLOAT32_RANGE = 80.0
#: a bound above this many nats screens nothing worth the float32 pass: float64 instead
SCREEN_LIMIT = 0.05
#: candidates costing more than this share of the float64 pass: the float64 pass runs instead ...
CROWDED = 0.3
#: ... and the next REST calls of that kernel on the workspace skip the float32 pass
REST = 3
U32 = 2.0**-24
U64 = 2.0**-53
LOG_RELATIVE = 8.0  # float32 log: 4 ulps <= 8u relative
EXP_RELATIVE = 8.0  # float32 exp: likewise
SECOND_ORDER = 1.01


def _gamma(k: int, u: float) -> float:
    return k * u / (1.0 - k * u)


def correction_bound(
    n: int, m: int, spread: float, *, h: float | None = None, kt: float | None = None, float64: bool = False
) -> float:
    """Bound on ``|g - gain|`` for every correction query: of the float32 kernel, or with
    ``float64`` of the float64 factored kernel (module docstring).  ``h`` and ``kt``: the
    largest ``|B| / Z`` and ``(1/M) sum_c S_c |1 + log S_c|`` as the float32 kernel
    computed them, which replace their a-priori bounds ``log 2N`` and ``2 + log MN``
    (after covering their own error) when smaller."""
    rho = spread + math.log(2.0)
    u = U64 * (2 * rho + 4) if float64 else U32  # float64: exp(R - max) is taken in that precision
    zeta = _gamma(n, u) + 4 * u
    s = _gamma(m, u) + zeta + 6 * u
    log_err = u * ((2 + LOG_RELATIVE) * rho + 2)
    if float64:  # the float64 kernel sums sigma log u_c and sigma log s apart: terms up to rho
        log_err += 2 * zeta * rho
    big_h, big_kt = math.log(2.0 * n), 2.0 + math.log(m * n)
    if h is not None:  # |B/Z - computed| <= 2 zeta H + log_err
        big_h = min(big_h, (h + log_err) / (1.0 - 2 * zeta))
    if kt is not None:  # |d(x |1 + log x|)| <= (2 + |log x|) |dx|, |dS| <= s S
        big_kt = min(big_kt, (kt + 2 * s * (1 + s)) / (1.0 - s * (1 + s)))
    return SECOND_ORDER * (2 * zeta * big_h + zeta + log_err + s * big_kt)


def preference_bound(m: int, spread: float, *, float64: bool = False) -> float:
    """Bound on ``|g - gain|`` for every preference pair: of the float32 kernel, or with
    ``float64`` of the float64 factored kernel (module docstring)."""
    rho = spread + math.log(2.0)
    u = U64 * (2 * rho + 4) if float64 else U32
    g = _gamma(m, u)
    return SECOND_ORDER * ((2 * g + (4 + LOG_RELATIVE) * u) * rho + 2 * u + (g + 4 * u) * (2.0 + math.log(2.0 * m)))


def dense_bound(c: int, m: int, *, float64: bool = False) -> float:
    """Bound on ``|g - gain|`` for every query of the dense formula from log probabilities
    (C choices, M samples; ``gain_from_log_probabilities``): float32, or with ``float64``
    its float64 evaluation (module docstring)."""
    u = U64 if float64 else U32
    log_c = math.log(c) if c > 1 else 0.0
    plog2p = 4.0 / math.e**2 * c  # p log^2 p <= 4 / e^2 per entry
    a = (_gamma(c * m, u) + (2 + EXP_RELATIVE) * u) * log_c + u * plog2p
    t = (_gamma(m, u) + EXP_RELATIVE * u) * (2.0 + math.log(m * c)) + u * (log_c * (1 + math.log(m)) + plog2p)
    return SECOND_ORDER * (a + t) + c * 1e-35  # + entries below float32's normal range (p < 1.2e-38)


@dataclass(frozen=True)
class Screening:
    """What one screened kernel call did: its ``queries``, how many were ``rescored``
    in float64, and the ``margin`` (twice the bound) below the float32 best."""

    kernel: str
    queries: int
    rescored: int
    margin: float

    @property
    def fraction(self) -> float:
        return self.rescored / self.queries if self.queries else 0.0


def candidates(screen: np.ndarray, bound: float) -> np.ndarray:
    """Indices (ascending) of the queries whose screening value is within ``2 * bound``
    of the best: they hold every query whose float64 gain can be the largest."""
    threshold = float(np.max(screen)) - 2.0 * bound * (1.0 + 1e-6)
    return np.flatnonzero(screen >= threshold)


def decide(
    workspace: GainWorkspace,
    kernel: str,
    screen: Callable[[], tuple[np.ndarray, float]],
    rescore: Callable[[np.ndarray], np.ndarray],
    full: Callable[[], np.ndarray],
    cost: Callable[[np.ndarray], float] | None = None,
) -> np.ndarray:
    """The screened result: the screening values (float64 array of float32 values) and
    their bound from ``screen()``, with the float64 values ``rescore(rows)`` written over
    the candidates; or ``full()`` (the float64 kernel, exact everywhere) when the screen is
    unusable, or when the candidates would cost more than :data:`CROWDED` of it
    (``cost(rows)``, default their share of the queries: a collapsed belief leaves every
    gain within the margin); then the next :data:`REST` calls of this kernel on
    ``workspace`` skip the float32 pass before trying again.  Records a
    :class:`Screening` on ``workspace.last_screening`` (``rescored`` = all queries when
    the float64 pass ran, None when no screen was computed)."""
    rest = workspace.screen_rest
    if rest.get(kernel, 0) > 0:
        rest[kernel] -= 1
        return full()
    values, bound = screen()
    if not (bound <= SCREEN_LIMIT) or not np.all(np.isfinite(values)):
        return full()
    rows = candidates(values, bound)
    if (cost(rows) if cost is not None else len(rows) / len(values)) > CROWDED:
        rest[kernel] = REST
        workspace.last_screening = Screening(kernel, len(values), len(values), 2.0 * bound)
        return full()
    values[rows] = rescore(rows)
    workspace.last_screening = Screening(kernel, len(values), len(rows), 2.0 * bound)
    return values
